"""Frozen, validated configuration dataclasses for every layer of raven_gym.

Units are SI throughout (m, s, rad, m/s, rad/s). Each dataclass validates its fields in
``__post_init__`` and raises ``ValueError`` naming the field, the value and what is allowed.
The same types drive the environment keyword arguments and the command-line scripts.

Sections (one per layer, see DESIGN.md §1):
    planning   PlannerConfig, ReferenceConfig, MpcConfig
    robot      LocomotionConfig
    estimation DelayNoiseConfig
    task       TaskConfig, ScenarioConfig, RavenRewardConfig, DirectNavRewardConfig
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from raven_gym._validation import (
    require_choice,
    require_finite_scalar,
    require_int,
    require_non_negative,
    require_positive,
    require_range,
)

# --------------------------------------------------------------------------------------------
# planning
# --------------------------------------------------------------------------------------------

PLANNER_SHAPES = ("circle", "polygon")


@dataclass(frozen=True)
class PlannerConfig:
    """DAVG visibility-graph planner.

    Attributes:
        shape: ``"circle"`` (exact tangent graph of discs) or ``"polygon"`` (each disc replaced
            by its circumscribed regular polygon with ``sides`` sides).
        sides: polygon sides (>= 3), used only with ``shape="polygon"``.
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
        require_non_negative("turn_weight", self.turn_weight)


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

    def __post_init__(self) -> None:
        require_int("horizon", self.horizon, minimum=1)
        require_positive("dt", self.dt)
        for name in ("u_min", "u_max", "du_max", "r_u", "r_du"):
            value = getattr(self, name)
            if len(value) != 3:
                raise ValueError(f"{name} must have 3 entries (vx, vy, wz), got {value!r}")
            for v in value:
                require_finite_scalar(name, v)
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
        if not isinstance(self.solver, str) or not self.solver:
            raise ValueError(f"solver must be a non-empty solver name, got {self.solver!r}")
        require_positive("eps_abs", self.eps_abs)
        require_positive("eps_rel", self.eps_rel)
        require_int("max_iter", self.max_iter, minimum=1)
        if not isinstance(self.polishing, bool):
            raise ValueError(f"polishing must be a bool, got {self.polishing!r}")
        require_non_negative("max_plan_age", self.max_plan_age)


# --------------------------------------------------------------------------------------------
# robot
# --------------------------------------------------------------------------------------------

LOCOMOTION_BACKENDS = ("base",)


@dataclass(frozen=True)
class LocomotionConfig:
    """Locomotion layer: body-velocity command -> motion of the T1 in MuJoCo.

    ``base`` backend chain, per axis i in (vx, vy, wz), body frame:

    1. slew limit at the control rate (as Booster's deploy code):
       s_k = s_{k-1} + clip(u_k - s_{k-1}, -accel_max_i * ctrl_dt, +accel_max_i * ctrl_dt);
    2. first-order lag in every physics substep (MuJoCo ``filterexact`` activation):
       a_dot = (s + sway + noise - a) / tau_i;
    3. body-frame velocity servo on the Trunk's imu site, force limited:
       f_i = clamp(kv_i * (a - v_i), -force_max_i, +force_max_i).

    Step response from rest to a step of size U (|U| small enough that the servo does not
    saturate): s ramps at accel_max to U in U / accel_max seconds; v follows s through the lag
    (tau) plus the servo lag m / kv (about 3 ms with the defaults, m = 31.6 kg, I_z = 0.49 kg m^2);
    the steady-state error of a single-axis step is zero; combined walking and turning needs the
    centripetal force m v w at the CoM (0.064 m ahead of the servo point), held by the
    proportional servos with errors m v w / kv_y (vy) and 0.064 m v w / kv_wz (wz, 0.5 % of w at
    0.8 m/s, 0.5 rad/s); the peak
    acceleration is accel_max * h / (tau (1 - exp(-h / tau))) with h = ctrl_dt (1.068 * accel_max
    at the defaults, because the slew output is held for one tick).

    Attributes:
        backend: locomotion backend name (``"base"``; ``"legged"`` later).
        sim_dt: physics step [s].
        ctrl_dt: control tick [s]; ``ctrl_dt / sim_dt`` must be an integer.
        tau: first-order lag time constant per axis (vx, vy, wz) [s]; a command step smaller
            than accel_max * ctrl_dt (no slew) gives v(t) = U (1 - exp(-t / tau)).
        accel_max: slew limit of the commanded velocity (m/s^2, m/s^2, rad/s^2).
        kv: velocity-servo gains (N s/m, N s/m, N m s/rad); servo time constant m / kv.
        force_max: servo force limits (N, N, N m); bound the push into an obstacle.
        gait_frequency: gait phase frequency while walking [Hz] (Booster Gym player: 1.5).
        sway_amplitude: lateral gait sway amplitude of the base [m] (0 disables), a sinusoid
            at ``gait_frequency`` in the body y direction.
        velocity_noise: std of zero-mean Gaussian noise added to the lag input once per
            control tick (m/s, m/s, rad/s) (0 disables); drawn from the reset rng.
        standing_height: Trunk-origin height above the floor on the planar mount [m].
        obstacle_radius: physical radius of the obstacle cylinders [m].
        obstacle_height: height of the obstacle cylinders [m] (taller than the 1.16 m T1).
    """

    backend: str = "base"
    sim_dt: float = 0.002
    ctrl_dt: float = 0.02
    tau: tuple[float, float, float] = (0.15, 0.15, 0.15)
    accel_max: tuple[float, float, float] = (1.0, 1.0, 2.0)
    kv: tuple[float, float, float] = (1.0e4, 1.0e4, 150.0)
    force_max: tuple[float, float, float] = (600.0, 600.0, 100.0)
    gait_frequency: float = 1.5
    sway_amplitude: float = 0.0
    velocity_noise: tuple[float, float, float] = (0.0, 0.0, 0.0)
    standing_height: float = 0.665
    obstacle_radius: float = 0.5
    obstacle_height: float = 1.6

    def __post_init__(self) -> None:
        require_choice("backend", self.backend, LOCOMOTION_BACKENDS)
        require_positive("sim_dt", self.sim_dt)
        require_positive("ctrl_dt", self.ctrl_dt)
        ratio = self.ctrl_dt / self.sim_dt
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            raise ValueError(
                f"ctrl_dt / sim_dt must be an integer, got ctrl_dt={self.ctrl_dt}, "
                f"sim_dt={self.sim_dt} (ratio {ratio})"
            )
        for name in ("tau", "accel_max", "kv", "force_max"):
            value = getattr(self, name)
            if len(value) != 3:
                raise ValueError(f"{name} must have 3 entries (x, y, yaw), got {value!r}")
            for v in value:
                require_positive(name, v)
        if len(self.velocity_noise) != 3:
            raise ValueError(f"velocity_noise must have 3 entries, got {self.velocity_noise!r}")
        for v in self.velocity_noise:
            require_non_negative("velocity_noise", v)
        require_non_negative("gait_frequency", self.gait_frequency)
        require_non_negative("sway_amplitude", self.sway_amplitude)
        require_positive("standing_height", self.standing_height)
        require_positive("obstacle_radius", self.obstacle_radius)
        require_positive("obstacle_height", self.obstacle_height)

    @property
    def n_substeps(self) -> int:
        return int(round(self.ctrl_dt / self.sim_dt))


# --------------------------------------------------------------------------------------------
# estimation: delay and noise
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DelayNoiseConfig:
    """Delay and noise between the layers, identical for every method.

    ``command_delay`` and ``state_delay`` are seconds, either a fixed value or a ``(low, high)``
    range sampled uniformly per episode; they are quantised to control ticks, nearest tick
    with ties rounded up (``raven_gym.envs.delay_noise.delay_to_ticks``; 0.06 s at 50 Hz is
    exactly 3 ticks).
    Noise is zero-mean Gaussian, drawn fresh every control tick; the measurement is noised first,
    then delayed (``raven_gym.envs.delay_noise.make_estimator``). Training default: command delay
    U(0, 0.08) s, sigmas 0.02; ``clean()`` disables everything.

    Attributes:
        command_delay: delay of the velocity command [s].
        state_delay: delay of the state estimate [s].
        sigma_pos: std of robot position noise [m].
        sigma_psi: std of robot heading noise [rad].
        sigma_obs: std of obstacle position noise [m].
    """

    command_delay: float | tuple[float, float] = (0.0, 0.08)
    state_delay: float | tuple[float, float] = 0.0
    sigma_pos: float = 0.02
    sigma_psi: float = 0.02
    sigma_obs: float = 0.02

    def __post_init__(self) -> None:
        object.__setattr__(self, "command_delay", _as_range("command_delay", self.command_delay))
        object.__setattr__(self, "state_delay", _as_range("state_delay", self.state_delay))
        require_non_negative("sigma_pos", self.sigma_pos)
        require_non_negative("sigma_psi", self.sigma_psi)
        require_non_negative("sigma_obs", self.sigma_obs)

    @classmethod
    def clean(cls) -> DelayNoiseConfig:
        """No delay, no noise."""
        return cls(command_delay=0.0, state_delay=0.0, sigma_pos=0.0, sigma_psi=0.0, sigma_obs=0.0)


def _as_range(name: str, value: float | tuple[float, float]) -> float | tuple[float, float]:
    low, high = require_range(name, value, non_negative=True)
    return low if low == high else (low, high)


# --------------------------------------------------------------------------------------------
# task: episodes, scenarios, rewards
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TaskConfig:
    """Success/failure definitions shared by both environments.

    Attributes:
        eps_pos: success position tolerance epsilon_p [m].
        eps_psi: success heading tolerance epsilon_psi [rad].
        r_pen: keep-out radius around each obstacle centre [m].
        max_episode_seconds: truncation horizon [s] (enforced by ``TimeLimit``).
    """

    eps_pos: float = 0.2
    eps_psi: float = 0.2
    r_pen: float = 1.0
    max_episode_seconds: float = 20.0

    def __post_init__(self) -> None:
        require_positive("eps_pos", self.eps_pos)
        require_positive("eps_psi", self.eps_psi)
        require_positive("r_pen", self.r_pen)
        require_positive("max_episode_seconds", self.max_episode_seconds)


@dataclass(frozen=True)
class ScenarioConfig:
    """Random scenario distribution (DESIGN §3 "Episodes").

    Attributes:
        num_obstacles: K.
        arena: (length_x, length_y) of the arena [m], centred at ``arena_center``.
        arena_center: arena centre (x, y) [m].
        start_goal_distance: (min, max) straight-line start-goal distance [m].
        blocked_fraction: target fraction of episodes whose straight start-goal line crosses a
            keep-out circle.
        min_obstacle_gap: minimum distance between two obstacle centres [m].
        clearance: start and goal keep at least r_pen + clearance from every centre [m].
        start_goal_margin: start and goal keep this distance from the arena border [m].
    """

    num_obstacles: int = 3
    arena: tuple[float, float] = (9.0, 6.0)
    arena_center: tuple[float, float] = (4.5, 0.0)
    start_goal_distance: tuple[float, float] = (5.0, 8.0)
    blocked_fraction: float = 0.85
    min_obstacle_gap: float = 1.6
    clearance: float = 0.2
    start_goal_margin: float = 0.3

    def __post_init__(self) -> None:
        require_int("num_obstacles", self.num_obstacles, minimum=0)
        for v in self.arena:
            require_positive("arena", v)
        require_range("start_goal_distance", self.start_goal_distance)
        if not 0.0 <= require_finite_scalar("blocked_fraction", self.blocked_fraction) <= 1.0:
            raise ValueError(f"blocked_fraction must be in [0, 1], got {self.blocked_fraction!r}")
        require_non_negative("min_obstacle_gap", self.min_obstacle_gap)
        require_non_negative("clearance", self.clearance)
        require_non_negative("start_goal_margin", self.start_goal_margin)
        m2 = 2.0 * self.start_goal_margin
        if math.hypot(self.arena[0] - m2, self.arena[1] - m2) < self.start_goal_distance[0]:
            raise ValueError(
                f"start_goal_distance {self.start_goal_distance} cannot fit in the arena "
                f"{self.arena} with start_goal_margin {self.start_goal_margin}"
            )


@dataclass(frozen=True)
class RavenRewardConfig:
    """RAVEN meta-policy reward weights (paper Table "raven_reward")."""

    time: float = -5.0
    path: float = -20.0
    collision: float = -8.0
    penetration: float = -80.0
    action_rate: float = -0.5
    success: float = 5000.0
    fall: float = -50000.0

    def __post_init__(self) -> None:
        _check_weights(self)


@dataclass(frozen=True)
class DirectNavRewardConfig:
    """End-to-end baseline reward weights (paper Table "reward_direct")."""

    position: float = -2.0
    yaw: float = -0.5
    collision: float = -5.0
    penetration: float = -5.0
    progress: float = 0.5
    smoothness: float = -0.1
    forward: float = 0.5
    time: float = -5.0
    success: float = 100.0
    fall: float = -50000.0

    def __post_init__(self) -> None:
        _check_weights(self)


def _check_weights(cfg: object) -> None:
    for f in dataclasses.fields(cfg):  # type: ignore[arg-type]
        require_finite_scalar(f.name, getattr(cfg, f.name))


def replace(cfg, **changes):
    """``dataclasses.replace`` that re-runs validation (it does, since __post_init__ runs)."""
    return dataclasses.replace(cfg, **changes)


__all__ = [
    "LOCOMOTION_BACKENDS",
    "PLANNER_SHAPES",
    "DelayNoiseConfig",
    "DirectNavRewardConfig",
    "LocomotionConfig",
    "MpcConfig",
    "PlannerConfig",
    "RavenRewardConfig",
    "ReferenceConfig",
    "ScenarioConfig",
    "TaskConfig",
    "replace",
]
