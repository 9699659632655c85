"""raven_gym: RAVEN humanoid navigation environments (Booster T1, MuJoCo, Gymnasium).

Importing the package registers two Gymnasium environments::

    import gymnasium as gym
    import raven_gym  # noqa: F401  (registers the ids)

    env = gym.make("RavenMeta-v0")          # action: per-obstacle planning radii
    env = gym.make("DirectNav-v0")          # action: body-velocity command
    env = gym.make("raven_gym:RavenMeta-v0")  # same, without the explicit import
"""

from __future__ import annotations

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

__all__ = ["MAX_EPISODE_STEPS", "__version__"]
