"""AnchoredPPO (``--algo ppo_kl``): PPO plus a KL penalty towards the policy at the first update.

Oracles: SB3's own PPO (coefficient 0 must be it, bit for bit), Monte Carlo estimates of the
KL (the closed forms; the mixture's bound from above), and the policy before training (the
anchor, also across save/load and a resumed run)."""

from __future__ import annotations

import numpy as np
import pytest

th = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402
from torch.nn.utils import parameters_to_vector  # noqa: E402

from raven_gym.training import TrainConfig, load_policy, train  # noqa: E402
from raven_gym.training.anchored import AnchoredPPO  # noqa: E402
from raven_gym.training.runner import build_model, build_venv  # noqa: E402

ENV = {"max_episode_seconds": 2.0}


def _cfg(algo: str, anchor_coef: float | None = None, dist: str = "squashed",
         lr: float = 3e-4, **changes) -> TrainConfig:
    algo_kwargs = {"n_steps": 64, "batch_size": 64, "n_epochs": 2, "learning_rate": lr}
    if anchor_coef is not None:
        algo_kwargs["anchor_coef"] = anchor_coef
    return TrainConfig(env_id="DirectNav-v0", algo=algo, n_envs=2, vec_env="dummy",
                       n_workers=1, env_kwargs=ENV, eval_every=0, eval_episodes=1,
                       checkpoint_every=0, total_timesteps=256,
                       policy_kwargs={"actor_arch": [32], "critic_arch": [32],
                                      "action_dist": dist},
                       algo_kwargs=algo_kwargs, **changes)


def _learn(cfg: TrainConfig, steps: int = 256):
    venv = build_venv(cfg, seed=cfg.seed)
    model = build_model(cfg, venv)
    start = parameters_to_vector(model.policy.parameters()).detach().numpy().copy()
    model.learn(steps)
    return model, venv, start


def _vector(model) -> np.ndarray:
    return parameters_to_vector(model.policy.parameters()).detach().numpy()


@pytest.mark.parametrize("dist", ["squashed", "mixture"])
def test_coefficient_zero_is_sb3_ppo_bit_for_bit(dist):
    ref, ref_venv, _ = _learn(_cfg("ppo", dist=dist))
    mine, venv, _ = _learn(_cfg("ppo_kl", 0.0, dist=dist))
    try:
        assert type(ref) is PPO and type(mine) is AnchoredPPO
        np.testing.assert_array_equal(_vector(mine), _vector(ref))
        assert mine._n_updates == ref._n_updates == 4  # 2 rollouts of 2 x 64 steps, 2 epochs
    finally:
        ref_venv.close()
        venv.close()


def _moved(dist: str):
    """A model after one update (the anchor set), then π_θ moved off π_ref (mean and σ), and
    4000 observation rows from its rollouts."""
    model, venv, _ = _learn(_cfg("ppo_kl", 0.0, dist=dist), steps=64)
    venv.close()
    assert model.anchor_policy() is not None
    with th.no_grad():
        model.policy.log_std.add_(th.tensor([0.3, -0.2, 0.1]))
        model.policy.action_net.bias.add_(th.linspace(-0.5, 0.5, model.policy.action_net.bias
                                                      .numel()))
    obs = model.rollout_buffer.get(None).__next__().observations
    return model, {k: v.repeat(4000 // len(v) + 1, 1)[:4000] for k, v in obs.items()}


def _monte_carlo_kl(p, q, draws: int = 50) -> float:
    """Oracle: mean over rows and draws of log p(a) − log q(a), a ~ p, in action space (for
    the squashed head through its tanh Jacobian)."""
    th.manual_seed(0)
    vals = []
    for _ in range(draws):
        a = p.sample()
        vals.append((p.log_prob(a) - q.log_prob(a)).mean())
    return float(th.stack(vals).mean())


@pytest.mark.parametrize("dist", ["clipped", "squashed"])
def test_the_closed_form_kl_matches_monte_carlo_for_gaussian_heads(dist):
    from raven_gym.training.anchored import kl_divergence

    model, rows = _moved(dist)
    with th.no_grad():
        p = model.anchor_policy().get_distribution(rows)
        q = model.policy.get_distribution(rows)
        exact = float(kl_divergence(p, q).mean())
        mc = _monte_carlo_kl(p, q)
        assert float(kl_divergence(p, p).abs().max()) == 0.0
        assert abs(float(model._anchor_kl(rows)) - exact) < 1e-6
    assert exact > 0.1
    assert abs(mc - exact) < 0.03 * exact, (mc, exact)


def test_the_mixture_kl_bounds_monte_carlo_from_above_and_is_zero_at_the_anchor():
    from raven_gym.training.anchored import kl_divergence

    model, rows = _moved("mixture")
    with th.no_grad():
        p = model.anchor_policy().get_distribution(rows)
        q = model.policy.get_distribution(rows)
        bound = float(kl_divergence(p, q).mean())
        mc = _monte_carlo_kl(p, q)
        same = kl_divergence(p, model.anchor_policy().get_distribution(rows))
    assert mc > 0.1
    assert bound >= mc * 0.99, (bound, mc)
    assert float(same.abs().max()) < 1e-6


def test_the_penalty_keeps_the_policy_near_the_anchor():
    """The same run (learning rate 3e-3, 512 steps) without and with a strong penalty: the
    anchored policy ends much closer to where it started (KL to the anchor < 1/5)."""
    far, venv_a, start_a = _learn(_cfg("ppo_kl", 0.0, lr=3e-3), steps=512)
    near, venv_b, start_b = _learn(_cfg("ppo_kl", 20.0, lr=3e-3), steps=512)
    try:
        np.testing.assert_array_equal(start_a, start_b)
        obs = near.rollout_buffer.get(None).__next__().observations
        with th.no_grad():
            kl_far, kl_near = float(far._anchor_kl(obs)), float(near._anchor_kl(obs))
        assert kl_near < 0.2 * kl_far
    finally:
        venv_a.close()
        venv_b.close()


def test_the_anchor_survives_save_load_and_resume(tmp_path):
    """The anchor is the policy at the first update: after training, after AnchoredPPO.load,
    and after a resumed train.py segment; PPO.load and load_policy still read the model."""
    cfg = _cfg("ppo_kl", 1.0)
    out = tmp_path / "run"
    first = train(cfg.replace(total_timesteps=128), out, command="a", progress_bar=False)
    anchor = first.anchor_params.copy()
    assert not np.array_equal(anchor, _vector(first))  # it trained away from the anchor
    loaded = AnchoredPPO.load(out / "model.zip", device="cpu")
    np.testing.assert_array_equal(loaded.anchor_params, anchor)
    assert loaded.anchor_coef == 1.0
    resumed = train(cfg.replace(total_timesteps=256), out, resume=True, command="b",
                    progress_bar=False)
    assert resumed.num_timesteps == 256
    np.testing.assert_array_equal(resumed.anchor_params, anchor)
    PPO.load(out / "model.zip", device="cpu")
    policy = load_policy(out)
    obs = resumed.observation_space.sample()
    assert policy.predict(obs["actor"], deterministic=True).shape == (3,)


def test_a_bad_coefficient_is_named():
    cfg = _cfg("ppo_kl", -1.0)
    venv = build_venv(cfg, seed=0)
    try:
        with pytest.raises(ValueError, match="anchor_coef must be a finite number >= 0, got -1"):
            build_model(cfg, venv)
    finally:
        venv.close()
