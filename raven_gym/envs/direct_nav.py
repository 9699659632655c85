"""``DirectNav-v0``: the end-to-end RL baseline (the action is the velocity command)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from raven_gym.config import DirectNavActionConfig, DirectNavRewardConfig, resolve_config
from raven_gym.envs.arguments import COMMON_ARGUMENTS
from raven_gym.envs.core import NavigationEnv
from raven_gym.envs.rewards import direct_nav_reward
from raven_gym.planning.davg.planner import VisibilityGraphPlanner


def command_from_action(
    action: Sequence[float], u_min: Sequence[float], u_max: Sequence[float]
) -> np.ndarray:
    """Scale a in [-1, 1]^3 to a body-velocity command; 0 means stop.

    The positive half is scaled by the upper bound and the negative half by the lower bound:
    u_i = a_i * u_max_i for a_i >= 0, u_i = -a_i * u_min_i for a_i < 0 (u_min_i <= 0).
    Python floats on purpose: three values, where numpy's per-call overhead dominates.
    """
    return np.array(
        [a * hi if a >= 0.0 else -a * lo for a, lo, hi in zip(action, u_min, u_max)]
    )


class DirectNavEnv(NavigationEnv):
    """End-to-end baseline: the policy outputs the T1's body-velocity command directly.

    The command goes through exactly the same delay, noise and locomotion layer as RAVEN's MPC
    command, with the same velocity limits.

    ## Action Space
    ``Box(-1, 1, (3,), float32)`` → (vx, vy, wz): positive halves scaled by ``u_max``
    (1.0 m/s, 0.5 m/s, 1.0 rad/s), negative halves by ``u_min`` (−0.5 m/s, −0.5 m/s,
    −1.0 rad/s); 0 means stop. Out-of-range values are clipped; a wrong shape or a non-finite
    value raises ``ValueError``.

    ## Observation Space
    ``Dict(actor=Box(15 + 4K), critic=Box(2(15 + 4K)))`` float32 (27 / 54 at K = 3): robot pose
    W, goal pose W, goal pose B, obstacles W, obstacles B, previous velocity command.

    ## Rewards (paper Table "reward_direct"; weights in :class:`DirectNavRewardConfig`)
    position −2 · d_t, yaw −0.5 · |ψ − ψ_g|, collision −5 · #(inside r_pen), penetration
    −5 · Σ max(0, r_pen − d_i), progress +0.5 · (d_{t−1} − d_t), smoothness
    −0.1 · ||u_t − u_{t−1}||², forward +0.5 · Δp·(g − p)/||g − p||, time −5, success +100,
    fall −50000; each weighted term in ``info["reward_<name>"]``.

    ## Starting State / Episode End
    As ``RavenMeta-v0``: random or named scenario; terminates on success or fall; the env
    truncates itself after ``max_episode_seconds`` (no ``TimeLimit``), and the last step
    carries ``info["episode_metrics"]``. Copying or pickling raises ``TypeError``.

    ## Version History
    v0: initial release (``base`` locomotion backend); later within v0, without changing any
    existing episode: ``legged`` backend, ``pose_history``, ``command_history``, ``profile``.

    ## Arguments
    Keyword arguments of ``gymnasium.make("DirectNav-v0", ...)``:

    =========================  ==========================================================
    argument (default)         meaning
    =========================  ==========================================================
    ``u_min``                  command at a = -1 per axis (<= 0), (vx, vy, wz);
    ((-0.5, -0.5, -1.0))       ``action_config.u_min`` (default: ``MpcConfig.u_min``).
    ``u_max`` ((1, 0.5, 1))    command at a = +1 per axis (>= 0); ``action_config.u_max``.
    ``action_config``          :class:`~raven_gym.config.DirectNavActionConfig` or dict.
    ``reward_weights``         :class:`~raven_gym.config.DirectNavRewardConfig` or dict.
    =========================  ==========================================================

    Shared with ``RavenMeta-v0``:

    """

    _meta_obs = False

    def __init__(
        self,
        *,
        u_min: tuple[float, float, float] | None = None,
        u_max: tuple[float, float, float] | None = None,
        action_config: DirectNavActionConfig | dict | None = None,
        reward_weights: DirectNavRewardConfig | dict | None = None,
        **kwargs: Any,
    ) -> None:
        if u_min is not None and not isinstance(u_min, tuple):
            u_min = tuple(u_min) if isinstance(u_min, (list, np.ndarray)) else u_min
        if u_max is not None and not isinstance(u_max, tuple):
            u_max = tuple(u_max) if isinstance(u_max, (list, np.ndarray)) else u_max
        self.action_config = resolve_config(
            DirectNavActionConfig,
            action_config,
            "action_config",
            {"u_min": ("u_min", u_min), "u_max": ("u_max", u_max)},
        )
        self.reward_weights = resolve_config(
            DirectNavRewardConfig, reward_weights, "reward_weights"
        )
        super().__init__(**kwargs)
        self.u_min = np.array(self.action_config.u_min)
        self.u_max = np.array(self.action_config.u_max)
        self._u_min_list = list(self.action_config.u_min)
        self._u_max_list = list(self.action_config.u_max)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self._pending = np.zeros(3)
        self._planner: VisibilityGraphPlanner | None = None  # made on first use
        self._geodesic_prev: float | None = None

    def _reset_method(self) -> None:
        self._pending = np.zeros(3)
        self._geodesic_prev = None

    def _geodesic(self, pose: np.ndarray) -> float:
        """Free-space shortest-path distance from ``pose`` to the goal around the keep-out
        circles (DAVG). With the robot inside a keep-out circle the planner shrinks that circle
        to pass just inside the robot (``start_inside``), so the distance is continuous where
        the robot crosses the boundary: entering the circle earns nothing (likewise a goal
        inside a circle widened by ``geodesic_margin``). The straight distance only when the
        planner finds no path."""
        if self._planner is None:
            self._planner = VisibilityGraphPlanner(turn_weight=0.0)  # length only
        goal, centers = self.scenario.goal, self._true_centers
        path = self._planner.plan_checked(np.asarray(pose, dtype=float), goal, centers,
                                          np.full(len(centers), self.task.r_pen
                                                  + self.reward_weights.geodesic_margin))
        if path.status != "no_path":
            return float(path.length)
        return float(np.hypot(goal[0] - pose[0], goal[1] - pose[1]))

    def _decode_action(self, action: np.ndarray) -> None:
        self._pending = command_from_action(action.tolist(), self._u_min_list, self._u_max_list)

    def _tick_command(self) -> np.ndarray:
        return self._pending

    def _reward(self, prev_pose: np.ndarray) -> tuple[float, dict[str, float]]:
        geodesic = None
        if self.reward_weights.geodesic_progress:
            before = (self._geodesic_prev if self._geodesic_prev is not None
                      else self._geodesic(prev_pose))
            self._geodesic_prev = self._geodesic(self._pose)
            geodesic = (before, self._geodesic_prev)
        return direct_nav_reward(
            self.reward_weights,
            self._acc,
            self._pose,
            prev_pose,
            self.scenario.goal,
            self._command,
            self._prev_command,
            self._success,
            self._fell,
            geodesic,
        )


DirectNavEnv.__doc__ = (DirectNavEnv.__doc__ or "").rstrip(" ") + COMMON_ARGUMENTS
