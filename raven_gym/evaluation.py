"""Evaluation loop shared by ``eval.py`` and the tests.

A *method* is a policy object with ``reset(env)`` and ``act(obs, env) -> action``; episodes are
seeded so that every method and delay sees the same scenarios and noise (``seed + i`` for
episode ``i``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

import raven_gym  # noqa: F401  (registers the environments)
from raven_gym.envs.raven_meta import action_from_radius
from raven_gym.metrics import EpisodeMetrics


class Method(Protocol):
    """What the evaluation loop needs from a method."""

    env_id: str
    name: str

    def reset(self, env: Any) -> None: ...

    def act(self, obs: Any, env: Any) -> np.ndarray: ...


@dataclass
class FixedRadiusMpc:
    """The paper's MPC baseline: RavenMeta's DAVG + cf-MPC inner loop with every planning
    radius fixed (default 1.0 m).

    The constant meta action is the inverse of the radius map for the env's [r_min, r_max];
    :meth:`env_kwargs` widens that range when ``radius`` lies outside the default one.
    """

    radius: float = 1.0
    env_id: str = "RavenMeta-v0"
    name: str = "MPC"

    def env_kwargs(self) -> dict[str, float]:
        r_min, r_max = min(0.8, self.radius), max(1.5, self.radius)
        return {"r_min": r_min, "r_max": r_max}

    def reset(self, env: Any) -> None:
        u = env.unwrapped
        self._action = np.full(
            u.num_obstacles, action_from_radius(self.radius, u.r_min, u.r_max), dtype=np.float32
        )

    def act(self, obs: Any, env: Any) -> np.ndarray:
        return self._action


def run_episodes(
    method: Method,
    episodes: int,
    seed: int,
    env_kwargs: dict[str, Any],
    on_reset: Callable[[Any, int], None] | None = None,
    on_step: Callable[[Any, dict[str, Any], int], None] | None = None,
    on_end: Callable[[Any, EpisodeMetrics, int], None] | None = None,
    progress: Any = None,
) -> list[EpisodeMetrics]:
    """Run ``episodes`` seeded episodes of ``method``; return their metrics.

    Episode ``i`` is reset with ``seed + i``. The callbacks receive the (wrapped) env, and the
    episode index (``on_step`` also the step's info).
    """
    env = gym.make(method.env_id, **env_kwargs)
    results: list[EpisodeMetrics] = []
    try:
        for i in range(episodes):
            obs, info = env.reset(seed=seed + i)
            method.reset(env)
            if on_reset is not None:
                on_reset(env, i)
            done = False
            while not done:
                obs, _, terminated, truncated, info = env.step(method.act(obs, env))
                if on_step is not None:
                    on_step(env, info, i)
                done = terminated or truncated
            metrics = info.get("episode_metrics")
            if metrics is None:  # truncated by gymnasium's TimeLimit before the env's own horizon
                metrics = env.unwrapped.current_metrics()
            results.append(metrics)
            if on_end is not None:
                on_end(env, metrics, i)
            if progress is not None:
                progress.update(1)
    finally:
        env.close()
    return results


def scenario_env_kwargs(
    scenario: str,
    delay: float,
    sigmas: Sequence[float] = (0.0, 0.0, 0.0),
) -> dict[str, Any]:
    """Environment kwargs of an evaluation setting: fixed delay, fixed noise levels."""
    return {
        "scenario": scenario,
        "delay": float(delay),
        "sigma_pos": float(sigmas[0]),
        "sigma_psi": float(sigmas[1]),
        "sigma_obs": float(sigmas[2]),
    }
