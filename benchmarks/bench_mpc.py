#!/usr/bin/env python
"""cf-MPC speed: median µs of one ``CfMpc.solve`` (N = 20, K = 3) vs qpsolvers each tick.

    python benchmarks/bench_mpc.py [--passes 3]

The ticks are recorded from a closed-loop run of the paper scenario (DAVG + cf-MPC driving a
kinematic model of the T1's locomotion: slew 1 m/s^2, first-order lag 0.15 s, ctrl_dt = 0.02 s),
so the warm starts are the realistic ones. Each pass replays the recorded ticks in order on a
freshly reset solver and times every call; the median over all calls is reported.

Rows (same process, same ticks, same tolerances):

* ours: native OSQP (set up once on the pre-equilibrated QP; per tick ``update`` + warm-started
  ``solve``), the whole ``CfMpc.solve`` including validation, data fill and result projection;
  the row also reports the median OSQP iteration count;
* baseline ``qpsolvers osqp``: ``CfMpc.build_qp`` + ``qpsolvers.solve_qp(..., solver="osqp")``
  every tick (OSQP set up from scratch each call, previous solution as ``initvals``);
* baseline ``qpsolvers daqp``: the same QP, dense, through ``qpsolvers.solve_qp(solver="daqp")``.

``run()`` returns the rows for ``benchmarks/bench_planning.py``'s combined table.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import warnings

import numpy as np
import qpsolvers

from raven_gym.config import MpcConfig
from raven_gym.planning.controller import DavgCfMpcController
from raven_gym.planning.cfmpc import CfMpc

CTRL_DT = 0.02
PAPER_START = (3.0, -1.0, -1.57)
PAPER_GOAL = (6.0, 1.8, 0.0)
PAPER_CENTERS = ((5.4, -1.4), (4.4, 1.0), (3.0, 1.5))
Tick = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def record_ticks(t_max: float = 12.0) -> list[Tick]:
    """(state, reference states, centers, radii, u_prev) of every tick of a closed-loop run."""
    ctrl = DavgCfMpcController.baseline(radius=1.0)
    x = np.array(PAPER_START, dtype=float)
    g = np.array(PAPER_GOAL)
    c = np.array(PAPER_CENTERS)
    accel = np.array([1.0, 1.0, 2.0])
    lag = 1.0 - np.exp(-CTRL_DT / 0.15)
    slewed = np.zeros(3)
    vel = np.zeros(3)
    ticks: list[Tick] = []
    for _ in range(int(t_max / CTRL_DT)):
        u_prev = ctrl.u_prev
        u, info = ctrl.command(x, g, c)
        ticks.append((x.copy(), np.array(info["reference"].states), c, info["mpc_radii"], u_prev))
        slewed = slewed + np.clip(u - slewed, -accel * CTRL_DT, accel * CTRL_DT)
        vel = vel + lag * (slewed - vel)
        cs, sn = np.cos(x[2]), np.sin(x[2])
        x = x + CTRL_DT * np.array([cs * vel[0] - sn * vel[1], sn * vel[0] + cs * vel[1], vel[2]])
        if np.hypot(*(x[:2] - g[:2])) < 0.05 and abs(x[2] - g[2]) < 0.05:
            break
    return ticks


def time_native(ticks: list[Tick], passes: int) -> tuple[list[float], list[int]]:
    """Seconds of every ``CfMpc.solve`` and the OSQP iterations of the first pass."""
    return time_replay(ticks, "osqp", passes)


def time_qpsolvers(ticks: list[Tick], passes: int, solver: str) -> list[float]:
    cfg = MpcConfig()
    builder = CfMpc(cfg, num_obstacles=3, ctrl_dt=CTRL_DT)
    kwargs: dict = {}
    if solver == "osqp":  # the same settings as the native path
        kwargs = dict(eps_abs=cfg.eps_abs, eps_rel=cfg.eps_rel, max_iter=cfg.max_iter,
                      polishing=cfg.polishing, adaptive_rho_interval=15, check_termination=5,
                      scaling=3)  # OSQP's own scaling here: it is set up afresh every tick
    dense = solver not in qpsolvers.sparse_solvers
    times = []
    for _ in range(passes):
        z_prev = None
        for tick in ticks:
            t0 = time.perf_counter()
            qp = builder.build_qp(*tick)
            P, G, A = qp.P, qp.G, qp.A
            if dense:
                P, G, A = P.toarray(), G.toarray(), A.toarray()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                z = qpsolvers.solve_qp(P, qp.q, G, qp.h, A, qp.b, qp.lb, qp.ub, solver=solver,
                                       initvals=z_prev, **kwargs)
            times.append(time.perf_counter() - t0)
            z_prev = z
    return times


def record_env_ticks(steps: int = 1500, random_radii: bool = True, seed: int = 0
                     ) -> list[Tick | None]:
    """``CfMpc.solve`` arguments of every control tick of ``RavenMeta-v0`` (``None`` = reset).

    Random meta actions (``action_space.seed(seed)``) change every radius every step, the
    early-training case; ``random_radii=False`` holds the action at 0 (constant radii).
    """
    import gymnasium as gym

    import raven_gym  # noqa: F401  (registers the envs)

    env = gym.make("RavenMeta-v0")
    env.action_space.seed(seed)
    env.reset(seed=seed)
    mpc = env.unwrapped.controller.mpc
    ticks: list[Tick | None] = []
    inner = mpc.solve

    def recording(state, reference, centers, radii, u_prev):  # type: ignore[no-untyped-def]
        ref = reference.states if hasattr(reference, "states") else reference
        ticks.append(tuple(np.array(a, dtype=float) for a in (state, ref, centers, radii, u_prev)))
        return inner(state, reference, centers, radii, u_prev)

    mpc.solve = recording
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for _ in range(steps):
        a = env.action_space.sample() if random_radii else zero
        *_, term, trunc, _ = env.step(a)
        if term or trunc:
            ticks.append(None)
            env.reset()
    env.close()
    return ticks


def time_replay(ticks: list[Tick | None], solver: str, passes: int
                ) -> tuple[list[float], list[int]]:
    """Seconds of every ``CfMpc.solve`` replaying ``ticks`` (reset at ``None``), iterations."""
    mpc = CfMpc(MpcConfig(solver=solver), num_obstacles=3, ctrl_dt=CTRL_DT)
    times, iters = [], []
    for p in range(passes):
        mpc.reset()
        for tick in ticks:
            if tick is None:
                mpc.reset()
                continue
            t0 = time.perf_counter()
            res = mpc.solve(*tick)
            times.append(time.perf_counter() - t0)
            if p == 0:
                iters.append(res.iterations)
    return times, iters


def env_steps_per_second(solver: str, steps: int = 3000, random_radii: bool = True,
                         seed: int = 0) -> float:
    """``RavenMeta-v0`` steps/s with ``mpc_solver=solver`` (the bench_envs.py protocol)."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "bench_envs", Path(__file__).with_name("bench_envs.py")
    )
    bench_envs = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench_envs)
    return bench_envs.steps_per_second(
        "RavenMeta-v0", steps, seed=seed, constant=not random_radii, mpc_solver=solver
    )


def run_backends(passes: int = 2, env_steps: int = 1500) -> list[dict]:
    """Native DAQP (condensed) vs native OSQP on the same recorded RavenMeta-v0 ticks.

    Rows: ``name``, ``median_us``, ``mean_us``, ``p99_us``, ``iterations_median``,
    ``iterations_max`` for each backend and radii mode.
    """
    rows = []
    for random_radii in (False, True):
        ticks = record_env_ticks(env_steps, random_radii)
        n = sum(t is not None for t in ticks)
        for solver in ("osqp", "daqp-native"):
            times, iters = time_replay(ticks, solver, passes)
            us = np.array(times) * 1e6
            rows.append({
                "name": (f"{solver}, RavenMeta-v0 ticks, "
                         f"{'random' if random_radii else 'constant'} radii ({n} ticks)"),
                "median_us": float(np.median(us)),
                "mean_us": float(us.mean()),
                "p99_us": float(np.percentile(us, 99)),
                "iterations_median": float(np.median(iters)),
                "iterations_max": int(max(iters)),
            })
    return rows


def run(passes: int = 3) -> list[dict]:
    """Benchmark rows: ``name``, ``median_us``, ``baseline``, ``baseline_median_us``, ``ratio``."""
    ticks = record_ticks()
    times, iters = time_native(ticks, passes)
    ours = statistics.median(times) * 1e6
    name = (f"cf-MPC solve, native OSQP (N=20, K=3, {len(ticks)} closed-loop ticks, "
            f"{statistics.median(iters):g} iterations median)")
    rows = []
    for solver in ("osqp", "daqp"):
        if solver not in qpsolvers.available_solvers:
            continue
        base = statistics.median(time_qpsolvers(ticks, passes, solver)) * 1e6
        rows.append({
            "name": name,
            "median_us": ours,
            "baseline": f"build_qp + qpsolvers.solve_qp(solver={solver!r}) each tick",
            "baseline_median_us": base,
            "ratio": base / ours,
        })
    return rows


def _pin_to_one_core() -> str:
    if hasattr(os, "sched_setaffinity"):
        try:
            core = min(os.sched_getaffinity(0))
            os.sched_setaffinity(0, {core})
            return f"pinned to core {core}"
        except OSError:
            pass
    return "not pinned"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--passes", type=int, default=3, help="replays of the recorded ticks")
    ap.add_argument("--backends", action="store_true",
                    help="also: osqp vs daqp-native on recorded RavenMeta-v0 ticks, env steps/s")
    ap.add_argument("--env-steps", type=int, default=3000, help="env steps for --backends")
    args = ap.parse_args()
    note = _pin_to_one_core()
    rows = run(args.passes)
    print(f"| benchmark | median µs | baseline | baseline median µs | ratio |  ({note})")
    print("|---|---:|---|---:|---:|")
    for r in rows:
        print(f"| {r['name']} | {r['median_us']:.1f} | {r['baseline']} | "
              f"{r['baseline_median_us']:.1f} | {r['ratio']:.1f}× |")
    if args.backends:
        print("\n| backend, ticks | median µs | mean µs | p99 µs | iterations median / max |")
        print("|---|---:|---:|---:|---:|")
        for r in run_backends(args.passes, args.env_steps // 2):
            print(f"| {r['name']} | {r['median_us']:.1f} | {r['mean_us']:.1f} | "
                  f"{r['p99_us']:.1f} | {r['iterations_median']:g} / {r['iterations_max']} |")
        print("\n| RavenMeta-v0 env steps/s | osqp | daqp-native |")
        print("|---|---:|---:|")
        for random_radii in (True, False):
            sps = [env_steps_per_second(s, args.env_steps, random_radii)
                   for s in ("osqp", "daqp-native")]
            print(f"| {'random' if random_radii else 'constant (a = 0)'} actions, "
                  f"{args.env_steps} steps | {sps[0]:.0f} | {sps[1]:.0f} |")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
