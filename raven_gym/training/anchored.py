"""PPO that stays near a reference policy: the clipped surrogate plus a KL penalty.

Fine-tuning an imitation warm start with plain PPO tends to undo the imitation before the
reward's gradient can improve on it (measured for both ``RavenMeta-v0`` and ``DirectNav-v0``,
README "Trained models"). :class:`AnchoredPPO` (``--algo ppo_kl``) adds to PPO's minibatch loss

    L = L_clip + c_ent · L_ent + c_vf · L_vf + anchor_coef · KL(π_ref(·|o) ‖ π_θ(·|o))

where π_ref is the policy as it was at the first update of the run (after the warm start or
``init_from``: the policy to improve on), frozen. The KL is taken in closed form per
observation of the minibatch (:func:`kl_divergence`: exact for the Gaussian heads, the
joint-over-components upper bound for the mixture), so the penalty adds no sampling noise: a
one-sample estimate ``log π_ref(a) − log π_θ(a)``, a ~ π_ref, is unbiased but its gradient,
zero in expectation at π_θ = π_ref, is noise that a large ``anchor_coef`` turns into a random
walk away from the anchor (measured). ``anchor_coef`` 0 is SB3's PPO exactly (tested against
``stable_baselines3.PPO`` bit for bit).

π_ref is saved with the model (``anchor_params``, the flattened parameters as a numpy array in
the zip's data, so that ``PPO.load`` still reads the model), and a resumed run keeps anchoring
to the original policy, not to its last checkpoint. Logged per update: ``train/anchor_kl``
(the minibatch mean) and ``train/anchor_loss`` (``anchor_coef`` times it).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.utils import explained_variance
from torch.nn import functional as F
from torch.nn.utils import parameters_to_vector, vector_to_parameters

from raven_gym.training.policy import GaussianMixtureDistribution


def kl_divergence(p: Any, q: Any) -> th.Tensor:
    """KL(p ‖ q) per state for two SB3 action distributions of the same head, in closed form.

    Diagonal Gaussians (``"clipped"``) and tanh-squashed ones (``"squashed"``: the KL of the
    Gaussians before the squash, which a bijection leaves unchanged): Σ_j log(σq/σp) +
    (σp² + (μp − μq)²) / (2σq²) − 1/2. Mixtures (``"mixture"``, the same M components in
    both): KL(w_p ‖ w_q) + Σ_k w_p,k KL(N_p,k ‖ N_q,k), the KL of the joint over (component,
    action), which bounds the mixtures' KL from above and is 0 exactly when every weight and
    component agree."""
    if isinstance(p, GaussianMixtureDistribution):
        log_wp = th.log_softmax(p.logits, dim=-1)
        log_wq = th.log_softmax(q.logits, dim=-1)
        comp = _gauss_kl(p.means, p.stds, q.means, q.stds).sum(-1)
        return (log_wp.exp() * (log_wp - log_wq + comp)).sum(-1)
    a, b = p.distribution, q.distribution
    return _gauss_kl(a.mean, a.stddev, b.mean, b.stddev).sum(-1)


def _gauss_kl(mp: th.Tensor, sp: th.Tensor, mq: th.Tensor, sq: th.Tensor) -> th.Tensor:
    return th.log(sq / sp) + (sp**2 + (mp - mq) ** 2) / (2 * sq**2) - 0.5


class AnchoredPPO(PPO):
    """SB3 PPO with a KL penalty towards the policy at the first update (module docstring).

    ``anchor_coef`` ≥ 0: the penalty's weight (0: plain PPO)."""

    def __init__(self, *args: Any, anchor_coef: float = 0.0, **kwargs: Any) -> None:
        coef = float(anchor_coef)
        if not np.isfinite(coef) or coef < 0:
            raise ValueError(f"anchor_coef must be a finite number >= 0, got {anchor_coef!r}")
        self.anchor_coef = coef
        super().__init__(*args, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        # ``load`` restores the saved vector before calling this: keep it
        self.anchor_params: np.ndarray | None = getattr(self, "anchor_params", None)
        self._anchor_policy: Any = None

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_anchor_policy"]

    def anchor_policy(self) -> Any:
        """The frozen reference policy π_ref (fixed at the first update; None before it)."""
        if self.anchor_params is None:
            return None
        if self._anchor_policy is None:
            ref = self.policy_class(self.observation_space, self.action_space,
                                    self.lr_schedule, **self.policy_kwargs).to(self.device)
            vector_to_parameters(th.as_tensor(self.anchor_params, device=self.device),
                                 ref.parameters())
            ref.set_training_mode(False)
            for p in ref.parameters():
                p.requires_grad_(False)
            self._anchor_policy = ref
        return self._anchor_policy

    def _anchor_kl(self, observations: Any) -> th.Tensor:
        """The minibatch mean of :func:`kl_divergence` (π_ref(·|o) ‖ π_θ(·|o))."""
        with th.no_grad():
            ref_dist = self.anchor_policy().get_distribution(observations)
        return kl_divergence(ref_dist, self.policy.get_distribution(observations)).mean()

    def train(self) -> None:
        """One PPO update over the rollout buffer (SB3's clipped surrogate, value loss, entropy
        term, gradient clipping and ``target_kl`` early stop, in the same order), plus
        ``anchor_coef`` · KL(π_ref ‖ π_θ) when ``anchor_coef`` > 0.

        Written out rather than calling ``PPO.train``: SB3 builds the minibatch loss inside
        that method and offers no hook for another term. Kept step for step equal to SB3 2.x
        by the bit-for-bit test with coefficient 0 (``tests/test_anchored.py``), which fails
        if an SB3 upgrade changes the update."""
        anchored = self.anchor_coef > 0
        if self.anchor_params is None:
            self.anchor_params = parameters_to_vector(
                self.policy.parameters()).detach().cpu().numpy().copy()
            self._anchor_policy = None
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        clip_range = self.clip_range(self._current_progress_remaining)
        clip_range_vf = (None if self.clip_range_vf is None
                         else self.clip_range_vf(self._current_progress_remaining))
        logs: dict[str, list[float]] = {k: [] for k in (
            "entropy_loss", "policy_gradient_loss", "value_loss", "clip_fraction",
            "anchor_kl")}
        approx_kl_divs: list[float] = []
        loss = th.zeros(())
        stop = False
        for _ in range(self.n_epochs):
            approx_kl_divs = []
            for batch in self.rollout_buffer.get(self.batch_size):
                loss, log_prob = self._minibatch_loss(batch, clip_range, clip_range_vf, logs,
                                                      anchored)
                with th.no_grad():
                    log_ratio = log_prob - batch.old_log_prob
                    approx_kl = th.mean((th.exp(log_ratio) - 1) - log_ratio).cpu().numpy()
                    approx_kl_divs.append(approx_kl)
                if self.target_kl is not None and approx_kl > 1.5 * self.target_kl:
                    stop = True
                    break
                self.policy.optimizer.zero_grad()
                loss.backward()
                th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()
            self._n_updates += 1
            if stop:
                break

        self._record(logs, approx_kl_divs, loss, clip_range, clip_range_vf, anchored)

    def _minibatch_loss(self, batch: Any, clip_range: float, clip_range_vf: float | None,
                        logs: dict[str, list[float]], anchored: bool
                        ) -> tuple[th.Tensor, th.Tensor]:
        """SB3's PPO loss of one minibatch (plus the anchor term), its parts logged; returns
        the loss and the new log-probabilities."""
        actions = batch.actions
        if isinstance(self.action_space, spaces.Discrete):
            actions = actions.long().flatten()
        values, log_prob, entropy = self.policy.evaluate_actions(batch.observations, actions)
        values = values.flatten()
        adv = batch.advantages
        if self.normalize_advantage and len(adv) > 1:
            adv = (adv - adv.mean()) / (adv.std() + 1e-8)
        ratio = th.exp(log_prob - batch.old_log_prob)
        policy_loss = -th.min(adv * ratio,
                              adv * th.clamp(ratio, 1 - clip_range, 1 + clip_range)).mean()
        logs["policy_gradient_loss"].append(policy_loss.item())
        logs["clip_fraction"].append(th.mean((th.abs(ratio - 1) > clip_range).float()).item())
        if clip_range_vf is None:
            values_pred = values
        else:
            values_pred = batch.old_values + th.clamp(values - batch.old_values,
                                                      -clip_range_vf, clip_range_vf)
        value_loss = F.mse_loss(batch.returns, values_pred)
        logs["value_loss"].append(value_loss.item())
        entropy_loss = -th.mean(-log_prob) if entropy is None else -th.mean(entropy)
        logs["entropy_loss"].append(entropy_loss.item())
        loss = policy_loss + self.ent_coef * entropy_loss + self.vf_coef * value_loss
        if anchored:
            kl = self._anchor_kl(batch.observations)
            logs["anchor_kl"].append(kl.item())
            loss = loss + self.anchor_coef * kl
        return loss, log_prob

    def _record(self, logs: dict[str, list[float]], approx_kl_divs: list[float],
                loss: th.Tensor, clip_range: float, clip_range_vf: float | None,
                anchored: bool) -> None:
        """The update's statistics, under SB3's names."""
        rb = self.rollout_buffer
        for name in ("entropy_loss", "policy_gradient_loss", "value_loss", "clip_fraction"):
            self.logger.record(f"train/{name}", np.mean(logs[name]))
        self.logger.record("train/approx_kl", np.mean(approx_kl_divs))
        self.logger.record("train/loss", loss.item())
        self.logger.record("train/explained_variance",
                           explained_variance(rb.values.flatten(), rb.returns.flatten()))
        if anchored:
            self.logger.record("train/anchor_kl", np.mean(logs["anchor_kl"]))
            self.logger.record("train/anchor_loss", self.anchor_coef * np.mean(logs["anchor_kl"]))
        if hasattr(self.policy, "log_std"):
            self.logger.record("train/std", th.exp(self.policy.log_std).mean().item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/clip_range", clip_range)
        if clip_range_vf is not None:
            self.logger.record("train/clip_range_vf", clip_range_vf)


__all__ = ["AnchoredPPO", "kl_divergence"]
