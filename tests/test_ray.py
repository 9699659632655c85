"""Ray: env shards as actors on a real two-node cluster (``ray.cluster_utils.Cluster`` on this
machine), against ``DummyVecEnv`` and serial runs as the oracle; a killed actor replaced and its
envs re-seeded; clear errors for an unreachable address and a missing extra.

Every test here that starts Ray is marked ``ray`` and runs only in a loopback-only network
namespace (``tests/conftest.py``), so Ray binds 127.0.0.1 and nothing leaves the machine."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from stable_baselines3.common.vec_env import DummyVecEnv

from raven_gym.training.vec_env import make_env_fn

ROOT = Path(__file__).resolve().parents[1]
ENV_KW = {"max_episode_seconds": 1.0, "decimation": 5}


@pytest.fixture(scope="module")
def cluster():
    """Two Ray nodes of one CPU each on this machine; the driver connected to the head."""
    ray = pytest.importorskip("ray")
    from ray.cluster_utils import Cluster

    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    c.add_node(num_cpus=1)
    c.wait_for_nodes()
    ray.init(address=c.address, log_to_driver=False)
    yield c
    ray.shutdown()
    c.shutdown()


def _fns(n, env_id="DirectNav-v0"):
    return [make_env_fn(env_id, ENV_KW) for _ in range(n)]


def _rollout(venv, steps, seed):
    venv.seed(seed)
    obs = venv.reset()
    rng = np.random.default_rng(0)
    out = [obs]
    for _ in range(steps):
        act = rng.uniform(-1, 1, size=(venv.num_envs, *venv.action_space.shape))
        obs, rew, done, infos = venv.step(act.astype(np.float32))
        out.append((obs, rew, done, [sorted(i) for i in infos]))
    return out


def _same(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b)
    return a == b


@pytest.mark.ray
def test_shards_on_both_nodes_give_the_dummy_transitions(cluster):
    from raven_gym.training.ray_vec_env import RayVecEnv

    venv = RayVecEnv(_fns(4), n_workers=2)
    try:
        assert len(set(venv.nodes)) == 2  # SPREAD: one shard per node
        assert {n["NodeID"] for n in __import__("ray").nodes() if n["Alive"]} == set(venv.nodes)
        ours = _rollout(venv, 25, seed=7)  # 25 steps of 1 s episodes: several resets
        assert venv.get_attr("num_obstacles") == [3, 3, 3, 3]
    finally:
        venv.close()
    dummy = DummyVecEnv(_fns(4))
    theirs = _rollout(dummy, 25, seed=7)
    dummy.close()
    assert _same(ours, theirs)
    assert any(step[2].any() for step in ours[1:])  # episodes did end inside the window


@pytest.mark.ray
def test_training_on_the_cluster_equals_dummy_bit_for_bit(cluster, tmp_path):
    import torch as th

    from raven_gym.training import default_config, train

    base = default_config("DirectNav-v0")
    cfg = base.replace(
        policy_kwargs={**base.policy_kwargs, "actor_arch": [16], "critic_arch": [16]},
        algo_kwargs={**base.algo_kwargs, "n_steps": 32, "batch_size": 64, "n_epochs": 2},
        env_kwargs=ENV_KW, n_envs=4, n_workers=2, eval_episodes=1, eval_every=0,
        checkpoint_every=0, total_timesteps=256,
    )
    models = {}
    for kind in ("dummy", "ray"):
        models[kind] = train(cfg.replace(vec_env=kind), tmp_path / kind, progress_bar=False)
    a, b = (models[k].policy.state_dict() for k in ("dummy", "ray"))
    assert a.keys() == b.keys()
    assert all(th.equal(a[k], b[k]) for k in a)


def _wait_until_dead(handle, timeout: float = 60.0) -> None:
    """Block until the killed actor ``handle`` no longer answers (``ray.kill`` is
    asynchronous: a call made at once may still be served)."""
    import time

    import ray

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            ray.get(handle.spaces.remote(), timeout=10)
        except ray.exceptions.RayActorError:
            return
        except ray.exceptions.GetTimeoutError:
            continue
        time.sleep(0.05)
    raise AssertionError(f"the killed actor still answers after {timeout:g} s")


@pytest.mark.ray
def test_a_killed_actor_is_replaced_and_its_envs_reseeded(cluster):
    import ray

    from raven_gym.training.ray_vec_env import RESTART_SEED_STRIDE, RayVecEnv

    venv = RayVecEnv(_fns(4), n_workers=2)
    try:
        venv.seed(100)
        venv.reset()
        act = np.zeros((4, 3), dtype=np.float32)
        before, _, _, _ = venv.step(act)
        ray.kill(venv.actor_handles()[1], no_restart=True)
        _wait_until_dead(venv.actor_handles()[1])  # ray.kill returns before the actor is gone
        obs, rew, done, infos = venv.step(act)
        # shard 1 (envs 2, 3) ended as truncated episodes at their last observation
        assert done.tolist() == [False, False, True, True] and rew[2:].tolist() == [0.0, 0.0]
        for i in (2, 3):
            assert infos[i]["TimeLimit.truncated"] and infos[i]["worker_restarted"] == 1
            assert _same(infos[i]["terminal_observation"],
                         {k: v[i] for k, v in before.items()})
        assert venv.restarts == [{"shard": 1, "envs": [2, 3], "replacement": 1,
                                  "seed": 100 + 2 + RESTART_SEED_STRIDE, "error":
                                  venv.restarts[0]["error"], "step_count": 1}]
        # the new envs start the episodes a fresh env seeded so would start
        fresh = DummyVecEnv(_fns(2))
        fresh.seed(100 + 2 + RESTART_SEED_STRIDE)
        want = fresh.reset()
        fresh.close()
        assert _same({k: v[2:] for k, v in obs.items()}, want)
        venv.step(act)  # and the run goes on
    finally:
        venv.close()


@pytest.mark.ray
def test_training_goes_on_after_an_actor_is_killed(cluster, tmp_path):
    import ray
    from stable_baselines3.common.callbacks import BaseCallback

    from raven_gym.training import default_config, runner

    class KillOnce(BaseCallback):
        def _on_step(self):
            if self.num_timesteps == 40:
                ray.kill(self.training_env.unwrapped.actor_handles()[0], no_restart=True)
            return True

    base = default_config("DirectNav-v0")
    cfg = base.replace(
        policy_kwargs={**base.policy_kwargs, "actor_arch": [16], "critic_arch": [16]},
        algo_kwargs={**base.algo_kwargs, "n_steps": 32, "batch_size": 64, "n_epochs": 1},
        env_kwargs=ENV_KW, n_envs=2, n_workers=2, vec_env="ray", eval_episodes=1,
        eval_every=0, checkpoint_every=0, total_timesteps=128,
    )
    venv = runner.build_venv(cfg, seed=0)
    model = runner.build_model(cfg, venv)
    restarts = runner.WorkerRestartCallback()
    model.learn(128, callback=[KillOnce(), restarts])
    assert model.num_timesteps == 128
    assert [r["shard"] for r in venv.unwrapped.restarts] == [0] and restarts.seen == 1
    venv.close()


@pytest.mark.ray
def test_an_unreachable_address_fails_fast_naming_it(tmp_path):
    """As a user would: train.py in a fresh process (no Ray running), a closed loopback port."""
    from raven_gym.cluster import check_reachable

    t0 = time.perf_counter()
    res = subprocess.run(
        [sys.executable, "train.py", "--env", "DirectNav-v0", "--vec-env", "ray",
         "--ray-address", "127.0.0.1:1", "--timesteps", "64", "--out", str(tmp_path / "r")],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    assert res.returncode != 0
    assert "cannot reach the Ray cluster at '127.0.0.1:1'" in res.stderr, res.stderr[-2000:]
    assert time.perf_counter() - t0 < 60.0  # the import of torch/SB3 is most of it
    with pytest.raises(ValueError, match="must be host:port"):
        check_reachable("nonsense")


def test_vec_env_ray_without_the_extra_says_how_to_install(monkeypatch):
    from raven_gym.training.vec_env import make_vec_env

    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(ImportError, match=r"vec_env='ray' needs Ray.*pip install -e \"\.\[ray\]\""):
        make_vec_env("DirectNav-v0", ENV_KW, 2, "ray", 2)


def _node_of(_):
    import ray

    return ray.get_runtime_context().get_node_id()


@pytest.mark.ray
def test_evaluation_pool_spans_both_nodes_and_equals_serial(cluster, tmp_path):
    import ray

    from raven_gym.evaluation.distributed import ray_pool, run_evaluation
    from raven_gym.evaluation.runner import Evaluation, setting_env_kwargs
    from raven_gym.results.jobs import Job, mpc_spec, run_jobs, shared_pool, worker_pool

    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # _node_of, by value
    with ray_pool(workers=2) as pool:
        assert len(set(pool.map(_node_of, range(8)))) == 2  # one pool process per node
        # eval.py's path: Method objects pickled to the pool, the first episode run here
        methods = [mpc_spec(1.0).build(), mpc_spec(1.2).build()]
        ev = Evaluation(methods, [0.06], episodes=6, seed=300, env_kwargs=setting_env_kwargs())
        assert run_evaluation(ev, pool, local_episodes=1, chunk=2)
        # make_results' path: jobs on the shared pool
        jobs = [Job.make(mpc_spec(1.0), ev.columns[0].env_kwargs, range(300, 306))]
        with shared_pool(pool), worker_pool(2) as p:
            assert p is pool
            pooled = run_jobs(jobs, workers=2, chunk=2, pool=p)
    serial = Evaluation([mpc_spec(1.0).build(), mpc_spec(1.2).build()], [0.06], episodes=6,
                        seed=300, env_kwargs=setting_env_kwargs())
    serial.run()
    for a, b in zip(ev.columns, serial.columns):
        assert a.seeds == b.seeds == list(range(300, 306))
        assert [r.metrics.as_dict() for r in a.results] == [r.metrics.as_dict()
                                                             for r in b.results]
    assert [r.metrics.as_dict() for r in pooled[0]] == [r.metrics.as_dict()
                                                        for r in serial.columns[0].results]


@pytest.mark.ray
def test_eval_py_with_ray_address_equals_the_serial_run(cluster, tmp_path):
    """As a user would: eval.py --ray-address (the two-node cluster) against plain eval.py."""
    import json

    args = ["eval.py", "--method", "mpc", "raven", "--episodes", "4", "--delay", "0.06",
            "--seed", "900"]
    out = {}
    for name, extra in (("ray", ["--ray-address", cluster.address, "--workers", "2"]),
                        ("serial", [])):
        res = subprocess.run([sys.executable, *args, *extra, "--json",
                              str(tmp_path / f"{name}.json")], cwd=ROOT, capture_output=True,
                             text=True, timeout=300)
        assert res.returncode == 0, res.stderr[-3000:]
        out[name] = json.loads((tmp_path / f"{name}.json").read_text())["columns"]
    assert out["ray"] == out["serial"]


@pytest.mark.ray
def test_a_sweep_runs_its_trials_on_the_cluster_and_writes_their_run_directories(
        cluster, tmp_path):
    import ray
    import torch as th

    from raven_gym.training import default_config, train
    from raven_gym.training.sweep import run_sweep

    base = default_config("DirectNav-v0")
    base = base.replace(
        policy_kwargs={**base.policy_kwargs, "actor_arch": [16], "critic_arch": [16]},
        algo_kwargs={**base.algo_kwargs, "n_steps": 32, "batch_size": 32, "n_epochs": 1},
        env_kwargs=ENV_KW, n_envs=1, vec_env="dummy", eval_episodes=1, eval_every=0,
        checkpoint_every=0, total_timesteps=64,
    )
    grid = {"algo_kwargs.learning_rate": [1e-3]}
    rows = run_sweep(base, [0, 1], grid, tmp_path / "sweep", log=lambda s: None)
    assert [r["trial"] for r in rows] == ["learning_rate=0.001_seed0", "learning_rate=0.001_seed1"]
    alive = {n["NodeID"] for n in ray.nodes() if n["Alive"]}
    assert {r["node"] for r in rows} <= alive
    for r in rows:
        run = tmp_path / "sweep" / r["trial"]
        for name in ("model.zip", "vecnormalize.pkl", "config.json", "eval.json", "README.md"):
            assert (run / name).is_file(), (r["trial"], name)
        assert r["step"] == 64 and r["success_rate"] is not None
    # the trial is the run train() makes here with the same config, bit for bit
    from stable_baselines3 import PPO

    local = train(base.replace(seed=1, algo_kwargs={**base.algo_kwargs, "learning_rate": 1e-3}),
                  tmp_path / "local", progress_bar=False)
    remote = PPO.load(tmp_path / "sweep" / rows[1]["trial"] / "model.zip", device="cpu")
    a, b = local.policy.state_dict(), remote.policy.state_dict()
    assert all(th.equal(a[k], b[k]) for k in a)
    summary = (tmp_path / "sweep" / "summary.md").read_text()
    assert "learning_rate=0.001_seed1" in summary and "Mean over seeds" in summary
    # a second call finds both trials done and runs nothing
    again = run_sweep(base, [0, 1], grid, tmp_path / "sweep", log=lambda s: None)
    assert [r.get("node") for r in again] == [None, None]
