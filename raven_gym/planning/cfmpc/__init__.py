"""Collision-free MPC (cf-MPC): an LTV quadratic program that tracks the DAVG reference.

* :mod:`~raven_gym.planning.cfmpc.problem`: the QP (math, layout, per-tick fill,
  :class:`QpProblem` built but not solved).
* :mod:`~raven_gym.planning.cfmpc.backends`: the solvers behind one interface (condensed DAQP,
  native OSQP, any qpsolvers solver).
* :mod:`~raven_gym.planning.cfmpc.fallback`: projection onto the bounds and the plans used
  after a solver failure.
* :mod:`~raven_gym.planning.cfmpc.mpc`: :class:`CfMpc`, the facade, and :class:`MpcResult`.
* :mod:`~raven_gym.planning.cfmpc.kernels`: the per-tick numerics (fill, condensed planar QP,
  pruning, rollout, projection) as compiled loops.
"""

from raven_gym.planning.cfmpc.backends import BackendSolution, QpBackend
from raven_gym.planning.cfmpc.mpc import MPC_STATUSES, CfMpc, MpcResult
from raven_gym.planning.cfmpc.problem import OsqpForm, QpProblem

__all__ = [
    "MPC_STATUSES",
    "BackendSolution",
    "CfMpc",
    "MpcResult",
    "OsqpForm",
    "QpBackend",
    "QpProblem",
]
