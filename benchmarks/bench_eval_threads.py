#!/usr/bin/env python
"""Evaluation of a learned policy in parallel processes: torch's default threads against one.

    python benchmarks/bench_eval_threads.py [--model models/raven_meta_base] [--episodes 3]
                                            [--processes 2]

``--processes`` spawned processes each run the same ``--episodes`` seeded RavenMeta-v0 episodes
(delay 0.06 s, training noise) with ``LearnedPolicy``: once with ``torch_threads=None`` (torch's
default, one intra-op thread per core) and once with ``torch_threads=1`` (the default of
``LearnedPolicy``), which is how ``eval.py`` and ``docs/make_results.py``'s workers run. Reported:
each case's episode-loop wall time (the slowest process; imports and loading excluded) and
their ratio. The actions are the same in
both cases (checked), so the difference is only the threads' contention.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


def _episodes(args: tuple[str, int, int | None]) -> tuple[float, float]:
    model, episodes, threads = args
    import gymnasium as gym

    import raven_gym  # noqa: F401
    from raven_gym.evaluation.methods import LearnedPolicy
    from raven_gym.evaluation.runner import setting_env_kwargs

    method = LearnedPolicy(model, "RavenMeta-v0", torch_threads=threads)
    kwargs = {**setting_env_kwargs(sigmas=(0.02, 0.02, 0.02)), **method.env_kwargs()}
    env = gym.make("RavenMeta-v0", **kwargs, delay=0.06)
    checksum = 0.0
    t0 = time.perf_counter()
    for seed in range(300_000, 300_000 + episodes):
        obs, info = env.reset(seed=seed)
        method.reset(env, info)
        while True:
            action = method.act(obs, env)
            checksum += float(action.sum())
            obs, _, term, trunc, info = env.step(action)
            if term or trunc:
                break
    env.close()
    return time.perf_counter() - t0, checksum


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", default=os.path.join(ROOT, "models", "raven_meta_base"))
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--processes", type=int, default=2)
    a = p.parse_args()
    ctx = multiprocessing.get_context("spawn")
    walls = {}
    sums = {}
    for label, threads in (("torch default", None), ("1 thread", 1)):
        with ctx.Pool(a.processes) as pool:
            pool.map(int, range(a.processes))  # workers started before the clock
            out = pool.map(_episodes, [(a.model, a.episodes, threads)] * a.processes)
        walls[label] = max(t for t, _ in out)
        sums[label] = [c for _, c in out]
        print(f"{label:14s} {a.processes} processes x {a.episodes} episodes: "
              f"{walls[label]:.2f} s (slowest process's episode loop)")
    if sums["torch default"] != sums["1 thread"]:
        raise SystemExit("the actions differ between the two cases")
    print(f"ratio (torch default / 1 thread): {walls['torch default'] / walls['1 thread']:.1f}x"
          f" (os.cpu_count() = {os.cpu_count()})")


if __name__ == "__main__":
    main()
