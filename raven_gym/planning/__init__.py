"""Planning core: geometry, DAVG visibility-graph planner, reference trajectory, cf-MPC and the
DAVG + cf-MPC controller (the paper's MPC baseline at radius 1.0 m). numpy, with the per-tick
numerics compiled by numba."""

from raven_gym.planning.cfmpc import CfMpc, MpcResult
from raven_gym.planning.controller import DavgCfMpcController
from raven_gym.planning.davg import Path, VisibilityGraphPlanner
from raven_gym.planning.reference import Reference, build_reference

__all__ = [
    "CfMpc",
    "DavgCfMpcController",
    "MpcResult",
    "Path",
    "Reference",
    "VisibilityGraphPlanner",
    "build_reference",
]
