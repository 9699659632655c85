"""Training: the asymmetric actor-critic policy, PPO configs, vectorised envs, curves and
checkpoints, and the deployable actor (extra ``train``: torch, stable-baselines3).

    from raven_gym.training import TrainConfig, default_config, train, load_policy
    model = train(default_config("DirectNav-v0").replace(total_timesteps=100_000), "runs/dn")
    policy = load_policy("runs/dn")            # actor only, normaliser included
    action = policy.predict(obs["actor"])      # (d,) or (B, d) -> actions in [-1, 1]
"""

from raven_gym.training.algos import ALGOS, get_algo, register_algo
from raven_gym.training.config import (
    ENV_IDS,
    TrainConfig,
    default_config,
    load_config,
    merge,
    shipped_config,
    shipped_configs,
)
from raven_gym.training.deploy import ActorModule, ActorPolicy, export_actor, load_policy
from raven_gym.training.policy import AsymmetricActorCriticPolicy, TanhGaussianDistribution
from raven_gym.training.runner import train

__all__ = [
    "ALGOS",
    "ENV_IDS",
    "ActorModule",
    "ActorPolicy",
    "AsymmetricActorCriticPolicy",
    "TanhGaussianDistribution",
    "TrainConfig",
    "default_config",
    "export_actor",
    "get_algo",
    "load_config",
    "load_policy",
    "merge",
    "register_algo",
    "shipped_config",
    "shipped_configs",
    "train",
]
