#!/usr/bin/env python
"""Planner speed: median µs of ``VisibilityGraphPlanner.plan`` vs extremitypathfinder.

    python benchmarks/bench_planning.py [--scenes 30] [--repeats 20] [--no-epf]

Random scenes (fixed seed) with K = 3, 10, 30 discs; both planner shapes. Two more rows time
the planner on the inputs it really sees: the ticks of ``RavenMeta-v0`` with random actions
(recorded first, seeds 0-1, 300 steps each), through ``plan`` (argument checks) and
``plan_checked`` (the trusted per-tick entry point, baseline: ``plan``). The baseline is
extremitypathfinder (environment build + query, the usual per-tick use when obstacles move) on
the hexagon version of the same scenes, measured in the same process; extremitypathfinder needs
disjoint holes, so its scenes keep the hexagons apart. The process is pinned to one core where
the OS allows it.

Other benchmark modules in this folder can contribute rows: if ``bench_mpc.py`` exists and
exposes ``run() -> list[dict]`` with keys ``name``, ``median_us``, ``baseline_median_us``,
``ratio`` (baseline / ours), its rows are appended to the same table.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path as FsPath

import numpy as np

from raven_gym.planning.davg import VisibilityGraphPlanner

HERE = FsPath(__file__).resolve().parent
EXTRA_MODULES = ("bench_mpc",)


def pin_to_one_core() -> str:
    if hasattr(os, "sched_setaffinity"):
        core = sorted(os.sched_getaffinity(0))[0]
        os.sched_setaffinity(0, {core})
        return f"pinned to core {core}"
    return "not pinned (no sched_setaffinity)"


def random_scenes(k: int, n: int, seed: int = 0) -> list[tuple[np.ndarray, ...]]:
    """``n`` scenes with ``k`` discs (radius 1.0, the paper's keep-out circle) in an arena that
    grows with k, hexagons pairwise disjoint, start/goal outside every hexagon and far apart."""
    rng = np.random.default_rng(seed + 1000 * k)
    side = 3.0 * np.sqrt(k) + 3.0
    hex_r = 1.0 / np.cos(np.pi / 6)
    scenes = []
    while len(scenes) < n:
        centers: list[np.ndarray] = []
        tries = 0
        while len(centers) < k and tries < 10000:
            tries += 1
            p = rng.uniform(0.0, side, 2)
            if all(np.hypot(*(p - q)) > 2 * hex_r + 0.1 for q in centers):
                centers.append(p)
        if len(centers) < k:
            continue
        c = np.array(centers)
        pts = []
        while len(pts) < 2:
            p = rng.uniform(-1.0, side + 1.0, 2)
            if np.all(np.hypot(*(p - c).T) > hex_r + 0.1):
                pts.append(p)
        if np.hypot(*(pts[0] - pts[1])) < 0.5 * side:
            continue
        psi = rng.uniform(-np.pi, np.pi, 2)
        scenes.append((np.r_[pts[0], psi[0]], np.r_[pts[1], psi[1]], c, np.ones(k)))
    return scenes


def median_us(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        fn()
        samples.append((time.perf_counter_ns() - t0) / 1e3)
    return statistics.median(samples)


def bench_scenes(fn: Callable[[tuple], object], scenes: list, repeats: int) -> float:
    """Median over all scenes and repeats of one call, µs."""
    samples = []
    for sc in scenes:
        fn(sc)
        for _ in range(repeats):
            t0 = time.perf_counter_ns()
            fn(sc)
            samples.append((time.perf_counter_ns() - t0) / 1e3)
    return statistics.median(samples)


def epf_plan(scene: tuple) -> float:
    from extremitypathfinder import PolygonEnvironment

    s, g, c, r = scene
    ang = np.pi / 6 + 2 * np.pi * np.arange(6) / 6
    unit = np.stack((np.cos(ang), np.sin(ang)), 1)[::-1]  # holes clockwise
    holes = [c[k] + (r[k] / np.cos(np.pi / 6)) * unit for k in range(c.shape[0])]
    lo = min(c.min(), s[:2].min(), g[:2].min()) - 5.0
    hi = max(c.max(), s[:2].max(), g[:2].max()) + 5.0
    env = PolygonEnvironment()
    env.store([(lo, lo), (hi, lo), (hi, hi), (lo, hi)], holes, validate=False)
    _, length = env.find_shortest_path(tuple(s[:2]), tuple(g[:2]))
    return length


def planning_rows(n_scenes: int, repeats: int, use_epf: bool) -> list[dict]:
    rows = []
    for k in (3, 10, 30):
        scenes = random_scenes(k, n_scenes)
        reps = repeats if k < 30 else max(2, repeats // 5)
        base = None
        if use_epf:
            epf_scenes = scenes if k < 30 else scenes[: max(2, n_scenes // 5)]
            base = bench_scenes(epf_plan, epf_scenes, max(1, reps // 4))
        variants = (("circle", {}), ("polygon", {"sides": 6}), ("circle", {"prune": True}))
        for shape, extra in variants:
            planner = VisibilityGraphPlanner(shape=shape, **extra)
            med = bench_scenes(lambda sc, p=planner: p.plan(*sc), scenes, reps)
            name = f"DAVG plan, {shape}" + (", prune" if extra.get("prune") else "") + f", K={k}"
            rows.append({
                "name": name,
                "median_us": med,
                "baseline_median_us": base,
                "ratio": (base / med) if base else None,
            })
    return rows


def record_ravenmeta_ticks(seeds: int = 2, steps: int = 300) -> list[tuple[np.ndarray, ...]]:
    """The planner inputs ``(start, goal, centers, radii)`` of ``RavenMeta-v0`` ticks with
    uniformly random actions."""
    import gymnasium as gym

    import raven_gym  # noqa: F401

    env = gym.make("RavenMeta-v0")
    planner = env.unwrapped.controller.planner
    ticks: list[tuple[np.ndarray, ...]] = []
    plan = planner.plan_checked  # the entry point the controller calls each tick

    def spy(*args: np.ndarray) -> object:
        ticks.append(tuple(np.array(a, dtype=np.float64) for a in args))
        return plan(*args)

    planner.plan_checked = spy
    for seed in range(seeds):
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        for _ in range(steps):
            a = rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
    env.close()
    return ticks


def ravenmeta_rows(repeats: int) -> list[dict]:
    ticks = record_ravenmeta_ticks()
    planner = VisibilityGraphPlanner()
    reps = max(1, repeats // 10)
    full = bench_scenes(lambda sc: planner.plan(*sc), ticks, reps)
    trusted = bench_scenes(lambda sc: planner.plan_checked(*sc), ticks, reps)
    name = f"DAVG on {len(ticks)} recorded RavenMeta-v0 ticks (random actions)"
    return [
        {"name": f"{name}, plan", "median_us": full, "baseline": "—",
         "baseline_median_us": None, "ratio": None},
        {"name": f"{name}, plan_checked", "median_us": trusted, "baseline": "plan",
         "baseline_median_us": full, "ratio": full / trusted},
    ]


def extra_rows() -> list[dict]:
    rows: list[dict] = []
    for mod_name in EXTRA_MODULES:
        path = HERE / f"{mod_name}.py"
        if not path.is_file():
            continue
        spec = importlib.util.spec_from_file_location(mod_name, path)
        if spec is None or spec.loader is None:
            continue
        module = importlib.util.module_from_spec(spec)
        sys.modules[mod_name] = module
        spec.loader.exec_module(module)
        if hasattr(module, "run"):
            rows.extend(module.run())
    return rows


def format_table(rows: list[dict], note: str) -> str:
    def fmt(v: float | None, spec: str) -> str:
        return "—" if v is None else format(v, spec)

    lines = [
        f"| benchmark | median µs | baseline | baseline median µs | ratio (baseline / ours) |"
        f"  ({note})",
        "|---|---:|---|---:|---:|",
    ]
    for row in rows:
        lines.append(
            f"| {row['name']} | {fmt(row['median_us'], '.1f')} | "
            f"{row.get('baseline', 'extremitypathfinder (hexagons)')} | "
            f"{fmt(row.get('baseline_median_us'), '.1f')} | {fmt(row.get('ratio'), '.1f')}× |"
        )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--scenes", type=int, default=30, help="random scenes per K")
    ap.add_argument("--repeats", type=int, default=20, help="timed calls per scene")
    ap.add_argument("--no-epf", action="store_true", help="skip the extremitypathfinder baseline")
    args = ap.parse_args()
    note = pin_to_one_core()
    use_epf = not args.no_epf
    if use_epf:
        try:
            import extremitypathfinder  # noqa: F401
        except ImportError:
            print("extremitypathfinder not installed: no baseline column", file=sys.stderr)
            use_epf = False
    rows = planning_rows(args.scenes, args.repeats, use_epf)
    rows.extend(ravenmeta_rows(args.repeats))
    rows.extend(extra_rows())
    note += "; baseline: extremitypathfinder build+query on hexagons" if use_epf else ""
    print(format_table(rows, note))


if __name__ == "__main__":
    main()
