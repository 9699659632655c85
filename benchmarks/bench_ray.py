#!/usr/bin/env python
"""What ``--vec-env ray`` costs against ``sharded`` and ``dummy`` on this machine (one run), and
a projection of rollout steps/s on N machines from the measured per-step and per-round-trip
costs.

    unshare -n sh -c 'ip link set lo up && python benchmarks/bench_ray.py'   # as root
    python benchmarks/bench_ray.py --env RavenMeta-v0 --n-envs 8 --steps 400

Rows: env steps/s of the same ``n_envs`` envs with random actions (no learning) stepped by
``dummy`` (one process), ``sharded`` (``n_workers`` processes, pipes) and ``ray``
(``n_workers`` actors on a local Ray); the ratio of each to ``dummy``. Then the costs the
projection uses: ``t_env`` (one env step, in the dummy row), ``t_rt`` (one Ray actor round trip
carrying a shard's actions and observations, measured with a no-op actor returning arrays of
the same size) and ``t_policy(B)`` (the driver's batched policy forward for B envs). Projection,
for N machines of C cores each running one shard of E envs per core (B = N C E):
``steps/s = B / (E t_env + t_rt + t_policy(B))`` — the shards step in parallel, the driver
waits for the slowest round trip, then acts for all B. The machine is shared: compare ratios.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch as th

import raven_gym  # noqa: F401
from raven_gym.training.vec_env import make_vec_env


def rate(venv, steps: int) -> float:
    venv.seed(0)
    venv.reset()
    rng = np.random.default_rng(0)
    shape = (venv.num_envs, *venv.action_space.shape)
    acts = [rng.uniform(-1, 1, shape).astype(np.float32) for _ in range(steps)]
    venv.step(acts[0])  # warm-up
    t0 = time.perf_counter()
    for a in acts:
        venv.step(a)
    return steps * venv.num_envs / (time.perf_counter() - t0)


def round_trip(obs_bytes: int, act_bytes: int, n: int = 300) -> float:
    import ray

    @ray.remote(num_cpus=0)
    class Echo:
        def __init__(self, size: int) -> None:
            self.out = np.zeros(size, dtype=np.uint8)

        def step(self, actions: np.ndarray) -> np.ndarray:
            return self.out

    echo = Echo.remote(obs_bytes)
    act = np.zeros(act_bytes, dtype=np.uint8)
    ray.get(echo.step.remote(act))
    t0 = time.perf_counter()
    for _ in range(n):
        ray.get(echo.step.remote(act))
    dt = (time.perf_counter() - t0) / n
    ray.kill(echo)
    return dt


def policy_time(obs_dim: int, batch: int, n: int = 200) -> float:
    th.set_num_threads(1)
    net = th.nn.Sequential(th.nn.Linear(obs_dim, 512), th.nn.SiLU(), th.nn.Linear(512, 256),
                           th.nn.SiLU(), th.nn.Linear(256, 128), th.nn.SiLU(),
                           th.nn.Linear(128, 3))
    x = th.zeros(batch, obs_dim)
    with th.no_grad():
        net(x)
        t0 = time.perf_counter()
        for _ in range(n):
            net(x)
    return (time.perf_counter() - t0) / n


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default="DirectNav-v0")
    p.add_argument("--n-envs", type=int, default=8)
    p.add_argument("--n-workers", type=int, default=2)
    p.add_argument("--steps", type=int, default=1000, help="VecEnv steps per row")
    a = p.parse_args()
    from raven_gym.cluster import connect

    ray = connect(num_cpus=a.n_workers)
    rows = {}
    for kind in ("dummy", "sharded", "ray"):
        venv = make_vec_env(a.env, {}, a.n_envs, kind, a.n_workers)
        try:
            rows[kind] = rate(venv, a.steps)
            obs = venv.reset()
        finally:
            venv.close()
    obs_bytes = sum(v.nbytes for v in obs.values()) // a.n_envs
    obs_dim = obs["actor"].shape[1]
    per_shard = a.n_envs // a.n_workers
    t_env = 1.0 / rows["dummy"]
    t_rt = round_trip(obs_bytes * per_shard + 64 * per_shard, 12 * per_shard)
    print(f"{a.env}, {a.n_envs} envs, {a.n_workers} workers, {a.steps} VecEnv steps per row "
          f"(ray {ray.__version__})\n")
    print("| vec_env | env steps/s | vs dummy |\n|---|---|---|")
    for kind, r in rows.items():
        print(f"| {kind} | {r:,.0f} | {r / rows['dummy']:.2f}x |")
    print(f"\nt_env {t_env * 1e3:.3f} ms per env step; t_rt {t_rt * 1e3:.3f} ms per round trip "
          f"of a {per_shard}-env shard ({obs_bytes * per_shard / 1024:.1f} KiB back)")
    print("\nProjection, E = 4 envs per core, one shard per core:\n")
    print("| machines x cores | envs B | t_policy(B) ms | rollout steps/s |\n|---|---|---|---|")
    e = 4
    for n_machines, cores in ((1, 2), (1, 16), (4, 16), (16, 16), (64, 16)):
        b = n_machines * cores * e
        tp = policy_time(obs_dim, b)
        sps = b / (e * t_env + t_rt + tp)
        print(f"| {n_machines} x {cores} | {b} | {tp * 1e3:.2f} | {sps:,.0f} |")


if __name__ == "__main__":
    main()
