#!/usr/bin/env python
"""Locomotion throughput: control ticks per second of the ``base`` backend, one core.

    python benchmarks/bench_locomotion.py [--ticks 5000] [--obstacles 3] [--repeats 5]

One tick = slew + lag input + gait animation + ``mj_step(model, data, nstep=10)`` + contact
check (ctrl_dt 0.02 s, sim_dt 0.002 s). The same-run reference is a bare
``mj_step(model, data, nstep=10)`` of the same compiled model. Commands change every 50 ticks
(walk, side-step, turn), the obstacles stand away from the path so no contact solve is timed.
The best of ``--repeats`` runs is reported (least disturbed by other processes). Prints a
markdown table.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import mujoco
import numpy as np

from raven_gym.config import LocomotionConfig
from raven_gym.robot import make_locomotion


def pin_one_core() -> str:
    """Pin this process to one CPU (the first allowed); returns a description."""
    if not hasattr(os, "sched_setaffinity"):
        return "unpinned (no sched_setaffinity)"
    core = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {core})
    return f"core {core}"


def bench_ticks(ticks: int, obstacles: int, repeats: int) -> tuple[float, float, int]:
    """Best ticks/s of ``BaseLocomotion.step`` and of bare ``mj_step(nstep)`` on its model."""
    lo = make_locomotion(LocomotionConfig(), obstacles)
    # Obstacles on a far ring: present in collision detection, never touched.
    angles = np.linspace(0.0, 2.0 * np.pi, obstacles, endpoint=False)
    lo.set_obstacles(np.stack([200.0 * np.cos(angles), 200.0 * np.sin(angles)], axis=1))
    rng = np.random.default_rng(0)
    commands = np.array([[0.8, 0.0, 0.0], [0.3, 0.4, 0.0], [0.5, 0.0, 0.8], [-0.3, -0.2, -0.5]])

    def run_loco() -> float:
        lo.reset(np.zeros(3), rng)
        t0 = time.perf_counter()
        for k in range(ticks):
            if k % 50 == 0:
                lo.set_command(commands[(k // 50) % len(commands)])
            lo.step()
        return ticks / (time.perf_counter() - t0)

    model, data = lo.model, lo.data
    nstep = lo.n_substeps

    def run_bare() -> float:
        lo.reset(np.zeros(3), rng)
        data.ctrl[:] = commands[0]
        t0 = time.perf_counter()
        for _ in range(ticks):
            mujoco.mj_step(model, data, nstep=nstep)
        return ticks / (time.perf_counter() - t0)

    run_loco()  # warm-up
    run_bare()
    best_loco = best_bare = 0.0
    for _ in range(repeats):  # interleaved, so both see the same machine state
        best_loco = max(best_loco, run_loco())
        best_bare = max(best_bare, run_bare())
    return best_loco, best_bare, nstep


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=5000, help="control ticks per run")
    parser.add_argument("--obstacles", type=int, default=3, help="K obstacle cylinders")
    parser.add_argument("--repeats", type=int, default=5, help="runs; the best is reported")
    args = parser.parse_args()
    where = pin_one_core()
    loco, bare, nstep = bench_ticks(args.ticks, args.obstacles, args.repeats)
    print(
        f"MuJoCo {mujoco.__version__}, Python {platform.python_version()}, {where}, "
        f"K = {args.obstacles}, {args.ticks} ticks x best of {args.repeats}\n"
    )
    print("| what | ticks/s | µs/tick | ratio to bare mj_step |")
    print("|---|---:|---:|---:|")
    print(
        f"| BaseLocomotion.step ({nstep} substeps) | {loco:,.0f} | {1e6 / loco:.1f} | "
        f"{loco / bare:.2f} |"
    )
    print(f"| bare mj_step(nstep={nstep}), same model | {bare:,.0f} | {1e6 / bare:.1f} | 1.00 |")


if __name__ == "__main__":
    main()
