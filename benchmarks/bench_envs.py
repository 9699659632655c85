#!/usr/bin/env python
"""Environment throughput of RavenMeta-v0 and DirectNav-v0 against gymnasium's Humanoid-v5,
measured in the same run, plus where the time of a RavenMeta-v0 step goes.

    python benchmarks/bench_envs.py [--steps 3000] [--rounds 3]

One process pinned to one core. Actions are random (seeded); episodes are reset when they end
(reset time included). Every case is measured ``--rounds`` times, interleaved with the
Humanoid-v5 reference, and the ratio of the summed times is reported (the machine's load then
hits both alike). The second table splits a RavenMeta-v0 step (random actions, training
defaults) into planner, reference, cf-MPC (fill + solve + fallbacks), controller glue (MPC radii,
info), physics (``mj_step``) and env (everything else: action decoding, delay FIFO, locomotion
bookkeeping and gait, estimator, observation, reward, info, metrics).

``--clock cpu`` times with the thread's CPU clock instead of the wall clock: on a machine shared
with other jobs, time the process spends preempted then counts for neither side.
``--checkout DIR`` benchmarks the raven_gym tree in DIR (default: this file's checkout), so two
trees can be compared with the same script.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import mujoco

_CHECKOUT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if "--checkout" in sys.argv:  # before the import below: which raven_gym tree to measure
    _CHECKOUT = os.path.abspath(sys.argv[sys.argv.index("--checkout") + 1])
sys.path.insert(0, _CHECKOUT)
import raven_gym  # noqa: E402

_clock = time.perf_counter


def _episode_runner(env_id: str, steps: int, seed: int, constant: bool, kwargs: dict):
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

    def run() -> float:
        t0 = _clock()
        for a in actions:
            *_, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        return _clock() - t0

    return env, run


def _timed(fn: Callable, totals: dict, key: str) -> Callable:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = _clock()
        try:
            return fn(*args, **kwargs)
        finally:
            totals[key] += _clock() - t0

    return wrapper


def raven_breakdown(steps: int, seed: int = 0) -> dict[str, float]:
    """Mean microseconds per RavenMeta-v0 step in each phase (random actions, defaults)."""
    import raven_gym.planning.controller as controller_module
    try:
        import raven_gym.robot.planar as base_module
    except ImportError:  # a tree from before the rename
        import raven_gym.robot.base as base_module

    totals: dict[str, float] = defaultdict(float)
    env, run = _episode_runner("RavenMeta-v0", steps, seed, False, {})
    ctrl = env.unwrapped.controller
    # The per-tick entry points (the trusted ones where the tree has them).
    plan_name = "plan_checked" if hasattr(ctrl.planner, "plan_checked") else "plan"
    setattr(ctrl.planner, plan_name, _timed(getattr(ctrl.planner, plan_name), totals, "planner"))
    ref_name = ("sample_reference" if hasattr(controller_module, "sample_reference")
                else "build_reference")
    saved_reference = getattr(controller_module, ref_name)
    setattr(controller_module, ref_name, _timed(saved_reference, totals, "reference"))
    mpc_name = "solve_trusted" if hasattr(ctrl.mpc, "solve_trusted") else "solve"
    setattr(ctrl.mpc, mpc_name, _timed(getattr(ctrl.mpc, mpc_name), totals, "mpc"))
    cmd_name = "command_checked" if hasattr(ctrl, "command_checked") else "command"
    setattr(ctrl, cmd_name, _timed(getattr(ctrl, cmd_name), totals, "controller"))

    class _Mujoco:  # the base backend's view of mujoco, with mj_step timed
        def __getattr__(self, name: str) -> Any:
            return getattr(mujoco, name)

        mj_step = staticmethod(_timed(mujoco.mj_step, totals, "physics"))

    saved = base_module.mujoco
    base_module.mujoco = _Mujoco()
    try:
        totals.clear()
        total = run()
    finally:
        base_module.mujoco = saved
        setattr(controller_module, ref_name, saved_reference)
    env.close()
    us = 1e6 / steps
    out = {
        "planner": totals["planner"] * us,
        "reference": totals["reference"] * us,
        "cf-MPC (fill, solve, result)": totals["mpc"] * us,
        "controller glue": (totals["controller"] - totals["planner"] - totals["reference"]
                            - totals["mpc"]) * us,
        "physics (mj_step)": totals["physics"] * us,
        "env (rest)": (total - totals["controller"] - totals["physics"]) * us,
    }
    out["total"] = total * us
    return out


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--clock", choices=("wall", "cpu"), default="wall")
    p.add_argument("--checkout", default=_CHECKOUT, help="raven_gym tree to measure")
    p.add_argument("--no-breakdown", action="store_true", help="skip the phase table")
    args = p.parse_args()
    global _clock
    _clock = time.thread_time if args.clock == "cpu" else time.perf_counter
    print(f"raven_gym from {os.path.dirname(raven_gym.__file__)}, clock {args.clock}")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    clean = {"delay": 0.0, "sigma_pos": 0.0, "sigma_psi": 0.0, "sigma_obs": 0.0}
    cases = (
        ("RavenMeta-v0, random actions, training defaults", "RavenMeta-v0", 0.6, False, {}),
        ("RavenMeta-v0, random actions, no delay/noise", "RavenMeta-v0", 0.6, False, clean),
        ("RavenMeta-v0, constant radii 1.15 m, training defaults", "RavenMeta-v0", 0.8, True, {}),
        ("DirectNav-v0, random actions, training defaults", "DirectNav-v0", 2.5, False, {}),
    )
    _, ref_run = _episode_runner("Humanoid-v5", args.steps, 0, False, {})
    runners = [(label, target, _episode_runner(env_id, args.steps, 0, constant, kw)[1])
               for label, env_id, target, constant, kw in cases]
    ref_time = 0.0
    times = [0.0] * len(runners)
    for _ in range(args.rounds):
        for i, (_, _, run) in enumerate(runners):
            ref_time += ref_run()
            times[i] += run()
    n = args.steps * args.rounds
    ref_sps = n * len(runners) / ref_time  # the reference ran once before every case
    print(f"| environment | steps/s | × Humanoid-v5 | target |  (one core, {args.steps} steps "
          f"x {args.rounds} rounds)")
    print("|---|---:|---:|---:|")
    print(f"| Humanoid-v5 (gymnasium, reference) | {ref_sps:,.0f} | 1.00 | — |")
    for (label, target, _), t in zip(runners, times):
        sps = n / t
        print(f"| {label} | {sps:,.0f} | {sps / ref_sps:.2f} | ≥ {target:.1f}× |")
    if args.no_breakdown:
        return
    print()
    phases = raven_breakdown(args.steps)
    total = phases.pop("total")
    print(f"| RavenMeta-v0 step phase | µs/step | share |  (random actions, {args.steps} steps)")
    print("|---|---:|---:|")
    for name, us in phases.items():
        print(f"| {name} | {us:.0f} | {100 * us / total:.0f} % |")
    print(f"| total | {total:.0f} | 100 % |")


if __name__ == "__main__":
    main()
