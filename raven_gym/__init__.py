"""raven_gym: RAVEN humanoid navigation environments (Booster T1, MuJoCo, Gymnasium).

Importing the package registers two Gymnasium environments::

    import gymnasium as gym
    import raven_gym  # noqa: F401  (registers the ids)

    env = gym.make("RavenMeta-v0")            # action: per-obstacle planning radii
    env = gym.make("DirectNav-v0")            # action: body-velocity command
    env = gym.make("raven_gym:RavenMeta-v0")  # same, without the explicit import

The public classes are re-exported lazily (importing ``raven_gym`` stays cheap):
``RavenMetaEnv``, ``DirectNavEnv``, ``VisibilityGraphPlanner``, ``Path``, ``CfMpc``,
``MpcResult``, ``DavgCfMpcController``, ``EpisodeMetrics``, ``MetricsTracker`` and the config
dataclasses of :mod:`raven_gym.config`.
"""

from __future__ import annotations

import importlib
from typing import Any

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

#: 20 s at 50 Hz.
MAX_EPISODE_STEPS = 1000

for _env_id, _entry in (
    ("RavenMeta-v0", "raven_gym.envs.raven_meta:RavenMetaEnv"),
    ("DirectNav-v0", "raven_gym.envs.direct_nav:DirectNavEnv"),
):
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry, max_episode_steps=MAX_EPISODE_STEPS)

_LAZY = {
    "RavenMetaEnv": "raven_gym.envs.raven_meta",
    "DirectNavEnv": "raven_gym.envs.direct_nav",
    "NavigationEnv": "raven_gym.envs.core",
    "Scenario": "raven_gym.envs.scenarios",
    "VisibilityGraphPlanner": "raven_gym.planning.visibility_graph",
    "Path": "raven_gym.planning.visibility_graph",
    "CfMpc": "raven_gym.planning.cfmpc",
    "MpcResult": "raven_gym.planning.cfmpc",
    "DavgCfMpcController": "raven_gym.planning.controller",
    "EpisodeMetrics": "raven_gym.metrics",
    "MetricsTracker": "raven_gym.metrics",
    "PlannerConfig": "raven_gym.config",
    "ReferenceConfig": "raven_gym.config",
    "MpcConfig": "raven_gym.config",
    "LocomotionConfig": "raven_gym.config",
    "DelayNoiseConfig": "raven_gym.config",
    "TaskConfig": "raven_gym.config",
    "ScenarioConfig": "raven_gym.config",
    "RavenRewardConfig": "raven_gym.config",
    "DirectNavRewardConfig": "raven_gym.config",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'raven_gym' has no attribute {name!r}")


__all__ = ["MAX_EPISODE_STEPS", "__version__", *_LAZY]
