#!/usr/bin/env python
"""The ``legged`` backend: velocity tracking, robustness and speed, with same-run baselines.

    python benchmarks/bench_legged.py [--reference PATH.onnx] [--seeds 20] [--seconds 60]

1. **Tracking**: 10 s from rest per command (the backend slews the command at (1, 1, 2) /s),
   shipped policy and the reference policy (ONNX, needs onnxruntime) side by side in this run.
   Achieved mean body velocity over t in [2, 10] s, yaw drift (heading change over the 10 s for
   the translation rows, heading error against wz t for the turning rows), falls. "ok": every
   axis within max(10 % of the command, 0.05) of the command.
2. **Robustness**: ``--seeds`` x ``--seconds`` of random command sequences with the MPC's
   bounds (vx in [-0.5, 1], |vy| <= 0.5, |wz| <= 1; piecewise constant targets and ramps; the
   backend's slew (1, 1, 2) /s) and a per-seed command delay U(0, 0.08) s (a FIFO of ticks):
   falls, mean |velocity error|.
3. **Speed** (one pinned core): control ticks/s of the backend (10 substeps + observation +
   policy), its physics alone, and the policy alone; then ``RavenMeta-v0`` with
   ``locomotion="legged"`` (and ``"base"``) against gymnasium's ``Humanoid-v5``, interleaved in
   the same process, as ratios.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # this checkout
import gymnasium as gym
import mujoco

import raven_gym  # noqa: F401
from raven_gym.config import LocomotionConfig
from raven_gym.robot.legged import LeggedLocomotion, load_policy

# The reference policy (MuJoCo Playground's T1 joystick policy, ONNX), not part of the package.
REFERENCE = os.environ.get(
    "RAVEN_REFERENCE_POLICY",
    str(Path(__file__).resolve().parents[2] / "shared" / "reference" / "t1_joystick_policy.onnx"),
)
ROWS = [
    (0.25, 0.0, 0.0), (0.5, 0.0, 0.0), (0.75, 0.0, 0.0), (1.0, 0.0, 0.0),
    (0.0, 0.3, 0.0), (0.0, -0.3, 0.0), (0.0, 0.0, 0.5), (0.0, 0.0, -0.5),
]  # fmt: skip
LOW = np.array([-0.5, -0.5, -1.0])
HIGH = np.array([1.0, 0.5, 1.0])


def tracking_row(loco: LeggedLocomotion, cmd, seconds: float = 10.0, warm: float = 2.0):
    loco.reset(np.zeros(3), np.random.default_rng(0))
    u = np.asarray(cmd, dtype=float)
    loco.set_command(u)
    n, w = round(seconds / loco.ctrl_dt), round(warm / loco.ctrl_dt)
    acc = np.zeros(3)
    yaw = 0.0
    prev = 0.0
    fell = False
    for k in range(n):
        loco.step()
        psi = float(loco.base_pose()[2])
        yaw += math.remainder(psi - prev, 2 * math.pi)  # unwrapped heading
        prev = psi
        fell = fell or loco.fallen
        if k >= w:
            acc += loco.base_velocity()
    v = acc / (n - w)
    # heading drift: turning rows against the ideal (slewed) heading, else the heading change
    ramp = abs(u[2]) / 2.0  # s to reach wz at 2 rad/s^2
    ideal = u[2] * (seconds - 0.5 * ramp)
    return v, yaw - ideal, fell


def within(v, u) -> bool:
    return bool(np.all(np.abs(v - u) <= np.maximum(0.1 * np.abs(u), 0.05)))


class Sequence:
    """MPC-like command sequence: 1-5 s segments, constant or ramp targets, 10 % zero."""

    def __init__(self, rng: np.random.Generator, dt: float):
        self.rng, self.dt, self.cmd = rng, dt, np.zeros(3)
        self._next()

    def _next(self) -> None:
        r = self.rng
        self.left = int(r.uniform(1.0, 5.0) / self.dt)
        u = r.random()
        t = np.zeros(3) if u < 0.1 else r.uniform(LOW, HIGH)
        if 0.1 <= u < 0.4:
            t[r.random(3) < 0.5] = 0.0
        self.target = t
        self.rate = (t - self.cmd) / self.left if r.random() < 0.4 else None

    def __call__(self) -> np.ndarray:
        if self.left <= 0:
            self._next()
        self.left -= 1
        self.cmd = self.cmd + self.rate if self.rate is not None else self.target.copy()
        return self.cmd.copy()


def robustness(loco: LeggedLocomotion, seeds: int, seconds: float):
    falls = 0
    errs = []
    for seed in range(seeds):
        rng = np.random.default_rng(1000 + seed)
        delay = int(round(rng.uniform(0.0, 0.08) / loco.ctrl_dt))
        fifo = [np.zeros(3)] * delay
        seq = Sequence(rng, loco.ctrl_dt)
        loco.reset(np.zeros(3), np.random.default_rng(seed))
        for _ in range(round(seconds / loco.ctrl_dt)):
            fifo.append(seq())
            loco.set_command(fifo.pop(0))
            loco.step()
            errs.append(np.abs(loco.base_velocity() - loco.slewed_command))
            if loco.fallen:
                falls += 1
                print(f"  seed {seed}: fell ({loco.fall_reason}) at t = {loco.time:.2f} s")
                break
    return falls, np.mean(errs, axis=0)


def speed(loco: LeggedLocomotion, ticks: int):
    loco.reset(np.zeros(3), np.random.default_rng(0))
    loco.set_command(np.array([0.5, 0.0, 0.2]))
    for _ in range(100):
        loco.step()
    t0 = time.perf_counter()
    for _ in range(ticks):
        loco.step()
    full = ticks / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    for _ in range(ticks):
        mujoco.mj_step(loco.model, loco.data, nstep=loco.n_substeps)
    physics = ticks / (time.perf_counter() - t0)
    obs = loco.observation()
    t0 = time.perf_counter()
    for _ in range(ticks):
        loco.policy(obs)
    policy_us = 1e6 * (time.perf_counter() - t0) / ticks
    return full, physics, policy_us


def env_runner(env_id: str, steps: int, kwargs: dict):
    env = gym.make(env_id, **kwargs)
    env.action_space.seed(0)
    env.reset(seed=0)
    actions = [env.action_space.sample() for _ in range(steps)]
    for a in actions[:20]:
        *_, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()

    def run() -> float:
        t0 = time.perf_counter()
        for a in actions:
            *_, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        return time.perf_counter() - t0

    return run


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reference", default=REFERENCE, help="reference ONNX ('' to skip)")
    ap.add_argument("--policy", default=None, help="policy file (default: the shipped one)")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--speed-ticks", type=int, default=2000)
    ap.add_argument("--env-steps", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--skip", default="", help="comma list of parts to skip: track,robust,speed")
    args = ap.parse_args()
    skip = set(filter(None, args.skip.split(",")))
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    cfg = LocomotionConfig(backend="legged", policy_path=args.policy)
    shipped = LeggedLocomotion(cfg, 0)
    reference = None
    if args.reference and Path(args.reference).is_file():
        try:
            reference = LeggedLocomotion(cfg, 0, policy=load_policy(args.reference))
        except ValueError as exc:
            print(f"reference skipped: {exc}")

    if "track" not in skip:
        print("| command (vx, vy, wz) | policy | achieved (vx, vy, wz) | yaw drift [rad] | falls "
              "| ok |")
        print("|---|---|---|---:|---:|---|")
        for row in ROWS:
            u = np.array(row)
            for name, loco in (("shipped", shipped), ("reference", reference)):
                if loco is None:
                    continue
                v, drift, fell = tracking_row(loco, u)
                ok = within(v, u) and not fell
                print(f"| {row} | {name} | ({v[0]:+.3f}, {v[1]:+.3f}, {v[2]:+.3f}) | "
                      f"{drift:+.3f} | {int(fell)} | {'yes' if ok else 'no'} |", flush=True)
        print()

    if "robust" not in skip:
        for name, loco in (("shipped", shipped),):
            t0 = time.perf_counter()
            falls, err = robustness(loco, args.seeds, args.seconds)
            print(f"robustness {name}: {args.seeds} seeds x {args.seconds:.0f} s, command delay "
                  f"U(0, 0.08) s: falls {falls}; mean |v - slewed command| = "
                  f"({err[0]:.3f}, {err[1]:.3f}, {err[2]:.3f}) ({time.perf_counter() - t0:.0f} s)",
                  flush=True)
        print()

    if "speed" not in skip:
        full, physics, policy_us = speed(shipped, args.speed_ticks)
        print(f"backend ticks/s (one core): {full:,.0f} (physics alone {physics:,.0f}; "
              f"policy {policy_us:.1f} us per call)")
        if reference is not None:
            rfull, _, rus = speed(reference, args.speed_ticks)
            print(f"  same run, reference policy (onnxruntime): {rfull:,.0f} ticks/s, "
                  f"policy {rus:.1f} us per call")
        ref = env_runner("Humanoid-v5", args.env_steps, {})
        legged = env_runner("RavenMeta-v0", args.env_steps, {"locomotion": "legged"})
        base = env_runner("RavenMeta-v0", args.env_steps, {})
        t_ref = t_legged = t_base = 0.0
        for _ in range(args.rounds):
            t_ref += ref()
            t_legged += legged()
            t_ref += ref()
            t_base += base()
        n = args.env_steps * args.rounds
        ref_sps = 2 * n / t_ref
        print("| environment | steps/s | x Humanoid-v5 |")
        print("|---|---:|---:|")
        print(f"| Humanoid-v5 | {ref_sps:,.0f} | 1.00 |")
        print(f"| RavenMeta-v0, locomotion='legged' | {n / t_legged:,.0f} | "
              f"{n / t_legged / ref_sps:.2f} |")
        print(f"| RavenMeta-v0, locomotion='base' | {n / t_base:,.0f} | "
              f"{n / t_base / ref_sps:.2f} |")


if __name__ == "__main__":
    main()
