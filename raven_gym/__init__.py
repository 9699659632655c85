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

Horizon: the ids are registered without ``max_episode_steps``; each env truncates itself after
``max_episode_seconds`` (default 20 s = 1000 steps, ``env.unwrapped.max_episode_steps``), so
``gym.make(id, max_episode_seconds=40)`` runs 2000 steps and the last one always carries
``info["episode_metrics"]``.

Rendering: on Linux without a display (no ``DISPLAY`` / ``WAYLAND_DISPLAY``), importing this
package sets ``MUJOCO_GL=egl`` when it is unset and MuJoCo has not been imported yet, so
``render_mode="rgb_array"`` (and Gymnasium's ``check_env`` render check) work headless. Set
``MUJOCO_GL`` yourself (``osmesa`` for software rendering) to choose otherwise.
"""

from __future__ import annotations

import importlib
import os
import sys
from typing import Any


def _default_mujoco_gl() -> None:
    """``MUJOCO_GL=egl`` on a headless Linux machine, if unset and MuJoCo not yet imported."""
    if (
        sys.platform.startswith("linux")
        and "MUJOCO_GL" not in os.environ
        and not os.environ.get("DISPLAY")
        and not os.environ.get("WAYLAND_DISPLAY")
        and "mujoco" not in sys.modules
    ):
        os.environ["MUJOCO_GL"] = "egl"


_default_mujoco_gl()

from gymnasium.envs.registration import register, registry  # noqa: E402

from raven_gym._versions import __version__  # noqa: E402

for _env_id, _entry in (
    ("RavenMeta-v0", "raven_gym.envs.raven_meta:RavenMetaEnv"),
    ("DirectNav-v0", "raven_gym.envs.direct_nav:DirectNavEnv"),
):
    if _env_id not in registry:
        # No max_episode_steps: the env owns its horizon (max_episode_seconds).
        register(id=_env_id, entry_point=_entry)

_LAZY = {
    "RavenMetaEnv": "raven_gym.envs.raven_meta",
    "DirectNavEnv": "raven_gym.envs.direct_nav",
    "NavigationEnv": "raven_gym.envs.core",
    "Scenario": "raven_gym.envs.scenarios",
    "VisibilityGraphPlanner": "raven_gym.planning.davg",
    "Path": "raven_gym.planning.davg",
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
    "ObservationConfig": "raven_gym.config",
    "RavenActionConfig": "raven_gym.config",
    "DirectNavActionConfig": "raven_gym.config",
    "register_locomotion": "raven_gym.robot.locomotion",
    "registered_backends": "raven_gym.robot.locomotion",
    "RavenRewardConfig": "raven_gym.config",
    "DirectNavRewardConfig": "raven_gym.config",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'raven_gym' has no attribute {name!r}")


__all__ = ["__version__", *_LAZY]
