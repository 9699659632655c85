"""Configs of the task: episodes, scenarios, observations, actions and rewards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from raven_gym._validation import (
    require_bool,
    require_choice,
    require_finite_scalar,
    require_int,
    require_non_negative,
    require_positive,
    require_range,
)
from raven_gym.config._common import check_weights, float_tuple, str_field
from raven_gym.config.planning import MpcConfig

#: Choices of ``ScenarioConfig.obstacle_motion`` (``obstacle_motion=`` of the environments).
OBSTACLE_MOTIONS = ("static", "constant_velocity", "pursuit")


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
        obstacle_motion: how the obstacles move (:data:`OBSTACLE_MOTIONS`): ``"static"``
            (the paper), ``"constant_velocity"`` (each obstacle at a speed drawn uniformly in
            ``[0, max_obstacle_speed]`` in a uniform direction, its centre reflected at the
            arena's border) or ``"pursuit"`` (each obstacle steers towards the robot at its
            drawn speed, turning at most ``pursuit_turn_rate``; reflected at the border too).
            A scenario kind of its own (``"crossing"``, ``"head_on"``, ``"pursuer"``) sets
            the motion of its episode; it needs a motion other than ``"static"`` (the
            observation has the velocity field only then).
        max_obstacle_speed: largest obstacle speed [m/s] (> 0).
        pursuit_turn_rate: largest turn rate of a pursuing obstacle [rad/s] (> 0).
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
    obstacle_motion: str = "static"
    max_obstacle_speed: float = 0.5
    pursuit_turn_rate: float = 1.0

    def __post_init__(self) -> None:
        str_field(self, "name")
        require_choice("obstacle_motion", self.obstacle_motion, OBSTACLE_MOTIONS)
        require_positive("max_obstacle_speed", self.max_obstacle_speed)
        require_positive("pursuit_turn_rate", self.pursuit_turn_rate)
        require_int("num_obstacles", self.num_obstacles, minimum=0)
        for v in float_tuple(self, "arena", 2, "length_x, length_y"):
            require_positive("arena", v)
        float_tuple(self, "arena_center", 2, "x, y")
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
        lo = float_tuple(self, "u_min", 3, "vx, vy, wz")
        hi = float_tuple(self, "u_max", 3, "vx, vy, wz")
        if any(v > 0.0 for v in lo) or any(v < 0.0 for v in hi):
            raise ValueError(
                f"u_min/u_max must satisfy u_min <= 0 <= u_max per axis, got u_min={lo}, "
                f"u_max={hi}"
            )


@dataclass(frozen=True)
class RavenRewardConfig:
    """RAVEN meta-policy reward weights (paper Table "raven_reward").

    ``max_penetration`` is not the paper's: the weight of the growth of the episode's max
    penetration P over each step (the evaluation's penetration metric, summed over the episode);
    0 (the default) leaves the paper's reward exactly as it was, and adds no ``info`` key.
    """

    time: float = -5.0
    path: float = -20.0
    collision: float = -8.0
    penetration: float = -80.0
    action_rate: float = -0.5
    success: float = 5000.0
    fall: float = -50000.0
    max_penetration: float = 0.0

    def __post_init__(self) -> None:
        check_weights(self)


@dataclass(frozen=True)
class DirectNavRewardConfig:
    """End-to-end baseline reward weights (paper Table "reward_direct").

    ``geodesic_progress`` is not the paper's: the weight of the decrease of the free-space
    shortest-path distance to the goal (around the keep-out circles, from the DAVG planner,
    on the true state) over the step — a progress potential that also pays for the sideways
    part of a detour. 0 (the default) leaves the paper's reward exactly as it was.
    ``geodesic_margin`` [m] (>= 0, default 0) widens the circles of that path to
    r_pen + margin, so that the path the potential pays for keeps the margin outside the keep-out
    band in which the collision and penetration terms charge.
    """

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
    geodesic_progress: float = 0.0
    geodesic_margin: float = 0.0

    def __post_init__(self) -> None:
        check_weights(self)
        require_non_negative("geodesic_margin", self.geodesic_margin)
