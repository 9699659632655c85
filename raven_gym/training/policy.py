"""Asymmetric actor-critic policy for SB3 PPO.

The actor reads only the deployable observation ``obs[policy_obs_key]`` (noisy, delayed); the
critic reads only ``obs[value_obs_key]`` (the privileged [noisy, clean] features). The two are
separate MLPs with no shared parameter, so the actor's action can never depend on the clean
state, and the policy-gradient loss never reaches the critic (nor the value loss the actor).

Built on SB3's documented extension points: :class:`ActorCriticPolicy` with a pass-through
features extractor and ``_build_mlp_extractor`` returning a module that exposes
``latent_dim_pi``, ``latent_dim_vf``, ``forward_actor`` and ``forward_critic``. Every custom
argument is returned by ``_get_constructor_parameters``, so ``PPO.load(path)`` rebuilds the policy
without ``custom_objects`` wherever :mod:`raven_gym` is importable.

Action distributions (``action_dist``):

* ``"squashed"``: a = tanh(u), u ~ N(mu, diag(sigma^2)). The log-density of a follows from the
  change of variables u = atanh(a):

      log p(a) = sum_i [ log N(u_i; mu_i, sigma_i) - log(1 - tanh(u_i)^2) ],
      log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u))   (stable for large |u|).

  The entropy has no closed form; :meth:`TanhGaussianDistribution.entropy` returns the
  single-sample, reparametrised estimate H[a] ~= H[u] + sum_i log(1 - tanh(u~_i)^2) with a fresh
  sample u~ per state (unbiased for the squashed entropy; its gradient reaches the mean, which
  keeps the mean away from the saturated tails).

  ``mean_bound`` B (optional, off by default) bounds the pre-squash mean smoothly,
  mu = B tanh(m / B) for the head's output m. Without it nothing stops mu from drifting past
  the saturation of float32 tanh (|u| > ~8.3 rounds a to exactly +/-1, clamped back to
  atanh(1 - 1e-6) = 7.25 for the log-density): there log p(a) is the far tail of the Gaussian
  and changes by (u - mu) / sigma^2 per unit of mu, so one PPO epoch can move a stored
  action's log-ratio by tens (approx_kl 30-80 measured) and the ratio overflows to inf, then
  NaN. With B = 4 and sigma <= 0.6 a sample passes 7.25 with probability < 1e-7, and the
  deterministic action reaches tanh(4) = 0.99933 of the bound.
* ``"clipped"``: SB3's diagonal Gaussian; actions are clipped to [-1, 1] by SB3/the env, the
  log-prob and entropy are the Gaussian's.
* ``"mixture"``: a mixture of ``mixture_components`` (M) diagonal Gaussians whose weights,
  means and standard deviations all depend on the state (a mixture density network head):

      p(a | o) = sum_k w_k(o) N(a; mu_k(o), diag(sigma_k(o)^2)),
      log sigma_k(o) = clamp(log_std + s_k(o), -6, 1)

  (``log_std`` a learned per-dimension offset starting at ``log_std_init``, s_k the head's
  output). The log-density is the exact log-sum-exp over the components; the entropy has no
  closed form and is left to PPO's estimate from the log-probabilities (SB3's
  ``entropy() is None`` path); the deterministic action (``mode``) is the mean of the
  heaviest component, so where the demonstrations at similar states split between two
  manoeuvres (passing an obstacle on the left or on the right) the policy commits to one
  instead of averaging them into a command between. Actions are clipped like ``"clipped"``.
"""

from __future__ import annotations

import math
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.distributions import DiagGaussianDistribution, sum_independent_dims
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

ACTION_DISTS = ("squashed", "clipped", "mixture")
ACTOR_ITEMS_MODES = ("equivariant", "invariant")
ACTIVATIONS: dict[str, type[nn.Module]] = {
    "silu": nn.SiLU,
    "tanh": nn.Tanh,
    "relu": nn.ReLU,
    "elu": nn.ELU,
}
DEFAULT_ARCH = (512, 256, 128)

# Actions are clamped to +/- (1 - _EPS) before atanh; float32 resolves 1 - 1e-6.
_EPS = 1e-6
_LOG2 = math.log(2.0)


def log1m_tanh_sq(u: th.Tensor) -> th.Tensor:
    """log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)), finite for every finite u."""
    return 2.0 * (_LOG2 - u - nn.functional.softplus(-2.0 * u))


def bound_mean(m: th.Tensor, bound: float) -> th.Tensor:
    """B tanh(m / B): the identity near 0 (slope 1), never beyond B in magnitude."""
    return bound * th.tanh(m / bound)


def _mean_bound(value: Any, action_dist: str) -> float | None:
    if value is None:
        return None
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not math.isfinite(value) or value <= 0):
        raise ValueError(f"mean_bound must be a positive finite number or None, got {value!r}")
    if action_dist != "squashed":
        raise ValueError(f"mean_bound bounds the squashed Gaussian's mean: it needs "
                         f"action_dist 'squashed', got action_dist={action_dist!r}")
    return float(value)


class TanhGaussianDistribution(DiagGaussianDistribution):
    """Diagonal Gaussian squashed by tanh: actions in (-1, 1) (see the module docstring)."""

    def log_prob(self, actions: th.Tensor) -> th.Tensor:
        a = th.clamp(actions, -1.0 + _EPS, 1.0 - _EPS)
        u = th.atanh(a)
        return self._log_prob_u(u)

    def _log_prob_u(self, u: th.Tensor) -> th.Tensor:
        return sum_independent_dims(self.distribution.log_prob(u) - log1m_tanh_sq(u))

    def entropy(self) -> th.Tensor:
        u = self.distribution.rsample()
        return sum_independent_dims(self.distribution.entropy() + log1m_tanh_sq(u))

    def sample(self) -> th.Tensor:
        return th.tanh(self.distribution.rsample())

    def mode(self) -> th.Tensor:
        return th.tanh(self.distribution.mean)

    def log_prob_from_params(
        self, mean_actions: th.Tensor, log_std: th.Tensor
    ) -> tuple[th.Tensor, th.Tensor]:
        self.proba_distribution(mean_actions, log_std)
        u = self.distribution.rsample()
        return th.tanh(u), self._log_prob_u(u)


#: Bounds of a mixture component's log standard deviation (numerical safety of the NLL).
MIXTURE_LOG_STD_BOUNDS = (-6.0, 1.0)


class GaussianMixtureDistribution(DiagGaussianDistribution):
    """Mixture of M diagonal Gaussians over an m-dimensional action (the module docstring).

    The head's output per state is ``[logits (M), means (M*m), log-std offsets (M*m)]``; it
    goes through SB3's Gaussian code path (``action_net`` and ``log_std`` from
    :meth:`proba_distribution_net`), so PPO, ``predict`` and saving work unchanged.
    """

    def __init__(self, action_dim: int, components: int) -> None:
        super().__init__(action_dim)
        self.components = int(components)
        self.logits: th.Tensor | None = None
        self.means: th.Tensor | None = None
        self.stds: th.Tensor | None = None

    def proba_distribution_net(
        self, latent_dim: int, log_std_init: float = 0.0
    ) -> tuple[nn.Module, nn.Parameter]:
        m, k = self.action_dim, self.components
        head = nn.Linear(latent_dim, k * (1 + 2 * m))
        log_std = nn.Parameter(th.ones(m) * log_std_init, requires_grad=True)
        return head, log_std

    def proba_distribution(  # type: ignore[override]
        self, mean_actions: th.Tensor, log_std: th.Tensor
    ) -> GaussianMixtureDistribution:
        m, k = self.action_dim, self.components
        self.logits = mean_actions[..., :k]
        self.means = mean_actions[..., k : k + k * m].reshape(*mean_actions.shape[:-1], k, m)
        offsets = mean_actions[..., k + k * m :].reshape(*mean_actions.shape[:-1], k, m)
        lo, hi = MIXTURE_LOG_STD_BOUNDS
        self.stds = th.clamp(log_std + offsets, lo, hi).exp()
        self.distribution = None  # type: ignore[assignment]
        return self

    def _component_log_probs(self, actions: th.Tensor) -> th.Tensor:
        """log w_k + log N(a; mu_k, sigma_k), shape (..., M)."""
        assert self.means is not None and self.stds is not None and self.logits is not None
        z = (actions.unsqueeze(-2) - self.means) / self.stds
        log_n = (-0.5 * z**2 - th.log(self.stds) - 0.5 * math.log(2.0 * math.pi)).sum(-1)
        return th.log_softmax(self.logits, dim=-1) + log_n

    def log_prob(self, actions: th.Tensor) -> th.Tensor:
        return th.logsumexp(self._component_log_probs(actions), dim=-1)

    def entropy(self) -> th.Tensor | None:  # type: ignore[override]
        return None

    def _pick(self, index: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        assert self.means is not None and self.stds is not None
        idx = index[..., None, None].expand(*index.shape, 1, self.action_dim)
        return self.means.gather(-2, idx).squeeze(-2), self.stds.gather(-2, idx).squeeze(-2)

    def sample(self) -> th.Tensor:
        assert self.logits is not None
        k = th.distributions.Categorical(logits=self.logits).sample()
        mean, std = self._pick(k)
        return mean + std * th.randn_like(mean)

    def mode(self) -> th.Tensor:
        assert self.logits is not None
        return self._pick(self.logits.argmax(dim=-1))[0]

    def log_prob_from_params(
        self, mean_actions: th.Tensor, log_std: th.Tensor
    ) -> tuple[th.Tensor, th.Tensor]:
        actions = self.actions_from_params(mean_actions, log_std)
        return actions, self.log_prob(actions)


class DictPassthrough(BaseFeaturesExtractor):
    """Features extractor that hands the (preprocessed) Dict observation on unchanged; the
    key selection happens in :class:`AsymmetricMlpExtractor` so that each network provably
    reads only its own key. ``features_dim`` is the total flat size (informational)."""

    def __init__(self, observation_space: gym.spaces.Dict) -> None:
        if not isinstance(observation_space, gym.spaces.Dict):
            raise ValueError(
                "AsymmetricActorCriticPolicy needs a Dict observation space (the env's "
                f"privileged_obs=True), got {observation_space!r}"
            )
        total = sum(int(np.prod(s.shape)) for s in observation_space.spaces.values())
        super().__init__(observation_space, features_dim=total)

    def forward(self, observations: dict[str, th.Tensor]) -> dict[str, th.Tensor]:  # type: ignore[override]
        return observations


def mlp(in_dim: int, arch: tuple[int, ...], activation_fn: type[nn.Module]) -> nn.Sequential:
    """Linear -> activation for every width in ``arch`` (an empty arch is the identity)."""
    layers: list[nn.Module] = []
    for width in arch:
        layers += [nn.Linear(in_dim, width), activation_fn()]
        in_dim = width
    return nn.Sequential(*layers)


class ItemSetNet(nn.Module):
    """Permutation-equivariant actor trunk for per-item actions (RavenMeta's radii).

    x (B, d) is split into the global entries ``global_idx`` (G) and K item groups
    ``item_idx`` (K, F) (obstacle i: its world and body-frame centre and its previous meta
    action). Every item is encoded with the same MLP phi on [global, item_i]; the encodings'
    mean and max over the items tell every item about the others; the same MLP rho maps
    [e_i, mean_j e_j, max_j e_j] to item i's latent z_i:

        e_i = phi([g, x_i]),  z_i = rho([e_i, mean_j e_j, max_j e_j]),  out = [z_1 .. z_K]

    so permuting the items permutes the latents (and, with the shared :class:`PerItemHead`,
    the actions) the same way, and what the net learns about one obstacle slot holds for
    every slot. Output (B, K · rho_arch[-1]).

    With ``invariant`` (one action for the whole set, DirectNav's velocity command) rho maps
    [g, mean_j e_j, max_j e_j] to one latent (B, rho_arch[-1]) instead, which the listing
    order of the items cannot change.
    """

    def __init__(self, global_idx: list[int], item_idx: list[list[int]],
                 phi_arch: tuple[int, ...], rho_arch: tuple[int, ...],
                 activation_fn: type[nn.Module], invariant: bool = False) -> None:
        super().__init__()
        self.invariant = bool(invariant)
        self.items = len(item_idx)
        self.item_features = len(item_idx[0])
        self.register_buffer("global_idx", th.as_tensor(global_idx, dtype=th.long),
                             persistent=False)
        flat = [i for group in item_idx for i in group]
        self.register_buffer("item_idx", th.as_tensor(flat, dtype=th.long), persistent=False)
        self.phi = mlp(len(global_idx) + self.item_features, phi_arch, activation_fn)
        rho_in = len(global_idx) + 2 * phi_arch[-1] if self.invariant else 3 * phi_arch[-1]
        self.rho = mlp(rho_in, rho_arch, activation_fn)
        self.width = rho_arch[-1]

    def forward(self, x: th.Tensor) -> th.Tensor:
        b = x.shape[0]
        g = x.index_select(-1, self.global_idx).unsqueeze(1).expand(b, self.items, -1)
        xi = x.index_select(-1, self.item_idx).reshape(b, self.items, self.item_features)
        e = self.phi(th.cat([g, xi], dim=-1))
        pooled = th.cat([e.mean(dim=1), e.amax(dim=1)], dim=-1)
        if self.invariant:
            return self.rho(th.cat([g[:, 0], pooled], dim=-1))
        z = self.rho(th.cat([e, pooled.unsqueeze(1).expand(b, self.items, -1)], dim=-1))
        return z.reshape(b, self.items * self.width)


class PerItemHead(nn.Module):
    """The action head of :class:`ItemSetNet`: one linear map shared by the items,
    (B, K · w) -> (B, K)."""

    def __init__(self, width: int, items: int) -> None:
        super().__init__()
        self.width = int(width)
        self.items = int(items)
        self.linear = nn.Linear(self.width, 1)

    def forward(self, z: th.Tensor) -> th.Tensor:
        return self.linear(z.reshape(z.shape[0], self.items, self.width)).squeeze(-1)


class AsymmetricMlpExtractor(nn.Module):
    """Two separate MLPs: ``policy_net`` on ``features[policy_obs_key]`` (B, d_actor) without
    the entries ``actor_exclude`` and ``value_net`` on ``features[value_obs_key]`` (B,
    d_critic); latents (B, arch[-1])."""

    def __init__(
        self,
        actor_dim: int,
        critic_dim: int,
        actor_arch: tuple[int, ...],
        critic_arch: tuple[int, ...],
        activation_fn: type[nn.Module],
        policy_obs_key: str,
        value_obs_key: str,
        actor_exclude: tuple[int, ...] = (),
        actor_items: tuple[tuple[int, ...], ...] = (),
        actor_items_mode: str = "equivariant",
    ) -> None:
        super().__init__()
        self.policy_obs_key = policy_obs_key
        self.value_obs_key = value_obs_key
        keep = [i for i in range(actor_dim) if i not in set(actor_exclude)]
        # Not persistent: the index set is rebuilt from the constructor arguments on load.
        self.register_buffer("actor_keep", th.as_tensor(keep, dtype=th.long), persistent=False)
        self._select = len(keep) != actor_dim
        if actor_items:
            # positions in the kept vector; everything kept and in no item group is global
            pos = {i: n for n, i in enumerate(keep)}
            in_items = {i for group in actor_items for i in group}
            self.policy_net: nn.Module = ItemSetNet(
                [pos[i] for i in keep if i not in in_items],
                [[pos[i] for i in group] for group in actor_items],
                actor_arch[:-1], actor_arch[-1:], activation_fn,
                invariant=actor_items_mode == "invariant")
            self.latent_dim_pi = (actor_arch[-1] if actor_items_mode == "invariant"
                                  else len(actor_items) * actor_arch[-1])
        else:
            self.policy_net = mlp(len(keep), actor_arch, activation_fn)
            self.latent_dim_pi = actor_arch[-1] if actor_arch else len(keep)
        self.value_net = mlp(critic_dim, critic_arch, activation_fn)
        self.latent_dim_vf = critic_arch[-1] if critic_arch else critic_dim

    def forward(self, features: dict[str, th.Tensor]) -> tuple[th.Tensor, th.Tensor]:
        return self.forward_actor(features), self.forward_critic(features)

    def forward_actor(self, features: dict[str, th.Tensor]) -> th.Tensor:
        x = features[self.policy_obs_key]
        if self._select:
            x = x.index_select(-1, self.actor_keep)
        return self.policy_net(x)

    def forward_critic(self, features: dict[str, th.Tensor]) -> th.Tensor:
        return self.value_net(features[self.value_obs_key])


def _arch(name: str, value: Any) -> tuple[int, ...]:
    try:
        arch = tuple(int(w) for w in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of positive ints, got {value!r}") from None
    if any(w <= 0 for w in arch) or any(w != v for w, v in zip(arch, value)):
        raise ValueError(f"{name} must be a sequence of positive ints, got {value!r}")
    return arch


def _items(value: Any, dim: int, exclude: tuple[int, ...], arch: tuple[int, ...],
           action_dist: str, action_dim: int, mode: str) -> tuple[tuple[int, ...], ...]:
    """``actor_items`` validated (see :class:`AsymmetricActorCriticPolicy`)."""
    if value is None or (not isinstance(value, str) and len(value) == 0):
        return ()
    try:
        groups = tuple(tuple(int(i) for i in group) for group in value)
        ok = all(int(i) == i and not isinstance(i, bool) for g in value for i in g)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"actor_items must be a list of index lists, got {value!r}")
    if mode == "equivariant" and len(groups) != action_dim:
        raise ValueError(f"actor_items must have one group per action entry ({action_dim}), "
                         f"got {len(groups)}")
    if len({len(g) for g in groups}) != 1 or not groups[0]:
        raise ValueError(f"actor_items groups must be non-empty and of equal size, got "
                         f"sizes {[len(g) for g in groups]}")
    flat = [i for g in groups for i in g]
    if any(i < 0 or i >= dim for i in flat) or len(set(flat)) != len(flat):
        raise ValueError(f"actor_items must be distinct indices in [0, {dim}), got "
                         f"{[list(g) for g in groups]}")
    if set(flat) & set(exclude):
        raise ValueError(f"actor_items and actor_exclude share indices "
                         f"{sorted(set(flat) & set(exclude))}")
    if mode == "equivariant" and action_dist == "mixture":
        raise ValueError("actor_items_mode 'equivariant' needs action_dist 'squashed' or "
                         "'clipped', got 'mixture'")
    if len(arch) < 2:
        raise ValueError(f"actor_items needs at least two actor_arch widths (phi, rho), got "
                         f"{list(arch)}")
    return groups


def _check_spaces(observation_space: gym.spaces.Space, action_space: gym.spaces.Space,
                  activation: str, action_dist: str, policy_obs_key: str, value_obs_key: str,
                  mixture_components: Any) -> None:
    """The policy's arguments against the spaces; ``ValueError`` naming the argument."""
    if activation not in ACTIVATIONS:
        raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}, got {activation!r}")
    if action_dist not in ACTION_DISTS:
        raise ValueError(f"action_dist must be one of {ACTION_DISTS}, got {action_dist!r}")
    if not isinstance(observation_space, gym.spaces.Dict):
        raise ValueError(
            "AsymmetricActorCriticPolicy needs a Dict observation space (the env's "
            f"privileged_obs=True), got {observation_space!r}"
        )
    for name, key in (("policy_obs_key", policy_obs_key), ("value_obs_key", value_obs_key)):
        if key not in observation_space.spaces:
            raise ValueError(
                f"{name} {key!r} is not an observation key; keys: "
                f"{sorted(observation_space.spaces)}"
            )
        if len(observation_space[key].shape) != 1:
            raise ValueError(f"{name} {key!r} must be a flat Box, got {observation_space[key]}")
    if not isinstance(action_space, gym.spaces.Box):
        raise ValueError(f"action space must be a Box, got {action_space!r}")
    if action_dist == "squashed" and not (
        np.all(action_space.low == -1.0) and np.all(action_space.high == 1.0)
    ):
        raise ValueError(
            f"action_dist='squashed' needs the action space [-1, 1], got {action_space!r}"
        )
    if (isinstance(mixture_components, bool) or not isinstance(mixture_components, int)
            or mixture_components < 1):
        raise ValueError(
            f"mixture_components must be a positive int, got {mixture_components!r}")


def _actor_exclude(actor_exclude: Any, dim: int) -> tuple[int, ...]:
    """``actor_exclude`` as sorted unique indices into the actor vector, leaving one."""
    try:
        exclude = tuple(sorted({int(i) for i in actor_exclude}))
    except (TypeError, ValueError):
        raise ValueError(
            f"actor_exclude must be a list of indices, got {actor_exclude!r}") from None
    if any(i < 0 or i >= dim for i in exclude) or len(exclude) >= dim:
        raise ValueError(
            f"actor_exclude must be indices in [0, {dim}) leaving at least one, got "
            f"{list(actor_exclude)!r}")
    return exclude


class AsymmetricActorCriticPolicy(ActorCriticPolicy):
    """SB3 actor-critic whose actor sees only ``obs[policy_obs_key]`` and whose critic sees only
    ``obs[value_obs_key]``.

    Args (besides SB3's ``ActorCriticPolicy`` arguments; ``net_arch`` is not used):
        actor_arch: hidden widths of the actor MLP (default (512, 256, 128)).
        critic_arch: hidden widths of the critic MLP (default (512, 256, 128)).
        activation: ``"silu"`` (Swish, default), ``"tanh"``, ``"relu"`` or ``"elu"``.
        action_dist: ``"squashed"`` (tanh Gaussian, default) or ``"clipped"`` (SB3 Gaussian).
        policy_obs_key: observation key of the actor (default ``"actor"``).
        value_obs_key: observation key of the critic (default ``"critic"``).
        log_std_init: initial log standard deviation of the (pre-squash) Gaussian.
        mixture_components: number of Gaussians of ``action_dist="mixture"`` (default 4).
        actor_exclude: indices of the actor observation the actor network does not read
            (default none; ``train.py`` configs may name observation fields instead, see
            :func:`raven_gym.envs.observations.actor_fields`). The critic reads its key whole.
        actor_items: K groups of actor-observation indices, one per action entry (default
            none: the plain MLP actor). The actor is then the permutation-equivariant
            :class:`ItemSetNet` (phi = ``actor_arch[:-1]``, rho = ``actor_arch[-1]``) with the
            shared :class:`PerItemHead`: action i depends on group i, the other groups only
            through their pooled encodings, and the entries in no group are global. Needs a
            Gaussian ``action_dist``, K = the action size, at least two ``actor_arch`` widths,
            equal-sized disjoint groups outside ``actor_exclude``. ``train.py`` configs may say
            ``"obstacles"`` (RavenMeta: obstacle i's world and body-frame centre and previous
            meta action, :func:`raven_gym.envs.observations.obstacle_items`).
        mean_bound: B > 0 bounds the squashed Gaussian's pre-squash mean, mu = B tanh(m / B)
            (default None: unbounded, as every model trained before it; see the module
            docstring). Only with ``action_dist="squashed"``.
        actor_items_mode: ``"equivariant"`` (default: one action entry per group, as above)
            or ``"invariant"``: the groups' order does not matter and the action is the
            set's (DirectNav's velocity command): rho maps [global, mean, max] of the item
            encodings to one latent, read by SB3's usual head (any ``action_dist``, any K).
    """

    def __init__(
        self,
        observation_space: gym.spaces.Space,
        action_space: gym.spaces.Space,
        lr_schedule: Any,
        *,
        actor_arch: tuple[int, ...] | list[int] = DEFAULT_ARCH,
        critic_arch: tuple[int, ...] | list[int] = DEFAULT_ARCH,
        activation: str = "silu",
        action_dist: str = "squashed",
        policy_obs_key: str = "actor",
        value_obs_key: str = "critic",
        mixture_components: int = 4,
        actor_exclude: tuple[int, ...] | list[int] = (),
        actor_items: Any = (),
        actor_items_mode: str = "equivariant",
        mean_bound: float | None = None,
        **kwargs: Any,
    ) -> None:
        self.mean_bound = _mean_bound(mean_bound, action_dist)
        self.actor_arch = _arch("actor_arch", actor_arch)
        self.critic_arch = _arch("critic_arch", critic_arch)
        _check_spaces(observation_space, action_space, activation, action_dist,
                      policy_obs_key, value_obs_key, mixture_components)
        if kwargs.get("use_sde") and action_dist != "clipped":
            raise ValueError(f"use_sde (SB3's gSDE) needs action_dist 'clipped' (gSDE is its "
                             f"own Gaussian), got action_dist={action_dist!r}")
        dim = int(observation_space[policy_obs_key].shape[0])
        exclude = _actor_exclude(actor_exclude, dim)
        if actor_items_mode not in ACTOR_ITEMS_MODES:
            raise ValueError(f"actor_items_mode must be one of {ACTOR_ITEMS_MODES}, got "
                             f"{actor_items_mode!r}")
        self.actor_items_mode = actor_items_mode
        self.actor_items = _items(actor_items, dim, exclude, self.actor_arch, action_dist,
                                  int(np.prod(action_space.shape)), actor_items_mode)
        self.mixture_components = mixture_components
        self.actor_exclude = exclude
        self.activation = activation
        self.action_dist_name = action_dist
        self.policy_obs_key = policy_obs_key
        self.value_obs_key = value_obs_key
        kwargs.setdefault("features_extractor_class", DictPassthrough)
        kwargs.pop("net_arch", None)
        kwargs.pop("activation_fn", None)
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            activation_fn=ACTIVATIONS[activation],
            **kwargs,
        )

    def _build_mlp_extractor(self) -> None:
        space = self.observation_space
        self.mlp_extractor = AsymmetricMlpExtractor(
            int(space[self.policy_obs_key].shape[0]),
            int(space[self.value_obs_key].shape[0]),
            self.actor_arch,
            self.critic_arch,
            self.activation_fn,
            self.policy_obs_key,
            self.value_obs_key,
            self.actor_exclude,
            self.actor_items,
            self.actor_items_mode,
        ).to(self.device)

    def _build(self, lr_schedule: Any) -> None:
        if self.action_dist_name == "squashed":
            self.action_dist = TanhGaussianDistribution(int(np.prod(self.action_space.shape)))
        elif self.action_dist_name == "mixture":
            self.action_dist = GaussianMixtureDistribution(
                int(np.prod(self.action_space.shape)), self.mixture_components)
        super()._build(lr_schedule)
        if self.actor_items and self.actor_items_mode == "equivariant":
            # the shared per-item head replaces SB3's Linear(K w, K), with SB3's output init
            self.action_net = PerItemHead(self.actor_arch[-1], len(self.actor_items)).to(
                self.device)
            if self.ortho_init:
                self.action_net.apply(partial(self.init_weights, gain=0.01))
            self.optimizer = self.optimizer_class(  # type: ignore[call-arg]
                self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)
        if self.action_dist_name == "mixture":
            # The orthogonal init's output gain 0.01 starts every component at the same mean,
            # and identical components receive identical gradients: start them apart (in
            # place, so the optimizer keeps its references).
            self.action_net.reset_parameters()

    def _get_action_dist_from_latent(self, latent_pi: th.Tensor) -> Any:
        if self.mean_bound is None:
            return super()._get_action_dist_from_latent(latent_pi)
        mean = bound_mean(self.action_net(latent_pi), self.mean_bound)
        return self.action_dist.proba_distribution(mean, self.log_std)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.pop("net_arch", None)
        data.pop("activation_fn", None)
        if self.mean_bound is not None:  # older models load without the key
            data["mean_bound"] = self.mean_bound
        data.update(
            actor_arch=self.actor_arch,
            critic_arch=self.critic_arch,
            activation=self.activation,
            action_dist=self.action_dist_name,
            policy_obs_key=self.policy_obs_key,
            value_obs_key=self.value_obs_key,
            mixture_components=self.mixture_components,
            actor_exclude=self.actor_exclude,
            actor_items=self.actor_items,
            actor_items_mode=self.actor_items_mode,
        )
        return data


__all__ = [
    "ACTION_DISTS",
    "ACTOR_ITEMS_MODES",
    "AsymmetricActorCriticPolicy",
    "AsymmetricMlpExtractor",
    "DictPassthrough",
    "GaussianMixtureDistribution",
    "ItemSetNet",
    "PerItemHead",
    "TanhGaussianDistribution",
    "bound_mean",
    "log1m_tanh_sq",
]
