"""Shared core of the RAVEN navigation environments.

:class:`NavigationEnv` owns everything the two environments have in common: the MuJoCo scene
and locomotion backend, the command delay and the state estimate (noise, delay), scenario
sampling, success/fall detection, the per-episode metrics, the horizon and the observation
layout. Subclasses only define how an action becomes a velocity command and their reward table:

* :class:`raven_gym.envs.raven_meta.RavenMetaEnv` -- action = per-obstacle planning radii; the
  DAVG planner + cf-MPC produce the command.
* :class:`raven_gym.envs.direct_nav.DirectNavEnv` -- action = the velocity command itself.

One control tick (ctrl_dt = 0.02 s, 50 Hz):

    estimate_t --(policy / planner + MPC)--> command_t --(delay FIFO)--> locomotion
      --(10 physics substeps)--> true state_{t+1} --(noise, delay)--> estimate_{t+1}

The estimate of the latest tick is both what the actor observes and what the MPC uses at the
next tick, so both see exactly the same noisy/delayed state. Rewards, success, fall and
metrics use the true state.

Configuration: every default lives in the dataclasses of :mod:`raven_gym.config`; the flat
keyword arguments are shortcuts for single fields (default ``None`` = the config's value), and a
shortcut that contradicts an explicitly passed config raises ``ValueError`` naming both
(:func:`raven_gym.config.resolve_config`).
"""

from __future__ import annotations

import functools
import math
import os
from collections import deque
from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from raven_gym._angles import wrap_scalar
from raven_gym._validation import renamed_error, require_array, require_choice, require_int
from raven_gym.config import (
    RANDOM_SCENARIO_KINDS,
    RENDER_HEIGHT,
    RENDER_WIDTH,
    DelayNoiseConfig,
    LocomotionConfig,
    ObservationConfig,
    RobustProfile,
    ScenarioConfig,
    TaskConfig,
    profile_from,
    resolve_config,
)
from raven_gym.envs.actuation import CommandDelay
from raven_gym.envs.estimation import StateNoise, make_estimator
from raven_gym.envs.motion import (
    MOTION_SCENARIO_KINDS,
    MotionDraw,
    ObstacleMotion,
    VelocityEstimator,
    draw_motion,
)
from raven_gym.envs.observations import (
    nav_features,
    nav_obs_dim,
    pose_history_features,
    velocity_features,
)
from raven_gym.envs.randomize import ProfileDraw, delay_tick_range, draw_profile
from raven_gym.envs.rewards import StepAccumulator
from raven_gym.envs.scenarios import (
    NAMED_SCENARIOS,
    Scenario,
    arena_bounds,
    check_random_scenarios,
    named_scenario,
    replace_name,
    sample_gap_scenario,
    sample_scenario,
)
from raven_gym.metrics import EpisodeMetrics, MetricsTracker
from raven_gym.robot.locomotion import Locomotion, make_locomotion, require_backend

_SEED_HIGH = 2**63 - 1


class NavigationEnv(gym.Env):
    """Base class of ``RavenMeta-v0`` and ``DirectNav-v0`` (see their docstrings).

    Subclasses implement :meth:`_decode_action` (validated, clipped action -> per-step state),
    :meth:`_tick_command` (the velocity command of one control tick), :meth:`_reward`, and set
    ``_meta_obs`` (whether the previous meta action is part of the observation).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}
    _meta_obs: bool = False

    def __init__(
        self,
        *,
        num_obstacles: int | None = None,
        delay: float | tuple[float, float] | None = None,
        state_delay: float | tuple[float, float] | None = None,
        sigma_pos: float | None = None,
        sigma_psi: float | None = None,
        sigma_obs: float | None = None,
        locomotion: str | None = None,
        privileged_obs: bool | None = None,
        pose_history: int | None = None,
        command_history: int | None = None,
        profile: str | RobustProfile | dict | None = None,
        max_episode_seconds: float | None = None,
        decimation: int | None = None,
        scenario: str | None = None,
        obstacle_motion: str | None = None,
        max_obstacle_speed: float | None = None,
        obstacle_radius: float | None = None,
        r_pen: float | None = None,
        eps_pos: float | None = None,
        eps_psi: float | None = None,
        locomotion_config: LocomotionConfig | dict | None = None,
        scenario_config: ScenarioConfig | dict | None = None,
        task_config: TaskConfig | dict | None = None,
        delay_noise_config: DelayNoiseConfig | dict | None = None,
        observation_config: ObservationConfig | dict | None = None,
        render_mode: str | None = None,
        render_width: int | None = None,
        render_height: int | None = None,
    ) -> None:
        super().__init__()
        given = dict(locals())  # the arguments as passed, for error messages that name them
        given.pop("self")
        given.pop("__class__", None)
        self._resolve_configs(given)
        self._check_configs(given)
        self._setup_rendering(render_mode, render_width, render_height)
        self._build_layers()
        self._init_episode_state()

    @staticmethod
    def _named(given: Mapping[str, Any], flat: str, config: str, field: str) -> str:
        """The name of what the user passed: the flat argument ``flat`` when given (or when
        the config ``config`` was not), else ``field`` of the config."""
        return flat if given[flat] is not None or given[config] is None else field

    def _resolve_configs(self, given: dict[str, Any]) -> None:
        """The configs from the flat shortcuts over the dataclasses (and the profile)."""
        # -- the robustness profile (it draws the delay and the noise; module randomize) -------
        self.profile: RobustProfile | None = profile_from(given["profile"])
        if self.profile is not None:
            for flat in ("delay", "sigma_pos", "sigma_psi", "sigma_obs"):
                if given[flat] is not None:
                    raise ValueError(
                        f"{flat}={given[flat]!r} contradicts the profile, which draws it at every "
                        f"reset; give the range in the profile instead (profile={{...}})"
                    )
            if given["observation_config"] is None:  # the profile's history, unless the user
                for k in ("pose_history", "command_history"):  # set one
                    if given[k] is None:
                        given[k] = getattr(self.profile, k)

        def flat(*pairs: tuple[str, str]) -> dict[str, tuple[str, Any]]:
            return {field: (name, given[name]) for field, name in pairs}

        self.task = resolve_config(TaskConfig, given["task_config"], "task_config", flat(
            ("eps_pos", "eps_pos"), ("eps_psi", "eps_psi"), ("r_pen", "r_pen"),
            ("max_episode_seconds", "max_episode_seconds"), ("decimation", "decimation")))
        self.scenario_config = resolve_config(
            ScenarioConfig, given["scenario_config"], "scenario_config",
            flat(("num_obstacles", "num_obstacles"), ("name", "scenario"),
                 ("obstacle_motion", "obstacle_motion"),
                 ("max_obstacle_speed", "max_obstacle_speed")))
        self.locomotion_config = resolve_config(
            LocomotionConfig, given["locomotion_config"], "locomotion_config",
            flat(("backend", "locomotion"), ("obstacle_radius", "obstacle_radius")))
        self.delay_noise = resolve_config(
            DelayNoiseConfig, given["delay_noise_config"], "delay_noise_config", flat(
                ("command_delay", "delay"), ("state_delay", "state_delay"),
                ("sigma_pos", "sigma_pos"), ("sigma_psi", "sigma_psi"),
                ("sigma_obs", "sigma_obs")))
        self.observation_config = resolve_config(
            ObservationConfig, given["observation_config"], "observation_config", flat(
                ("privileged_obs", "privileged_obs"), ("pose_history", "pose_history"),
                ("command_history", "command_history")))
        if self.profile is not None and given["delay_noise_config"] is not None:
            default = DelayNoiseConfig()
            for f in ("command_delay", "sigma_pos", "sigma_psi", "sigma_obs"):
                if getattr(self.delay_noise, f) != getattr(default, f):
                    raise ValueError(
                        f"delay_noise_config.{f}={getattr(self.delay_noise, f)!r} contradicts "
                        f"the profile, which draws it at every reset (delay_noise_config may "
                        f"set state_delay)"
                    )

    def _check_configs(self, given: Mapping[str, Any]) -> None:
        """Cross-config checks (each names the argument the user passed) and the derived
        sizes: obstacles, control tick, horizon, step length, observation layout."""
        named = functools.partial(self._named, given)
        task, sc, loco = self.task, self.scenario_config, self.locomotion_config
        k = sc.num_obstacles
        self.num_obstacles = k
        require_backend(named("locomotion", "locomotion_config", "locomotion_config.backend"),
                        loco.backend)
        self.ctrl_dt = loco.ctrl_dt
        try:
            self._max_ticks = task.max_ticks(self.ctrl_dt)
        except ValueError as exc:
            field = "decimation" if str(exc).startswith("decimation") else "max_episode_seconds"
            raise renamed_error(exc, field, named(field, "task_config", f"task_config.{field}")
                                ) from None
        self.decimation = task.decimation
        self.dt = self.ctrl_dt * self.decimation  # seconds per env step
        if loco.obstacle_radius >= task.r_pen:
            name = named("obstacle_radius", "locomotion_config",
                         "locomotion_config.obstacle_radius")
            raise ValueError(
                f"{name} must be < r_pen = {task.r_pen} m (the keep-out circle must contain the "
                f"physical obstacle, or episodes start inside a cylinder), got "
                f"{loco.obstacle_radius!r}"
            )
        self._check_delays(named)
        self.moving_obstacles = sc.obstacle_motion != "static"
        if sc.name in MOTION_SCENARIO_KINDS:
            self._require_moving(
                f"{named('scenario', 'scenario_config', 'scenario_config.name')}={sc.name!r}",
                named("obstacle_motion", "scenario_config", "scenario_config.obstacle_motion"))
            check_random_scenarios(sc, task, named("num_obstacles", "scenario_config",
                                                   "scenario_config.num_obstacles"))
        elif sc.name != "random":
            require_choice(named("scenario", "scenario_config", "scenario_config.name"),
                           sc.name, ("random", *NAMED_SCENARIOS, *MOTION_SCENARIO_KINDS))
            named_scenario(sc.name, k)  # validates the obstacle count now, not at reset
        else:
            check_random_scenarios(sc, task, named("num_obstacles", "scenario_config",
                                                   "scenario_config.num_obstacles"))
        self.scenario_name = sc.name
        self.privileged_obs = self.observation_config.privileged_obs
        self.pose_history = int(self.observation_config.pose_history)
        self.command_history = int(self.observation_config.command_history)
        self._profile_draw: ProfileDraw | None = None
        self._draw_names: tuple[str, ...] = ()
        if self.profile is not None:
            delay_tick_range(self.profile, self.ctrl_dt)  # the range holds a whole tick
            self._draw_names = RobustProfile.draw_names(loco.backend)
            self._check_scenario_mix(self.profile)

    def _check_delays(self, named: Callable[[str, str, str], str]) -> None:
        """Every delay (or the profile's delay range) within the horizon."""
        horizon = self.task.max_episode_seconds
        delays = [("command_delay", "delay"), ("state_delay", "state_delay")]
        if self.profile is not None:
            delays[0] = ("command_delay", "profile.command_delay")
        for field, flat in delays:
            value = getattr(self.delay_noise, field)
            if flat == "profile.command_delay":
                value = self.profile.command_delay
            high = value[1] if isinstance(value, tuple) else value
            if high > horizon:
                name = (flat if flat == "profile.command_delay"
                        else named(flat, "delay_noise_config", f"delay_noise_config.{field}"))
                raise ValueError(
                    f"{name} must be <= max_episode_seconds = {horizon} s (a longer delay is "
                    f"never seen within an episode and its buffer grows with it), got {value!r}"
                )

    def _setup_rendering(self, render_mode: str | None, width: int | None,
                         height: int | None) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(
                f"render_mode must be None or 'rgb_array' (for recordings use "
                f"raven_gym.viz / eval.py --render rerun), got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.render_width = require_int(
            "render_width", RENDER_WIDTH if width is None else width, minimum=16
        )
        self.render_height = require_int(
            "render_height", RENDER_HEIGHT if height is None else height, minimum=16
        )
        self._renderer = None

    def _build_layers(self) -> None:
        """The robot backend, the command delay in front of it, the estimator, the metrics
        and the observation spaces."""
        k = self.num_obstacles
        self.robot: Locomotion = make_locomotion(self.locomotion_config, k)
        # The env validates actions at step and builds every command and state array itself, so
        # the layers below trust their inputs (one check per step, at the boundary).
        command_delay = self.delay_noise.command_delay
        if self.profile is not None:  # the range it draws from (delay_range reports it)
            command_delay = self.profile.command_delay
        self.actuation: CommandDelay = CommandDelay(
            self.robot, command_delay, self.ctrl_dt, validate=False
        )
        self.estimator = make_estimator(self.delay_noise, self.ctrl_dt, validate=False)
        self._tracker = MetricsTracker(self.task.r_pen)
        self._motion: ObstacleMotion | None = None
        self._velocity_estimator: VelocityEstimator | None = None
        if self.moving_obstacles:
            lo, hi, _, _ = arena_bounds(self.scenario_config, self.task)
            self._motion = ObstacleMotion(lo, hi, self.scenario_config.pursuit_turn_rate,
                                          self.ctrl_dt)
            self._velocity_estimator = VelocityEstimator(self.delay_noise.sigma_obs_vel)

        d = nav_obs_dim(k, self._meta_obs, self.pose_history, self.command_history,
                        self.moving_obstacles)
        self.obs_dim = d
        self._critic_extra = (
            len(self._draw_names) if self.profile is not None and self.profile.critic_draw
            else 0
        )
        actor = gym.spaces.Box(-np.inf, np.inf, shape=(d,), dtype=np.float32)
        if self.privileged_obs:
            critic = gym.spaces.Box(
                -np.inf, np.inf, shape=(2 * d + self._critic_extra,), dtype=np.float32
            )
            self.observation_space = gym.spaces.Dict({"actor": actor, "critic": critic})
        else:
            self.observation_space = actor

    def _init_episode_state(self) -> None:
        """Episode state (set in reset)."""
        k = self.num_obstacles
        self.scenario: Scenario | None = None
        self._centers_list: list[tuple[float, float]] = []
        self._dists: list[float] = []  # true distance to each obstacle centre [m]
        self._pose = np.zeros(3)
        self._estimate_pose = np.zeros(3)
        self._estimate_centers = np.zeros((k, 2))
        self._estimate_velocities: list[list[float]] = [[0.0, 0.0] for _ in range(k)]
        self._true_centers = np.zeros((k, 2))  # where the obstacles are (static: the scenario's)
        self._prev_command = np.zeros(3)
        self._command = np.zeros(3)
        # Poses of the last pose_history observations, most recent first (estimate, true).
        self._history_estimate: deque = deque(maxlen=self.pose_history)
        self._history_true: deque = deque(maxlen=self.pose_history)
        # previous_command of the last command_history observations, most recent first.
        self._history_command: deque = deque(maxlen=self.command_history)
        self._ticks = 0
        self._acc = StepAccumulator()
        self._fell = False
        self._success = False
        self._episode_metrics: EpisodeMetrics | None = None

    @property
    def max_episode_steps(self) -> int:
        """The horizon in environment steps: ceil(horizon ticks / decimation)."""
        return -(-self._max_ticks // self.decimation)

    @property
    def max_episode_ticks(self) -> int:
        """The horizon in control ticks (``max_episode_seconds / ctrl_dt``)."""
        return self._max_ticks

    def __reduce_ex__(self, protocol):  # copy.copy, copy.deepcopy and pickle all use it
        raise TypeError(
            f"{type(self).__name__} cannot be copied or pickled: it holds MuJoCo buffers (and "
            f"RavenMeta a compiled QP solver) that a copy would not share correctly. Make a "
            f"new env with gymnasium.make(env.spec.id, **env.spec.kwargs) and reset it with "
            f"the same seed to get the same episode."
        )

    # ------------------------------------------------------------------ subclass hooks
    def _decode_action(self, action: np.ndarray) -> None:
        raise NotImplementedError

    def _tick_command(self) -> np.ndarray:
        raise NotImplementedError

    def _reward(self, prev_pose: np.ndarray) -> tuple[float, dict[str, float]]:
        raise NotImplementedError

    def _reset_method(self) -> None:
        """Reset method-specific state (previous action, controller warm start)."""

    def _prev_action(self) -> np.ndarray | None:
        return None

    def _method_info(self) -> dict[str, Any]:
        return {}

    # ------------------------------------------------------------------ scenario
    def _check_scenario_mix(self, profile: RobustProfile) -> None:
        """Every kind of ``profile.scenario_mix`` must be samplable with this env's obstacles
        (raises ``ValueError`` naming ``profile.scenario_mix``)."""
        for kind, _ in profile.scenario_mix:
            if kind in MOTION_SCENARIO_KINDS:
                self._require_moving(f"profile.scenario_mix kind {kind!r}")
                continue
            if kind in RANDOM_SCENARIO_KINDS:
                if kind == "gaps":
                    try:
                        sample_gap_scenario(np.random.default_rng(0), self.scenario_config,
                                            self.task)
                    except (ValueError, RuntimeError) as exc:
                        raise ValueError(f"profile.scenario_mix kind 'gaps': {exc}") from None
                continue
            if kind not in NAMED_SCENARIOS:
                raise ValueError(
                    f"profile.scenario_mix kinds must be among "
                    f"{(*RANDOM_SCENARIO_KINDS, *MOTION_SCENARIO_KINDS, *NAMED_SCENARIOS)}, "
                    f"got {kind!r}"
                )
            try:
                named_scenario(kind, self.num_obstacles)
            except ValueError as exc:
                raise ValueError(f"profile.scenario_mix: {exc}") from None

    def _require_moving(self, what: str, motion_name: str = "obstacle_motion") -> None:
        """``ValueError`` unless the obstacles move: ``what`` (a motion scenario kind) needs
        them (the observation has the velocity field only then)."""
        if not self.moving_obstacles:
            raise ValueError(f"{what} moves its obstacles: it needs {motion_name} "
                             f"'constant_velocity' or 'pursuit', got 'static'")

    def _choose_scenario(self, options: dict[str, Any] | None, kind: str | None = None
                         ) -> Scenario:
        opts = dict(options or {})
        unknown = set(opts) - {"scenario", "start", "goal", "obstacles", "obstacle_velocities"}
        if unknown:
            raise ValueError(
                f"reset options must be among 'scenario', 'start', 'goal', 'obstacles', "
                f"'obstacle_velocities', got unknown keys {sorted(unknown)}"
            )
        if "obstacle_velocities" in opts and not self.moving_obstacles:
            raise ValueError("reset option 'obstacle_velocities' needs moving obstacles "
                             "(obstacle_motion 'constant_velocity' or 'pursuit'); this env's "
                             "are 'static'")
        custom = {"start", "goal", "obstacles"} & set(opts)
        if custom:
            if custom != {"start", "goal", "obstacles"}:
                raise ValueError(
                    "reset options 'start', 'goal' and 'obstacles' must be given together, "
                    f"got only {sorted(custom)}"
                )
            return Scenario.from_values(
                opts["start"], opts["goal"], opts["obstacles"], num_obstacles=self.num_obstacles
            )
        name = opts.get("scenario", self.scenario_name)
        if name == "random" and kind is not None and "scenario" not in opts:
            name = kind  # the profile's draw
            if name == "gaps":
                return sample_gap_scenario(self.np_random, self.scenario_config, self.task)
        if name in MOTION_SCENARIO_KINDS:  # a random scenario under the kind's name
            self._require_moving(f"reset option scenario={name!r}")
            return replace_name(sample_scenario(self.np_random, self.scenario_config,
                                                self.task), name)
        if name == "random":
            return sample_scenario(self.np_random, self.scenario_config, self.task)
        return named_scenario(
            require_choice("scenario", name, ("random", *NAMED_SCENARIOS)), self.num_obstacles
        )

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        draw = None
        if self.profile is not None:  # its own child stream, before the scenario
            s_prof = int(self.np_random.integers(0, _SEED_HIGH))
            draw = draw_profile(self.profile, self.locomotion_config.backend, self.ctrl_dt,
                                np.random.default_rng(s_prof))
            if self.robot.dynamics_names:
                self.robot.set_dynamics(draw.dynamics)
            self._noise_layer().set_sigmas(draw.sigma_pos, draw.sigma_psi, draw.sigma_obs)
        self._profile_draw = draw
        sc = self._choose_scenario(options, None if draw is None else draw.scenario_kind)
        # Independent child streams, drawn in a fixed order so that every method sees the same
        # scenario, delay and noise for the same seed.
        s_loco, s_est = self.np_random.integers(0, _SEED_HIGH, size=2)
        if self._motion is not None:  # a third stream, only with moving obstacles
            sc, velocity_rng = self._reset_motion(
                sc, options, int(self.np_random.integers(0, _SEED_HIGH)))
        self.scenario = sc
        self._true_centers = sc.centers
        self.actuation.set_obstacles(sc.centers)
        self.actuation.set_goal(sc.goal)
        self.actuation.reset(sc.start, np.random.default_rng(int(s_loco)))
        if draw is not None:
            self.actuation.set_delay_ticks(draw.delay_ticks)
        self.estimator.reset(np.random.default_rng(int(s_est)))
        if self._velocity_estimator is not None:
            self._velocity_estimator.reset(velocity_rng, self.estimator.delay_ticks)
        self._pose = self.actuation.base_pose()
        self._centers_list = [tuple(c) for c in sc.centers.tolist()]
        self._goal_list = sc.goal.tolist()
        x, y = float(self._pose[0]), float(self._pose[1])
        self._dists = [math.hypot(cx - x, cy - y) for cx, cy in self._centers_list]
        self._measure()
        if self.pose_history:  # H copies of the reset pose push out the last episode's H
            est, true = tuple(self._estimate_pose.tolist()), tuple(self._pose.tolist())
            self._history_estimate.extend([est] * self.pose_history)
            self._history_true.extend([true] * self.pose_history)
        if self.command_history:
            self._history_command.extend([(0.0, 0.0, 0.0)] * self.command_history)
        self._tracker.reset(self._pose, sc.centers)
        self._prev_command = np.zeros(3)
        self._command = np.zeros(3)
        self._ticks = 0
        self._fell = False
        self._success = False
        self._episode_metrics = None
        self._acc.clear()
        self._reset_method()
        info = self._info()
        return self._observation(), info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if self.scenario is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(
                f"action must have shape {self.action_space.shape}, got shape {a.shape}: "
                f"{np.asarray(action).tolist()!r}"
            )
        values = a.tolist()
        if not all(map(math.isfinite, values)):
            raise ValueError(f"action must be finite, got {values!r}")
        self._decode_action(np.array([min(1.0, max(-1.0, v)) for v in values]))

        prev_pose = self._pose
        r_pen = self.task.r_pen
        acc, tracker, robot, actuation = self._acc, self._tracker, self.robot, self.actuation
        centers_list, ctrl_dt = self._centers_list, self.ctrl_dt
        hypot = math.hypot
        acc.clear()
        self._prev_command = self._command
        if self.pose_history:  # the poses the previous observation showed
            self._history_estimate.appendleft(tuple(self._estimate_pose.tolist()))
            self._history_true.appendleft(tuple(prev_pose.tolist()))
        if self.command_history:  # the previous_command the previous observation showed
            self._history_command.appendleft(tuple(self._prev_command.tolist()))
        terminated = False
        px, py, _ = prev_pose.tolist()
        # The last step of an episode stops at the horizon (decimation need not divide it).
        motion = self._motion
        if motion is not None:  # moved in place every tick
            centers_list = motion.centers_list
        for _ in range(min(self.decimation, self._max_ticks - self._ticks)):
            command = self._tick_command()
            self._command = command
            actuation.set_command(command)
            if motion is not None:  # the obstacles' move of this tick, then the robot's
                motion.step(px, py)
                robot.move_obstacles(centers_list)
            actuation.step()
            self._ticks += 1
            pose = robot.base_pose()
            x, y, psi = pose.tolist()
            step_len = hypot(x - px, y - py)
            px, py = x, y
            self._pose = pose
            dists = self._dists = [hypot(cx - x, cy - y) for cx, cy in centers_list]
            acc.add(step_len, dists, r_pen)
            tracker.record(x, y, min(dists, default=math.inf), self._ticks * ctrl_dt)
            self._measure()
            self._fell = bool(robot.fallen)
            self._success = self._at_goal_xy(x, y, psi) and not self._fell
            if self._fell or self._success:
                terminated = True
                break
        truncated = (not terminated) and self._ticks >= self._max_ticks
        reward, terms = self._reward(prev_pose)
        if terminated or truncated:
            self._episode_metrics = self._tracker.finish(success=self._success, fell=self._fell)
        info = self._info()
        info.update(terms)
        return self._observation(), reward, terminated, truncated, info

    # ------------------------------------------------------------------ helpers
    def _noise_layer(self) -> StateNoise:
        """The :class:`StateNoise` layer of the estimator stack."""
        layer = self.estimator
        while not isinstance(layer, StateNoise):
            layer = layer.estimator
        return layer

    def _measure(self) -> None:
        if self._motion is not None:  # this tick's centres, for the estimate, obs and info
            self._true_centers = self._motion.centers
            self._estimate_velocities = self._velocity_estimator.measure(
                self._motion.velocities_list)
        est = self.estimator.measure(self._pose, self._true_centers)
        self._estimate_pose = est.pose
        self._estimate_centers = est.centers

    def _reset_motion(self, sc: Scenario, options: dict[str, Any] | None, seed: int
                      ) -> tuple[Scenario, np.random.Generator]:
        """The episode's obstacle motion from its own stream ``seed``: the scenario with the
        initial centres the motion starts from, and the velocity estimate's generator. A
        motion kind's scenario carries the kind as its name."""
        rng = np.random.default_rng(seed)
        s_draw, s_vel = rng.integers(0, _SEED_HIGH, size=2)
        sc_cfg = self.scenario_config
        lo, hi, keep, _ = arena_bounds(sc_cfg, self.task)
        draw = draw_motion(sc.name, sc_cfg.obstacle_motion, sc.start, sc.goal,
                           sc.centers, lo, hi, sc_cfg.max_obstacle_speed, keep,
                           np.random.default_rng(int(s_draw)))
        given = (options or {}).get("obstacle_velocities")
        if given is not None:
            v = require_array("obstacle_velocities", given, (self.num_obstacles, 2))
            draw = MotionDraw(draw.centers, v.copy(), draw.pursuers)
        self._motion.reset(draw)
        return (Scenario(sc.start, sc.goal, draw.centers, sc.name),
                np.random.default_rng(int(s_vel)))

    def _at_goal_xy(self, x: float, y: float, psi: float) -> bool:
        gx, gy, gpsi = self._goal_list
        return (
            math.hypot(x - gx, y - gy) < self.task.eps_pos
            and abs(wrap_scalar(psi - gpsi)) < self.task.eps_psi
        )

    def _observation(self) -> Any:
        goal = self.scenario.goal
        prev_action = self._prev_action()
        actor = nav_features(
            self._estimate_pose, goal, self._estimate_centers, self._command, prev_action
        )
        if self.pose_history:
            actor += pose_history_features(
                tuple(self._estimate_pose.tolist()), self._history_estimate)
        commands: list[float] = []
        if self.command_history:
            for c in self._history_command:
                commands += c
            actor += commands
        motion = self._motion
        if motion is not None:
            actor += velocity_features(self._estimate_pose.item(2), self._estimate_velocities)
        if not self.privileged_obs:
            return np.array(actor, dtype=np.float32)
        clean = nav_features(self._pose, goal, self._true_centers, self._command, prev_action)
        if self.pose_history:
            clean += pose_history_features(tuple(self._pose.tolist()), self._history_true)
        clean += commands
        if motion is not None:
            clean += velocity_features(self._pose.item(2), motion.velocities_list)
        if self._critic_extra:
            clean += self._profile_draw.vector
        critic = np.array(actor + clean, dtype=np.float32)
        return {"actor": critic[: self.obs_dim].copy(), "critic": critic}

    def _info(self) -> dict[str, Any]:
        p = self._pose
        if self._dists:
            d_min = min(self._dists)
            penetration = max(0.0, self.task.r_pen - d_min)
            clearance = d_min - self.task.r_pen
        else:
            penetration, clearance = 0.0, math.inf
        info: dict[str, Any] = {
            "is_success": self._success,
            "fell": self._fell,
            "fall_reason": self.robot.fall_reason if self._fell else None,
            "obstacle_contact": bool(self.robot.obstacle_contact),
            "penetration_depth": penetration,
            "min_clearance": clearance,
            "command": self._command.copy(),
            "pose": p.copy(),
            "estimate": self._estimate_pose.copy(),
            "time": self._ticks * self.ctrl_dt,
            "command_delay_ticks": int(self.actuation.delay_ticks),
            "scenario": self.scenario.name,
            "physics_warnings": self.robot.physics_warnings(),
        }
        info.update(self._method_info())
        if self._motion is not None:
            info["obstacle_positions"] = self._true_centers.copy()
            info["obstacle_velocities"] = self._motion.velocities
        if self._profile_draw is not None:
            info["profile"] = self._profile_draw.as_info()
        if self._episode_metrics is not None:
            info["episode_metrics"] = self._episode_metrics
        return info

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        """``render_mode="rgb_array"``: an (H, W, 3) uint8 image from a camera that follows the
        robot from behind and above.

        Rendering needs an OpenGL context. Importing ``raven_gym`` on Linux without a display
        sets ``MUJOCO_GL=egl`` unless it is already set (before MuJoCo is imported); if no
        context can be made, a ``RuntimeError`` says what to set (``MUJOCO_GL=egl`` or
        ``osmesa``, before the first ``import mujoco``)."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            vis = self.robot.model.vis.global_
            vis.offwidth = max(vis.offwidth, self.render_width)
            vis.offheight = max(vis.offheight, self.render_height)
            try:
                self._renderer = mujoco.Renderer(
                    self.robot.model, height=self.render_height, width=self.render_width
                )
            except Exception as exc:  # GL start-up fails in backend-specific ways
                raise RuntimeError(
                    f"could not create an OpenGL context for render() (MUJOCO_GL="
                    f"{os.environ.get('MUJOCO_GL', '<unset>')!r}): {exc}. On a machine "
                    f"without a display set MUJOCO_GL=egl (GPU/EGL) or MUJOCO_GL=osmesa "
                    f"(software) in the environment before mujoco is first imported"
                ) from exc
            self._camera = mujoco.MjvCamera()
            self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
            self._camera.distance = 5.0
            self._camera.elevation = -35.0
        x, y, psi = self._pose.tolist()
        self._camera.lookat[:] = (x, y, 0.5)
        self._camera.azimuth = math.degrees(psi) + 180.0 + 25.0
        self._renderer.update_scene(self.robot.data, camera=self._camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()

    # ------------------------------------------------------------------ accessors
    def current_metrics(self) -> EpisodeMetrics:
        """Metrics of the episode so far (as if it ended now)."""
        return self._tracker.finish(success=self._success, fell=self._fell)

    @property
    def pose(self) -> np.ndarray:
        """True robot pose (x, y, psi) (fresh array)."""
        return self._pose.copy()

    @property
    def goal(self) -> np.ndarray:
        return self.scenario.goal.copy()

    @property
    def obstacle_centers(self) -> np.ndarray:
        """(K, 2) fresh array of the obstacle centres now (the scenario's, or where moving
        ones are)."""
        return self._true_centers.copy()

    @property
    def obstacle_velocities(self) -> np.ndarray:
        """(K, 2) the true obstacle velocities now [m/s] (zeros for static obstacles)."""
        if self._motion is not None:
            return self._motion.velocities
        return np.zeros((self.num_obstacles, 2))

    @property
    def estimated_obstacle_velocities(self) -> np.ndarray:
        """(K, 2) the estimated obstacle velocities of the latest tick (zeros when static)."""
        return np.array(self._estimate_velocities, dtype=np.float64).reshape(-1, 2)


__all__ = ["NavigationEnv"]
