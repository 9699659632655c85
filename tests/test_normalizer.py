"""Slot-shared observation statistics (``TrainConfig.normalize_obs_slots``): the pooled mean and
variance against numpy over all slots' samples together, and the end-to-end property they are
for: a set actor deployed with its normaliser is invariant (DirectNav) or equivariant
(RavenMeta) under a permutation of the *raw* obstacle slots, where with SB3's per-entry
statistics it is not."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

th = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402

from raven_gym.envs.observations import actor_fields, obstacle_items  # noqa: E402
from raven_gym.training import TrainConfig, default_config  # noqa: E402
from raven_gym.training.deploy import ActorPolicy  # noqa: E402
from raven_gym.training.normalizer import (  # noqa: E402
    SlotSharedRunningMeanStd,
    check_slots,
    observation_slots,
)
from raven_gym.training.policy import AsymmetricActorCriticPolicy  # noqa: E402
from raven_gym.training.runner import build_venv, obstacle_slots  # noqa: E402

SLOTS = [[1, 2, 7], [3, 4, 8], [5, 6, 9]]  # K = 3 slots of F = 3 entries in a 11-vector


def _batches(rng: np.random.Generator) -> list[np.ndarray]:
    """Batches of different sizes whose slots have clearly different distributions."""
    out = []
    for n in (5, 40, 1, 300):
        x = rng.normal(size=(n, 11))
        for k, group in enumerate(SLOTS):
            x[:, group] = x[:, group] * (1.0 + 2.0 * k) + 3.0 * k - 1.0
        out.append(x)
    return out


def test_pooled_statistics_are_those_of_all_slots_samples_together():
    rng = np.random.default_rng(0)
    rms = SlotSharedRunningMeanStd((11,), SLOTS, epsilon=1e-12)
    batches = _batches(rng)
    for b in batches:
        rms.update(b)
    data = np.concatenate(batches)
    slots = np.asarray(SLOTS)
    for j in range(slots.shape[1]):
        pooled = data[:, slots[:, j]].ravel()  # every slot's sample of entry j
        for i in slots[:, j]:
            np.testing.assert_allclose(rms.mean[i], pooled.mean(), rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(rms.var[i], pooled.var(), rtol=1e-9)
    for i in (0, 10):  # outside the slots: the entry's own statistics
        np.testing.assert_allclose(rms.mean[i], data[:, i].mean(), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(rms.var[i], data[:, i].var(), rtol=1e-9)
    # the control: per-entry statistics of the same data differ between the slots
    assert np.ptp(data[:, slots[:, 0]].mean(axis=0)) > 5.0
    # copy and pickle keep the sharing
    for other in (rms.copy(), pickle.loads(pickle.dumps(rms))):
        assert isinstance(other, SlotSharedRunningMeanStd)
        np.testing.assert_array_equal(other.slots, slots)
        np.testing.assert_array_equal(other.mean, rms.mean)
        other.update(batches[0])
        np.testing.assert_array_equal(other.mean[slots[0]], other.mean[slots[1]])


def test_slots_are_validated_and_the_critic_holds_noisy_then_clean_entries():
    with pytest.raises(ValueError, match="equal, non-zero length"):
        check_slots([[0, 1]], 4)
    with pytest.raises(ValueError, match=r"distinct indices in \[0, 4\)"):
        check_slots([[0, 1], [1, 2]], 4)
    with pytest.raises(ValueError, match=r"distinct indices in \[0, 4\)"):
        check_slots([[0, 1], [2, 4]], 4)
    assert observation_slots([[0, 1], [2, 3]], 5, "critic") == [[0, 1, 5, 6], [2, 3, 7, 8]]
    with pytest.raises(ValueError, match="'actor' or 'critic'"):
        observation_slots([[0, 1], [2, 3]], 5, "goal")
    with pytest.raises(ValueError, match="normalize_obs_slots must be true or false"):
        TrainConfig(normalize_obs_slots="yes")
    with pytest.raises(ValueError, match="normalize_obs_slots needs normalize_obs"):
        TrainConfig(normalize_obs=False, normalize_obs_slots=True)


def _config(env_id: str, shared: bool) -> TrainConfig:
    base = default_config(env_id)
    return base.replace(n_envs=2, vec_env="dummy", normalize_obs_slots=shared,
                        env_kwargs={"max_episode_seconds": 3.0})


def _venv_with_statistics(cfg: TrainConfig, steps: int = 30):
    """The run's VecNormalize after ``steps`` random steps, and the raw actor observations seen.
    The scenes put every obstacle in every slot with about the same frequency, so to make the
    slots' statistics clearly different (as on a long run's data, std 1.26 vs 1.91 m) the
    per-entry update also sees slot-dependent shifts."""
    venv = build_venv(cfg, seed=3)
    rng = np.random.default_rng(0)
    venv.reset()
    raw = []
    for _ in range(steps):
        a = rng.uniform(-1, 1, (venv.num_envs, *venv.action_space.shape)).astype(np.float32)
        venv.step(a)
        raw.append(venv.get_original_obs()["actor"].copy())
    raw = np.concatenate(raw)
    slots = obstacle_slots(cfg)
    shifted = raw.copy()
    for k, g in enumerate(slots):
        shifted[:, g] = shifted[:, g] * (1.0 + 0.5 * k) + 0.7 * k
    venv.obs_rms["actor"].update(shifted)
    return venv, raw, slots


def _set_actor(cfg: TrainConfig, venv, mode: str) -> ActorPolicy:
    from raven_gym.training.runner import resolve_policy_kwargs

    kwargs = resolve_policy_kwargs(cfg.replace(policy_kwargs={
        "actor_items": "obstacles", "actor_items_mode": mode, "actor_arch": [32, 32, 16],
        "critic_arch": [32, 32],
        "action_dist": "squashed" if mode == "equivariant" else "mixture"}))
    th.manual_seed(0)
    model = PPO(AsymmetricActorCriticPolicy, venv, n_steps=64, batch_size=64,
                policy_kwargs=kwargs, device="cpu", seed=0)
    with th.no_grad():  # spread the actions (SB3's 0.01 output gain makes them ~0)
        for p in model.policy.action_net.parameters():
            p.normal_(0.0, 0.3)
    return ActorPolicy.from_model(model, venv)


@pytest.mark.parametrize("env_id,mode", [("DirectNav-v0", "invariant"),
                                         ("RavenMeta-v0", "equivariant")])
def test_shared_statistics_make_the_deployed_set_actor_permutation_safe_on_raw_inputs(
        env_id, mode):
    errors = {}
    for shared in (True, False):
        cfg = _config(env_id, shared)
        venv, raw, slots = _venv_with_statistics(cfg)
        try:
            rms = venv.obs_rms["actor"]
            assert isinstance(rms, SlotSharedRunningMeanStd) == shared
            policy = _set_actor(cfg, venv, mode)
            ref = policy.predict(raw)
            assert np.abs(ref - ref[:1]).max() > 0.05  # not a constant policy
            worst = 0.0
            for perm in ([1, 0, 2], [2, 0, 1]):
                permuted = raw.copy()
                for i, j in enumerate(perm):
                    permuted[:, slots[i]] = raw[:, slots[j]]
                got = policy.predict(permuted)
                want = ref if mode == "invariant" else ref[:, perm]
                worst = max(worst, float(np.abs(got - want).max()))
            errors[shared] = worst
        finally:
            venv.close()
    assert errors[True] < 1e-5, errors
    assert errors[False] > 1e-3, errors  # the control: per-entry statistics break it


def test_a_loaded_unshared_normaliser_is_pooled_and_a_shared_one_kept(tmp_path):
    cfg = _config("DirectNav-v0", shared=False)
    venv, _, slots = _venv_with_statistics(cfg, steps=5)
    path = tmp_path / "vecnormalize.pkl"
    venv.save(str(path))
    before = venv.obs_rms["actor"]
    venv.close()
    shared = build_venv(cfg.replace(normalize_obs_slots=True), seed=3, normalizer=path)
    try:
        rms = shared.obs_rms["actor"]
        assert isinstance(rms, SlotSharedRunningMeanStd)
        col = np.asarray(slots)[:, 0]
        np.testing.assert_allclose(rms.mean[col], before.mean[col].mean())
        np.testing.assert_allclose(
            rms.var[col], (before.var[col] + before.mean[col] ** 2).mean()
            - before.mean[col].mean() ** 2)
        assert shared.obs_rms["critic"].slots.shape == (3, 8)
        shared.save(str(path))
    finally:
        shared.close()
    again = build_venv(cfg.replace(normalize_obs_slots=True), seed=3, normalizer=path)
    try:
        np.testing.assert_array_equal(again.obs_rms["actor"].mean, rms.mean)
    finally:
        again.close()
    assert slots == obstacle_items(actor_fields(3, meta=False))
