"""Frozen, validated configuration dataclasses for every layer of raven_gym.

Units are SI throughout (m, s, rad, m/s, rad/s). Each dataclass validates its fields in
``__post_init__`` and raises ``ValueError`` naming the field, the value and what is allowed.
The same types drive the environment keyword arguments and the command-line scripts.

Sections (one per layer, top to bottom):
    planning   PlannerConfig, ReferenceConfig, MpcConfig
    robot      LocomotionConfig
    estimation DelayNoiseConfig
    randomise  RobustProfile (per-episode draws of delay, noise, locomotion and scenario)
    task       TaskConfig, ScenarioConfig, ObservationConfig, RavenActionConfig,
               DirectNavActionConfig, RavenRewardConfig, DirectNavRewardConfig

These dataclasses are the one home of every default. The environments' flat keyword arguments
(``mpc_solver``, ``obstacle_radius``, ``delay``, ...) are shortcuts for single fields; their
defaults are ``None`` ("take the config's value"). :func:`resolve_config` implements the rule:
a config given as an instance or a dict of its fields is used as given, a flat argument that
contradicts it raises ``ValueError`` naming both, and validation errors name the argument the
user passed (``mpc_config.horizon``, ``mpc_solver``).
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from typing import Any, TypeVar

from raven_gym._validation import (
    renamed_error,
    require_bool,
    require_choice,
    require_finite_scalar,
    require_int,
    require_non_negative,
    require_positive,
    require_range,
)

#: Largest ``PlannerConfig.sides``. The polygon graph's memory and time grow as about
#: ``(K·sides)³`` (9 obstacles at 32 sides: ~2 s and ~300 MB per plan; at 48 sides ~1 GB);
#: at 32 sides the circumscribed polygon exceeds its disc by ``1/cos(π/32) - 1`` = 0.48 % of
#: the radius, so more sides buy nothing that the exact ``shape="circle"`` does not give.
MAX_POLYGON_SIDES = 32

#: Largest |x|, |y| [m] of a start, goal or obstacle centre given at reset. Far beyond any arena
#: (the default one is 9 m x 6 m); it keeps positions where float64 physics stays accurate and
#: far from the park position of unused obstacles (-100 m) and MuJoCo's own reset limit.
MAX_COORDINATE = 1000.0

#: Default ``render_width`` / ``render_height`` of ``render_mode="rgb_array"`` [pixels].
RENDER_WIDTH = 640
RENDER_HEIGHT = 480


def _float_tuple(cfg: object, name: str, n: int, what: str) -> tuple[float, ...]:
    """Field ``name`` of ``cfg`` as a tuple of ``n`` finite floats (stored back as a tuple)."""
    value = getattr(cfg, name)
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != n:
        raise ValueError(f"{name} must have {n} entries ({what}), got {value!r}")
    out = tuple(require_finite_scalar(name, v) for v in value)
    object.__setattr__(cfg, name, out)
    return out


def _str_field(cfg: object, name: str) -> str:
    value = getattr(cfg, name)
    if not isinstance(value, str) or not value:
        raise ValueError(f"{name} must be a non-empty string, got {value!r}")
    return value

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

    def __post_init__(self) -> None:
        require_int("horizon", self.horizon, minimum=1)
        require_int("command_lookahead", self.command_lookahead, minimum=0)
        if self.command_lookahead >= self.horizon:
            raise ValueError(
                f"command_lookahead must be < horizon={self.horizon}, "
                f"got {self.command_lookahead!r}"
            )
        require_positive("dt", self.dt)
        for name in ("u_min", "u_max", "du_max", "r_u", "r_du"):
            _float_tuple(self, name, 3, "vx, vy, wz")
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
        _str_field(self, "solver")
        require_positive("eps_abs", self.eps_abs)
        require_positive("eps_rel", self.eps_rel)
        require_int("max_iter", self.max_iter, minimum=1)
        require_bool("polishing", self.polishing)
        require_non_negative("max_plan_age", self.max_plan_age)


# --------------------------------------------------------------------------------------------
# robot
# --------------------------------------------------------------------------------------------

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
        backend: locomotion backend name, one of
            ``raven_gym.robot.locomotion.registered_backends()`` (``"base"`` built in; add
            your own with ``register_locomotion``). Checked when the backend is made.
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
        policy_path: ``legged`` backend only: walking-policy file in the T1 joystick interface
            (85 observations -> 23 joint targets; ``.npz`` weights, TorchScript ``.pt``, or
            ``.onnx`` with onnxruntime installed); ``None`` uses the shipped policy. The file is
            checked when the backend is made.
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
    policy_path: str | None = None

    def __post_init__(self) -> None:
        _str_field(self, "backend")
        if self.policy_path is not None:
            if isinstance(self.policy_path, os.PathLike):
                object.__setattr__(self, "policy_path", os.fspath(self.policy_path))
            if not isinstance(self.policy_path, str) or not self.policy_path:
                raise ValueError(
                    f"policy_path must be None or a non-empty file path, got {self.policy_path!r}"
                )
        require_positive("sim_dt", self.sim_dt)
        require_positive("ctrl_dt", self.ctrl_dt)
        ratio = self.ctrl_dt / self.sim_dt
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            raise ValueError(
                f"ctrl_dt / sim_dt must be an integer, got ctrl_dt={self.ctrl_dt}, "
                f"sim_dt={self.sim_dt} (ratio {ratio})"
            )
        for name in ("tau", "accel_max", "kv", "force_max"):
            for v in _float_tuple(self, name, 3, "x, y, yaw"):
                require_positive(name, v)
        for v in _float_tuple(self, "velocity_noise", 3, "vx, vy, wz"):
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
    with ties rounded up (``raven_gym.envs.delays.delay_to_ticks``; 0.06 s at 50 Hz is
    exactly 3 ticks).
    Noise is zero-mean Gaussian, drawn fresh every control tick; the measurement is noised first,
    then delayed (``raven_gym.envs.estimation.make_estimator``). Training default: command delay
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
# randomisation: the robust profile
# --------------------------------------------------------------------------------------------

#: Scenario kinds a profile's ``scenario_mix`` may draw: ``"random"``
#: (:func:`raven_gym.envs.scenarios.sample_scenario`), ``"gaps"`` (two obstacles forming a
#: narrow gap across the start-goal line, :func:`raven_gym.envs.scenarios.sample_gap_scenario`)
#: and the named fixed scenarios (checked by the environment).
RANDOM_SCENARIO_KINDS = ("random", "gaps")

#: Names of :func:`profile_from` shortcuts: ``"paper"`` (no profile: the paper's fixed delay
#: and noise, today's default) and ``"robust"`` (:class:`RobustProfile` at its defaults).
PROFILE_NAMES = ("paper", "robust")


@dataclass(frozen=True)
class RobustProfile:
    """Per-episode randomisation: delays, noise, locomotion response and scenario kind are
    unknown to the policy and drawn at every ``reset`` from the env's ``np_random``.

    Every range is ``(low, high)`` (a scalar means the fixed value); a draw is uniform over it.
    Which fields are used depends on the backend: ``base_*`` on ``base``, ``legged_*`` on
    ``legged`` (another registered backend gets the delay, noise and scenario draws only).

    Attributes:
        command_delay: command delay [s]; drawn uniformly over the whole control ticks in the
            range (``ceil(low / ctrl_dt) .. floor(high / ctrl_dt)``, 0..15 ticks by default).
        sigma_pos, sigma_psi, sigma_obs: std of the robot position [m], heading [rad] and
            obstacle position [m] noise, each drawn independently.
        base_lag_scale: ``base``: multiplier of ``LocomotionConfig.tau`` (all three axes
            together; 0.5..2 is a lag of 0.075..0.3 s at the default 0.15 s).
        base_tracking_gain: ``base``: per-axis ratio of the velocity reached to the velocity
            commanded (vx, vy, wz drawn independently): the slewed command is multiplied by it
            before the lag (a robot that under- or overshoots its commands).
        base_yaw_bias: ``base``: a constant yaw-rate drift [rad/s] added while walking.
        legged_friction: ``legged``: sliding friction of the floor (the scene's is 0.6).
        legged_kp_scale: ``legged``: multiplier of the 23 joint servos' stiffness kp.
        legged_trunk_mass: ``legged``: mass added to the Trunk [kg] (a payload; its inertia
            scales with its mass).
        legged_push_speed: ``legged``: size of the random pushes, a horizontal velocity change
            of the Trunk [m/s] in a uniformly random direction (0 disables).
        legged_push_interval: ``legged``: seconds between two pushes (drawn once per episode;
            the first push comes one interval after the start).
            The legged ranges are what the shipped walking policy survives at their corners:
            standing and walking at 0.6 m/s for 8 s with pushes every 2 s, no fall at kp ×0.9
            with +2 kg and 0.2 m/s pushes, while kp ×0.85 or 0.9 with +1 to +3 kg and
            0.3 m/s pushes sank it (``fall_reason`` "low") in 2-4 of 8 runs.
        scenario_mix: ``(kind, weight)`` pairs; each episode's scenario kind is drawn with
            these weights from ``"random"``, ``"gaps"`` or a named scenario (used only when the
            env's scenario is ``"random"`` and ``reset`` got no scenario option).
        pose_history, command_history: the observation history the profile's actor gets
            (:class:`ObservationConfig`), applied unless the env is given ``pose_history`` /
            ``command_history`` / ``observation_config`` itself (a trained model keeps its own
            layout). A policy that cannot see the delay infers it from these.
        critic_draw: append the episode's draw (:meth:`draw_names` order, the delay in seconds)
            to the critic half of the observation (the asymmetric critic may know what the
            actor has to infer).
    """

    command_delay: float | tuple[float, float] = (0.0, 0.3)
    sigma_pos: float | tuple[float, float] = (0.0, 0.05)
    sigma_psi: float | tuple[float, float] = (0.0, 0.05)
    sigma_obs: float | tuple[float, float] = (0.0, 0.05)
    base_lag_scale: float | tuple[float, float] = (0.5, 2.0)
    base_tracking_gain: float | tuple[float, float] = (0.8, 1.1)
    base_yaw_bias: float | tuple[float, float] = (-0.05, 0.05)
    legged_friction: float | tuple[float, float] = (0.4, 1.0)
    legged_kp_scale: float | tuple[float, float] = (0.9, 1.15)
    legged_trunk_mass: float | tuple[float, float] = (-1.0, 2.0)
    legged_push_speed: float | tuple[float, float] = (0.0, 0.2)
    legged_push_interval: float | tuple[float, float] = (2.0, 5.0)
    scenario_mix: tuple[tuple[str, float], ...] = (("random", 0.6), ("gaps", 0.4))
    pose_history: int = 10
    command_history: int = 10
    critic_draw: bool = True

    _SIGNED = ("base_yaw_bias", "legged_trunk_mass")
    _POSITIVE = ("base_lag_scale", "base_tracking_gain", "legged_friction", "legged_kp_scale",
                 "legged_push_interval")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name in ("scenario_mix", "pose_history", "command_history", "critic_draw"):
                continue
            value = require_range(f.name, getattr(self, f.name),
                                  non_negative=f.name not in self._SIGNED)
            if f.name in self._POSITIVE and value[0] <= 0.0:
                raise ValueError(f"{f.name} must be > 0, got {getattr(self, f.name)!r}")
            object.__setattr__(self, f.name, value)
        mix = self.scenario_mix
        if isinstance(mix, dict):
            mix = tuple(mix.items())
        try:
            pairs = tuple((str(k), float(w)) for k, w in mix)
        except (TypeError, ValueError):
            raise ValueError(
                f"scenario_mix must be (kind, weight) pairs, got {self.scenario_mix!r}") from None
        if not pairs or any(not k for k, _ in pairs):
            raise ValueError(f"scenario_mix must name at least one kind, got {self.scenario_mix!r}")
        if len({k for k, _ in pairs}) != len(pairs):
            raise ValueError(f"scenario_mix has a kind twice: {self.scenario_mix!r}")
        for k, w in pairs:
            if not math.isfinite(w) or w < 0.0:
                raise ValueError(f"scenario_mix weight of {k!r} must be >= 0, got {w!r}")
        if sum(w for _, w in pairs) <= 0.0:
            raise ValueError(f"scenario_mix weights must sum to > 0, got {self.scenario_mix!r}")
        object.__setattr__(self, "scenario_mix", pairs)
        for name in ("pose_history", "command_history"):
            require_int(name, getattr(self, name), minimum=0)
            if getattr(self, name) > MAX_POSE_HISTORY:
                raise ValueError(
                    f"{name} must be an int in [0, {MAX_POSE_HISTORY}], got {getattr(self, name)!r}"
                )
        require_bool("critic_draw", self.critic_draw)

    @staticmethod
    def draw_names(backend: str) -> tuple[str, ...]:
        """The keys of ``info["profile"]`` (and the critic's draw entries) on ``backend``."""
        common = ("command_delay", "sigma_pos", "sigma_psi", "sigma_obs", "scenario_gaps")
        return common + PROFILE_DYNAMICS.get(backend, ())


#: Locomotion parameters a profile draws per backend (the keys of ``Locomotion.set_dynamics``).
PROFILE_DYNAMICS: dict[str, tuple[str, ...]] = {
    "base": ("lag_scale", "gain_vx", "gain_vy", "gain_wz", "yaw_bias"),
    "legged": ("friction", "kp_scale", "trunk_mass", "push_speed", "push_interval"),
}


def profile_from(value: Any, arg_name: str = "profile") -> RobustProfile | None:
    """The profile of an env argument: ``None`` or ``"paper"`` (none: the paper's fixed delay
    and noise), ``"robust"`` (:class:`RobustProfile` defaults), a :class:`RobustProfile`, or a
    dict of some of its fields (the others at the robust defaults)."""
    if value is None or (isinstance(value, str) and value == "paper"):
        return None
    if isinstance(value, str):
        if value == "robust":
            return RobustProfile()
        raise ValueError(f"{arg_name} must be one of {PROFILE_NAMES}, a RobustProfile or a dict "
                         f"of its fields, got {value!r}")
    return resolve_config(RobustProfile, value, arg_name)


# --------------------------------------------------------------------------------------------
# task: episodes, scenarios, rewards
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TaskConfig:
    """Episode definition shared by both environments: success, keep-out, horizon, rate.

    Attributes:
        eps_pos: success position tolerance epsilon_p [m].
        eps_psi: success heading tolerance epsilon_psi [rad].
        r_pen: keep-out radius around each obstacle centre [m].
        max_episode_seconds: truncation horizon [s]; the environment truncates itself after
            ``max_episode_seconds / ctrl_dt`` control ticks (a whole number), and it is the
            only horizon (the ids are registered without a ``TimeLimit``).
        decimation: control ticks per environment step (the action is held for them).
    """

    eps_pos: float = 0.2
    eps_psi: float = 0.2
    r_pen: float = 1.0
    max_episode_seconds: float = 20.0
    decimation: int = 1

    def __post_init__(self) -> None:
        require_positive("eps_pos", self.eps_pos)
        require_positive("eps_psi", self.eps_psi)
        require_positive("r_pen", self.r_pen)
        require_positive("max_episode_seconds", self.max_episode_seconds)
        require_int("decimation", self.decimation, minimum=1)

    def max_ticks(self, ctrl_dt: float) -> int:
        """The horizon in control ticks; ValueError unless it is a whole number >= decimation."""
        ticks = self.max_episode_seconds / ctrl_dt
        n = int(round(ticks))
        if abs(ticks - n) > 1e-6 or n < 1:
            raise ValueError(
                f"max_episode_seconds must be a whole number of control ticks "
                f"(ctrl_dt = {ctrl_dt} s), got {self.max_episode_seconds!r}"
            )
        if self.decimation > n:
            raise ValueError(
                f"decimation must be <= the horizon of {n} control ticks "
                f"(max_episode_seconds / ctrl_dt), got {self.decimation!r}"
            )
        return n


@dataclass(frozen=True)
class ScenarioConfig:
    """Which scenario an episode uses, and the distribution of random scenarios.

    Attributes:
        name: ``"random"`` (sampled from the fields below at every reset) or the name of a
            fixed scenario in ``raven_gym.envs.scenarios.NAMED_SCENARIOS`` (``"paper"``,
            ``"gap"``, ``"slalom"``; checked by the environment).
        num_obstacles: K. With random scenarios the environment checks at construction that
            K obstacles fit the arena with these margins and the task's ``r_pen``.
        arena: (length_x, length_y) of the arena [m], centred at ``arena_center``.
        arena_center: arena centre (x, y) [m].
        start_goal_distance: (min, max) straight-line start-goal distance [m].
        blocked_fraction: target fraction of episodes whose straight start-goal line crosses a
            keep-out circle.
        min_obstacle_gap: minimum distance between two obstacle centres [m].
        clearance: start and goal keep at least r_pen + clearance from every centre [m].
        start_goal_margin: start and goal keep this distance from the arena border [m].
    """

    name: str = "random"
    num_obstacles: int = 3
    arena: tuple[float, float] = (9.0, 6.0)
    arena_center: tuple[float, float] = (4.5, 0.0)
    start_goal_distance: tuple[float, float] = (5.0, 8.0)
    blocked_fraction: float = 0.85
    min_obstacle_gap: float = 1.6
    clearance: float = 0.2
    start_goal_margin: float = 0.3

    def __post_init__(self) -> None:
        _str_field(self, "name")
        require_int("num_obstacles", self.num_obstacles, minimum=0)
        for v in _float_tuple(self, "arena", 2, "length_x, length_y"):
            require_positive("arena", v)
        _float_tuple(self, "arena_center", 2, "x, y")
        distance = require_range("start_goal_distance", self.start_goal_distance)
        object.__setattr__(self, "start_goal_distance", distance)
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


#: Largest ``ObservationConfig.pose_history`` (past poses in the observation).
MAX_POSE_HISTORY = 50


@dataclass(frozen=True)
class ObservationConfig:
    """Observation layout options.

    Attributes:
        privileged_obs: ``True``: ``Dict(actor=Box(d), critic=Box(2d))`` (asymmetric
            actor-critic); ``False``: the actor ``Box(d)`` alone.
        pose_history: H >= 0 (at most :data:`MAX_POSE_HISTORY`). ``H > 0`` appends the
            field ``pose_history`` (3H entries, not in the paper's table) to the observation:
            for j = 1..H, the pose observed j env steps ago in the body frame of the pose
            observed now, ``(R(psi)^T (p_j - p), wrap(psi_j - psi))``. The actor's entries are
            built from the noisy/delayed estimates, the critic's clean half from the true poses;
            before the episode's first steps the missing poses are the reset pose. It tells the
            actor how it has been moving (its velocity, under the same noise) without the
            previous command it could copy. 0 (the default) is the paper's observation.
        command_history: C >= 0 (at most :data:`MAX_POSE_HISTORY`). ``C > 0`` appends the
            field ``command_history`` (3C entries, after ``pose_history``): for j = 1..C, the
            ``previous_command`` field of the observation j env steps ago (vx, vy, wz body
            frame; zeros before the episode's first steps). Commands carry no noise, so the
            critic's clean half has the same values. With ``pose_history`` it lets the actor
            infer an unknown command delay (how long its motion takes to follow its
            commands); 0 (the default) is the paper's observation.
    """

    privileged_obs: bool = True
    pose_history: int = 0
    command_history: int = 0

    def __post_init__(self) -> None:
        require_bool("privileged_obs", self.privileged_obs)
        require_int("pose_history", self.pose_history, minimum=0)
        if self.pose_history > MAX_POSE_HISTORY:
            raise ValueError(
                f"pose_history must be an int in [0, {MAX_POSE_HISTORY}] (env steps of past "
                f"poses in the observation), got {self.pose_history!r}"
            )
        require_int("command_history", self.command_history, minimum=0)
        if self.command_history > MAX_POSE_HISTORY:
            raise ValueError(
                f"command_history must be an int in [0, {MAX_POSE_HISTORY}] (env steps of past "
                f"commands in the observation), got {self.command_history!r}"
            )


#: Default clearance [m] kept on either side of a gap's threshold by the gap-keeping rule
#: (:mod:`raven_gym.planning.gaps`; ``RavenActionConfig.gap_margin``, the heuristic's).
GAP_MARGIN = 0.02


@dataclass(frozen=True)
class RavenActionConfig:
    """RavenMeta action map: a_i in [-1, 1] -> r_i = (a_i + 1)(r_max - r_min)/2 + r_min [m].

    Attributes:
        r_min: smallest planning radius [m] (> 0).
        r_max: largest planning radius [m] (>= r_min).
        keep_gaps: r_0 [m] of the gap-keeping projection, or ``None`` (default: off, the
            paper's action map). On, the radii of every action are moved
            (:func:`raven_gym.planning.gaps.keep_gap_topology`: each violated pair by half its
            excess, within [r_min, r_max]) so that a pair of obstacles with centres
            D_ij > 2 r_0 apart keeps a gap (r_i + r_j <= D_ij - gap_margin) and any other pair
            stays closed (r_i + r_j >= D_ij + gap_margin): the policy changes how far the path
            keeps from each obstacle, not which gaps it may take. Which pairs are open is
            decided once per episode, on the estimated centres of the first step (so noise
            cannot flip it); the distances are the current estimates.
        gap_margin: clearance [m] kept on either side of the threshold (>= 0; the default is
            :data:`GAP_MARGIN`, the heuristic's too).
    """

    r_min: float = 0.8
    r_max: float = 1.5
    keep_gaps: float | None = None
    gap_margin: float = GAP_MARGIN

    def __post_init__(self) -> None:
        lo = require_positive("r_min", self.r_min)
        hi = require_finite_scalar("r_max", self.r_max)
        if hi < lo:
            raise ValueError(
                f"r_min/r_max must satisfy 0 < r_min <= r_max, got ({self.r_min}, {self.r_max})"
            )
        if self.keep_gaps is not None:
            object.__setattr__(self, "keep_gaps", require_positive("keep_gaps", self.keep_gaps))
        object.__setattr__(self, "gap_margin",
                           require_non_negative("gap_margin", self.gap_margin))


@dataclass(frozen=True)
class DirectNavActionConfig:
    """DirectNav action map: a in [-1, 1]^3 -> body-velocity command (vx, vy, wz).

    Defaults are the cf-MPC's input bounds (``MpcConfig.u_min`` / ``u_max``), so both methods
    command the robot within the same limits.

    Attributes:
        u_min: command at a_i = -1 per axis (<= 0) (m/s, m/s, rad/s).
        u_max: command at a_i = +1 per axis (>= 0) (m/s, m/s, rad/s).
    """

    u_min: tuple[float, float, float] = MpcConfig.u_min
    u_max: tuple[float, float, float] = MpcConfig.u_max

    def __post_init__(self) -> None:
        lo = _float_tuple(self, "u_min", 3, "vx, vy, wz")
        hi = _float_tuple(self, "u_max", 3, "vx, vy, wz")
        if any(v > 0.0 for v in lo) or any(v < 0.0 for v in hi):
            raise ValueError(
                f"u_min/u_max must satisfy u_min <= 0 <= u_max per axis, got u_min={lo}, "
                f"u_max={hi}"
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


C = TypeVar("C")


def resolve_config(
    cls: type[C],
    given: C | dict[str, Any] | None,
    arg_name: str,
    shortcuts: dict[str, tuple[str, Any]] | None = None,
) -> C:
    """The config of one layer from a config argument and its flat shortcut arguments.

    Args:
        cls: the config dataclass.
        given: ``None`` (defaults), an instance of ``cls``, or a dict of some of its fields.
        arg_name: the user-facing name of ``given`` (``"mpc_config"``), used in messages.
        shortcuts: ``field -> (flat argument name, value)``; a value of ``None`` means "not
            given".

    Rules: with ``given`` omitted, the shortcuts set their fields on the defaults. With
    ``given`` passed, it is used as is, and a shortcut whose value differs from the config's
    field raises ``ValueError`` naming both (``mpc_solver='osqp' contradicts
    mpc_config.solver='daqp-native'``); an equal value is accepted. Validation errors name the
    argument the user passed (``mpc_config.horizon must be ...``, ``mpc_solver must be ...``).
    """
    fields = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    if given is None:
        cfg = None
    elif isinstance(given, cls):
        cfg = given
    elif isinstance(given, dict):
        unknown = sorted(str(k) for k in set(given) - fields)
        if unknown:
            raise ValueError(
                f"{arg_name} has no field(s) {unknown}; {cls.__name__} fields are "
                f"{sorted(fields)}"
            )
        try:
            cfg = cls(**given)
        except ValueError as exc:
            raise _prefixed(exc, given, arg_name) from None
    else:
        raise ValueError(
            f"{arg_name} must be a {cls.__name__}, a dict of its fields or None, got {given!r}"
        )
    flat = {f: nv for f, nv in (shortcuts or {}).items() if nv[1] is not None}
    if cfg is None:
        try:
            return cls(**{f: v for f, (_, v) in flat.items()})
        except ValueError as exc:
            raise _prefixed(exc, {f: n for f, (n, _) in flat.items()}, None) from None
    for f, (name, value) in flat.items():
        try:
            normalised = getattr(dataclasses.replace(cfg, **{f: value}), f)
        except ValueError as exc:
            raise renamed_error(exc, f, name) from None
        if normalised != getattr(cfg, f):
            raise ValueError(
                f"{name}={value!r} contradicts {arg_name}.{f}={getattr(cfg, f)!r}; pass one of "
                f"them (or the same value in both)"
            )
    return cfg


def _prefixed(exc: ValueError, names: dict[str, Any], arg_name: str | None) -> ValueError:
    """Re-word a validation error to name the user's argument.

    ``arg_name`` given: fields are shown as ``arg_name.field``; otherwise ``names`` maps each
    field to the flat argument that set it.
    """
    msg = str(exc)
    for field in sorted(names, key=len, reverse=True):
        if msg.startswith(field) and msg[len(field) : len(field) + 1] in (" ", "/", ":"):
            user = f"{arg_name}.{field}" if arg_name is not None else names[field]
            return renamed_error(exc, field, user)
    return ValueError(f"{arg_name}: {msg}") if arg_name is not None else exc


__all__ = [
    "MAX_COORDINATE",
    "MAX_POLYGON_SIDES",
    "MAX_POSE_HISTORY",
    "PLANNER_SHAPES",
    "PROFILE_DYNAMICS",
    "PROFILE_NAMES",
    "RANDOM_SCENARIO_KINDS",
    "RENDER_HEIGHT",
    "RENDER_WIDTH",
    "DelayNoiseConfig",
    "DirectNavActionConfig",
    "DirectNavRewardConfig",
    "LocomotionConfig",
    "MpcConfig",
    "ObservationConfig",
    "PlannerConfig",
    "RavenActionConfig",
    "RavenRewardConfig",
    "ReferenceConfig",
    "RobustProfile",
    "ScenarioConfig",
    "TaskConfig",
    "profile_from",
    "replace",
    "resolve_config",
]
