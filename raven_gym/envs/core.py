"""Shared core of the RAVEN navigation environments.

:class:`NavigationEnv` owns everything the two environments have in common (DESIGN §1): the
MuJoCo scene and locomotion backend, the command delay and the state estimate (noise, delay),
scenario sampling, success/fall detection, the per-episode metrics and the observation layout.
Subclasses only define how an action becomes a velocity command and their reward table:

* :class:`raven_gym.envs.raven_meta.RavenMetaEnv` — action = per-obstacle planning radii; the
  DAVG planner + cf-MPC produce the command.
* :class:`raven_gym.envs.direct_nav.DirectNavEnv` — action = the velocity command itself.

One control tick (ctrl_dt = 0.02 s, 50 Hz):

    estimate_t --(policy / planner + MPC)--> command_t --(delay FIFO)--> locomotion
      --(10 physics substeps)--> true state_{t+1} --(noise, delay)--> estimate_{t+1}

The estimate of the latest tick is both what the actor observes and what the MPC uses at the
next tick, so both see exactly the same noisy/delayed state. Rewards, success, fall and
metrics use the true state.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from raven_gym._angles import wrap_scalar
from raven_gym._validation import require_choice, require_int, require_positive
from raven_gym.config import (
    LOCOMOTION_BACKENDS,
    DelayNoiseConfig,
    LocomotionConfig,
    ScenarioConfig,
    TaskConfig,
    replace,
)
from raven_gym.envs.delay_noise import CommandDelay, make_estimator
from raven_gym.envs.observations import nav_features, nav_obs_dim
from raven_gym.envs.rewards import StepAccumulator
from raven_gym.envs.scenarios import NAMED_SCENARIOS, Scenario, named_scenario, sample_scenario
from raven_gym.metrics import EpisodeMetrics, MetricsTracker
from raven_gym.robot.locomotion import Locomotion, make_locomotion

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
        num_obstacles: int = 3,
        delay: float | tuple[float, float] = (0.0, 0.08),
        state_delay: float | tuple[float, float] = 0.0,
        sigma_pos: float = 0.02,
        sigma_psi: float = 0.02,
        sigma_obs: float = 0.02,
        locomotion: str = "base",
        privileged_obs: bool = True,
        max_episode_seconds: float = 20.0,
        decimation: int = 1,
        scenario: str = "random",
        obstacle_radius: float = 0.5,
        r_pen: float = 1.0,
        eps_pos: float = 0.2,
        eps_psi: float = 0.2,
        locomotion_config: LocomotionConfig | None = None,
        scenario_config: ScenarioConfig | None = None,
        render_mode: str | None = None,
        render_width: int = 640,
        render_height: int = 480,
    ) -> None:
        super().__init__()
        k = require_int("num_obstacles", num_obstacles, minimum=0)
        self.num_obstacles = k
        self.decimation = require_int("decimation", decimation, minimum=1)
        if not isinstance(privileged_obs, bool):
            raise ValueError(f"privileged_obs must be True or False, got {privileged_obs!r}")
        self.privileged_obs = privileged_obs
        if render_mode not in (None, "rgb_array"):
            raise ValueError(
                f"render_mode must be None or 'rgb_array' (for recordings use "
                f"raven_gym.viz / eval.py --render rerun), got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.render_width = require_int("render_width", render_width, minimum=16)
        self.render_height = require_int("render_height", render_height, minimum=16)
        self._renderer = None

        self.task = TaskConfig(
            eps_pos=eps_pos, eps_psi=eps_psi, r_pen=r_pen, max_episode_seconds=max_episode_seconds
        )
        if scenario_config is None:
            scenario_config = ScenarioConfig(num_obstacles=k)
        elif scenario_config.num_obstacles != k:
            scenario_config = replace(scenario_config, num_obstacles=k)
        self.scenario_config = scenario_config
        if scenario != "random":
            require_choice("scenario", scenario, ("random", *NAMED_SCENARIOS))
            named_scenario(scenario, k)  # validates the obstacle count now, not at reset
        self.scenario_name = scenario

        if locomotion_config is None:
            require_choice("locomotion", locomotion, LOCOMOTION_BACKENDS)
            locomotion_config = LocomotionConfig(
                backend=locomotion,
                obstacle_radius=require_positive("obstacle_radius", obstacle_radius),
            )
        self.locomotion_config = locomotion_config
        self.delay_noise = DelayNoiseConfig(
            command_delay=delay,
            state_delay=state_delay,
            sigma_pos=sigma_pos,
            sigma_psi=sigma_psi,
            sigma_obs=sigma_obs,
        )
        self.ctrl_dt = locomotion_config.ctrl_dt
        self.dt = self.ctrl_dt * self.decimation  # seconds per env step
        self._max_ticks = int(round(max_episode_seconds / self.ctrl_dt))

        self.robot: Locomotion = make_locomotion(locomotion_config, k)
        self.locomotion: CommandDelay = CommandDelay(
            self.robot, self.delay_noise.command_delay, self.ctrl_dt
        )
        self.estimator = make_estimator(self.delay_noise, self.ctrl_dt)
        self._tracker = MetricsTracker(self.task.r_pen)

        d = nav_obs_dim(k, self._meta_obs)
        self.obs_dim = d
        actor = gym.spaces.Box(-np.inf, np.inf, shape=(d,), dtype=np.float32)
        if privileged_obs:
            critic = gym.spaces.Box(-np.inf, np.inf, shape=(2 * d,), dtype=np.float32)
            self.observation_space = gym.spaces.Dict({"actor": actor, "critic": critic})
        else:
            self.observation_space = actor

        # Episode state (set in reset).
        self.scenario: Scenario | None = None
        self._centers_list: list[tuple[float, float]] = []
        self._dists: list[float] = []  # true distance to each obstacle centre [m]
        self._pose = np.zeros(3)
        self._estimate_pose = np.zeros(3)
        self._estimate_centers = np.zeros((k, 2))
        self._prev_command = np.zeros(3)
        self._command = np.zeros(3)
        self._ticks = 0
        self._acc = StepAccumulator()
        self._fell = False
        self._success = False
        self._episode_metrics: EpisodeMetrics | None = None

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
    def _choose_scenario(self, options: dict[str, Any] | None) -> Scenario:
        opts = dict(options or {})
        unknown = set(opts) - {"scenario", "start", "goal", "obstacles"}
        if unknown:
            raise ValueError(
                f"reset options must be among 'scenario', 'start', 'goal', 'obstacles', "
                f"got unknown keys {sorted(unknown)}"
            )
        custom = {"start", "goal", "obstacles"} & set(opts)
        if custom:
            if custom != {"start", "goal", "obstacles"}:
                raise ValueError(
                    "reset options 'start', 'goal' and 'obstacles' must be given together, "
                    f"got only {sorted(custom)}"
                )
            sc = Scenario.from_values(opts["start"], opts["goal"], opts["obstacles"])
            if sc.num_obstacles != self.num_obstacles:
                raise ValueError(
                    f"obstacles must have {self.num_obstacles} rows (num_obstacles), "
                    f"got {sc.num_obstacles}"
                )
            return sc
        name = opts.get("scenario", self.scenario_name)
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
        sc = self._choose_scenario(options)
        self.scenario = sc
        # Independent child streams, drawn in a fixed order so that every method sees the same
        # scenario, delay and noise for the same seed.
        s_loco, s_est = self.np_random.integers(0, _SEED_HIGH, size=2)
        self.locomotion.set_obstacles(sc.centers)
        self.locomotion.set_goal(sc.goal)
        self.locomotion.reset(sc.start, np.random.default_rng(int(s_loco)))
        self.estimator.reset(np.random.default_rng(int(s_est)))
        self._pose = self.locomotion.base_pose()
        self._centers_list = [tuple(c) for c in sc.centers.tolist()]
        x, y = float(self._pose[0]), float(self._pose[1])
        self._dists = [math.hypot(cx - x, cy - y) for cx, cy in self._centers_list]
        self._measure()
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
        self._acc.clear()
        self._prev_command = self._command
        terminated = False
        for _ in range(self.decimation):
            command = self._tick_command()
            self._command = command
            self.locomotion.set_command(command)
            self.locomotion.step()
            self._ticks += 1
            pose = self.robot.base_pose()
            x, y = float(pose[0]), float(pose[1])
            step_len = math.hypot(x - self._pose[0], y - self._pose[1])
            self._pose = pose
            self._dists = [math.hypot(cx - x, cy - y) for cx, cy in self._centers_list]
            self._acc.add(step_len, self._dists, r_pen)
            self._tracker.record(
                x, y, min(self._dists, default=math.inf), self._ticks * self.ctrl_dt
            )
            self._measure()
            self._fell = bool(self.robot.fallen)
            self._success = self._at_goal(pose) and not self._fell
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
    def _measure(self) -> None:
        est = self.estimator.measure(self._pose, self.scenario.centers)
        self._estimate_pose = est.pose
        self._estimate_centers = est.centers

    def _at_goal(self, pose: np.ndarray) -> bool:
        g = self.scenario.goal
        return (
            math.hypot(pose[0] - g[0], pose[1] - g[1]) < self.task.eps_pos
            and abs(wrap_scalar(float(pose[2] - g[2]))) < self.task.eps_psi
        )

    def _observation(self) -> Any:
        goal = self.scenario.goal
        prev_action = self._prev_action()
        actor = nav_features(
            self._estimate_pose, goal, self._estimate_centers, self._command, prev_action
        )
        if not self.privileged_obs:
            return np.array(actor, dtype=np.float32)
        clean = nav_features(self._pose, goal, self.scenario.centers, self._command, prev_action)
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
            "obstacle_contact": bool(self.robot.obstacle_contact),
            "penetration_depth": penetration,
            "min_clearance": clearance,
            "command": self._command.copy(),
            "pose": p.copy(),
            "estimate": self._estimate_pose.copy(),
            "time": self._ticks * self.ctrl_dt,
            "command_delay_ticks": int(self.locomotion.delay_ticks),
            "scenario": self.scenario.name,
        }
        info.update(self._method_info())
        if self._episode_metrics is not None:
            info["episode_metrics"] = self._episode_metrics
        return info

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        """``render_mode="rgb_array"``: an (H, W, 3) uint8 image from a camera that follows the
        robot from behind and above. Headless machines need ``MUJOCO_GL=egl`` (or ``osmesa``)
        set before MuJoCo is imported."""
        if self.render_mode != "rgb_array":
            return None
        import mujoco

        if self._renderer is None:
            vis = self.robot.model.vis.global_
            vis.offwidth = max(vis.offwidth, self.render_width)
            vis.offheight = max(vis.offheight, self.render_height)
            self._renderer = mujoco.Renderer(
                self.robot.model, height=self.render_height, width=self.render_width
            )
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
        return self.scenario.centers.copy()


def as_config(cls, value, name: str):
    """Accept a config instance, a dict of its fields, or None (defaults)."""
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if isinstance(value, dict):
        try:
            return cls(**value)
        except TypeError as exc:
            raise ValueError(f"{name}: {exc}") from None
    raise ValueError(
        f"{name} must be a {cls.__name__}, a dict of its fields or None, got {value!r}"
    )


__all__ = ["NavigationEnv", "as_config"]
