"""Configs of the planning layer: the DAVG planner, the reference path and the cf-MPC.
"""

from __future__ import annotations

from dataclasses import dataclass

from raven_gym._validation import (
    require_bool,
    require_choice,
    require_int,
    require_non_negative,
    require_positive,
)
from raven_gym.config._common import float_tuple, str_field

#: Largest ``PlannerConfig.sides``. The polygon graph's memory and time grow as about
#: ``(K·sides)³`` (9 obstacles at 32 sides: ~2 s and ~300 MB per plan; at 48 sides ~1 GB);
#: at 32 sides the circumscribed polygon exceeds its disc by ``1/cos(π/32) - 1`` = 0.48 % of
#: the radius, so more sides buy nothing that the exact ``shape="circle"`` does not give.
MAX_POLYGON_SIDES = 32


PLANNER_SHAPES = ("circle", "polygon")


@dataclass(frozen=True)
class PlannerConfig:
    """DAVG visibility-graph planner.

    Attributes:
        shape: ``"circle"`` (exact tangent graph of discs) or ``"polygon"`` (each disc replaced
            by its circumscribed regular polygon with ``sides`` sides).
        sides: polygon sides (3 .. ``MAX_POLYGON_SIDES``), used only with ``shape="polygon"``.
        turn_weight: w_turn [m/rad], cost = length + w_turn * total heading change.
        prune: DAVG active-obstacle pruning (never changes the answer).
    """

    shape: str = "circle"
    sides: int = 6
    turn_weight: float = 0.3
    prune: bool = False

    def __post_init__(self) -> None:
        require_choice("shape", self.shape, PLANNER_SHAPES)
        require_int("sides", self.sides, minimum=3)
        if self.sides > MAX_POLYGON_SIDES:
            raise ValueError(
                f"sides must be <= {MAX_POLYGON_SIDES} (the polygon graph's memory grows as "
                f"(K·sides)³; at {MAX_POLYGON_SIDES} sides the polygon is within 0.5 % of the "
                f"disc, use shape='circle' for the exact disc), got {self.sides!r}"
            )
        require_non_negative("turn_weight", self.turn_weight)
        require_bool("prune", self.prune)


@dataclass(frozen=True)
class ReferenceConfig:
    """Reference trajectory sampled from a planned path each control tick.

    Attributes:
        v_max: cap on the reference speed [m/s].
        k_goal: v_ref = min(v_max, k_goal * distance_to_goal) [1/s].
        heading_blend_distance: over the last this many metres of path the heading reference
            blends from the path tangent into the goal heading [m].
    """

    v_max: float = 0.8
    k_goal: float = 1.0
    heading_blend_distance: float = 1.0

    def __post_init__(self) -> None:
        require_positive("v_max", self.v_max)
        require_positive("k_goal", self.k_goal)
        require_non_negative("heading_blend_distance", self.heading_blend_distance)


@dataclass(frozen=True)
class MpcConfig:
    """cf-MPC: LTV QP over (x, y, psi) with body-frame inputs (vx, vy, wz).

    Attributes:
        horizon: N prediction steps.
        dt: MPC step dt_mpc [s].
        u_min, u_max: input bounds (vx [m/s], vy [m/s], wz [rad/s]).
        du_max: rate bounds (m/s^2, m/s^2, rad/s^2); |u_k - u_{k-1}| <= du_max * dt.
        q_pos, q_psi: stage weights on position [1/m^2] and heading [1/rad^2] error.
        q_terminal: multiplier of the stage weights on the last state.
        r_u: weights on the deviation of each input from the reference's feed-forward input
            (vx, vy, wz); zero steady-state tracking error on a feasible reference.
        r_du: input-rate weights (vx, vy, wz), on u_k - u_{k-1} (u_{-1} = previous command).
        slack_linear, slack_quadratic: penalty on each obstacle slack delta_j >= 0.
        solver: ``"daqp-native"`` (default: the condensed QP, states eliminated and provably
            inactive half-planes dropped, through DAQP's own API), ``"osqp"`` (OSQP's own API,
            set up once and warm-started), any name in
            ``qpsolvers.available_solvers`` (e.g. ``"daqp"``), or ``"qpsolvers:<name>"`` to force
            the qpsolvers route (``"qpsolvers:osqp"``). Checked when the MPC is constructed.
        eps_abs, eps_rel, max_iter: solver tolerances (OSQP) and iteration cap (all).
        polishing: OSQP solution polishing (off: one extra KKT factorisation per tick for
            accuracy far below the locomotion noise).
        max_plan_age: a previous plan older than this is stale and not reused by the
            ``fallback_shifted`` path after a solver failure [s].
        command_lookahead: the command sent is the plan's input this many MPC steps ahead
            (0, the default: its first move, the paper's MPC); the next tick's rate bounds start
            from the command sent. A lead of j · dt seconds that compensates the locomotion lag
            and delay (measured in the README, "A stronger classical alternative"). Must be
            < ``horizon``.
        predict_obstacles: with moving obstacles (``ScenarioConfig.obstacle_motion``) the
            half-planes of step k follow each obstacle's constant-velocity prediction from its
            estimated position and velocity, ``o_j + (k + 1) dt v_j``; ``False`` keeps every
            obstacle where it was last seen (the ablation). No effect on static obstacles.
        planner_lead: with prediction, the DAVG planner plans around each moving obstacle's
            centre predicted this many seconds ahead, ``o_j + lead v_j`` [s] (>= 0; the MPC's
            half-planes follow the prediction step by step either way). Chosen on 300
            episodes (seeds 2000+ and 3000+, MPC 1.0 m, constant velocity <= 0.5 m/s, 0.06 s
            delay): 0 s 95.0 % success / 3.0 % falls, 0.5 s 96.0 / 2.0, 1.0 s 96.7 / 1.3,
            1.5 s 96.7 / 1.7; pursuit (200 episodes, the same seeds): 0 s 87 / 13,
            1.0 s 91 / 9 (docs/motion.md).
    """

    horizon: int = 20
    dt: float = 0.1
    u_min: tuple[float, float, float] = (-0.5, -0.5, -1.0)
    u_max: tuple[float, float, float] = (1.0, 0.5, 1.0)
    du_max: tuple[float, float, float] = (1.0, 1.0, 2.0)
    q_pos: float = 10.0
    q_psi: float = 2.0
    q_terminal: float = 5.0
    r_u: tuple[float, float, float] = (0.1, 0.2, 0.05)
    r_du: tuple[float, float, float] = (1.0, 1.0, 0.5)
    slack_linear: float = 1.0e3
    slack_quadratic: float = 1.0e4
    solver: str = "daqp-native"
    eps_abs: float = 1.0e-4
    eps_rel: float = 1.0e-4
    max_iter: int = 4000
    polishing: bool = False
    max_plan_age: float = 0.5
    command_lookahead: int = 0
    predict_obstacles: bool = True
    planner_lead: float = 1.0

    def __post_init__(self) -> None:
        require_int("horizon", self.horizon, minimum=1)
        require_bool("predict_obstacles", self.predict_obstacles)
        require_non_negative("planner_lead", self.planner_lead)
        require_int("command_lookahead", self.command_lookahead, minimum=0)
        if self.command_lookahead >= self.horizon:
            raise ValueError(
                f"command_lookahead must be < horizon={self.horizon}, "
                f"got {self.command_lookahead!r}"
            )
        require_positive("dt", self.dt)
        for name in ("u_min", "u_max", "du_max", "r_u", "r_du"):
            float_tuple(self, name, 3, "vx, vy, wz")
        for lo, hi, axis in zip(self.u_min, self.u_max, ("vx", "vy", "wz")):
            if not lo <= 0.0 <= hi:
                raise ValueError(
                    f"u_min/u_max for {axis} must satisfy u_min <= 0 <= u_max, got ({lo}, {hi})"
                )
        for name in ("du_max",):
            for v in getattr(self, name):
                require_positive(name, v)
        for name in ("r_u", "r_du"):
            for v in getattr(self, name):
                require_non_negative(name, v)
        require_non_negative("q_pos", self.q_pos)
        require_non_negative("q_psi", self.q_psi)
        require_non_negative("q_terminal", self.q_terminal)
        require_non_negative("slack_linear", self.slack_linear)
        require_positive("slack_quadratic", self.slack_quadratic)
        str_field(self, "solver")
        require_positive("eps_abs", self.eps_abs)
        require_positive("eps_rel", self.eps_rel)
        require_int("max_iter", self.max_iter, minimum=1)
        require_bool("polishing", self.polishing)
        require_non_negative("max_plan_age", self.max_plan_age)
