"""Training pipeline: sharded vec env vs DummyVecEnv, config validation, save/load (also in a
fresh process), train.py end to end with resume, and a short learning check."""

from __future__ import annotations

import json
import os
import pickle
import re
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

th = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402

import raven_gym  # noqa: E402
from raven_gym.training import (  # noqa: E402
    TrainConfig,
    default_config,
    export_actor,
    load_config,
    load_policy,
    shipped_config,
    train,
)
from raven_gym.training.callbacks import evaluate  # noqa: E402
from raven_gym.training.deploy import ActorPolicy  # noqa: E402
from raven_gym.training.runner import build_model, env_objects, read_state  # noqa: E402
from raven_gym.training.vec_env import ShardedVecEnv, make_env_fn  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SMALL = {
    "policy_kwargs": {"actor_arch": [32, 32], "critic_arch": [32, 32]},
    "algo_kwargs": {"n_steps": 64, "batch_size": 64, "n_epochs": 2},
}
SHORT_ENV = {"max_episode_seconds": 2.0}


def _small(env_id: str, **changes) -> TrainConfig:
    base = default_config(env_id)
    cfg = base.replace(
        policy_kwargs={**base.policy_kwargs, **SMALL["policy_kwargs"]},
        algo_kwargs={**base.algo_kwargs, **SMALL["algo_kwargs"]},
        env_kwargs=SHORT_ENV,
        n_envs=2,
        vec_env="dummy",
        eval_episodes=2,
        eval_every=0,
        checkpoint_every=0,
        update_threads=1,
    )
    return cfg.replace(**changes)


def test_sharded_vec_env_matches_dummy_vec_env():
    fns = [make_env_fn("DirectNav-v0", SHORT_ENV) for _ in range(5)]
    ref = DummyVecEnv(fns)
    sharded = ShardedVecEnv(fns, n_workers=2)
    try:
        ref.seed(7)
        sharded.seed(7)
        o_ref, o_sh = ref.reset(), sharded.reset()
        for k in o_ref:
            np.testing.assert_array_equal(o_ref[k], o_sh[k])
        rng = np.random.default_rng(0)
        dones_seen = 0
        for _ in range(120):  # 2 s episodes: every env resets at least once
            a = rng.uniform(-1, 1, (5, 3)).astype(np.float32)
            r1, r2 = ref.step(a), sharded.step(a)
            for k in r1[0]:
                np.testing.assert_array_equal(r1[0][k], r2[0][k])
            np.testing.assert_array_equal(r1[1], r2[1])
            np.testing.assert_array_equal(r1[2], r2[2])
            for i1, i2 in zip(r1[3], r2[3]):
                assert i1.get("episode_metrics") == i2.get("episode_metrics")
            dones_seen += int(r1[2].sum())
        assert dones_seen >= 5
        assert sharded.get_attr("num_obstacles") == [3] * 5
        assert sharded.env_method("get_wrapper_attr", "dt", indices=[4]) == [0.02]
    finally:
        ref.close()
        sharded.close()


def test_config_files_and_validation(tmp_path):
    for env_id in ("RavenMeta-v0", "DirectNav-v0"):
        cfg = default_config(env_id)
        assert cfg.env_id == env_id
        assert cfg.algo_kwargs["gae_lambda"] == 0.95 and cfg.algo_kwargs["clip_range"] == 0.2
        assert cfg.policy_kwargs["actor_arch"] == [512, 256, 128]
    f = tmp_path / "c.json"
    f.write_text(json.dumps({"env_id": "DirectNav-v0", "algo_kwargs": {"gamma": 0.995}}))
    cfg = load_config(f)
    assert cfg.algo_kwargs["gamma"] == 0.995 and cfg.algo_kwargs["n_epochs"] == 5
    f.write_text(json.dumps({"env_id": "DirectNav-v0", "n_env": 3}))
    with pytest.raises(ValueError, match="n_env"):
        load_config(f)
    with pytest.raises(ValueError, match="n_envs"):
        TrainConfig(n_envs=0)
    with pytest.raises(ValueError, match="vec_env"):
        TrainConfig(vec_env="mpi")
    with pytest.raises(ValueError, match="env must be one of"):
        default_config("Humanoid-v5")


def test_env_objects_builds_config_dataclasses():
    from raven_gym.config import ScenarioConfig

    kw = env_objects({"scenario_config": {"num_obstacles": 0, "start_goal_distance": [1, 2]},
                      "delay": [0.0, 0.1], "sigma_pos": 0.01})
    assert kw["scenario_config"] == ScenarioConfig(num_obstacles=0, start_goal_distance=(1, 2))
    assert kw["delay"] == (0.0, 0.1) and kw["sigma_pos"] == 0.01


_FRESH = """
import json, pickle, sys
import numpy as np
from stable_baselines3 import PPO
model = PPO.load(sys.argv[1] + "/model.zip", device="cpu")
with open(sys.argv[1] + "/vecnormalize.pkl", "rb") as f:
    norm = pickle.load(f)
obs = dict(np.load(sys.argv[2]))
n = norm.normalize_obs(obs)
a, _ = model.predict(n, deterministic=True)
ot, _ = model.policy.obs_to_tensor(n)
v = model.policy.predict_values(ot).detach().numpy()
np.savez(sys.argv[3], a=a, v=v)
"""


def _obs_batch(env_id: str, n: int = 12) -> dict[str, np.ndarray]:
    env = gym.make(env_id, **SHORT_ENV)
    obs, _ = env.reset(seed=3)
    rows = [obs]
    rng = np.random.default_rng(0)
    for _ in range(n - 1):
        obs, _, term, trunc, _ = env.step(rng.uniform(-1, 1, env.action_space.shape))
        rows.append(obs)
        if term or trunc:
            obs, _ = env.reset()
    return {k: np.stack([r[k] for r in rows]) for k in rows[0]}


@pytest.mark.slow
def test_save_load_identical_actions_values_and_normaliser(tmp_path):
    out = tmp_path / "run"
    model = train(_small("DirectNav-v0", total_timesteps=256), out, progress_bar=False)
    obs = _obs_batch("DirectNav-v0")
    with (out / "vecnormalize.pkl").open("rb") as f:
        norm = pickle.load(f)
    assert norm.obs_rms["actor"].count > 256  # statistics were learned, not the identity
    assert not np.allclose(norm.obs_rms["actor"].mean, 0.0)
    n = norm.normalize_obs(obs)
    a_ref, _ = model.predict(n, deterministic=True)
    with th.no_grad():
        v_ref = model.policy.predict_values(model.policy.obs_to_tensor(n)[0]).numpy()
    # Same process, PPO.load without custom_objects.
    loaded = PPO.load(out / "model.zip", device="cpu")
    a1, _ = loaded.predict(n, deterministic=True)
    np.testing.assert_array_equal(a1, a_ref)
    # Deployment path: actor observation only, saved normaliser applied inside.
    policy = load_policy(out)
    np.testing.assert_array_equal(policy.predict(obs["actor"]), a_ref)
    # Unnormalised input gives different actions: the normaliser matters in this check.
    raw_a, _ = model.predict(obs, deterministic=True)
    assert np.abs(raw_a - a_ref).max() > 1e-4
    # TorchScript export of the actor with its normaliser.
    path = export_actor(out, tmp_path / "actor.pt")
    scripted = th.jit.load(str(path))
    with th.no_grad():
        np.testing.assert_array_equal(scripted(th.as_tensor(obs["actor"])).numpy(), a_ref)
    # A fresh process.
    np.savez(tmp_path / "obs.npz", **obs)
    script = tmp_path / "fresh.py"
    script.write_text(_FRESH)
    subprocess.run(
        [sys.executable, str(script), str(out), str(tmp_path / "obs.npz"), str(tmp_path / "r.npz")],
        check=True, cwd=ROOT, timeout=120, env=_env_with_project(),
    )
    res = np.load(tmp_path / "r.npz")
    np.testing.assert_array_equal(res["a"], a_ref)
    np.testing.assert_array_equal(res["v"], v_ref)


def _env_with_project() -> dict[str, str]:
    """The environment of a child process that imports this checkout's raven_gym."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return env


def _run_train(args: list[str], timeout: float = 240) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "train.py", "--no-progress", *args],
        cwd=ROOT, capture_output=True, text=True, timeout=timeout, env=_env_with_project(),
    )


def _verify_rrd(path: Path) -> None:
    res = subprocess.run(
        [sys.executable, "-m", "rerun", "rrd", "verify", str(path)],
        capture_output=True, text=True, timeout=120,
    )
    assert res.returncode == 0, res.stderr + res.stdout


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ["DirectNav-v0", "RavenMeta-v0"])
def test_train_py_end_to_end_and_resume(tmp_path, env_id):
    cfg = tmp_path / "cfg.json"
    # No imitation warm start (the env's default config has none either; tests/test_imitation.py
    # covers it): this test is about the PPO run, its artifacts and --resume.
    cfg.write_text(json.dumps({"env_id": env_id, **SMALL, "update_threads": 1}))
    out = tmp_path / "run"
    vec = ["--vec-env", "sharded", "--n-workers", "2"] if env_id == "RavenMeta-v0" else []
    common = ["--n-envs", "2", "--eval-episodes", "1", "--checkpoint-every", "256",
              "--env-kwargs", json.dumps(SHORT_ENV), *vec]
    res = _run_train(["--config", str(cfg), "--env", env_id, "--timesteps", "512", "--seed", "3",
                      "--out", str(out), "--delay", "0", "0.06", "--sigma-pos", "0.01", *common])
    assert res.returncode == 0, res.stderr[-3000:]
    for name in ("model.zip", "vecnormalize.pkl", "config.json", "eval.json", "train.rrd",
                 "curves.png", "eval_curves.png", "README.md", "checkpoint/model.zip",
                 "checkpoint/state.pkl", "checkpoint/vecnormalize.pkl"):
        assert (out / name).is_file(), name
    saved = json.loads((out / "config.json").read_text())
    assert saved["env_id"] == env_id and saved["seed"] == 3
    assert saved["env_kwargs"]["delay"] == [0.0, 0.06] and saved["env_kwargs"]["sigma_pos"] == 0.01
    assert saved["meta"]["versions"]["raven_gym"] == raven_gym.__version__
    import mujoco

    assert saved["meta"]["versions"]["mujoco"] == mujoco.__version__
    assert saved["meta"]["versions"]["numpy"] == np.__version__
    assert "--timesteps 512" in saved["meta"]["commands"][0]
    assert read_state(out)["num_timesteps"] == 512
    evals = json.loads((out / "eval.json").read_text())
    assert evals[-1]["step"] == 512 and len(evals[-1]["episodes"]) == 1
    assert 0 < evals[-1]["wall_time"] <= read_state(out)["wall_time"]  # the run's own clock
    _verify_rrd(out / "train.rrd")
    card = (out / "README.md").read_text()
    assert "--timesteps 512" in card and "| seed | 3 |" in card
    assert card.splitlines()[0] == f"# {out.name}: PPO on {env_id}"
    log = (out / "train.log").read_text().splitlines()
    assert log[0] == "PPO from the first step (no imitation warm start)", log[:2]
    assert log[1] == f"PPO: env steps 0 -> 512 on {env_id}, 2 envs"
    assert res.stdout.splitlines()[0] == log[0]

    res = _run_train(["--algo", "ppo", "--resume", str(out), "--timesteps", "1024"])
    assert res.returncode == 0, res.stderr[-3000:]
    assert read_state(out)["num_timesteps"] == 1024
    assert PPO.load(out / "model.zip", device="cpu").num_timesteps == 1024
    steps = [json.loads(x)["step"] for x in (out / "curves.jsonl").read_text().splitlines()]
    assert steps == sorted(steps) and steps[-1] == 1024 and min(steps) <= 512
    assert [e["step"] for e in json.loads((out / "eval.json").read_text())] == [512, 1024]
    assert len(json.loads((out / "config.json").read_text())["meta"]["commands"]) == 2
    _verify_rrd(out / "train.rrd")
    # Changing the saved config on resume is refused.
    res = _run_train(["--resume", str(out), "--seed", "4"])
    assert res.returncode != 0 and "seed: 3 -> 4" in res.stderr and "only --timesteps" in res.stderr

    # The trained directory is what eval.py loads (in a fresh process, as a user would).
    method = "rl" if env_id == "DirectNav-v0" else "raven"
    res = subprocess.run(
        [sys.executable, "eval.py", "--method", method, "--model", str(out), "--episodes", "1",
         "--delay", "0", "--scenario", "paper", "--json", str(tmp_path / "eval.json")],
        cwd=ROOT, capture_output=True, text=True, timeout=240, env=_env_with_project(),
    )
    assert res.returncode == 0, res.stderr[-3000:]
    result = json.loads((tmp_path / "eval.json").read_text())
    assert "Average Path Length" in res.stdout
    assert len(json.dumps(result)) > 100 and str(out) in json.dumps(result)


def test_train_py_rejects_bad_arguments(tmp_path):
    res = _run_train(["--env", "DirectNav-v0", "--env-kwargs", "[1]", "--out", str(tmp_path)])
    assert res.returncode != 0 and "--env-kwargs" in res.stderr
    res = _run_train(["--env", "Humanoid-v5"])
    assert res.returncode != 0 and "invalid choice" in res.stderr


@pytest.fixture(scope="module")
def train_cli():
    """train.py loaded as a module (its argument parsing and config building)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("train_cli", ROOT / "train.py")
    cli = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cli)
    return cli


@pytest.mark.parametrize("flag, key, value, bad, error", [
    ("--imitation-workers", "workers", 2, "0", r"imitation\.workers must be a positive int"),
    ("--dagger-rounds", "dagger_rounds", 4, "-1", r"imitation\.dagger_rounds must be an int >= 0"),
])
def test_train_py_imitation_flags_set_only_their_key(train_cli, flag, key, value, bad, error):
    cli = train_cli
    config = str(ROOT / "raven_gym/training/configs/RavenMeta-v0-reach-gaps-set.json")
    base = cli.build_config(cli.parse_args(["--config", config]))
    cfg = cli.build_config(cli.parse_args(["--config", config, flag, str(value)]))
    assert cfg.imitation == {**base.imitation, key: value} and base.imitation[key] != value
    with pytest.raises(ValueError, match=error):
        cli.build_config(cli.parse_args(["--config", config, flag, bad]))
    with pytest.raises(ValueError, match=f"{flag} needs a config with an imitation"):
        cli.build_config(cli.parse_args(["--env", "DirectNav-v0", flag, "2"]))


def test_train_py_resume_accepts_the_saved_flags_and_names_real_changes(train_cli, tmp_path):
    """A resumed run may repeat the flags it was started with (as a user re-running the
    command would); each flag that would change the saved config is named with both values."""
    cli = train_cli
    first = ["--env", "DirectNav-v0", "--algo", "ppo", "--n-envs", "4", "--seed", "3",
             "--delay", "0.02", "0.1", "--env-kwargs", '{"decimation": 5}']
    saved = cli.build_config(cli.parse_args(first))
    run = tmp_path / "run"
    again = [*first, "--resume", str(run), "--timesteps", str(saved.total_timesteps * 2)]
    cli.check_resume_flags(cli.parse_args(again), saved, run)  # the same flags: accepted
    cli.check_resume_flags(cli.parse_args(["--resume", str(run)]), saved, run)
    cli.check_resume_flags(cli.parse_args(["--resume", str(run), "--out", str(run)]), saved, run)
    for flags, named in (
        (["--seed", "4"], "seed: 3 -> 4"),
        (["--algo", "ppo", "--n-envs", "8"], "n_envs: 4 -> 8"),
        (["--delay", "0.05"], "env_kwargs.delay: [0.02, 0.1] -> 0.05"),
        (["--env-kwargs", '{"decimation": 4}'], "env_kwargs.decimation: 5 -> 4"),
        (["--env", "RavenMeta-v0"], 'env_id: "DirectNav-v0" -> "RavenMeta-v0"'),
        (["--out", str(tmp_path / "other")], "contradicts --resume"),
    ):
        with pytest.raises(ValueError, match=re.escape(named)):
            cli.check_resume_flags(cli.parse_args(["--resume", str(run), *flags]), saved, run)
    # --config: the file is read as for a fresh run and compared whole
    config = tmp_path / "c.json"
    config.write_text(json.dumps(saved.to_dict()))
    cli.check_resume_flags(cli.parse_args(["--resume", str(run), "--config", str(config)]),
                           saved, run)
    config.write_text(json.dumps({**saved.to_dict(), "n_envs": 2}))
    with pytest.raises(ValueError, match="n_envs: 4 -> 2"):
        cli.check_resume_flags(cli.parse_args(["--resume", str(run), "--config", str(config)]),
                               saved, run)


def test_train_py_teacher_kwargs_merges_into_the_teacher_only(train_cli):
    cli = train_cli
    config = str(ROOT / "raven_gym/training/configs/RavenMeta-v0-reach-gaps-set.json")
    base = cli.build_config(cli.parse_args(["--config", config]))
    cfg = cli.build_config(cli.parse_args(
        ["--config", config, "--teacher-kwargs", '{"r_base": 1.0, "gain": 0.25}']))
    want = {**base.imitation["teacher_kwargs"], "r_base": 1.0, "gain": 0.25}
    assert cfg.imitation["teacher_kwargs"] == want
    assert base.imitation["teacher_kwargs"]["r_base"] != 1.0
    assert {k: v for k, v in cfg.imitation.items() if k != "teacher_kwargs"} == {
        k: v for k, v in base.imitation.items() if k != "teacher_kwargs"}
    assert cfg.replace(imitation=base.imitation) == base
    with pytest.raises(ValueError, match="--teacher-kwargs must be a JSON object"):
        cli.build_config(cli.parse_args(["--config", config, "--teacher-kwargs", "[1]"]))
    with pytest.raises(ValueError, match=r"--teacher-kwargs.*r_base"):
        cli.build_config(cli.parse_args(
            ["--config", config, "--teacher-kwargs", '{"r_base": -1}']))
    with pytest.raises(ValueError, match=r"--teacher-kwargs.*radius_gain"):
        cli.build_config(cli.parse_args(
            ["--config", config, "--teacher-kwargs", '{"radius_gain": 1}']))
    with pytest.raises(ValueError, match="--teacher-kwargs needs a config with an imitation"):
        cli.build_config(cli.parse_args(["--env", "DirectNav-v0", "--teacher-kwargs", "{}"]))


@pytest.mark.slow
def test_short_training_beats_the_initial_policy(tmp_path):
    """The shipped easy task (no obstacles, goal 1.5-2.5 m away, 4 s episodes, reward 50 per
    metre of progress towards the goal, so return / 50 = metres closed)."""
    cfg = shipped_config("DirectNav-v0-easy")
    assert cfg.env_kwargs["reward_weights"]["progress"] == 50.0
    seeds = list(range(500, 510))
    env_kwargs = env_objects(cfg.env_kwargs)
    model = train(cfg, tmp_path / "run", progress_bar=False)
    trained = evaluate(load_policy(tmp_path / "run"), "DirectNav-v0", env_kwargs, seeds)
    # The initial policy: same architecture and seed, no training.
    th.manual_seed(cfg.seed)
    fresh = build_model(cfg, DummyVecEnv([make_env_fn("DirectNav-v0", env_kwargs)]))
    initial = evaluate(ActorPolicy.from_model(fresh), "DirectNav-v0", env_kwargs, seeds)
    # Trained: at least 0.3 m more progress on average, and better on most episodes.
    gain = trained["return"] - initial["return"]
    assert gain > 15.0, (trained["return"], initial["return"])
    better = sum(
        t["return"] > i["return"] + 5 for t, i in zip(trained["episodes"], initial["episodes"])
    )
    assert better >= 7, (trained["episodes"], initial["episodes"])
    assert model.num_timesteps >= cfg.total_timesteps


def test_init_from_copies_policy_and_normaliser_and_checks_the_source(tmp_path):
    import pickle

    import torch as th

    from raven_gym.training import train

    src = tmp_path / "src"
    # the "other backend": the source trains on a different env setting than the target
    a = train(_small("DirectNav-v0", total_timesteps=128, seed=3,
                     env_kwargs={**SHORT_ENV, "delay": 0.1}), src, progress_bar=False)
    dst = tmp_path / "dst"
    b = train(_small("DirectNav-v0", total_timesteps=0, seed=9, init_from=str(src)), dst,
              progress_bar=False)
    pa, pb = a.policy.state_dict(), b.policy.state_dict()
    assert pa.keys() == pb.keys()
    assert all(th.equal(pa[k], pb[k]) for k in pa)  # seed 9 alone would give other weights
    with (src / "vecnormalize.pkl").open("rb") as f:
        na = pickle.load(f)
    with (dst / "vecnormalize.pkl").open("rb") as f:
        nb = pickle.load(f)
    for key in na.obs_rms:  # the statistics went on from the source's (final eval adds none)
        np.testing.assert_array_equal(na.obs_rms[key].mean, nb.obs_rms[key].mean)
    meta = json.loads((dst / "config.json").read_text())
    assert meta["init_from"] == str(src) and meta["meta"]["init_from"]["steps"] >= 128
    wide = train(_small("DirectNav-v0", total_timesteps=0, seed=9, init_from=str(src),
                        init_log_std=-1.25), tmp_path / "wide", progress_bar=False)
    pw = wide.policy.state_dict()
    assert th.equal(pw["log_std"], th.full_like(pa["log_std"], -1.25))
    assert not th.equal(pa["log_std"], pw["log_std"])
    assert all(th.equal(pa[k], pw[k]) for k in pa if k != "log_std")
    with pytest.raises(ValueError, match="init_log_std needs init_from"):
        _small("DirectNav-v0", init_log_std=-1.0)
    assert "Initialised from" in (dst / "README.md").read_text()
    with pytest.raises(ValueError, match="does not exist"):
        train(_small("DirectNav-v0", init_from=str(tmp_path / "none")), tmp_path / "x",
              progress_bar=False)
    with pytest.raises(ValueError, match="trained on DirectNav-v0"):
        train(_small("RavenMeta-v0", imitation={}, init_from=str(src)), tmp_path / "y",
              progress_bar=False)
    with pytest.raises(ValueError, match="observation_space"):
        train(_small("DirectNav-v0", init_from=str(src), env_kwargs={**SHORT_ENV,
                     "num_obstacles": 2}), tmp_path / "z", progress_bar=False)
    with pytest.raises(ValueError, match="total_timesteps"):
        TrainConfig(total_timesteps=0)


def test_imitation_from_an_init_model_starts_from_its_policy_and_normaliser(tmp_path):
    """DAgger rounds on top of an existing student (``init_from`` + ``imitation``): with a fit
    that cannot move the weights (lr 1e-12), the warm-started policy is the source's, not the
    fresh network the same seed draws; the normaliser's sample count is the source's plus
    exactly the labelled steps (teacher rollouts + one DAgger round)."""
    import pickle

    from raven_gym.training import train

    src = tmp_path / "src"
    a = train(_small("DirectNav-v0", total_timesteps=128, seed=3), src, progress_bar=False)
    spec = {"teacher": "mpc_command", "teacher_kwargs": {"radius": 1.1}, "steps": 60,
            "epochs": 1, "learning_rate": 1e-12, "dagger_rounds": 1, "dagger_steps": 40,
            "loss": "nll"}
    cfg = _small("DirectNav-v0", total_timesteps=0, seed=9, imitation=spec)
    b = train(cfg.replace(init_from=str(src)), tmp_path / "dst", progress_bar=False)
    c = train(cfg, tmp_path / "fresh", progress_bar=False)
    pa, pb, pc = (m.policy.state_dict() for m in (a, b, c))
    assert max(float((pa[k] - pb[k]).abs().max()) for k in pa) < 1e-6
    assert max(float((pa[k] - pc[k]).abs().max()) for k in pa) > 1e-2
    with (src / "vecnormalize.pkl").open("rb") as f:
        na = pickle.load(f)
    with (tmp_path / "dst" / "vecnormalize.pkl").open("rb") as f:
        nb = pickle.load(f)
    for key in na.obs_rms:
        assert nb.obs_rms[key].count == pytest.approx(na.obs_rms[key].count + 60 + 40)
    meta = json.loads((tmp_path / "dst" / "config.json").read_text())["meta"]
    assert len(meta["imitation"]["dagger"]) == 1 and meta["init_from"]["dir"] == str(src)
    card = (tmp_path / "dst" / "README.md").read_text()
    assert "the warm start above began from them" in card


def test_resume_drops_history_logged_after_the_checkpoint(tmp_path):
    from raven_gym.training.runner import _truncate_history

    (tmp_path / "curves.jsonl").write_text(
        "".join(json.dumps({"step": s, "values": {"a": 1.0}}) + "\n" for s in (100, 200, 300))
    )
    (tmp_path / "eval.json").write_text(json.dumps([{"step": 200}, {"step": 300}]))
    _truncate_history(tmp_path, 200)
    steps = [json.loads(x)["step"] for x in (tmp_path / "curves.jsonl").read_text().splitlines()]
    assert steps == [100, 200]
    assert json.loads((tmp_path / "eval.json").read_text()) == [{"step": 200}]


def test_curriculum_config_selects_stages_and_validates():
    stages = [
        {"until": 100, "env_kwargs": {"scenario_config": {"num_obstacles": 0}, "sigma_pos": 0.0}},
        {"until": 300, "env_kwargs": {"scenario_config": {"start_goal_distance": [1.0, 3.0]}}},
    ]
    full = {"scenario_config": {"num_obstacles": 3, "clearance": 0.3}, "sigma_pos": 0.02}
    cfg = TrainConfig(env_id="DirectNav-v0", env_kwargs=full, curriculum=stages)
    assert [cfg.stage_at(s) for s in (0, 99, 100, 299, 300, 10**6)] == [0, 0, 1, 1, 2, 2]
    # Dict values are updated key by key, other keys replaced; the full task after the last.
    assert cfg.env_kwargs_at(0) == {
        "scenario_config": {"num_obstacles": 0, "clearance": 0.3}, "sigma_pos": 0.0}
    assert cfg.env_kwargs_at(299) == {
        "scenario_config": {"num_obstacles": 3, "clearance": 0.3,
                            "start_goal_distance": [1.0, 3.0]}, "sigma_pos": 0.02}
    assert cfg.env_kwargs_at(300) == full and cfg.env_kwargs == full
    for bad, match in (
        ({"until": 5}, "curriculum\\[0\\]"),
        ({"until": 0, "env_kwargs": {}}, "until"),
        ({"until": 5.0, "env_kwargs": {}}, "until"),
        ({"until": 5, "env_kwargs": []}, "env_kwargs"),
    ):
        with pytest.raises(ValueError, match=match):
            TrainConfig(curriculum=[bad])
    with pytest.raises(ValueError, match="strictly increasing"):
        TrainConfig(curriculum=[{"until": 5, "env_kwargs": {}}, {"until": 5, "env_kwargs": {}}])


def test_curriculum_switches_the_training_envs(tmp_path):
    """Stage 0: 0.5 s episodes (25 ticks) up to step 256; then the full task, 1 s (50 ticks).
    Episode lengths come from the envs' Monitor, independent of the curriculum code."""
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList

    from raven_gym.training.curriculum import CurriculumCallback, CurriculumState
    from raven_gym.training.runner import build_raw_venv, build_venv

    cfg = _small("DirectNav-v0", env_kwargs={"max_episode_seconds": 1.0},
                 curriculum=[{"until": 256, "env_kwargs": {"max_episode_seconds": 0.5}}])
    lengths: list[tuple[int, int]] = []

    class Lengths(BaseCallback):
        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "episode" in info:
                    lengths.append((self.num_timesteps, info["episode"]["l"]))
            return True

    venv = build_venv(cfg, cfg.seed)
    model = build_model(cfg, venv)
    curriculum = CurriculumCallback(cfg, venv, CurriculumState.start(cfg, 0, None),
                                    lambda stage, seed: build_raw_venv(cfg, seed, stage))
    model.learn(640, callback=CallbackList([curriculum, Lengths()]))
    before = [n for t, n in lengths if t <= 256]
    after = [n for t, n in lengths if t > 256]
    assert before and max(before) == 25, lengths
    assert after.count(50) >= 2 and max(after) == 50, lengths
    # Resuming inside the full task builds the full-task envs directly.
    assert curriculum.state.stage == 1 and curriculum.state.advances == [
        {"stage": 1, "step": 256, "reason": "until"}]
    resumed = build_venv(cfg, cfg.seed, stage=cfg.stage_at(300))
    assert [t.max_episode_seconds for t in resumed.get_attr("task")] == [1.0, 1.0]
    resumed.close()
    venv.close()


def test_every_shipped_config_and_curriculum_stage_builds_its_env():
    from raven_gym.training.config import shipped_configs

    for name in shipped_configs():
        cfg = shipped_config(name)
        for stage in range(len(cfg.curriculum) + 1):  # every stage, gated or not, then the task
            env = gym.make(cfg.env_id, **env_objects(cfg.env_kwargs_of(stage)))
            obs, _ = env.reset(seed=0)
            assert env.observation_space.contains(obs), (name, stage)
            env.close()


def test_curve_writer_compacts_the_recording_on_close(tmp_path):
    """Dumps logged live, seconds apart, each become a small chunk; ``close`` rewrites the
    recording from ``curves.jsonl`` so the same scalars take several times less space."""
    import time

    from raven_gym.training.logging import CurveWriter, read_curves

    writer = CurveWriter(tmp_path)
    for i in range(60):
        writer.write({f"train/k{j}": float(i * j) for j in range(20)}, {}, step=1024 * i)
        time.sleep(0.02)  # longer than the batcher's flush interval: one chunk per dump
    writer.rec.flush()
    live = (tmp_path / "train.rrd").stat().st_size
    writer.close()
    writer.close()  # idempotent
    closed = (tmp_path / "train.rrd").stat().st_size
    assert closed < live / 2, (live, closed)
    assert not list(tmp_path.glob("*.tmp"))
    steps = [r["step"] for r in read_curves(tmp_path / "curves.jsonl")]
    assert steps == [1024 * i for i in range(60)]
    _verify_rrd(tmp_path / "train.rrd")


def test_every_shipped_config_builds_its_policy():
    """Policy arguments of every shipped config are accepted (names in ``actor_exclude``
    resolved for the env: the previous command is entries 24-26); the DAgger recipes and their
    fine-tunes are mixtures that hide it."""
    import dataclasses

    from raven_gym.training.config import shipped_configs
    from raven_gym.training.runner import build_raw_venv

    for name in shipped_configs():
        cfg = dataclasses.replace(shipped_config(name), n_envs=1, vec_env="dummy", n_workers=1)
        venv = build_raw_venv(cfg, seed=0)
        try:
            model = build_model(cfg, venv)
        finally:
            venv.close()
        params = model.policy._get_constructor_parameters()
        assert params["action_dist"] == cfg.policy_kwargs.get("action_dist", "squashed"), name
        hides = cfg.policy_kwargs.get("actor_exclude", [])
        assert hides in ([], ["previous_command"]), name  # the only name shipped configs use
        assert params["actor_exclude"] == ((24, 25, 26) if hides else ()), name
        if name.startswith(("DirectNav-v0-dagger", "DirectNav-v0-finetune")):
            # the mixture recipes and the fine-tunes of their students
            assert params["action_dist"] == "mixture" and hides, name
        if cfg.policy_kwargs.get("actor_items") and cfg.env_id == "RavenMeta-v0":
            # "obstacles" on RavenMeta at K = 3: world 12-17, body 18-23, previous action 27-29
            assert params["actor_items"] == ((12, 13, 18, 19, 27), (14, 15, 20, 21, 28),
                                             (16, 17, 22, 23, 29)), name
            assert params["actor_items_mode"] == "equivariant", name
        elif cfg.policy_kwargs.get("actor_items"):
            # "obstacles" on DirectNav at K = 3: world 12-17, body 18-23 (no meta action)
            assert params["actor_items"] == ((12, 13, 18, 19), (14, 15, 20, 21),
                                             (16, 17, 22, 23)), name
            assert params["actor_items_mode"] == "invariant", name


def test_actor_items_names_resolve_for_the_env_and_bad_ones_are_named():
    from raven_gym.training.config import TrainConfig
    from raven_gym.training.runner import resolve_policy_kwargs

    kw = resolve_policy_kwargs(TrainConfig(env_id="RavenMeta-v0", env_kwargs={
        "num_obstacles": 2}, policy_kwargs={"actor_items": "obstacles"}))
    # K = 2: world 12-15, body 16-19, previous command 20-22, previous action 23-24
    assert kw["actor_items"] == [[12, 13, 16, 17, 23], [14, 15, 18, 19, 24]]
    with pytest.raises(ValueError, match=r"policy_kwargs\.actor_items.*'goals'"):
        resolve_policy_kwargs(TrainConfig(env_id="RavenMeta-v0",
                                          policy_kwargs={"actor_items": "goals"}))


def test_the_default_configs_run_ppo_from_the_first_step():
    """``train.py --algo ppo`` without ``--config`` runs no imitation warm start on either env;
    the shipped RAVEN recipe asks for one, and the run's first log line announces it."""
    from raven_gym.training.runner import start_lines

    for env_id in ("RavenMeta-v0", "DirectNav-v0"):
        assert default_config(env_id).imitation == {}
    recipe = shipped_config("RavenMeta-v0-reach-gaps-set")
    first = start_lines(recipe, imitating=True)[0]
    assert first.startswith("imitation warm start first") and "'heuristic'" in first
    assert f"{recipe.imitation['steps']:,} teacher-labelled steps" in first
    assert f"{recipe.imitation['dagger_rounds']} DAgger rounds" in first
    assert start_lines(default_config("DirectNav-v0"), imitating=False, start_step=5) == [
        "PPO: env steps 5 -> 5,000,000 on DirectNav-v0, 16 envs"]
    init = default_config("DirectNav-v0").replace(init_from="models/direct_nav_base")
    assert start_lines(init, imitating=False)[0] == (
        "PPO from the first step, starting from the policy and normaliser of "
        "models/direct_nav_base (init_from; no imitation warm start)")


def test_shipped_init_from_configs_fit_the_shipped_models():
    """A config that starts from a shipped model (``init_from``: the package's, or the
    experiments' fine-tuning recipes in docs/experiments/configs) builds a policy that the
    model's parameters load into, and an env whose spaces are the model's."""
    import dataclasses

    import torch

    from raven_gym.training.config import shipped_configs
    from raven_gym.training.runner import _check_init_from, _init_from, build_raw_venv

    checked = 0
    configs = {name: shipped_config(name) for name in shipped_configs()}
    for f in sorted((ROOT / "docs" / "experiments" / "configs").glob("*.json")):
        configs[f.stem] = load_config(f)
    for name, cfg in configs.items():
        if cfg.init_from is None:
            continue
        cfg = dataclasses.replace(cfg, n_envs=1, vec_env="dummy", n_workers=1,
                                  init_from=str(ROOT / cfg.init_from))
        src = _check_init_from(cfg)
        venv = build_raw_venv(cfg, seed=0)
        try:
            model = build_model(cfg, venv)
        finally:
            venv.close()
        _init_from(model, PPO, src / "model.zip", cfg.init_from)
        theirs = PPO.load(src / "model.zip", device="cpu").policy.state_dict()
        for k, v in model.policy.state_dict().items():
            assert torch.equal(v, theirs[k]), (name, k)
        checked += 1
    assert checked >= 1


def test_critic_warmup_fits_only_the_critic_then_everything():
    """``critic_warmup``: the updates within the first N env steps leave every actor parameter
    (and the log-std) as it was, bit for bit, while the critic moves; the next update moves
    the actor too. A negative or non-integer count is refused by name."""
    import torch
    from stable_baselines3.common.callbacks import CallbackList

    from raven_gym.training.runner import CriticWarmupCallback, build_venv

    cfg = _small("DirectNav-v0", critic_warmup=128)  # one update: 2 envs x 64 steps
    venv = build_venv(cfg, seed=0)
    try:
        model = build_model(cfg, venv)
        before = {k: v.detach().clone() for k, v in model.policy.named_parameters()}
        cb = CriticWarmupCallback(cfg.critic_warmup)
        model.learn(total_timesteps=128, callback=CallbackList([cb]))
        after = {k: v.detach().clone() for k, v in model.policy.named_parameters()}
        critic = [k for k in before if k.startswith(CriticWarmupCallback.CRITIC_PREFIXES)]
        actor = [k for k in before if k not in critic]
        assert critic and actor and "log_std" in actor
        assert all(torch.equal(before[k], after[k]) for k in actor)
        assert any(not torch.equal(before[k], after[k]) for k in critic)
        model.learn(total_timesteps=128, callback=CallbackList([cb]), reset_num_timesteps=False)
        moved = {k for k in actor
                 if not torch.equal(after[k], model.policy.state_dict()[k])}
        assert moved, "the actor must learn after the warm-up"
    finally:
        venv.close()
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="critic_warmup must be an int >= 0"):
            _small("DirectNav-v0", critic_warmup=bad)


def test_slot_shared_statistics_leave_the_profile_draw_of_the_critic_its_own():
    """Under a profile the critic is [actor, clean actor, draw]: the obstacle slots share their
    statistics in both halves, and the draw's entries keep per-entry statistics (each entry's
    own mean after the normaliser has seen data)."""
    from raven_gym.training.normalizer import SlotSharedRunningMeanStd
    from raven_gym.training.runner import build_venv

    cfg = _small("RavenMeta-v0", env_kwargs={**SHORT_ENV, "profile": "robust"},
                 normalize_obs_slots=True)
    venv = build_venv(cfg, seed=0)
    try:
        d = venv.observation_space["actor"].shape[0]
        c = venv.observation_space["critic"].shape[0]
        assert c > 2 * d
        rms = venv.obs_rms["critic"]
        assert isinstance(rms, SlotSharedRunningMeanStd) and rms.slots.max() < 2 * d
        venv.reset()
        for _ in range(20):
            venv.step(np.stack([venv.action_space.sample() for _ in range(venv.num_envs)]))
        draw = rms.mean[2 * d:]
        assert len(np.unique(np.round(draw, 12))) == len(draw)  # not pooled together
        for g in rms.slots.T:  # every column of the slots: one shared value
            assert np.all(rms.mean[g] == rms.mean[g[0]])
    finally:
        venv.close()


def test_gsde_runs_with_the_asymmetric_policy_and_is_refused_for_other_dists():
    """SB3's gSDE (``algo_kwargs.use_sde``): the clipped-Gaussian actor gets SB3's
    state-dependent noise, whose exploration matrix is resampled every ``sde_sample_freq``
    steps — so consecutive stochastic actions on one observation repeat within that window;
    the squashed and mixture heads refuse it by name."""
    from stable_baselines3.common.distributions import StateDependentNoiseDistribution

    from raven_gym.training.runner import build_venv

    cfg = _small("DirectNav-v0",
                 policy_kwargs={**default_config("DirectNav-v0").policy_kwargs,
                                **SMALL["policy_kwargs"], "action_dist": "clipped",
                                "log_std_init": -2.0},
                 algo_kwargs={**default_config("DirectNav-v0").algo_kwargs,
                              **SMALL["algo_kwargs"], "use_sde": True, "sde_sample_freq": 4})
    venv = build_venv(cfg, seed=0)
    try:
        model = build_model(cfg, venv)
        assert isinstance(model.policy.action_dist, StateDependentNoiseDistribution)
        model.learn(128)
        obs = venv.reset()
        model.policy.reset_noise(venv.num_envs)
        a1, _ = model.predict(obs, deterministic=False)
        a2, _ = model.predict(obs, deterministic=False)
        assert np.array_equal(a1, a2)  # same noise matrix until it is resampled
        model.policy.reset_noise(venv.num_envs)
        a3, _ = model.predict(obs, deterministic=False)
        assert not np.array_equal(a1, a3)
        bad = cfg.replace(policy_kwargs={**cfg.policy_kwargs, "action_dist": "squashed"})
        with pytest.raises(ValueError, match=r"use_sde .* needs action_dist 'clipped'"):
            build_model(bad, venv)
    finally:
        venv.close()
