"""AsymmetricActorCriticPolicy: observation separation, gradient separation, the squashed
Gaussian's density and entropy against numerical integration, TorchScript export."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

th = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from scipy.special import ndtr  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402

import raven_gym  # noqa: E402, F401
from raven_gym.training.deploy import ActorPolicy  # noqa: E402
from raven_gym.training.policy import (  # noqa: E402
    AsymmetricActorCriticPolicy,
    GaussianMixtureDistribution,
    TanhGaussianDistribution,
    bound_mean,
    log1m_tanh_sq,
)


def _model(action_dist: str = "squashed", env_id: str = "DirectNav-v0", **policy_kwargs):
    env = gym.make(env_id)
    th.manual_seed(0)
    return PPO(
        AsymmetricActorCriticPolicy,
        env,
        n_steps=64,
        batch_size=64,
        policy_kwargs={"action_dist": action_dist, **policy_kwargs},
        device="cpu",
        seed=0,
    ), env


def _obs_batch(env, n: int = 16, seed: int = 0) -> dict[str, np.ndarray]:
    obs, _ = env.reset(seed=seed)
    rows = [obs]
    rng = np.random.default_rng(seed)
    for _ in range(n - 1):
        obs, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        rows.append(obs)
    return {k: np.stack([r[k] for r in rows]) for k in rows[0]}


@pytest.mark.parametrize("action_dist", ["squashed", "clipped"])
def test_actor_ignores_critic_observation_and_critic_sees_it(action_dist):
    model, env = _model(action_dist)
    pol = model.policy
    obs = _obs_batch(env)
    d = obs["actor"].shape[1]
    perturbed = {k: v.copy() for k, v in obs.items()}
    rng = np.random.default_rng(1)
    perturbed["critic"][:, d:] += rng.normal(0, 3.0, perturbed["critic"][:, d:].shape)
    a0, _ = model.predict(obs, deterministic=True)
    a1, _ = model.predict(perturbed, deterministic=True)
    np.testing.assert_array_equal(a0, a1)
    o0, _ = pol.obs_to_tensor(obs)
    o1, _ = pol.obs_to_tensor(perturbed)
    with th.no_grad():
        acts = th.as_tensor(a0)
        lp0 = pol.get_distribution(o0).log_prob(acts)
        lp1 = pol.get_distribution(o1).log_prob(acts)
        v0, v1 = pol.predict_values(o0), pol.predict_values(o1)
    assert th.equal(lp0, lp1)
    assert th.all(v0 != v1), "the value must depend on the clean features"
    # The check can fail: changing the actor observation does change the action.
    moved = {k: v.copy() for k, v in obs.items()}
    moved["actor"] += 3.0
    a2, _ = model.predict(moved, deterministic=True)
    assert np.all(np.abs(a2 - a0).max(axis=1) > 0)


def test_gradients_do_not_cross_between_actor_and_critic():
    model, env = _model("squashed")
    pol = model.policy
    obs_t, _ = pol.obs_to_tensor(_obs_batch(env))
    actor_params = [
        *pol.mlp_extractor.policy_net.parameters(), *pol.action_net.parameters(), pol.log_std
    ]
    critic_params = [*pol.mlp_extractor.value_net.parameters(), *pol.value_net.parameters()]
    assert {id(p) for p in actor_params}.isdisjoint(id(p) for p in critic_params)
    assert len(actor_params) + len(critic_params) == len(list(pol.parameters()))

    actions = th.rand(obs_t["actor"].shape[0], 3) * 1.8 - 0.9
    # PPO's actor loss: ratio term and entropy bonus.
    values, log_prob, entropy = pol.evaluate_actions(obs_t, actions)
    pol.zero_grad(set_to_none=True)
    (-(log_prob.exp() * th.randn_like(log_prob)).mean() - 0.01 * entropy.mean()).backward()
    assert all(p.grad is None or not p.grad.any() for p in critic_params)
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in actor_params)

    values, log_prob, entropy = pol.evaluate_actions(obs_t, actions)
    pol.zero_grad(set_to_none=True)
    ((values.flatten() - 5.0) ** 2).mean().backward()
    assert all(p.grad is None or not p.grad.any() for p in actor_params)
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in critic_params)


def _squashed(mu, log_std):
    d = TanhGaussianDistribution(len(mu))
    return d.proba_distribution(
        th.tensor(mu, dtype=th.float64)[None], th.tensor(log_std, dtype=th.float64)
    )


def test_squashed_log_prob_matches_numerical_density():
    """p(a) from a central difference of the CDF F(a) = prod_i Phi((atanh(a_i) - mu_i)/s_i)."""
    rng = np.random.default_rng(0)
    h = 1e-6
    for _ in range(20):
        mu = rng.normal(0, 1.5, 3)
        log_std = rng.uniform(-1.5, 0.7, 3)
        s = np.exp(log_std)
        a = np.tanh(rng.normal(mu, s))
        a = np.clip(a, -0.999, 0.999)
        dens = (
            ndtr((np.arctanh(a + h) - mu) / s) - ndtr((np.arctanh(a - h) - mu) / s)
        ) / (2 * h)
        expected = np.sum(np.log(dens))
        got = _squashed(mu, log_std).log_prob(th.tensor(a)[None]).item()
        assert got == pytest.approx(expected, abs=1e-4)


def test_squashed_density_integrates_to_one_and_entropy_estimate_is_unbiased():
    mu, log_std = np.array([0.7]), np.array([0.3])
    a = np.linspace(-1 + 1e-9, 1 - 1e-9, 400_001)
    dist = _squashed(mu, log_std)
    logp = dist.log_prob(th.tensor(a)[:, None]).numpy()
    p = np.exp(logp)
    assert np.trapezoid(p, a) == pytest.approx(1.0, abs=1e-3)
    h_numeric = -np.trapezoid(np.where(p > 0, p * logp, 0.0), a)
    th.manual_seed(0)
    big = _squashed(np.repeat(mu, 1), log_std)
    big.proba_distribution(th.full((200_000, 1), mu[0], dtype=th.float64),
                           th.tensor(log_std, dtype=th.float64))
    h_est = big.entropy().mean().item()
    assert h_est == pytest.approx(h_numeric, abs=0.01)
    # The base Gaussian's entropy is clearly different: the estimate is not a relabelling.
    assert abs(0.5 * math.log(2 * math.pi * math.e) + log_std[0] - h_numeric) > 0.3


def test_log1m_tanh_sq_is_stable():
    u = th.tensor([0.0, 1.0, -3.0, 20.0, -50.0], dtype=th.float64)
    expected = np.log(1 - np.tanh(u.numpy()[:3]) ** 2)
    np.testing.assert_allclose(log1m_tanh_sq(u)[:3].numpy(), expected, rtol=1e-12)
    # For large |u|, log(1 - tanh^2) ~ log 4 - 2|u|.
    np.testing.assert_allclose(log1m_tanh_sq(u)[3:].numpy(), math.log(4) - 2 * np.abs([20, 50.0]))


def test_squashed_actions_in_bounds_and_log_prob_finite_at_saturation():
    model, env = _model("squashed")
    dist = model.policy.action_dist
    dist.proba_distribution(th.full((1000, 3), 8.0), th.zeros(3))
    a = dist.sample()
    assert a.abs().max() <= 1.0
    assert th.isfinite(dist.log_prob(a)).all()


def _log_ratio_error(mu_old: float, mu_new: float, n: int = 2000) -> float:
    """Largest |PPO log-ratio - exact log-ratio| over n float32 actions drawn at mu_old.

    The exact ratio is p_new(u) / p_old(u) of the pre-squash sample u itself (float64): the
    tanh Jacobian cancels, so it is log N(u; mu_new, s) - log N(u; mu_old, s). PPO only has
    the stored float32 action a = tanh(u) and evaluates both densities at atanh(a)."""
    rng = np.random.default_rng(0)
    s = 0.4
    u = rng.normal(mu_old, s, (n, 3))
    a = th.tensor(np.tanh(u), dtype=th.float32)
    exact = np.sum(((u - mu_old) ** 2 - (u - mu_new) ** 2) / (2 * s * s), axis=1)
    log_std = th.full((3,), math.log(s))
    old = TanhGaussianDistribution(3).proba_distribution(th.full((n, 3), mu_old), log_std)
    new = TanhGaussianDistribution(3).proba_distribution(th.full((n, 3), mu_new), log_std)
    got = (new.log_prob(a) - old.log_prob(a)).numpy()
    return float(np.max(np.abs(got - exact)))


def test_mean_bound_keeps_ppo_log_ratios_exact_where_an_unbounded_mean_breaks_them():
    # Unbounded, a head output of 9 puts most samples past float32 tanh's saturation: the
    # log-ratio of a small step of the mean (9 -> 9.3) is off by several nats (a ratio of
    # e^k instead of ~1), the mechanism of the approx_kl spikes and NaN of long runs.
    assert _log_ratio_error(9.0, 9.3) > 3.0
    # The same head outputs through the bound B = 4: means 4 tanh(9/4), 4 tanh(9.3/4).
    b = 4.0
    assert _log_ratio_error(b * math.tanh(9.0 / b), b * math.tanh(9.3 / b)) < 0.05
    # and the bound is the identity near 0 and never beyond B
    m = th.linspace(-50, 50, 1001)
    assert th.all(bound_mean(m, b).abs() <= b)
    np.testing.assert_allclose(bound_mean(th.tensor([1e-3]), b).numpy(), [1e-3], rtol=1e-6)


def test_mean_bound_policy_trains_saves_loads_and_deploys(tmp_path):
    model, env = _model("squashed", mean_bound=2.0, actor_arch=(32,), critic_arch=(32,))
    with th.no_grad():  # push the head's output far out: the bound must hold the mean
        model.policy.action_net.bias.fill_(30.0)
    obs = _obs_batch(env)
    ref, _ = model.predict(obs, deterministic=True)
    np.testing.assert_allclose(ref, np.full_like(ref, math.tanh(2.0 * math.tanh(15.0))),
                               rtol=1e-6)
    policy = ActorPolicy.from_model(model)
    np.testing.assert_array_equal(policy.predict(obs["actor"]), ref)
    model.learn(64)
    model.save(tmp_path / "m.zip")
    loaded = PPO.load(tmp_path / "m.zip", device="cpu")
    assert loaded.policy.mean_bound == 2.0
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0],
                                  model.predict(obs, deterministic=True)[0])
    # a model without the bound saves no key and loads as before (unbounded)
    plain, _ = _model("squashed", actor_arch=(32,), critic_arch=(32,))
    assert "mean_bound" not in plain.policy._get_constructor_parameters()
    assert plain.policy.mean_bound is None


def test_torchscript_actor_gives_the_same_actions(tmp_path):
    model, env = _model("squashed")
    obs = _obs_batch(env)
    policy = ActorPolicy.from_model(model)
    scripted = th.jit.script(policy.module)
    scripted.save(str(tmp_path / "actor.pt"))
    loaded = th.jit.load(str(tmp_path / "actor.pt"))
    with th.no_grad():
        got = loaded(th.as_tensor(obs["actor"])).numpy()
    ref, _ = model.predict(obs, deterministic=True)
    np.testing.assert_array_equal(got, ref)
    np.testing.assert_array_equal(policy.predict(obs["actor"]), ref)
    ref3, _ = model.predict({k: v[3] for k, v in obs.items()}, deterministic=True)
    np.testing.assert_array_equal(policy.predict(obs["actor"][3]), ref3)


def test_constructor_parameters_round_trip():
    model, _ = _model("clipped", actor_arch=(32, 16), critic_arch=(8,), activation="tanh")
    params = model.policy._get_constructor_parameters()
    assert params["actor_arch"] == (32, 16) and params["critic_arch"] == (8,)
    assert params["action_dist"] == "clipped" and params["activation"] == "tanh"
    assert params["policy_obs_key"] == "actor" and params["value_obs_key"] == "critic"
    net = model.policy.mlp_extractor
    assert [m.out_features for m in net.policy_net if isinstance(m, th.nn.Linear)] == [32, 16]
    assert [m.out_features for m in net.value_net if isinstance(m, th.nn.Linear)] == [8]
    assert isinstance(net.policy_net[1], th.nn.Tanh)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"actor_arch": (64, 0)}, "actor_arch"),
        ({"critic_arch": "big"}, "critic_arch"),
        ({"activation": "gelu"}, "activation"),
        ({"action_dist": "beta"}, "action_dist"),
        ({"policy_obs_key": "state"}, "policy_obs_key"),
        ({"value_obs_key": "privileged"}, "value_obs_key"),
        ({"action_dist": "mixture", "mixture_components": 0}, "mixture_components"),
        ({"actor_exclude": [27]}, "actor_exclude"),
        ({"actor_exclude": ["x"]}, "actor_exclude"),
        ({"actor_exclude": list(range(27))}, "actor_exclude"),
        ({"mean_bound": -1.0}, "mean_bound"),
        ({"mean_bound": float("inf")}, "mean_bound"),
        ({"mean_bound": True}, "mean_bound"),
        ({"action_dist": "clipped", "mean_bound": 4.0}, "mean_bound"),
    ],
)
def test_bad_policy_arguments_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        _model(**kwargs)


def test_plain_box_observation_raises():
    env = gym.make("DirectNav-v0", privileged_obs=False)
    with pytest.raises(ValueError, match="Dict observation"):
        PPO(AsymmetricActorCriticPolicy, env, device="cpu")


def _mixture(logits, means, log_offsets, log_std):
    """A GaussianMixtureDistribution with the given (M,), (M, A), (M, A) parameters, one state."""
    m, a = np.asarray(means).shape
    d = GaussianMixtureDistribution(a, m)
    head = np.concatenate([logits, np.ravel(means), np.ravel(log_offsets)])
    return d.proba_distribution(th.tensor(head, dtype=th.float64)[None],
                                th.tensor(log_std, dtype=th.float64))


def test_mixture_log_prob_matches_the_weighted_gaussian_densities():
    """Oracle: log sum_k softmax(l)_k prod_i N(a_i; mu_ki, s_ki), written out with numpy."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        logits = rng.normal(0, 1, 3)
        means = rng.normal(0, 0.7, (3, 2))
        offsets = rng.uniform(-1.0, 0.5, (3, 2))
        log_std = rng.uniform(-0.5, 0.3, 2)
        a = rng.uniform(-1, 1, 2)
        w = np.exp(logits) / np.exp(logits).sum()
        s = np.exp(log_std + offsets)
        dens = np.prod(np.exp(-0.5 * ((a - means) / s) ** 2) / (s * math.sqrt(2 * math.pi)),
                       axis=1)
        got = _mixture(logits, means, offsets, log_std).log_prob(th.tensor(a)[None]).item()
        assert got == pytest.approx(math.log(np.sum(w * dens)), rel=1e-9)


def test_mixture_density_integrates_to_one_and_mode_is_the_heaviest_mean():
    dist = _mixture(np.log([0.3, 0.7]), [[-0.6], [0.5]], [[-1.0], [-1.5]], [0.0])
    a = np.linspace(-4, 4, 200_001)
    p = np.exp(dist.log_prob(th.tensor(a)[:, None]).numpy())
    assert np.trapezoid(p, a) == pytest.approx(1.0, abs=1e-6)
    assert dist.mode().item() == pytest.approx(0.5)
    assert dist.entropy() is None  # PPO then estimates it from the log-probabilities


def test_mixture_samples_follow_the_weights_and_components():
    """200k samples: the share near each mean is its weight (components well apart), and the
    spread around each mean is its standard deviation."""
    th.manual_seed(0)
    n = 200_000
    d = GaussianMixtureDistribution(1, 2)
    head = th.tensor([math.log(0.25), math.log(0.75), -2.0, 2.0, math.log(0.1), math.log(0.3)],
                     dtype=th.float64)
    d.proba_distribution(head.repeat(n, 1), th.zeros(1, dtype=th.float64))
    x = d.sample().numpy().ravel()
    left = x < 0
    assert left.mean() == pytest.approx(0.25, abs=0.005)
    assert x[left].std() == pytest.approx(0.1, rel=0.02)
    assert x[~left].mean() == pytest.approx(2.0, abs=0.005)
    assert x[~left].std() == pytest.approx(0.3, rel=0.02)


def test_mixture_policy_trains_with_ppo_and_deploys_with_the_same_actions(tmp_path):
    model, env = _model("mixture", mixture_components=3, actor_arch=(32,), critic_arch=(32,))
    model.learn(64)  # PPO's update with the entropy estimated from log-probabilities
    obs = _obs_batch(env)
    ref, _ = model.predict(obs, deterministic=True)
    policy = ActorPolicy.from_model(model)
    np.testing.assert_array_equal(policy.predict(obs["actor"]), ref)
    scripted = th.jit.script(policy.module)
    scripted.save(str(tmp_path / "actor.pt"))
    with th.no_grad():
        got = th.jit.load(str(tmp_path / "actor.pt"))(th.as_tensor(obs["actor"])).numpy()
    np.testing.assert_array_equal(got, ref)
    stochastic = policy.predict(obs["actor"], deterministic=False)
    assert stochastic.shape == ref.shape and np.abs(stochastic).max() <= 1.0


def test_actor_exclude_hides_those_entries_from_the_actor_only():
    model, env = _model("clipped", actor_exclude=[24, 25, 26], actor_arch=(32,))
    obs = _obs_batch(env)
    ref, _ = model.predict(obs, deterministic=True)
    hidden = {k: v.copy() for k, v in obs.items()}
    hidden["actor"][:, 24:27] += 3.0
    got, _ = model.predict(hidden, deterministic=True)
    np.testing.assert_array_equal(got, ref)
    seen = {k: v.copy() for k, v in obs.items()}
    seen["actor"][:, 8:10] += 3.0
    got, _ = model.predict(seen, deterministic=True)
    assert np.abs(got - ref).max() > 1e-4
    policy = ActorPolicy.from_model(model)
    np.testing.assert_array_equal(policy.predict(hidden["actor"]), ref)
    assert model.policy._get_constructor_parameters()["actor_exclude"] == (24, 25, 26)


def _set_model(**policy_kwargs):
    from raven_gym.envs.observations import actor_fields, obstacle_items

    kwargs = {"actor_items": obstacle_items(actor_fields(3, meta=True)),
              "actor_arch": (32, 32, 16), **policy_kwargs}
    model, env = _model(policy_kwargs.pop("action_dist", "squashed"), env_id="RavenMeta-v0",
                        **{k: v for k, v in kwargs.items() if k != "action_dist"})
    with th.no_grad():  # SB3's 0.01 output gain makes every action ~0: spread them
        model.policy.action_net.linear.weight.normal_()
    return model, env


def test_obstacle_items_are_the_entries_that_move_with_an_obstacle():
    """Oracle: the observation builder on the same scene with the obstacles listed in another
    order (and their previous meta actions with them) equals the original vector with the item
    groups moved and nothing else changed."""
    from raven_gym.envs.observations import actor_fields, nav_features, obstacle_items

    rng = np.random.default_rng(3)
    pose, goal = rng.normal(size=3), rng.normal(size=3)
    centers, cmd, prev = rng.normal(size=(3, 2)), rng.normal(size=3), rng.normal(size=3)
    perm = [2, 0, 1]
    x = np.array(nav_features(pose, goal, centers, cmd, prev))
    xp = np.array(nav_features(pose, goal, centers[perm], cmd, prev[perm]))
    groups = obstacle_items(actor_fields(3, meta=True))
    moved = x.copy()
    for i, j in enumerate(perm):
        moved[groups[i]] = x[groups[j]]
    np.testing.assert_array_equal(xp, moved)
    flat = sorted(i for g in groups for i in g)
    assert len(flat) == 15 and flat == sorted(set(flat))
    # DirectNav has no previous meta action: 4 entries per obstacle
    assert [len(g) for g in obstacle_items(actor_fields(3, meta=False))] == [4, 4, 4]


@pytest.mark.parametrize("action_dist", ["squashed", "clipped"])
def test_item_set_actor_permutes_its_radii_with_the_obstacles(action_dist):
    """Invariant: listing the obstacles in another order permutes the deterministic radii the
    same way (the plain MLP actor, the control, does not have this property)."""
    from raven_gym.envs.observations import actor_fields, obstacle_items

    model, env = _set_model(action_dist=action_dist)
    obs = _obs_batch(env)
    groups = obstacle_items(actor_fields(3, meta=True))
    for perm in ([1, 0, 2], [2, 0, 1]):
        permuted = {k: v.copy() for k, v in obs.items()}
        for i, j in enumerate(perm):
            permuted["actor"][:, groups[i]] = obs["actor"][:, groups[j]]
        ref, _ = model.predict(obs, deterministic=True)
        got, _ = model.predict(permuted, deterministic=True)
        assert np.abs(ref).max() > 0.05  # not a constant policy
        np.testing.assert_allclose(got, ref[:, perm], atol=1e-6)
    plain, _ = _model(action_dist, env_id="RavenMeta-v0", actor_arch=(32, 32, 16))
    ref, _ = plain.predict(obs, deterministic=True)
    got, _ = plain.predict(permuted, deterministic=True)
    assert np.abs(got - ref[:, perm]).max() > 1e-4


def test_item_set_actor_trains_saves_loads_and_deploys(tmp_path):
    model, env = _set_model()
    before = [p.detach().clone() for p in model.policy.mlp_extractor.policy_net.parameters()]
    model.learn(64)
    after = list(model.policy.mlp_extractor.policy_net.parameters())
    assert all((a - b).abs().max() > 0 for a, b in zip(after, before))
    obs = _obs_batch(env)
    ref, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / "m.zip")
    loaded = PPO.load(tmp_path / "m.zip", device="cpu")
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], ref)
    assert loaded.policy.actor_items == model.policy.actor_items
    policy = ActorPolicy.from_model(loaded)
    scripted = th.jit.script(policy.module)
    with th.no_grad():
        np.testing.assert_array_equal(scripted(th.as_tensor(obs["actor"])).numpy(), ref)
    np.testing.assert_array_equal(policy.predict(obs["actor"]), ref)


def _pooled_model(action_dist: str = "mixture", **policy_kwargs):
    from raven_gym.envs.observations import actor_fields, obstacle_items

    kwargs = {"actor_items": obstacle_items(actor_fields(3, meta=False)),
              "actor_items_mode": "invariant", "actor_arch": (32, 32, 16),
              "actor_exclude": (24, 25, 26), **policy_kwargs}
    model, env = _model(action_dist, env_id="DirectNav-v0", **kwargs)
    with th.no_grad():  # spread the actions (SB3's 0.01 output gain makes them ~0)
        for p in model.policy.action_net.parameters():
            p.normal_(0.0, 0.2)
    return model, env


@pytest.mark.parametrize("action_dist", ["mixture", "squashed", "clipped"])
def test_invariant_set_actor_ignores_the_obstacle_order(action_dist):
    """Invariant: listing DirectNav's obstacles in another order (the builder's vector with the
    groups moved, test above) leaves the deterministic command unchanged, while moving one
    obstacle changes it; the plain MLP actor, the control, changes with the order."""
    from raven_gym.envs.observations import actor_fields, obstacle_items

    model, env = _pooled_model(action_dist)
    batches = [_obs_batch(env, n=4, seed=s) for s in range(4)]  # four scenes
    obs = {k: np.concatenate([b[k] for b in batches]) for k in batches[0]}
    groups = obstacle_items(actor_fields(3, meta=False))
    ref, _ = model.predict(obs, deterministic=True)
    assert np.abs(ref - ref[:1]).max() > 0.05  # not a constant policy
    for perm in ([1, 0, 2], [2, 0, 1]):
        permuted = {k: v.copy() for k, v in obs.items()}
        for i, j in enumerate(perm):
            permuted["actor"][:, groups[i]] = obs["actor"][:, groups[j]]
        got, _ = model.predict(permuted, deterministic=True)
        np.testing.assert_allclose(got, ref, atol=1e-5)
    moved = {k: v.copy() for k, v in obs.items()}
    moved["actor"][:, groups[2]] += 0.5
    got, _ = model.predict(moved, deterministic=True)
    assert np.abs(got - ref).max() > 1e-3
    plain, _ = _model(action_dist, env_id="DirectNav-v0", actor_arch=(32, 32, 16))
    with th.no_grad():
        for p in plain.policy.action_net.parameters():
            p.normal_(0.0, 0.2)
    ref, _ = plain.predict(obs, deterministic=True)
    got, _ = plain.predict(permuted, deterministic=True)
    assert np.abs(got - ref).max() > 1e-3


def test_invariant_set_actor_trains_saves_loads_and_deploys(tmp_path):
    """The pooled trunk with the mixture head (DirectNav's shipped head): a PPO update moves
    every trunk parameter; PPO.load, the deployable actor and its TorchScript give the same
    commands."""
    model, env = _pooled_model()
    net = model.policy.mlp_extractor.policy_net
    assert net.invariant and model.policy.mlp_extractor.latent_dim_pi == 16
    before = [p.detach().clone() for p in net.parameters()]
    model.learn(64)
    assert all((a - b).abs().max() > 0 for a, b in zip(net.parameters(), before))
    obs = _obs_batch(env)
    ref, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / "m.zip")
    loaded = PPO.load(tmp_path / "m.zip", device="cpu")
    assert loaded.policy.actor_items_mode == "invariant"
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], ref)
    policy = ActorPolicy.from_model(loaded)
    scripted = th.jit.script(policy.module)
    np.testing.assert_allclose(policy.predict(obs["actor"]), ref, atol=1e-6)
    with th.no_grad():
        np.testing.assert_allclose(scripted(th.as_tensor(obs["actor"])).numpy(), ref, atol=1e-6)


def test_invariant_set_actor_takes_any_number_of_groups():
    """Unlike the per-item actor, the pooled one needs no group per action entry."""
    model, _ = _pooled_model(actor_items=[[12, 13, 18, 19], [14, 15, 20, 21]])
    assert model.policy.actor_items == ((12, 13, 18, 19), (14, 15, 20, 21))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"actor_items": [[12, 13], [14, 15]]}, "one group per action entry"),
        ({"actor_items": [[12, 13], [14, 15], [16]]}, "equal size"),
        ({"actor_items": [[12, 13], [13, 15], [16, 17]]}, "distinct"),
        ({"actor_items": [[12, 13], [14, 15], [16, 30]]}, "distinct indices in"),
        ({"actor_items": [[12, 13], [14, 15], ["a", 17]]}, "list of index lists"),
        ({"actor_items": [[12, 13], [14, 15], [16, 17]], "actor_exclude": [13]}, "share"),
        ({"actor_items": [[12, 13], [14, 15], [16, 17]], "actor_arch": (32,)}, "two"),
        ({"actor_items": [[12, 13], [14, 15], [16, 17]], "action_dist": "mixture"}, "mixture"),
        ({"actor_items": [[12, 13], [14, 15], [16, 17]], "actor_items_mode": "pooled"},
         "actor_items_mode must be one of"),
    ],
)
def test_bad_actor_items_raise(kwargs, match):
    kwargs = dict(kwargs)
    with pytest.raises(ValueError, match=match):
        _model(kwargs.pop("action_dist", "squashed"), env_id="RavenMeta-v0", **kwargs)
