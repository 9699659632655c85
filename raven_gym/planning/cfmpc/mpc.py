"""The cf-MPC facade: validate once, fill the QP, call the backend, fall back on failure."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from raven_gym._validation import require_array, require_int, require_positive
from raven_gym.config import MpcConfig
from raven_gym.planning.cfmpc import kernels
from raven_gym.planning.cfmpc.backends import BackendSolution, QpBackend, make_backend, parse_solver
from raven_gym.planning.cfmpc.fallback import (
    brake_plan,
    rollout,
    shifted_plan,
    violation,
)
from raven_gym.planning.cfmpc.problem import QpBuilder, QpProblem, TickData
from raven_gym.planning.reference import Reference

__all__ = ["MPC_STATUSES", "CfMpc", "MpcResult"]

#: Every value of :attr:`MpcResult.status`.
MPC_STATUSES = ("solved", "solved_inaccurate", "fallback_shifted", "fallback_brake")
_OK_STATUSES = ("solved", "solved_inaccurate")


@dataclass(frozen=True)
class MpcResult:
    """Outcome of one :meth:`CfMpc.solve`.

    Attributes:
        command: (3,) body-frame command ``(v_x [m/s], v_y [m/s], w_z [rad/s])`` to send now
            (``inputs[0]``).
        states: (N+1, 3) predicted world ``(x, y, psi)``; row 0 is the measured state.
        inputs: (N, 3) planned inputs, within the input box and the rate bounds.
        slack: (K,) obstacle slacks ``delta_j >= 0`` [m] (solved), or the largest half-plane
            violation of the fallback plan (fallback).
        status: one of :data:`MPC_STATUSES`.
        ok: the QP was solved (``"solved"`` or ``"solved_inaccurate"``).
        iterations: solver iterations (0 when the backend does not report them).
        solver_status: the backend's own status text (for diagnostics).
    """

    command: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    slack: np.ndarray
    status: str
    ok: bool
    iterations: int
    solver_status: str


class CfMpc:
    """Collision-free MPC tracking a :class:`~raven_gym.planning.reference.Reference`.

    The QP and its implied bounds are described in :mod:`raven_gym.planning.cfmpc.problem`,
    the backends in :mod:`raven_gym.planning.cfmpc.backends`. :meth:`solve` never raises for a
    runtime failure: when the backend returns no usable solution the MPC reuses the shifted
    previous plan (``"fallback_shifted"``, if one is younger than ``max_plan_age``) or brakes
    within the rate bounds (``"fallback_brake"``). Every returned plan is projected onto the
    input box and rate bounds (on a solved QP this moves it by at most the solver tolerance).
    Predicted states are the solver's (the model holds to its tolerance); a fallback plan's
    states are the model rollout of its inputs.

    Args:
        config: MPC parameters (horizon N, dt_mpc, bounds, weights, solver, tolerances).
        num_obstacles: K, fixed for the life of the object (the QP structure depends on it).
        ctrl_dt: control tick [s]; the first move may differ from the previous command by at
            most ``du_max * ctrl_dt``.

    Raises:
        ValueError: ``config.solver`` is not ``"daqp-native"``, ``"osqp"``, a name in
            ``qpsolvers.available_solvers`` or ``"qpsolvers:<available name>"``; or a bad
            ``num_obstacles`` / ``ctrl_dt``.
    """

    def __init__(
        self, config: MpcConfig | None = None, num_obstacles: int = 3, ctrl_dt: float = 0.02
    ) -> None:
        config = MpcConfig() if config is None else config
        if not isinstance(config, MpcConfig):
            raise ValueError(f"config must be an MpcConfig, got {type(config).__name__}")
        self.config = config
        self.num_obstacles = require_int("num_obstacles", num_obstacles, minimum=0)
        self.ctrl_dt = require_positive("ctrl_dt", ctrl_dt)
        self.horizon = config.horizon
        self.dt = config.dt
        name = parse_solver(config.solver)
        self.builder = QpBuilder(config, self.num_obstacles, self.ctrl_dt)
        self.backend: QpBackend = make_backend(name, self.builder)
        self.reset()

    @property
    def solver(self) -> str:
        """The backend in use: ``"daqp-native"``, ``"osqp"`` or ``"qpsolvers:<name>"``."""
        return self.backend.name

    def reset(self) -> None:
        """Forget the warm start and the previous plan (start of an episode).

        A reset object behaves bit for bit like a new one.
        """
        self._last_plan: np.ndarray | None = None  # (N, 3) inputs of the last solved QP
        self._plan_age = 0  # control ticks since _last_plan was computed
        self._last_states: np.ndarray | None = None  # (N+1, 3) states of the last plan
        self.backend.reset()

    def check_inputs(
        self,
        state: np.ndarray,
        reference: Reference | np.ndarray,
        centers: np.ndarray,
        radii: np.ndarray,
        u_prev: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The five inputs of :meth:`solve` as checked, fresh float64 arrays.

        Raises:
            ValueError: naming the argument, on a wrong shape, a non-finite value or a
                negative radius.
        """
        n_k = self.num_obstacles
        ref = reference.states if isinstance(reference, Reference) else reference
        if n_k == 0 and np.size(centers) == 0:
            centers = np.zeros((0, 2))
        x0 = require_array("state", state, (3,))
        ref = require_array("reference", ref, (self.horizon + 1, 3))
        centers = require_array("centers", centers, (n_k, 2))
        radii = require_array("radii", radii, (n_k,))
        u_prev = require_array("u_prev", u_prev, (3,))
        if n_k and float(radii.min()) < 0.0:
            raise ValueError(f"radii must be >= 0, got {radii.tolist()}")
        return x0, ref, centers, radii, u_prev

    def build_qp(
        self,
        state: np.ndarray,
        reference: Reference | np.ndarray,
        centers: np.ndarray,
        radii: np.ndarray,
        u_prev: np.ndarray,
        prune: bool = False,
        velocities: np.ndarray | None = None,
    ) -> QpProblem:
        """This tick's QP, built but not solved.

        Args:
            state: (3,) measured ``(x, y, psi)`` [m, m, rad].
            reference: :class:`Reference` or its (N+1, 3) states.
            centers: (K, 2) obstacle centres [m].
            radii: (K,) collision radii R_j [m] (0 switches an obstacle off).
            u_prev: (3,) previous command (body frame).
            prune: leave out of ``G`` the half-planes that no admissible trajectory can make
                active (the solution is the same).
            velocities: (K, 2) obstacle velocities [m/s] for the constant-velocity
                prediction of the half-planes (``None``: static; see
                :meth:`~raven_gym.planning.cfmpc.problem.QpBuilder.fill`).

        Returns:
            The :class:`~raven_gym.planning.cfmpc.problem.QpProblem` (fresh arrays).
        """
        tick = self.builder.fill(*self.check_inputs(state, reference, centers, radii, u_prev),
                                 self.check_velocities(velocities))
        return self.builder.assemble(tick, prune=prune)

    def check_velocities(self, velocities: np.ndarray | None) -> np.ndarray | None:
        """``velocities`` (K, 2) as a checked, C-contiguous float64 array (``None`` stays
        ``None``: static obstacles); ``ValueError`` naming it on a wrong shape or value."""
        if velocities is None:
            return None
        if self.num_obstacles == 0 and np.size(velocities) == 0:
            return np.zeros((0, 2))
        return np.ascontiguousarray(
            require_array("velocities", velocities, (self.num_obstacles, 2)))

    def solve(
        self,
        state: np.ndarray,
        reference: Reference | np.ndarray,
        centers: np.ndarray,
        radii: np.ndarray,
        u_prev: np.ndarray,
        velocities: np.ndarray | None = None,
    ) -> MpcResult:
        """Solve this tick's QP (arguments as :meth:`build_qp`) and return the plan.

        Raises ``ValueError`` only for invalid input (shape, finiteness, negative radius).
        Solver failures become ``status`` ``"fallback_shifted"`` or ``"fallback_brake"``.
        """
        return self.solve_trusted(*self.check_inputs(state, reference, centers, radii, u_prev),
                                  velocities=self.check_velocities(velocities))

    def solve_trusted(
        self,
        state: np.ndarray,
        reference: np.ndarray,
        centers: np.ndarray,
        radii: np.ndarray,
        u_prev: np.ndarray,
        velocities: np.ndarray | None = None,
    ) -> MpcResult:
        """:meth:`solve` for a caller that has already checked its inputs.

        ``state`` (3,), ``reference`` (N+1, 3) states, ``centers`` (K, 2) C-contiguous,
        ``radii`` (K,) >= 0, ``u_prev`` (3,) and ``velocities`` (K, 2) C-contiguous or
        ``None`` must be finite float64 arrays (as returned by :meth:`check_inputs`); nothing
        is checked here. Same result as :meth:`solve`.
        """
        lin = None
        if velocities is not None and self._last_states is not None:
            lin = self._last_states  # linearise moving obstacles about the plan in progress
        tick = self.builder.fill(state, reference, centers, radii, u_prev, velocities, lin)
        self._plan_age += 1
        sol: BackendSolution = self.backend.solve(tick)
        return self._result(tick, sol)

    def _result(self, tick: TickData, sol: BackendSolution) -> MpcResult:
        status = sol.status
        if sol.z is not None:
            b = self.builder
            inputs, states, slack = kernels.solved_plan(sol.z, tick.x0, tick.u_prev, b.rate_lo,
                                                        b.rate_hi, b.box)
            self._last_plan = inputs
            self._plan_age = 0
        else:
            inputs, status = self._fallback(tick)
            states = rollout(self.builder, tick, inputs)
            slack = violation(tick, states)
        inputs.flags.writeable = False
        states.flags.writeable = False
        self._last_states = states
        slack.flags.writeable = False
        return MpcResult(
            command=inputs[0].copy(),
            states=states,
            inputs=inputs,
            slack=slack,
            status=status,
            ok=status in _OK_STATUSES,
            iterations=int(sol.iterations),
            solver_status=sol.raw,
        )

    def _fallback(self, tick: TickData) -> tuple[np.ndarray, str]:
        """Inputs after a solver failure: shifted previous plan if fresh, else braking."""
        age_s = self._plan_age * self.ctrl_dt
        if self._last_plan is not None and age_s <= self.config.max_plan_age + 1e-12:
            plan = shifted_plan(self.builder, tick, self._last_plan, age_s)
            if plan is not None:
                return plan, "fallback_shifted"
        return brake_plan(self.builder, tick), "fallback_brake"

    def rollout(self, state: np.ndarray, reference: Reference | np.ndarray,
                centers: np.ndarray, radii: np.ndarray, u_prev: np.ndarray,
                inputs: np.ndarray) -> np.ndarray:
        """(N+1, 3) states of this tick's QP model driven by ``inputs`` (N, 3)."""
        tick = self.builder.fill(*self.check_inputs(state, reference, centers, radii, u_prev))
        inputs = require_array("inputs", inputs, (self.horizon, 3))
        return rollout(self.builder, tick, inputs)
