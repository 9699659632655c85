"""Versions of the packages whose numerics decide an episode, for the records that results
and trained models carry (MuJoCo's contact solver, numpy's reductions, the QP solvers and
torch's kernels change the last bits of a trajectory from one build to the next, and a
closed loop can grow those bits into a different episode)."""

from __future__ import annotations

import sys
from importlib import metadata

#: This package's version (``raven_gym.__version__``).
__version__ = "0.1.0"

#: Distributions recorded by :func:`package_versions`, in this order.
RECORDED_PACKAGES = (
    "raven_gym", "numpy", "scipy", "numba", "mujoco", "osqp", "daqp", "qpsolvers",
    "gymnasium", "torch", "stable_baselines3",
)  # fmt: skip


def package_versions() -> dict[str, str]:
    """``{distribution: version}`` for the installed ones of :data:`RECORDED_PACKAGES`, plus
    ``"python"``; read from the installed metadata, nothing is imported."""
    out: dict[str, str] = {}
    for name in RECORDED_PACKAGES:
        try:
            out[name] = metadata.version(name.replace("_", "-"))
        except metadata.PackageNotFoundError:
            continue
    out["python"] = sys.version.split()[0]
    return out
