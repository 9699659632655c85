"""Deployment: the actor alone, with the saved observation normaliser.

:func:`load_policy` returns an :class:`ActorPolicy` whose ``predict`` takes only the actor
observation (what a robot has: no clean state), normalises it with the training run's running
statistics exactly as ``VecNormalize`` does, and returns the action in [-1, 1].
:func:`export_actor` writes the same computation as a TorchScript module for use outside SB3.
"""

from __future__ import annotations

import copy
import pickle
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import PPO
from torch import nn

from raven_gym.training.policy import MIXTURE_LOG_STD_BOUNDS, bound_mean

MODEL_FILE = "model.zip"
NORMALIZER_FILE = "vecnormalize.pkl"


class ActorModule(nn.Module):
    """x (B, d) raw actor observation -> deterministic action (B, A) in [-1, 1].

    x_n = clip((x - mean) / sqrt(var + eps), -clip, clip) (float64, then float32, as SB3's
    VecNormalize), a = tanh(W h(x_n)) for the squashed Gaussian (tanh(B tanh(W h(x_n) / B))
    with the policy's ``mean_bound`` B), clip(W h(x_n), -1, 1) for the
    clipped one; h is the actor MLP on the entries ``keep`` of x_n (the policy's
    ``actor_exclude`` removed). For the mixture (``components`` M > 0) W h(x_n) is the head's
    [logits, means, log-std offsets] and the action is the clipped mean of the heaviest
    component.
    """

    def __init__(
        self,
        policy_net: nn.Module,
        action_net: nn.Module,
        mean: np.ndarray,
        std: np.ndarray,
        clip: float,
        squash: bool,
        keep: np.ndarray | None = None,
        components: int = 0,
        mean_bound: float | None = None,
    ) -> None:
        super().__init__()
        self.policy_net = policy_net
        self.action_net = action_net
        self.register_buffer("mean", th.as_tensor(np.asarray(mean, dtype=np.float64)))
        self.register_buffer("std", th.as_tensor(np.asarray(std, dtype=np.float64)))
        keep = np.arange(len(mean)) if keep is None else np.asarray(keep)
        self.register_buffer("keep", th.as_tensor(keep, dtype=th.long))
        self.clip = float(clip)
        self.squash = bool(squash)
        self.components = int(components)
        self.mean_bound = None if mean_bound is None else float(mean_bound)

    def normalize(self, x: th.Tensor) -> th.Tensor:
        xn = (x.to(th.float64) - self.mean) / self.std
        return th.clamp(xn, -self.clip, self.clip).to(th.float32)

    def head(self, x: th.Tensor) -> th.Tensor:
        """The action head's output (B, ·) for raw actor observations x (B, d)."""
        return self.action_net(self.policy_net(self.normalize(x).index_select(-1, self.keep)))

    def mixture(self, x: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """Mixture head split: logits (B, M), means (B, M, A), log-std offsets (B, M, A)."""
        h = self.head(x)
        k = self.components
        a = (h.shape[-1] - k) // (2 * k)
        means = h[:, k : k + k * a].reshape(h.shape[0], k, a)
        offsets = h[:, k + k * a :].reshape(h.shape[0], k, a)
        return h[:, :k], means, offsets

    def mean_action(self, x: th.Tensor) -> th.Tensor:
        """Pre-squash Gaussian mean (B, A); for the mixture its heaviest component's mean."""
        if self.components > 0:
            logits, means, _ = self.mixture(x)
            idx = logits.argmax(dim=-1)
            return means[th.arange(means.shape[0]), idx]
        if self.mean_bound is not None:
            return bound_mean(self.head(x), self.mean_bound)
        return self.head(x)

    def forward(self, x: th.Tensor) -> th.Tensor:
        mu = self.mean_action(x)
        if self.squash:
            return th.tanh(mu)
        return th.clamp(mu, -1.0, 1.0)


def _actor_stats(normalizer: Any, key: str, dim: int) -> tuple[np.ndarray, np.ndarray, float]:
    """(mean, sqrt(var + eps), clip) of ``key`` from a VecNormalize (identity if disabled)."""
    if normalizer is None or not normalizer.norm_obs:
        return np.zeros(dim), np.ones(dim), float("inf")
    rms = normalizer.obs_rms[key] if isinstance(normalizer.obs_rms, dict) else normalizer.obs_rms
    if key not in (normalizer.norm_obs_keys or [key]):
        return np.zeros(dim), np.ones(dim), float("inf")
    return rms.mean.copy(), np.sqrt(rms.var + normalizer.epsilon), float(normalizer.clip_obs)


class ActorPolicy:
    """The deployable actor: ``predict(actor_obs, deterministic=True) -> action``.

    Attributes:
        module: :class:`ActorModule` (deterministic part).
        log_std: (A,) log standard deviation of the pre-squash Gaussian (stochastic actions).
        obs_dim: d, the actor observation size.
    """

    def __init__(self, module: ActorModule, log_std: th.Tensor, obs_dim: int) -> None:
        self.module = module.eval()
        self.log_std = log_std.detach().clone()
        self.obs_dim = int(obs_dim)

    @classmethod
    def from_model(cls, model: Any, normalizer: Any = None) -> ActorPolicy:
        """From an SB3 model with :class:`AsymmetricActorCriticPolicy` and its VecNormalize."""
        policy = model.policy
        key = policy.policy_obs_key
        dim = int(policy.observation_space[key].shape[0])
        mean, std, clip = _actor_stats(normalizer, key, dim)
        module = ActorModule(
            copy.deepcopy(policy.mlp_extractor.policy_net).cpu(),
            copy.deepcopy(policy.action_net).cpu(),
            mean,
            std,
            clip,
            squash=policy.action_dist_name == "squashed",
            keep=policy.mlp_extractor.actor_keep.cpu().numpy(),
            components=(policy.mixture_components if policy.action_dist_name == "mixture"
                        else 0),
            mean_bound=getattr(policy, "mean_bound", None),
        )
        return cls(module, policy.log_std.cpu(), dim)

    def predict(self, actor_obs: Any, deterministic: bool = True) -> np.ndarray:
        """Action(s) for actor observation(s) of shape (d,) or (B, d); float32, in [-1, 1]."""
        x = np.asarray(actor_obs, dtype=np.float32)
        single = x.ndim == 1
        if x.ndim not in (1, 2) or x.shape[-1] != self.obs_dim:
            raise ValueError(
                f"actor_obs must have shape ({self.obs_dim},) or (B, {self.obs_dim}), "
                f"got {x.shape}"
            )
        xt = th.as_tensor(x[None] if single else x)
        with th.no_grad():
            if deterministic:
                a = self.module(xt)
            elif self.module.components > 0:
                logits, means, offsets = self.module.mixture(xt)
                k = th.distributions.Categorical(logits=logits).sample()
                rows = th.arange(means.shape[0])
                lo, hi = MIXTURE_LOG_STD_BOUNDS
                std = th.clamp(self.log_std + offsets[rows, k], lo, hi).exp()
                a = th.clamp(means[rows, k] + std * th.randn_like(std), -1.0, 1.0)
            else:
                mu = self.module.mean_action(xt)
                u = mu + th.exp(self.log_std) * th.randn_like(mu)
                a = th.tanh(u) if self.module.squash else th.clamp(u, -1.0, 1.0)
        out = a.numpy().astype(np.float32)
        return out[0] if single else out


def _resolve(model_dir: str | Path) -> Path:
    p = Path(model_dir)
    if p.is_file():
        p = p.parent
    if not (p / MODEL_FILE).exists():
        raise ValueError(f"model_dir {str(model_dir)!r} holds no {MODEL_FILE}")
    return p


def load_normalizer(model_dir: str | Path) -> Any:
    """The saved VecNormalize (detached from any env), or None if the run had none."""
    path = Path(model_dir) / NORMALIZER_FILE
    if not path.exists():
        return None
    with path.open("rb") as f:
        return pickle.load(f)


def load_policy(model_dir: str | Path) -> ActorPolicy:
    """The deployable actor of a training output directory (``model.zip`` + normaliser)."""
    p = _resolve(model_dir)
    model = PPO.load(p / MODEL_FILE, device="cpu")
    return ActorPolicy.from_model(model, load_normalizer(p))


def export_actor(model_dir: str | Path, path: str | Path) -> Path:
    """Write the deterministic actor (normaliser included) as TorchScript to ``path``.

    Load with ``torch.jit.load(path)``; call it on a float32 tensor (B, d) of raw actor
    observations to get actions (B, A) in [-1, 1].
    """
    policy = load_policy(model_dir)
    with warnings.catch_warnings():
        # torch >= 2.10 marks TorchScript deprecated; it remains the format that C++ and
        # robot-side runtimes load without Python.
        warnings.simplefilter("ignore", DeprecationWarning)
        scripted = th.jit.script(policy.module)
    out = Path(path)
    scripted.save(str(out))
    return out


__all__ = [
    "MODEL_FILE",
    "NORMALIZER_FILE",
    "ActorModule",
    "ActorPolicy",
    "export_actor",
    "load_normalizer",
    "load_policy",
]
