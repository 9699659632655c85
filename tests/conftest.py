"""Test configuration: headless MuJoCo rendering (EGL) unless the caller chose a backend."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest


def loopback_only() -> bool:
    """True inside a network namespace whose only interface is ``lo`` (``unshare -n``), where
    Ray binds 127.0.0.1 and no test can send traffic to any other address."""
    import socket

    try:
        return [name for _, name in socket.if_nameindex()] == ["lo"]
    except OSError:
        return False


def pytest_collection_modifyitems(config, items):
    """Tests marked ``ray`` start Ray: they run only with the extra installed and inside a
    loopback-only network namespace (``.ci/run`` runs the suite so); otherwise they are
    skipped, saying how to run them."""
    try:
        import ray  # noqa: F401
        have_ray = True
    except ImportError:
        have_ray = False
    isolated = loopback_only()
    if have_ray and isolated:
        return
    why = ("needs the Ray extra: pip install -e '.[ray]'" if not have_ray else
           "starts Ray: run inside a loopback-only network namespace, as root: "
           "unshare -n sh -c 'ip link set lo up && python -m pytest -q'")
    for item in items:
        if "ray" in item.keywords:
            item.add_marker(pytest.mark.skip(reason=why))
