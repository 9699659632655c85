#!/usr/bin/env python
"""cf-MPC speed: µs of one ``CfMpc.solve`` (N = 20, K = 3) per backend, same run.

    python benchmarks/bench_mpc.py [--passes 3] [--backends] [--env] [--closed-loop]

Default table: the paper scenario's closed-loop ticks (DAVG + cf-MPC driving a kinematic model
of the T1's locomotion: slew 1 m/s^2, first-order lag 0.15 s, ctrl_dt = 0.02 s), median µs of
the default backend (``"daqp-native"``, the whole ``CfMpc.solve`` including validation, data
fill and result projection) against ``build_qp + qpsolvers.solve_qp`` each tick (osqp, daqp).

``--backends``: ticks recorded inside ``RavenMeta-v0`` (constant radii and random radii every
step), replayed on every backend in turn per tick (so load changes hit all alike): median, mean,
p99, max µs and iterations. ``--env``: ``RavenMeta-v0`` steps/s per backend with
``Humanoid-v5`` in the same run. ``--closed-loop``: success, falls, mean max penetration and
mean path length per backend on the same seeded episodes (``run_episodes``; the MPC baseline
at 1.0 m and random radii).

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
from raven_gym.planning.cfmpc import CfMpc
from raven_gym.planning.controller import DavgCfMpcController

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
    """``CfMpc.solve_trusted`` arguments of every control tick of ``RavenMeta-v0`` (``None`` =
    reset).

    Random meta actions (``action_space.seed(seed)``) change every radius every step, the
    early-training case; ``random_radii=False`` holds the action at 0 (constant radii). The env
    runs with ``mpc_solver="osqp"`` so that the ticks do not depend on the backend under test.
    """
    import gymnasium as gym

    import raven_gym  # noqa: F401  (registers the envs)

    env = gym.make("RavenMeta-v0", mpc_solver="osqp")
    env.action_space.seed(seed)
    env.reset(seed=seed)
    mpc = env.unwrapped.controller.mpc
    ticks: list[Tick | None] = []
    inner = mpc.solve_trusted

    def recording(state, reference, centers, radii, u_prev):  # type: ignore[no-untyped-def]
        ticks.append(tuple(np.array(a, dtype=float) for a in (state, reference, centers, radii,
                                                              u_prev)))
        return inner(state, reference, centers, radii, u_prev)

    mpc.solve_trusted = recording  # the controller calls it through the instance
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for _ in range(steps):
        a = env.action_space.sample() if random_radii else zero
        *_, term, trunc, _ = env.step(a)
        if term or trunc:
            ticks.append(None)
            env.reset()
    env.close()
    if not any(t is not None for t in ticks):
        raise RuntimeError("no MPC tick was recorded")
    return ticks


def time_replay(ticks: list[Tick | None], solvers: tuple[str, ...], passes: int
                ) -> dict[str, tuple[list[float], list[int]]]:
    """Seconds of every ``CfMpc.solve`` per solver, replaying ``ticks`` (reset at ``None``).

    The solvers take turns on each tick (the order rotating), so that a change of machine load
    during the run affects all of them alike. Times are this thread's CPU time
    (``time.thread_time``), so that the process being preempted on a shared machine does not
    show up as a solver tail. Returns ``{solver: (times, iterations)}``.
    """
    mpcs = {s: CfMpc(MpcConfig(solver=s), num_obstacles=3, ctrl_dt=CTRL_DT) for s in solvers}
    out: dict[str, tuple[list[float], list[int]]] = {s: ([], []) for s in solvers}
    turn = 0
    for p in range(passes):
        for m in mpcs.values():
            m.reset()
        for tick in ticks:
            if tick is None:
                for m in mpcs.values():
                    m.reset()
                continue
            turn += 1
            order = solvers[turn % len(solvers):] + solvers[: turn % len(solvers)]
            for s in order:
                t0 = time.thread_time()
                res = mpcs[s].solve(*tick)
                out[s][0].append(time.thread_time() - t0)
                if p == 0:
                    out[s][1].append(res.iterations)
    return out


def env_steps_per_second(steps: int = 3000, random_radii: bool = True, seed: int = 0,
                         solvers: tuple[str, ...] = ("osqp", "daqp-native")) -> dict[str, float]:
    """``RavenMeta-v0`` steps/s per ``mpc_solver`` and of ``Humanoid-v5`` (the bench_envs.py
    protocol, same run)."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "bench_envs", Path(__file__).with_name("bench_envs.py")
    )
    bench_envs = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench_envs)
    out = {"Humanoid-v5": bench_envs.steps_per_second("Humanoid-v5", steps, seed=seed)}
    for s in solvers:
        out[s] = bench_envs.steps_per_second(
            "RavenMeta-v0", steps, seed=seed, constant=not random_radii, mpc_solver=s)
    return out


def run_backends(passes: int = 2, env_steps: int = 1500,
                 solvers: tuple[str, ...] = ("osqp", "daqp-native")) -> list[dict]:
    """Backends on the same recorded RavenMeta-v0 ticks (interleaved, same run).

    Rows: ``name``, ``median_us``, ``mean_us``, ``p99_us``, ``max_us``, ``iterations_median``,
    ``iterations_max`` for each backend and radii mode.
    """
    rows = []
    for random_radii in (False, True):
        ticks = record_env_ticks(env_steps, random_radii)
        n = sum(t is not None for t in ticks)
        for solver, (times, iters) in time_replay(ticks, solvers, passes).items():
            us = np.array(times) * 1e6
            rows.append({
                "name": (f"{solver}, RavenMeta-v0 ticks, "
                         f"{'random' if random_radii else 'constant'} radii ({n} ticks)"),
                "median_us": float(np.median(us)),
                "mean_us": float(us.mean()),
                "p99_us": float(np.percentile(us, 99)),
                "max_us": float(us.max()),
                "iterations_median": float(np.median(iters)),
                "iterations_max": int(max(iters)),
            })
    return rows


class RandomRadii:
    """Evaluation method: uniform random meta actions, seeded per episode."""

    env_id = "RavenMeta-v0"
    name = "random radii"
    key = "random_radii"

    def __init__(self, seed: int) -> None:
        self.seed = seed
        self.episode = 0

    def env_kwargs(self) -> dict:
        return {}

    def params(self) -> dict:
        return {"method": "random_radii", "seed": self.seed}

    def reset(self, env, info=None) -> None:  # type: ignore[no-untyped-def]
        self.rng = np.random.default_rng(self.seed + self.episode)
        self.episode += 1

    def act(self, obs, env) -> np.ndarray:  # type: ignore[no-untyped-def]
        return self.rng.uniform(-1.0, 1.0, env.unwrapped.num_obstacles).astype(np.float32)


def closed_loop(episodes: int = 50, seed: int = 0,
                solvers: tuple[str, ...] = ("osqp", "daqp-native")) -> list[dict]:
    """Closed-loop results per solver on the same seeded episodes (``run_column``, episode i
    reset with ``seed + i``, the env's default delay and noise).

    Two methods: the paper's MPC baseline (every radius 1.0 m, ``FixedRadiusMpc``) and random
    radii every step. Rows: ``solver``, ``method``, ``success``, ``fell`` (rates),
    ``max_penetration``, ``path_length`` (means) [m].
    """
    from raven_gym.evaluation import Column, FixedRadiusMpc, episode_seeds, run_column

    rows = []
    for solver in solvers:
        for method in (FixedRadiusMpc(1.0), RandomRadii(seed + 1000)):
            kwargs = dict(mpc_solver=solver, **method.env_kwargs())
            column = Column(method, 0.0, kwargs)
            run_column(column, episode_seeds(seed, episodes))
            res = column.metrics
            rows.append({
                "solver": solver, "method": method.name,
                "success": float(np.mean([m.success for m in res])),
                "fell": float(np.mean([m.fell for m in res])),
                "max_penetration": float(np.mean([m.max_penetration for m in res])),
                "path_length": float(np.mean([m.path_length for m in res])),
            })
    return rows


def run(passes: int = 3) -> list[dict]:
    """Benchmark rows: ``name``, ``median_us``, ``baseline``, ``baseline_median_us``, ``ratio``."""
    ticks: list[Tick | None] = list(record_ticks())
    times, iters = time_replay(ticks, ("daqp-native",), passes)["daqp-native"]
    ours = statistics.median(times) * 1e6
    name = (f"cf-MPC solve, condensed DAQP (N=20, K=3, {len(ticks)} closed-loop ticks, "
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
                    help="also: osqp vs daqp-native on recorded RavenMeta-v0 ticks")
    ap.add_argument("--env", action="store_true",
                    help="also: RavenMeta-v0 steps/s per backend vs Humanoid-v5 (same run)")
    ap.add_argument("--closed-loop", action="store_true",
                    help="also: closed-loop results per backend on seeded episodes")
    ap.add_argument("--episodes", type=int, default=50, help="episodes for --closed-loop")
    ap.add_argument("--env-steps", type=int, default=3000,
                    help="env steps for --env (half of it recorded for --backends)")
    args = ap.parse_args()
    note = _pin_to_one_core()
    rows = run(args.passes)
    print(f"| benchmark | median µs | baseline | baseline median µs | ratio |  ({note})")
    print("|---|---:|---|---:|---:|")
    for r in rows:
        print(f"| {r['name']} | {r['median_us']:.1f} | {r['baseline']} | "
              f"{r['baseline_median_us']:.1f} | {r['ratio']:.1f}× |")
    if args.backends:
        print("\n| backend, ticks | median µs | mean µs | p99 µs | max µs | "
              "iterations median / max |")
        print("|---|---:|---:|---:|---:|---:|")
        for r in run_backends(args.passes, args.env_steps // 2):
            print(f"| {r['name']} | {r['median_us']:.1f} | {r['mean_us']:.1f} | "
                  f"{r['p99_us']:.1f} | {r['max_us']:.0f} | {r['iterations_median']:g} / "
                  f"{r['iterations_max']} |")
    if args.env:
        print("\n| RavenMeta-v0 env steps/s | Humanoid-v5 | osqp | daqp-native |")
        print("|---|---:|---:|---:|")
        for random_radii in (True, False):
            sps = env_steps_per_second(args.env_steps, random_radii)
            h = sps["Humanoid-v5"]
            print(f"| {'random' if random_radii else 'constant (a = 0)'} actions, "
                  f"{args.env_steps} steps | {h:.0f} | {sps['osqp']:.0f} "
                  f"({sps['osqp'] / h:.2f}×) | {sps['daqp-native']:.0f} "
                  f"({sps['daqp-native'] / h:.2f}×) |")
    if args.closed_loop:
        print(f"\n| closed loop, {args.episodes} seeded episodes | solver | success | fell | "
              "mean max penetration m | mean path length m |")
        print("|---|---|---:|---:|---:|---:|")
        for r in closed_loop(args.episodes):
            print(f"| {r['method']} | {r['solver']} | {r['success']:.2f} | {r['fell']:.2f} | "
                  f"{r['max_penetration']:.4f} | {r['path_length']:.3f} |")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
