#!/usr/bin/env python
"""Environment throughput: steps per second of RavenMeta-v0 and DirectNav-v0, single process,
one core, with gymnasium's Humanoid-v5 measured in the same run as the reference.

    python benchmarks/bench_envs.py [--steps 3000]

Actions are random (seeded); episodes are reset when they end (reset time included). Prints a
markdown table with the steps/s and the ratio to Humanoid-v5.
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym

import raven_gym  # noqa: F401


def steps_per_second(
    env_id: str, steps: int, seed: int = 0, constant: bool = False, **kwargs: object
) -> float:
    """Steps/s with seeded random actions (``constant``: the zero action every step)."""
    env = gym.make(env_id, **kwargs)
    env.action_space.seed(seed)
    env.reset(seed=seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    if constant:
        actions = [a * 0 for a in actions]
    for a in actions[:50]:  # warm-up (solver set-up, caches)
        *_, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    t0 = time.perf_counter()
    for a in actions:
        *_, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    dt = time.perf_counter() - t0
    env.close()
    return steps / dt


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=3000)
    args = p.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    rows = []
    ref = steps_per_second("Humanoid-v5", args.steps)
    rows.append(("Humanoid-v5 (gymnasium, reference)", ref, None))
    clean = {"delay": 0.0, "sigma_pos": 0.0, "sigma_psi": 0.0, "sigma_obs": 0.0}
    cases = (
        ("RavenMeta-v0, random actions, training defaults", "RavenMeta-v0", 1500, False, {}),
        ("RavenMeta-v0, random actions, no delay/noise", "RavenMeta-v0", 1500, False, clean),
        ("RavenMeta-v0, constant radii 1.15 m, training defaults", "RavenMeta-v0", 1500, True, {}),
        ("DirectNav-v0, random actions, training defaults", "DirectNav-v0", 4000, False, {}),
    )
    for label, env_id, target, constant, kwargs in cases:
        sps = steps_per_second(env_id, args.steps, constant=constant, **kwargs)
        rows.append((label, sps, target))
    print(f"| environment | steps/s | × Humanoid-v5 | target |  (one core, {args.steps} steps)")
    print("|---|---:|---:|---:|")
    for label, sps, target in rows:
        tgt = f"≥ {target:,}" if target else "—"
        print(f"| {label} | {sps:,.0f} | {sps / ref:.2f} | {tgt} |")


if __name__ == "__main__":
    main()
