#!/usr/bin/env python
"""Imitation rollouts in parallel processes (``imitation.workers``) against the serial loop.

    python benchmarks/bench_imitation_workers.py [--steps 3000] [--workers 2] [--dagger]

Collects ``--steps`` teacher-labelled ``DirectNav-v0`` steps with the shipped base recipe's
teacher and env (``DirectNav-v0-dagger-fallweight-24.json``: ``mpc_command`` 1.1 m, lookahead
4, commands at 10 Hz, training delay and noise), once serially and once with ``--workers``
processes, in the same process one after the other. ``--dagger``: a DAgger round instead
(an untrained student of the recipe's architecture acts, the teacher labels). Reported: both
wall times (the parallel one includes starting its processes, as every round pays it) and
their ratio. The two datasets are checked to be equal.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--dagger", action="store_true")
    a = p.parse_args()

    import torch as th

    from raven_gym.training.config import load_config
    from raven_gym.training.imitation import Student, collect
    from raven_gym.training.runner import build_model, build_venv, env_objects

    th.set_num_threads(1)
    cfg = load_config(os.path.join(ROOT, "docs", "experiments", "configs",
                                   "DirectNav-v0-dagger-fallweight-24.json"))
    env_kwargs = env_objects(cfg.env_kwargs)
    actor = None
    if a.dagger:
        venv = build_venv(cfg.replace(n_envs=1), seed=0)
        actor = Student(build_model(cfg.replace(n_envs=1), venv).policy, venv)
    walls, data = {}, {}
    for label, workers in (("serial", 1), (f"{a.workers} workers", a.workers)):
        spec = {**cfg.imitation, "workers": workers}
        t0 = time.perf_counter()
        data[label] = collect(cfg.env_id, env_kwargs, spec, seed=0, actor=actor, steps=a.steps)
        walls[label] = time.perf_counter() - t0
        print(f"{label:10s} {a.steps} {'DAgger' if a.dagger else 'teacher'} steps: "
              f"{walls[label]:.1f} s ({a.steps / walls[label]:.0f} steps/s)")
    s, q = data.values()
    if not (np.array_equal(s.actions, q.actions)
            and all(np.array_equal(s.obs[k], q.obs[k]) for k in s.obs)):
        raise SystemExit("the two datasets differ")
    first, second = walls.values()
    print(f"ratio (serial / {a.workers} workers): {first / second:.2f}x "
          f"(os.cpu_count() = {os.cpu_count()})")


if __name__ == "__main__":
    main()
