"""Ray, for users who outgrow one machine: connecting to a local or remote cluster.

Ray is the optional extra ``pip install -e ".[ray]"``; nothing else in ``raven_gym`` imports it
unless asked for (``train.py --vec-env ray``, ``eval.py --ray``, ``docs/make_results.py
--ray``, ``sweep.py``). :func:`connect` starts a local Ray (no dashboard) or joins the cluster
at ``address`` (``host:port`` of the head's GCS, as printed by ``ray start --head``, or
``"auto"``), with ``RAY_ADDRESS`` as the fallback; an unreachable address fails within
seconds, naming it, before Ray is asked to connect.
"""

from __future__ import annotations

import os
import socket
from types import ModuleType
from typing import Any

#: How ``--vec-env ray`` / ``--ray`` say what to install.
INSTALL_HINT = 'pip install -e ".[ray]"  (or: pip install "ray>=2.40,<3")'


def require_ray(feature: str = "this feature") -> ModuleType:
    """The ``ray`` module; ``ImportError`` saying how to install it otherwise."""
    try:
        import ray
    except ImportError:
        raise ImportError(
            f"{feature} needs Ray, the optional extra of raven_gym: {INSTALL_HINT}"
        ) from None
    return ray


def resolve_address(address: str | None) -> str | None:
    """``address``, else ``RAY_ADDRESS``, else ``None`` (a local Ray)."""
    if address:
        return address
    return os.environ.get("RAY_ADDRESS") or None


def check_reachable(address: str, timeout: float = 5.0) -> None:
    """``ValueError`` naming ``address`` unless a TCP connection to it opens within
    ``timeout`` s (``"auto"`` and ``ray://`` client addresses are left to Ray)."""
    if address == "auto" or address.startswith("ray://"):
        return
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(f"Ray address must be host:port (or 'auto'), got {address!r}")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout):
            pass
    except OSError as exc:
        raise ValueError(
            f"cannot reach the Ray cluster at {address!r}: {exc} (start one with "
            f"`ray start --head`, or pass the address it prints)"
        ) from None


def connect(address: str | None = None, *, num_cpus: int | None = None,
            feature: str = "Ray") -> Any:
    """Ray, initialised: the running instance if there is one, else the cluster at
    ``address`` (or ``RAY_ADDRESS``), else a new local instance with ``num_cpus`` CPUs (all of
    this machine's by default). Returns the ``ray`` module."""
    ray = require_ray(feature)
    if ray.is_initialized():
        return ray
    address = resolve_address(address)
    if address is None:
        ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False,
                 configure_logging=False)
        return ray
    check_reachable(address)
    ray.init(address=address, log_to_driver=False, configure_logging=False)
    return ray


def node_id() -> str:
    """The Ray node id of the calling process (a driver, task or actor)."""
    return require_ray().get_runtime_context().get_node_id()


__all__ = ["INSTALL_HINT", "check_reachable", "connect", "node_id", "require_ray",
           "resolve_address"]
