"""Imitation warm start (``raven_gym.training.imitation``): validation, the discounted sums
against a brute-force double loop, and a warm start whose student must reproduce a teacher with
a known constant answer (a fixed planning radius) on states it never saw."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch as th

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO

from raven_gym.envs.raven_meta import radii_from_action
from raven_gym.training.config import TrainConfig
from raven_gym.training.imitation import (
    check_imitation,
    collect,
    discounted,
    warm_start,
)
from raven_gym.training.runner import build_model, build_venv, env_objects

ROOT = Path(__file__).resolve().parents[1]
ENV = {"r_min": 0.9, "r_max": 1.2, "max_episode_seconds": 1.0, "decimation": 2}


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ({"teacher": "oracle"}, "imitation.teacher must be one of"),
        ({"teacher": "mpc", "steps": 0}, "imitation.steps must be a positive int"),
        ({"teacher": "mpc", "epochs": 1.5}, "imitation.epochs"),
        ({"teacher": "mpc", "learning_rate": 0}, "imitation.learning_rate must be > 0"),
        ({"teacher": "mpc", "teacher_kwargs": 3}, "imitation.teacher_kwargs must be a dict"),
        ({"teacher": "mpc", "stepz": 3}, r"unknown keys \['stepz'\]"),
        ({"teacher": "mpc", "dagger_rounds": -1}, "imitation.dagger_rounds must be an int >= 0"),
        ({"teacher": "mpc", "augment": "yes"}, "imitation.augment must be true or false"),
        ({"teacher": "mpc", "loss": "huber"}, "imitation.loss must be one of"),
        ({"teacher": "mpc", "fall_window": -1}, "imitation.fall_window must be an int >= 0"),
        ({"teacher": "mpc", "fall_weight": -2}, "imitation.fall_weight must be a number >= 0"),
        ({"teacher": "mpc", "input_noise": 0.2}, "imitation.input_noise must be a dict"),
        ({"teacher": "mpc", "input_noise": {"previous_command": -1}}, "imitation.input_noise"),
        ({"teacher": "mpc", "input_noise": {"previous_command": True}}, "imitation.input_noise"),
        ([1], "imitation must be a dict"),
    ],
)
def test_bad_specs_name_the_key(spec, match):
    with pytest.raises(ValueError, match=match):
        check_imitation(spec)
    if isinstance(spec, dict):
        with pytest.raises(ValueError, match=match):
            TrainConfig(imitation=spec)


def test_defaults_are_filled_in_and_empty_means_none():
    assert check_imitation({}) == {}
    spec = check_imitation({"teacher": "heuristic"})
    assert spec["steps"] > 0 and spec["teacher_kwargs"] == {}


def test_discounted_sums_match_a_double_loop():
    rng = np.random.default_rng(0)
    v = rng.normal(size=23)
    starts = np.zeros(23, dtype=bool)
    starts[[0, 5, 6, 17]] = True
    gamma = 0.9
    bounds = [*np.flatnonzero(starts), 23]
    fwd = np.empty(23)
    back = np.empty(23)
    for a, b in itertools.pairwise(bounds):
        for t in range(a, b):
            fwd[t] = sum(gamma ** (t - j) * v[j] for j in range(a, t + 1))
            back[t] = sum(gamma ** (j - t) * v[j] for j in range(t, b))
    np.testing.assert_allclose(discounted(v, starts, gamma, forward=True), fwd, rtol=1e-12)
    np.testing.assert_allclose(discounted(v, starts, gamma, forward=False), back, rtol=1e-12)


@pytest.mark.parametrize("augment", [False, True])
def test_student_reproduces_a_constant_radius_teacher_on_unseen_states(augment):
    """Teacher: MPC with every radius 1.1 m. After the warm start the deterministic actor must
    command 1.1 m (the teacher's known answer) on observations from other seeds; with the
    symmetry augmentation too (the answer is invariant under every relabelling and mirror)."""
    cfg = TrainConfig(
        env_id="RavenMeta-v0", n_envs=2, vec_env="dummy", n_workers=1, env_kwargs=ENV,
        policy_kwargs={"actor_arch": [32, 32], "critic_arch": [32, 32]},
        algo_kwargs={"n_steps": 32, "batch_size": 32},
        imitation={"teacher": "mpc", "teacher_kwargs": {"radius": 1.1}, "steps": 3000,
                   "epochs": 30, "batch_size": 64, "learning_rate": 3e-3},
    )
    venv = build_venv(cfg, seed=0)
    try:
        model = build_model(cfg, venv)
        data = collect(cfg.env_id, env_objects(cfg.env_kwargs), cfg.imitation, seed=0)
        assert len(data.actions) == 3000 and data.starts[0]
        count0 = venv.obs_rms["actor"].count
        symmetry = None
        if augment:
            import gymnasium as gym

            from raven_gym.training.symmetry import TaskSymmetry

            probe = gym.make(cfg.env_id, **ENV)
            symmetry = TaskSymmetry.for_env(probe)
            probe.close()
        stats = warm_start(model, venv, data, cfg.imitation, gamma=0.98, seed=0,
                           symmetry=symmetry)
        assert venv.obs_rms["actor"].count == pytest.approx(count0 + 3000)
        assert stats["actor_mse_last"] < 0.1 * stats["actor_mse_first"]
        assert stats["value_mse_last"] < stats["value_mse_first"]
        # Unseen states: the rollouts of another seed range.
        other = collect(cfg.env_id, env_objects(cfg.env_kwargs),
                        {**cfg.imitation, "steps": 200}, seed=777)
        obs = venv.normalize_obs({k: v.copy() for k, v in other.obs.items()})
        actions, _ = model.predict(obs, deterministic=True)
        radii = radii_from_action(actions, 0.9, 1.2)
        err = np.abs(radii - 1.1)
        # The untrained actor is ~0.03 m off; a student that learned the teacher is within mm.
        assert err.mean() < 0.005 and err.max() < 0.02, (err.mean(), err.max())
    finally:
        venv.close()


@pytest.mark.parametrize("loss", ["mse", "l1", "nll", "mse-weighted"])
def test_l1_fits_the_median_and_mse_the_mean_of_split_labels(loss):
    """Oracle: on one state labelled 70 % with a and 30 % with b (a teacher that splits between
    two manoeuvres), the MSE minimiser is the mean 0.7 a + 0.3 b, the L1 minimiser the
    per-dimension median, a, and the mixture's maximum-likelihood fit has components at a
    (weight 0.7) and b (0.3), so its deterministic action is a. With the b samples weighted
    7/3 (``TeacherData.weights``, as ``fall_weight`` sets them) the weighted squared error's
    minimiser is the weighted mean, (a + b) / 2."""
    from raven_gym.training.imitation import TeacherData

    weights = np.r_[np.ones(70), np.full(30, 7.0 / 3.0)] if loss == "mse-weighted" else None
    loss = loss.split("-")[0]
    dist = {"action_dist": "mixture", "mixture_components": 2} if loss == "nll" else {}
    cfg = TrainConfig(
        env_id="RavenMeta-v0", n_envs=1, vec_env="dummy", n_workers=1, env_kwargs=ENV,
        policy_kwargs={"actor_arch": [16], "critic_arch": [16], **dist},
        algo_kwargs={"n_steps": 32, "batch_size": 32},
    )
    venv = build_venv(cfg, seed=0)
    try:
        model = build_model(cfg, venv)
        obs = venv.reset()
        raw = {k: np.repeat(venv.get_original_obs()[k][:1], 100, axis=0) for k in obs}
        a, b = np.array([0.5, -0.2, 0.3]), np.array([-0.5, 0.6, -0.3])
        actions = np.array([a] * 70 + [b] * 30, dtype=np.float32)
        data = TeacherData(obs=raw, actions=actions, rewards=np.zeros(100),
                           starts=np.r_[True, np.zeros(99, dtype=bool)], episodes=[], resets=1,
                           weights=weights)
        spec = {"epochs": 300, "batch_size": 100, "learning_rate": 3e-3, "value_coef": 0.0,
                "loss": loss}
        warm_start(model, venv, data, spec, gamma=0.98, seed=0, normalize=False)
        got, _ = model.predict(venv.normalize_obs({k: v[:1] for k, v in raw.items()}),
                               deterministic=True)
        want = {"mse": 0.7 * a + 0.3 * b, "l1": a, "nll": a}[loss]
        if weights is not None:
            want = 0.5 * a + 0.5 * b
        np.testing.assert_allclose(got[0], want, atol=0.03)
        if loss == "nll":
            import torch as th

            d = model.policy.get_distribution(
                {k: th.as_tensor(v) for k, v in venv.normalize_obs(
                    {k: v[:1] for k, v in raw.items()}).items()})
            order = th.softmax(d.logits[0], 0).argsort(descending=True)
            np.testing.assert_allclose(th.softmax(d.logits[0], 0)[order].detach().numpy(),
                                       [0.7, 0.3], atol=0.02)
            np.testing.assert_allclose(d.means[0, order].detach().numpy(), [a, b], atol=0.03)
    finally:
        venv.close()


def test_input_noise_draws_the_stated_std_on_the_named_fields_only():
    """``actor_noise`` maps field names to their actor-vector indices (an unknown name is
    refused, listing the fields); ``add_input_noise`` leaves the other columns bit for bit and
    gives the named ones zero-mean noise of the stated std (200k draws: within 1 %)."""
    import torch as th

    from raven_gym.training.imitation import actor_noise, add_input_noise

    spec = {"input_noise": {"previous_command": 0.3, "goal_pose_body": 0.0}}
    got = actor_noise("DirectNav-v0", {}, spec)
    assert got == {24: 0.3, 25: 0.3, 26: 0.3, 8: 0.0, 9: 0.0, 10: 0.0, 11: 0.0}
    assert actor_noise("DirectNav-v0", {}, {"input_noise": {}}) == {}
    with pytest.raises(ValueError, match=r"imitation\.input_noise: unknown observation field"):
        actor_noise("DirectNav-v0", {}, {"input_noise": {"velocity": 0.1}})
    obs = th.rand(200_000, 4)
    stds = th.tensor([0.0, 0.3, 0.0, 2.0])
    out = add_input_noise(obs, stds, th.Generator().manual_seed(0))
    assert th.equal(out[:, 0], obs[:, 0]) and th.equal(out[:, 2], obs[:, 2])
    diff = (out - obs)[:, [1, 3]]
    np.testing.assert_allclose(diff.std(0).numpy(), [0.3, 2.0], rtol=0.01)
    np.testing.assert_allclose(diff.mean(0).numpy(), [0.0, 0.0], atol=0.01)


def test_input_noise_shrinks_the_fit_like_regression_dilution():
    """Oracle (errors-in-variables): labels a = c·x with x ~ N(0, s²) in one observation field
    and everything else constant. Fitted on x + N(0, σ²) noise, the squared-error minimiser is
    E[a | x + ε] = c·s²/(s² + σ²)·(x + ε), so with σ = s the fitted student's slope on clean
    inputs halves (c/2); without noise it is c. The noise is in the field's raw units although
    the fit sees normalised observations."""
    from raven_gym.training.imitation import TeacherData

    cfg = TrainConfig(
        env_id="RavenMeta-v0", n_envs=1, vec_env="dummy", n_workers=1, env_kwargs=ENV,
        policy_kwargs={"actor_arch": [32], "critic_arch": [16]},
        algo_kwargs={"n_steps": 32, "batch_size": 32},
    )
    n, c, s_x, col = 4000, 0.5, 0.4, 27  # col: previous_action[0]
    rng = np.random.default_rng(0)
    x = rng.normal(0.0, s_x, n)
    slopes = {}
    for sigma in (0.0, s_x):
        venv = build_venv(cfg, seed=0)
        try:
            model = build_model(cfg, venv)
            venv.reset()
            base = venv.get_original_obs()
            raw = {k: np.repeat(base[k][:1], n, axis=0) for k in base}
            raw["actor"][:, col] = x
            raw["critic"][:, col] = x
            actions = np.zeros((n, 3), dtype=np.float32)
            actions[:, 0] = c * x
            data = TeacherData(obs=raw, actions=actions, rewards=np.zeros(n),
                               starts=np.r_[True, np.zeros(n - 1, dtype=bool)], episodes=[],
                               resets=1)
            spec = {"epochs": 60, "batch_size": 200, "learning_rate": 3e-3, "value_coef": 0.0,
                    "loss": "mse"}
            noise = {col: sigma} if sigma else None
            warm_start(model, venv, data, spec, gamma=0.98, seed=0, input_noise=noise)
            probe = {k: v[:400].copy() for k, v in raw.items()}
            grid = np.linspace(-s_x, s_x, 400)
            probe["actor"][:, col] = grid
            probe["critic"][:, col] = grid
            got, _ = model.predict(venv.normalize_obs(probe), deterministic=True)
            slopes[sigma] = float(np.polyfit(grid, got[:, 0], 1)[0])
        finally:
            venv.close()
    assert slopes[0.0] == pytest.approx(c, rel=0.1), slopes
    assert slopes[s_x] == pytest.approx(c / 2, rel=0.15), slopes


@pytest.mark.parametrize("dagger", [False, True])
def test_parallel_collection_equals_the_serial_one_bit_for_bit(dagger):
    """``workers`` 2 runs the episodes in two processes and must give the serial dataset
    exactly: observations, labels, rewards, episode starts and the cut-off last episode,
    metrics, fall weights; for the teacher's rollouts and for a DAgger round (a student after
    a gradient step acting, shipped to the workers)."""
    from raven_gym.training.imitation import Student, TeacherData

    env = {"max_episode_seconds": 1.5, "decimation": 5}
    spec = check_imitation({"teacher": "mpc_command", "teacher_kwargs": {"radius": 1.1},
                            "steps": 130, "fall_weight": 5.0, "fall_window": 4})
    actor = None
    if dagger:
        cfg = TrainConfig(env_id="DirectNav-v0", n_envs=1, vec_env="dummy", n_workers=1,
                          env_kwargs=env, policy_kwargs={"actor_arch": [8], "critic_arch": [8]},
                          algo_kwargs={"n_steps": 32, "batch_size": 32})
        venv = build_venv(cfg, seed=0)
        model = build_model(cfg, venv)
        # one training step first, as before a real DAgger round: the action distribution
        # then holds tensors with autograd history, which the process pickler refuses once
        # torch's tensor reductions are registered (train.py's imports register them)
        import torch.multiprocessing  # noqa: F401

        obs = venv.reset()
        obs_t, _ = model.policy.obs_to_tensor(obs)
        _, log_prob, _ = model.policy.evaluate_actions(obs_t, th.zeros((1, 3)))
        log_prob.sum().backward()
        actor = Student(model.policy, venv)
    # the parallel run first: the serial one's predict calls would overwrite that history
    par = collect("DirectNav-v0", env, {**spec, "workers": 2}, seed=3, actor=actor,
                  first_episode=2)
    serial = collect("DirectNav-v0", env, spec, seed=3, actor=actor, first_episode=2)
    assert isinstance(par, TeacherData) and len(serial.actions) == 130
    assert serial.resets == par.resets and serial.resets >= 3
    assert not serial.starts[-1] or serial.resets == int(serial.starts.sum())
    for k in serial.obs:
        np.testing.assert_array_equal(serial.obs[k], par.obs[k])
    for name in ("actions", "rewards", "starts", "weights"):
        np.testing.assert_array_equal(getattr(serial, name), getattr(par, name))
    assert [m.as_dict() for m in serial.episodes] == [m.as_dict() for m in par.episodes]
    assert len(serial.episodes) in (serial.resets - 1, serial.resets)


def test_dagger_rounds_label_the_students_states_with_the_teacher():
    """A DAgger round executes the student's actions but records the teacher's: with a
    constant-radius teacher every recorded action is that constant, whatever the student did,
    and the dataset grows by ``dagger_steps``."""
    from raven_gym.envs.raven_meta import action_from_radius
    from raven_gym.training.imitation import concat, student

    cfg = TrainConfig(
        env_id="RavenMeta-v0", n_envs=1, vec_env="dummy", n_workers=1, env_kwargs=ENV,
        policy_kwargs={"actor_arch": [16], "critic_arch": [16]},
        algo_kwargs={"n_steps": 32, "batch_size": 32},
        imitation={"teacher": "mpc", "teacher_kwargs": {"radius": 1.1}, "steps": 50,
                   "dagger_rounds": 1, "dagger_steps": 40},
    )
    venv = build_venv(cfg, seed=0)
    try:
        model = build_model(cfg, venv)  # untrained: its radii are not 1.1 m
        act = student(model, venv)
        rolled = collect(cfg.env_id, env_objects(cfg.env_kwargs), cfg.imitation, seed=0,
                         actor=act, steps=40)
        expected = action_from_radius(1.1, 0.9, 1.2)
        np.testing.assert_allclose(rolled.actions, expected, atol=1e-6)
        obs0 = {k: v[0] for k, v in rolled.obs.items()}
        assert np.abs(act(obs0) - expected).max() > 1e-3
        both = concat(rolled, rolled)
        assert len(both.actions) == 80 and both.starts[40]
        from raven_gym.training.imitation import run_imitation

        stats = run_imitation(model, venv, cfg.env_id, env_objects(cfg.env_kwargs),
                              cfg.imitation, gamma=0.98, seed=0)
        assert stats["steps"] == 90 and len(stats["dagger"]) == 1
    finally:
        venv.close()


@pytest.mark.slow
def test_train_py_runs_the_warm_start_once(tmp_path):
    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps({
        "env_id": "RavenMeta-v0", "n_envs": 2, "vec_env": "dummy", "n_workers": 1,
        "env_kwargs": ENV,
        "policy_kwargs": {"actor_arch": [32, 32], "critic_arch": [32, 32]},
        "algo_kwargs": {"n_steps": 32, "batch_size": 32, "n_epochs": 1},
        "imitation": {"teacher": "heuristic", "teacher_kwargs": {"gain": 0.5}, "steps": 100,
                      "epochs": 2, "fall_weight": 4.0, "fall_window": 7},
        "eval_every": 0, "eval_episodes": 1, "checkpoint_every": 0,
    }))
    out = tmp_path / "run"

    def run(*args: str) -> None:
        res = subprocess.run([sys.executable, "train.py", "--no-progress", *args], cwd=ROOT,
                             capture_output=True, text=True, timeout=300)
        assert res.returncode == 0, res.stderr[-3000:]

    # --timesteps 0: the warm-started policy alone is saved, evaluated and carded.
    run("--config", str(cfg), "--timesteps", "0", "--out", str(out))
    assert PPO.load(out / "model.zip", device="cpu").num_timesteps == 0
    assert json.loads((out / "eval.json").read_text())[-1]["step"] == 0
    meta = json.loads((out / "config.json").read_text())["meta"]
    assert meta["imitation"]["teacher"] == "heuristic" and meta["imitation"]["steps"] == 100
    first = (out / "train.log").read_text().splitlines()[0]
    assert first == ("imitation warm start first (TrainConfig.imitation): teacher 'heuristic' "
                     '{"gain": 0.5}, 100 teacher-labelled steps, 2 epochs'), first
    card = (out / "README.md").read_text()
    assert "Warm start: imitation of `heuristic`" in card
    assert "the last 7 steps before each fall weighted 4" in card
    assert card.splitlines()[0].endswith("imitation of `heuristic`, no PPO steps on RavenMeta-v0")
    rows = [json.loads(x) for x in (out / "curves.jsonl").read_text().splitlines()]
    assert rows[0]["step"] == 0 and "imitation/actor_mse_last" in rows[0]["values"]
    run("--resume", str(out), "--timesteps", "64")
    assert PPO.load(out / "model.zip", device="cpu").num_timesteps == 64
    title = (out / "README.md").read_text().splitlines()[0]
    assert title.endswith("imitation of `heuristic` + PPO on RavenMeta-v0"), title
    rows = [json.loads(x) for x in (out / "curves.jsonl").read_text().splitlines()]
    assert sum("imitation/actor_mse_last" in r["values"] for r in rows) == 1
    assert json.loads((out / "config.json").read_text())["meta"]["imitation"] == meta["imitation"]


def test_fall_weights_match_a_brute_force_episode_walk():
    """Oracle: walk every episode separately; a falling episode's last ``window`` samples (or
    all of it, if shorter) weigh ``weight``, everything else 1."""
    from raven_gym.training.imitation import fall_weights

    rng = np.random.default_rng(0)
    for _ in range(50):
        lengths = rng.integers(1, 12, size=rng.integers(1, 8))
        fell = rng.random(len(lengths)) < 0.5
        starts = np.concatenate([np.r_[True, np.zeros(n - 1, dtype=bool)] for n in lengths])
        ends = np.cumsum(lengths) - 1
        window = int(rng.integers(0, 6))
        got = fall_weights(starts, ends[fell], window, 4.0)
        want = []
        for n, f in zip(lengths, fell):
            seg = [1.0] * n
            if f:
                for j in range(max(0, n - window), n):
                    seg[j] = 4.0
            want.extend(seg)
        np.testing.assert_array_equal(got, want)


def test_collect_weights_the_last_steps_of_falling_episodes():
    """A student that drives straight ahead at full speed falls into the obstacles of most
    random scenarios: exactly the last ``fall_window`` recorded steps of each episode whose
    metrics say it fell carry ``fall_weight`` (the episodes are told apart by ``starts``)."""
    spec = check_imitation({"teacher": "mpc_command", "teacher_kwargs": {"radius": 1.1},
                            "fall_weight": 3.0, "fall_window": 4})
    env_kwargs = {"max_episode_seconds": 4.0, "decimation": 5}
    data = collect("DirectNav-v0", env_kwargs, spec, seed=0, steps=400,
                   actor=lambda obs: np.array([1.0, 0.0, 0.0], dtype=np.float32))
    bounds = [*np.flatnonzero(data.starts), len(data.starts)]
    falls = 0
    for j, m in enumerate(data.episodes):
        w = data.weights[bounds[j] : bounds[j + 1]]
        want = np.ones(len(w))
        if m.fell:
            falls += 1
            want[-4:] = 3.0
        np.testing.assert_array_equal(w, want)
    assert 2 <= falls < len(data.episodes), (falls, len(data.episodes))  # both branches
    assert np.all(data.weights[bounds[len(data.episodes)] :] == 1.0)  # the cut-off episode


def _dagger_setup(rounds: int = 2):
    cfg = TrainConfig(
        env_id="RavenMeta-v0", n_envs=1, vec_env="dummy", n_workers=1, env_kwargs=ENV,
        policy_kwargs={"actor_arch": [16], "critic_arch": [16]},
        algo_kwargs={"n_steps": 32, "batch_size": 32},
        imitation={"teacher": "heuristic", "teacher_kwargs": {"gain": 0.5}, "steps": 40,
                   "epochs": 3, "batch_size": 16, "dagger_rounds": rounds, "dagger_steps": 30,
                   "fall_weight": 3.0},
    )
    venv = build_venv(cfg, seed=0)
    return cfg, venv, build_model(cfg, venv)


def _params(model) -> dict[str, np.ndarray]:
    return {k: v.detach().numpy().copy() for k, v in model.policy.state_dict().items()}


def test_an_interrupted_dagger_run_resumes_to_the_same_policy_bit_for_bit(tmp_path):
    """Oracle: the same warm start run through without interruption. The first run is killed
    (an exception from its progress callback) right after round 1 of 3 was saved; a fresh
    model and normaliser resumed from the state must end with identical parameters,
    normaliser statistics and per-round statistics, and must not repeat round 1."""
    from raven_gym.training.imitation import read_state, run_imitation

    cfg, venv, model = _dagger_setup(3)
    try:
        ref = run_imitation(model, venv, cfg.env_id, env_objects(cfg.env_kwargs), cfg.imitation,
                            gamma=0.98, seed=0)
        ref_params, ref_obs_rms = _params(model), venv.obs_rms["actor"].mean.copy()
        ref_ret_var = float(venv.ret_rms.var)
    finally:
        venv.close()

    state = tmp_path / "imitation_state.pkl"

    class Killed(Exception):
        pass

    def kill_after_round_1(line: str) -> None:
        if line.startswith("imitation: DAgger round 1/"):
            raise Killed

    cfg, venv, model = _dagger_setup(3)
    try:
        with pytest.raises(Killed):
            run_imitation(model, venv, cfg.env_id, env_objects(cfg.env_kwargs), cfg.imitation,
                          gamma=0.98, seed=0, progress=kill_after_round_1, state_path=state)
    finally:
        venv.close()
    saved = read_state(state)
    assert len(saved["rounds"]) == 1 and len(saved["data"].actions) == 40 + 30

    lines: list[str] = []  # the "resumed" line shows the saved rounds were not rerun
    cfg, venv, model = _dagger_setup(3)
    try:
        assert any(np.abs(v - _params(model)[k]).max() > 0 for k, v in ref_params.items())
        out = run_imitation(model, venv, cfg.env_id, env_objects(cfg.env_kwargs), cfg.imitation,
                            gamma=0.98, seed=0, progress=lines.append, state_path=state)
        for k, v in ref_params.items():
            np.testing.assert_array_equal(_params(model)[k], v, err_msg=k)
        np.testing.assert_array_equal(venv.obs_rms["actor"].mean, ref_obs_rms)
        assert float(venv.ret_rms.var) == ref_ret_var
    finally:
        venv.close()
    assert lines[0].startswith("imitation: resumed after 1/3 DAgger rounds (70 steps")
    assert [x.split(",")[0] for x in lines[1:]] == ["imitation: DAgger round 2/3",
                                                     "imitation: DAgger round 3/3"]
    assert out["dagger"] == ref["dagger"] and out["steps"] == ref["steps"] == 130
    assert out["actor_mse_last"] == ref["actor_mse_last"]
    assert out["wall_time"] >= saved["wall_time"]


def test_a_resume_state_of_another_run_is_refused_by_name(tmp_path):
    from raven_gym.training.imitation import read_state, run_imitation

    state = tmp_path / "s.pkl"
    cfg, venv, model = _dagger_setup(0)
    try:
        run_imitation(model, venv, cfg.env_id, env_objects(cfg.env_kwargs), cfg.imitation,
                      gamma=0.98, seed=0, state_path=state)
        assert read_state(state)["rounds"] == []
        other = {**cfg.imitation, "teacher_kwargs": {"gain": 0.25}}
        with pytest.raises(ValueError, match="belongs to another run: spec differ"):
            run_imitation(model, venv, cfg.env_id, env_objects(cfg.env_kwargs), other,
                          gamma=0.98, seed=0, state_path=state)
        with pytest.raises(ValueError, match="gamma, seed differ"):
            run_imitation(model, venv, cfg.env_id, env_objects(cfg.env_kwargs), cfg.imitation,
                          gamma=0.9, seed=1, state_path=state)
    finally:
        venv.close()
    bad = tmp_path / "bad.pkl"
    bad.write_bytes(__import__("pickle").dumps({"version": 0}))
    with pytest.raises(ValueError, match="not an imitation state of version 1"):
        read_state(bad)


def test_train_killed_during_dagger_resumes_to_the_run_that_went_through(tmp_path,
                                                                        monkeypatch):
    """``train`` killed in the second DAgger round (its rollouts raise) and continued with
    ``resume=True`` ends, after the warm start and 64 PPO steps, with the parameters of the
    same run done in one go (oracle); the state file exists only while the warm start runs,
    and a fresh run into the killed run's directory is refused."""
    import raven_gym.training.imitation as imitation
    from raven_gym.training.runner import IMITATION_STATE_FILE, train

    cfg = TrainConfig(
        env_id="RavenMeta-v0", n_envs=2, vec_env="dummy", n_workers=1, env_kwargs=ENV,
        total_timesteps=64, eval_every=0, eval_episodes=1, checkpoint_every=0,
        policy_kwargs={"actor_arch": [16], "critic_arch": [16]},
        algo_kwargs={"n_steps": 32, "batch_size": 32, "n_epochs": 1},
        imitation={"teacher": "heuristic", "teacher_kwargs": {"gain": 0.5}, "steps": 40,
                   "epochs": 2, "batch_size": 16, "dagger_rounds": 2, "dagger_steps": 30},
    )
    whole = train(cfg, tmp_path / "whole", command="whole", progress_bar=False)
    assert not (tmp_path / "whole" / IMITATION_STATE_FILE).exists()

    real, calls = imitation.collect, []

    def dies_in_round_2(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:  # teacher rollouts, round 1, round 2
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    out = tmp_path / "killed"
    monkeypatch.setattr(imitation, "collect", dies_in_round_2)
    with pytest.raises(KeyboardInterrupt):
        train(cfg, out, command="first", progress_bar=False)
    monkeypatch.setattr(imitation, "collect", real)
    assert (out / IMITATION_STATE_FILE).exists() and not (out / "checkpoint").exists()
    with pytest.raises(ValueError, match="already holds a run; use --resume"):
        train(cfg, out, command="again", progress_bar=False)

    counted: list[int] = []

    def counting(*args, **kwargs):
        counted.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(imitation, "collect", counting)
    resumed = train(cfg, out, resume=True, command="second", progress_bar=False)
    assert len(counted) == 1  # only round 2's rollouts: the rest came from the state
    assert not (out / IMITATION_STATE_FILE).exists()
    mine, theirs = resumed.policy.state_dict(), whole.policy.state_dict()
    for k in theirs:
        np.testing.assert_array_equal(mine[k].numpy(), theirs[k].numpy(), err_msg=k)
    assert resumed.num_timesteps == whole.num_timesteps == 64
    meta = json.loads((out / "config.json").read_text())["meta"]
    assert meta["commands"] == ["first", "second"]
    assert [r["round"] for r in meta["imitation"]["dagger"]] == [1, 2]


def test_a_kept_warm_start_goes_on_with_more_rounds_to_the_longer_run(tmp_path):
    """Oracle: one run with 2 DAgger rounds. A run with 1 round that keeps its state
    (``keep_imitation_state``), continued by a fresh run with 2 rounds (``imitation_from``),
    must end with the same parameters and per-round statistics while collecting only round
    2's rollouts; fewer rounds than the state holds, another spec, a missing file and a config
    without imitation are refused by name."""
    import dataclasses

    import raven_gym.training.imitation as imitation
    from raven_gym.training.runner import IMITATION_KEPT_FILE, IMITATION_STATE_FILE, train

    def cfg(rounds: int, **spec) -> TrainConfig:
        return TrainConfig(
            env_id="RavenMeta-v0", n_envs=2, vec_env="dummy", n_workers=1, env_kwargs=ENV,
            total_timesteps=0, eval_every=0, eval_episodes=1, checkpoint_every=0,
            policy_kwargs={"actor_arch": [16], "critic_arch": [16]},
            algo_kwargs={"n_steps": 32, "batch_size": 32, "n_epochs": 1},
            imitation={"teacher": "heuristic", "teacher_kwargs": {"gain": 0.5}, "steps": 40,
                       "epochs": 2, "batch_size": 16, "dagger_rounds": rounds,
                       "dagger_steps": 30, **spec},
        )

    whole = train(cfg(2), tmp_path / "whole", command="whole", progress_bar=False)
    train(cfg(1), tmp_path / "one", command="one", progress_bar=False,
          keep_imitation_state=True)
    kept = tmp_path / "one" / IMITATION_KEPT_FILE
    assert kept.is_file() and not (tmp_path / "one" / IMITATION_STATE_FILE).exists()
    assert len(imitation.read_state(kept)["rounds"]) == 1

    real, calls = imitation.collect, []

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    imitation.collect = counting
    try:
        more = train(cfg(2), tmp_path / "two", command="two", progress_bar=False,
                     imitation_from=kept)
    finally:
        imitation.collect = real
    assert len(calls) == 1  # round 2 only
    assert not (tmp_path / "two" / IMITATION_STATE_FILE).exists()
    mine, theirs = more.policy.state_dict(), whole.policy.state_dict()
    for k in theirs:
        np.testing.assert_array_equal(mine[k].numpy(), theirs[k].numpy(), err_msg=k)
    meta = json.loads((tmp_path / "two" / "config.json").read_text())["meta"]
    ref = json.loads((tmp_path / "whole" / "config.json").read_text())["meta"]
    assert meta["imitation"]["dagger"] == ref["imitation"]["dagger"]
    assert meta["imitation_from"] == {"file": str(kept), "rounds": 1}
    assert "went on from the kept state" in (tmp_path / "two" / "README.md").read_text()

    two_kept = tmp_path / "two_kept"
    train(cfg(2), two_kept, command="k", progress_bar=False, keep_imitation_state=True)
    with pytest.raises(ValueError, match="holds 2 DAgger rounds, more than dagger_rounds = 1"):
        train(cfg(1), tmp_path / "fewer", progress_bar=False,
              imitation_from=two_kept / IMITATION_KEPT_FILE)
    with pytest.raises(ValueError, match="belongs to another run: spec differ"):
        train(cfg(3, epochs=3), tmp_path / "other", progress_bar=False, imitation_from=kept)
    with pytest.raises(ValueError, match="no such file"):
        train(cfg(2), tmp_path / "none", progress_bar=False,
              imitation_from=tmp_path / "missing.pkl")
    with pytest.raises(ValueError, match="no imitation warm start"):
        train(dataclasses.replace(cfg(2), imitation={}, total_timesteps=64), tmp_path / "noim",
              progress_bar=False, imitation_from=kept)
