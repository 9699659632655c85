"""``RavenMeta-v0``: the RAVEN meta-policy environment."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from raven_gym.config import (
    MpcConfig,
    PlannerConfig,
    RavenActionConfig,
    RavenRewardConfig,
    ReferenceConfig,
    resolve_config,
)
from raven_gym.envs.arguments import COMMON_ARGUMENTS
from raven_gym.envs.core import NavigationEnv
from raven_gym.envs.rewards import raven_reward
from raven_gym.planning.cfmpc import CfMpc
from raven_gym.planning.controller import DavgCfMpcController
from raven_gym.planning.davg import VisibilityGraphPlanner
from raven_gym.planning.gaps import keep_gap_topology, open_pairs, pair_distances


def radii_from_action(action: np.ndarray, r_min: float, r_max: float) -> np.ndarray:
    """r_i = 1/2 (a_i + 1)(r_max - r_min) + r_min (the paper's meta-policy action space)."""
    return 0.5 * (np.asarray(action, dtype=np.float64) + 1.0) * (r_max - r_min) + r_min


def action_from_radius(radius: float, r_min: float, r_max: float) -> float:
    """Inverse of :func:`radii_from_action` for one radius (r_min < r_max)."""
    return 2.0 * (radius - r_min) / (r_max - r_min) - 1.0


class RavenMetaEnv(NavigationEnv):
    """RAVEN: a meta-policy reshapes the visibility graph; DAVG + cf-MPC drive the T1.

    Each step the action sets one planning radius per obstacle; the DAVG planner computes the
    shortest path (length + turning cost) around the obstacles inflated to those radii, the
    cf-MPC tracks it with linearised collision constraints at the same radii, and its body-
    velocity command goes through the command delay to the T1's locomotion layer in MuJoCo.

    ## Action Space
    ``Box(-1, 1, (K,), float32)``; ``a_i`` maps to ``r_i = (a_i + 1)(r_max - r_min)/2 + r_min``
    [m] (defaults 0.8–1.5 m). Values outside [-1, 1] are clipped; a wrong shape or a non-finite
    value raises ``ValueError``. A constant action giving 1.0 m everywhere is the paper's MPC
    baseline. With ``keep_gaps`` = r_0 the radii are then projected so that the gaps between
    obstacles keep the topology of radius r_0 (:class:`~raven_gym.config.RavenActionConfig`);
    ``info["radii"]`` holds the radii used.

    ## Observation Space
    ``Dict(actor=Box(15 + 5K), critic=Box(2(15 + 5K)))`` float32 (30 / 60 at K = 3); layout in
    :mod:`raven_gym.envs.observations`: robot pose W, goal pose W, goal pose B, obstacles W,
    obstacles B, previous MPC command, previous meta action. ``actor`` is computed from the
    noisy/delayed estimate; ``critic`` is ``[actor, clean]``. ``privileged_obs=False`` returns the
    actor Box alone.

    ## Rewards (paper Table "raven_reward"; weights in :class:`RavenRewardConfig`)
    time −5 · 1, path −20 · ||p_t − p_{t−1}||, collision −8 · #(inside r_pen), penetration
    −80 · Σ max(0, r_pen − d_i), action rate −0.5 · Σ (r_t − r_{t−1})², success +5000, fall
    −50000. Each weighted term is in ``info["reward_<name>"]``; they sum to the reward.

    ## Starting State / Episode End
    Random scenario (``ScenarioConfig``) or a named one (``scenario="paper"``, or
    ``reset(options={"scenario": "paper"})``, or explicit ``start``/``goal``/``obstacles``).
    Terminates on success (||p − g|| < 0.2 m and |ψ − ψ_g| < 0.2 rad) or fall (robot–obstacle
    contact); truncates after ``max_episode_seconds`` (20 s = 1000 steps). The env owns the
    horizon (registered without a ``TimeLimit``), so the last step always carries
    ``info["episode_metrics"]``. ``info["physics_warnings"]`` lists MuJoCo instability warnings
    (empty normally).

    Copying or pickling the env raises ``TypeError`` (MuJoCo buffers, compiled QP solver); make
    a new one with ``gymnasium.make(env.spec.id, **env.spec.kwargs)`` and the same seed.

    ## Version History
    v0: initial release (``base`` locomotion backend); later within v0, without changing any
    existing episode: ``legged`` backend, ``pose_history``, ``command_history``, ``profile``.

    ## Arguments
    Keyword arguments of ``gymnasium.make("RavenMeta-v0", ...)``:

    =========================  ==========================================================
    argument (default)         meaning
    =========================  ==========================================================
    ``r_min`` (0.8)            radius at a_i = -1 [m]; ``action_config.r_min``.
    ``r_max`` (1.5)            radius at a_i = +1 [m], >= r_min; ``action_config.r_max``.
    ``keep_gaps`` (None)       r_0 [m] of the gap-keeping projection (off by default);
                               ``action_config.keep_gaps`` (and ``gap_margin``).
    ``planner_shape``          ``"circle"`` (exact tangent graph) or ``"polygon"``;
    ("circle")                 ``planner_config.shape``.
    ``planner_sides`` (6)      polygon sides, 3..32; ``planner_config.sides``.
    ``turn_weight`` (0.3)      w_turn [m/rad] of the path cost; ``planner_config``.
    ``prune`` (False)          DAVG active-obstacle pruning; ``planner_config.prune``.
    ``mpc_solver``             ``"daqp-native"`` (default, condensed QP), ``"osqp"`` or a
    ("daqp-native")            qpsolvers name; ``mpc_config.solver``.
    ``action_config``          :class:`~raven_gym.config.RavenActionConfig` or dict.
    ``planner_config``         :class:`~raven_gym.config.PlannerConfig` or dict.
    ``mpc_config``             :class:`~raven_gym.config.MpcConfig` or dict (horizon, dt,
                               bounds, weights, solver, tolerances).
    ``reference_config``       :class:`~raven_gym.config.ReferenceConfig` or dict.
    ``reward_weights``         :class:`~raven_gym.config.RavenRewardConfig` or dict.
    =========================  ==========================================================

    Shared with ``DirectNav-v0``:

    """

    _meta_obs = True

    def __init__(
        self,
        *,
        r_min: float | None = None,
        r_max: float | None = None,
        keep_gaps: float | None = None,
        planner_shape: str | None = None,
        planner_sides: int | None = None,
        turn_weight: float | None = None,
        prune: bool | None = None,
        mpc_solver: str | None = None,
        action_config: RavenActionConfig | dict | None = None,
        planner_config: PlannerConfig | dict | None = None,
        mpc_config: MpcConfig | dict | None = None,
        reference_config: ReferenceConfig | dict | None = None,
        reward_weights: RavenRewardConfig | dict | None = None,
        **kwargs: Any,
    ) -> None:
        # Own configs first: they are cheap to check, the scene is not.
        self.action_config = resolve_config(
            RavenActionConfig,
            action_config,
            "action_config",
            {"r_min": ("r_min", r_min), "r_max": ("r_max", r_max),
             "keep_gaps": ("keep_gaps", keep_gaps)},
        )
        self.planner_config = resolve_config(
            PlannerConfig,
            planner_config,
            "planner_config",
            {
                "shape": ("planner_shape", planner_shape),
                "sides": ("planner_sides", planner_sides),
                "turn_weight": ("turn_weight", turn_weight),
                "prune": ("prune", prune),
            },
        )
        self.mpc_config = resolve_config(
            MpcConfig, mpc_config, "mpc_config", {"solver": ("mpc_solver", mpc_solver)}
        )
        self.reference_config = resolve_config(
            ReferenceConfig, reference_config, "reference_config"
        )
        self.reward_weights = resolve_config(RavenRewardConfig, reward_weights, "reward_weights")
        super().__init__(**kwargs)
        self.r_min = self.action_config.r_min
        self.r_max = self.action_config.r_max
        self.keep_gaps = self.action_config.keep_gaps
        k = self.num_obstacles
        try:
            mpc = CfMpc(self.mpc_config, num_obstacles=k, ctrl_dt=self.ctrl_dt)
        except ValueError as exc:
            name = "mpc_solver" if mpc_solver is not None or mpc_config is None else (
                "mpc_config.solver"
            )
            msg = str(exc)
            internal = "config.solver (MpcConfig.solver)"
            if msg.startswith(internal):
                raise ValueError(name + msg[len(internal) :]) from None
            raise ValueError(f"mpc_config: {msg}") from None
        self.controller = DavgCfMpcController(
            planner=VisibilityGraphPlanner.from_config(self.planner_config),
            mpc=mpc,
            reference=self.reference_config,
            num_obstacles=k,
            ctrl_dt=self.ctrl_dt,
        )
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(k,), dtype=np.float32)
        self.last_control: dict[str, Any] = {}
        self._reset_method()

    # The previous meta action (and its radii) at reset is a = 0, the middle of the range.
    def _reset_method(self) -> None:
        k = self.num_obstacles
        self.controller.reset()
        self._action = np.zeros(k)
        self._radii = radii_from_action(self._action, self.r_min, self.r_max)
        self._prev_radii = self._radii.copy()
        self._plan_status = "none"
        self._mpc_status = "none"
        self._slack = np.zeros(k)
        self._gap_open: np.ndarray | None = None  # latched at the episode's first action
        self.last_control = {}
        self._max_penetration = self._tracker.max_penetration  # P so far, for its reward term

    def _decode_action(self, action: np.ndarray) -> None:
        self._prev_radii = self._radii
        self._action = action
        # radii_from_action on Python floats (the same operations in the same order; K is
        # small, numpy's per-call overhead would dominate).
        lo, span = self.r_min, self.r_max - self.r_min
        self._radii = np.array([0.5 * (a + 1.0) * span + lo for a in action.tolist()])
        if self.keep_gaps is not None:
            # The centres the observation that produced this action showed.
            dist = pair_distances(self._estimate_centers)
            if self._gap_open is None:
                self._gap_open = open_pairs(dist, self.keep_gaps)
            self._radii = keep_gap_topology(self._radii, dist, self._gap_open,
                                            self.action_config.gap_margin, lo, self.r_max)

    def _tick_command(self) -> np.ndarray:
        # The env builds and checks these arrays itself (float64, finite, radii >= r_min > 0).
        velocities = None
        if self._motion is not None and self.mpc_config.predict_obstacles:
            velocities = np.array(self._estimate_velocities, dtype=np.float64)
        command, info = self.controller.command_checked(
            self._estimate_pose, self.scenario.goal, self._estimate_centers, self._radii,
            velocities,
        )
        self._plan_status = info["plan_status"]
        self._mpc_status = info["mpc_status"]
        self._slack = info["mpc"].slack
        self.last_control = info
        return command  # fresh from the controller: the delay FIFO may hold it

    def _prev_action(self) -> np.ndarray:
        # Observation "previous meta action": the action that produced the current state.
        return self._action

    def _reward(self, prev_pose: np.ndarray) -> tuple[float, dict[str, float]]:
        gain = 0.0
        if self.reward_weights.max_penetration:  # the growth of P over this step
            p = self._tracker.max_penetration
            gain, self._max_penetration = p - self._max_penetration, p
        return raven_reward(
            self.reward_weights,
            self._acc,
            self._radii,
            self._prev_radii,
            self._success,
            self._fell,
            gain,
        )

    def _method_info(self) -> dict[str, Any]:
        return {
            "radii": self._radii.copy(),
            "plan_status": self._plan_status,
            "mpc_status": self._mpc_status,
            "mpc_slack": np.array(self._slack, dtype=np.float64),
        }


RavenMetaEnv.__doc__ = (RavenMetaEnv.__doc__ or "").rstrip(" ") + COMMON_ARGUMENTS
