"""Registry of training algorithms: name -> SB3 on-policy algorithm class.

Another algorithm plugs in with :func:`register_algo` (it must accept
``AsymmetricActorCriticPolicy`` and the ``algo_kwargs`` of its config)."""

from __future__ import annotations

from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm

from raven_gym.training.anchored import AnchoredPPO

#: ``ppo``: SB3's PPO; ``ppo_kl``: PPO with a KL penalty towards the policy at the first update
#: (:class:`~raven_gym.training.anchored.AnchoredPPO`, ``algo_kwargs.anchor_coef``).
ALGOS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "ppo_kl": AnchoredPPO}


def register_algo(name: str, cls: type[BaseAlgorithm]) -> None:
    """Make ``cls`` available as ``train.py --algo name``."""
    ALGOS[name] = cls


def get_algo(name: str) -> type[BaseAlgorithm]:
    if name not in ALGOS:
        raise ValueError(f"algo must be one of {sorted(ALGOS)}, got {name!r}")
    return ALGOS[name]


__all__ = ["ALGOS", "get_algo", "register_algo"]
