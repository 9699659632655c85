#!/usr/bin/env python
"""Speed of the environments with moving obstacles against the same env with static ones,
measured in the same run.

    python benchmarks/bench_motion.py [--steps 2000] [--rounds 3] [--clock cpu]

For each env id, ``obstacle_motion`` ``"constant_velocity"`` and ``"pursuit"`` are timed
against ``"static"`` (random seeded actions, resets included, one process), every case
``--rounds`` times interleaved with the static reference; the ratio of the summed times is
reported as static time / moving time (1.0: as fast; the goal is >= 0.8 for RavenMeta-v0).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_envs


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--clock", choices=("wall", "cpu"), default="wall")
    a = p.parse_args()
    if a.clock == "cpu":
        bench_envs._clock = time.thread_time
    print(f"{a.steps} steps x {a.rounds} rounds, {a.clock} clock")
    print("| env | motion | steps/s | static steps/s | speed vs static |")
    print("|---|---|---|---|---|")
    for env_id in ("RavenMeta-v0", "DirectNav-v0"):
        _, ref = bench_envs._episode_runner(env_id, a.steps, 0, False, {})
        for motion in ("constant_velocity", "pursuit"):
            _, run = bench_envs._episode_runner(env_id, a.steps, 0, False,
                                                {"obstacle_motion": motion})
            t_ref = t_run = 0.0
            for _ in range(a.rounds):
                t_ref += ref()
                t_run += run()
            n = a.steps * a.rounds
            print(f"| {env_id} | {motion} | {n / t_run:,.0f} | {n / t_ref:,.0f} | "
                  f"{t_ref / t_run:.2f}x |")


if __name__ == "__main__":
    main()
