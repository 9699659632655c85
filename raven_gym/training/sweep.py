"""Seed and hyperparameter sweeps of training runs as plain Ray tasks (``sweep.py``).

A sweep is a base :class:`~raven_gym.training.config.TrainConfig`, a list of seeds and a grid
of dotted config keys (``"algo_kwargs.learning_rate": [1e-4, 3e-4]``); every combination is a
*trial*, one Ray task that trains in a scratch directory on whichever node runs it and returns
that run directory (packed) to the driver, which unpacks it under ``out/<trial>/`` exactly as
``train.py --out`` would have written it (so nodes need no shared file system). Trials whose
directory already holds a model are not run again (a sweep resumes). ``summary.json`` and
``summary.md`` list every trial's last evaluation, and each grid point's mean over the seeds.
"""

from __future__ import annotations

import io
import itertools
import json
import math
import tarfile
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from raven_gym.training.config import TrainConfig, merge

#: The evaluation means a summary reports, in this order.
SUMMARY_KEYS = ("success_rate", "fall_rate", "path_length", "max_penetration", "return")


def set_dotted(cfg: TrainConfig, key: str, value: Any) -> TrainConfig:
    """``cfg`` with the field ``key`` (``"seed"``, ``"algo_kwargs.learning_rate"``,
    ``"env_kwargs.reward_weights.fall"``) set to ``value``; ``ValueError`` naming an unknown
    field."""
    data = cfg.to_dict()
    parts = key.split(".")
    if parts[0] not in data:
        raise ValueError(f"sweep key {key!r}: {parts[0]!r} is not a TrainConfig field "
                         f"(fields: {', '.join(sorted(data))})")
    node = data
    for p in parts[:-1]:
        child = node.get(p)
        if child is None:
            child = node[p] = {}
        if not isinstance(child, dict):
            raise ValueError(f"sweep key {key!r}: {p!r} is not a dict field")
        node = child
    node[parts[-1]] = value
    return merge(cfg, {parts[0]: data[parts[0]]}, source=f"sweep key {key!r}")


def trials(base: TrainConfig, seeds: Sequence[int], grid: Mapping[str, Sequence[Any]]
           ) -> list[tuple[str, dict[str, Any], TrainConfig]]:
    """Every (grid point, seed) combination: ``(name, params, config)``, grid-major."""
    for key, values in grid.items():
        if isinstance(values, (str, bytes)) or not isinstance(values, Sequence) or not values:
            raise ValueError(f"sweep grid {key!r} must be a non-empty list of values, got "
                             f"{values!r}")
    if not seeds:
        raise ValueError("a sweep needs at least one seed")
    keys = list(grid)
    out = []
    for combo in itertools.product(*(grid[k] for k in keys)):
        params = dict(zip(keys, combo))
        for seed in seeds:
            cfg = base
            for k, v in params.items():
                cfg = set_dotted(cfg, k, v)
            cfg = cfg.replace(seed=int(seed))
            name = "_".join([*(f"{k.rsplit('.', 1)[-1]}={v}" for k, v in params.items()),
                             f"seed{seed}"])
            out.append((name.replace("/", "-"), params, cfg))
    return out


def _pack(directory: Path) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        for path in sorted(directory.rglob("*")):
            tar.add(path, arcname=str(path.relative_to(directory)), recursive=False)
    return buf.getvalue()


def _unpack(data: bytes, directory: Path) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(data), mode="r:gz") as tar:
        tar.extractall(directory, filter="data")


def run_trial(cfg_dict: dict[str, Any], command: str) -> tuple[bytes, dict[str, Any]]:
    """One trial, where the task runs: train into a scratch directory; returns the packed run
    directory and where it ran (node id, wall time)."""
    from raven_gym.cluster import node_id
    from raven_gym.training.runner import train

    cfg = TrainConfig.from_dict(cfg_dict, source="sweep trial")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="raven_trial_") as tmp:
        run = Path(tmp) / "run"
        train(cfg, run, command=command, progress_bar=False)
        return _pack(run), {"node": node_id(), "wall_time": time.perf_counter() - t0}


def last_evaluation(run: Path) -> dict[str, Any]:
    """The means of the last evaluation in ``run/eval.json`` (empty if none)."""
    path = run / "eval.json"
    if not path.exists():
        return {}
    evals = json.loads(path.read_text())
    if not evals:
        return {}
    last = evals[-1]
    return {"step": last.get("step"), **{k: last.get(k) for k in SUMMARY_KEYS}}


def run_sweep(base: TrainConfig, seeds: Sequence[int], grid: Mapping[str, Sequence[Any]],
              out: str | Path, *, address: str | None = None, trial_cpus: float = 1.0,
              command: str = "sweep.py", log: Callable[[str], None] = print
              ) -> list[dict[str, Any]]:
    """Run every trial of the sweep as a Ray task (``trial_cpus`` CPUs each) on the Ray that
    :func:`raven_gym.cluster.connect` joins; returns the summary rows (also written to
    ``out/summary.json`` and ``out/summary.md``)."""
    from raven_gym.cluster import connect

    ray = connect(address, feature="sweep.py")
    out = Path(out)
    todo = trials(base, seeds, grid)
    names = [t[0] for t in todo]
    if len(set(names)) != len(names):
        raise ValueError(f"sweep trials must have distinct names, got {names}")
    task = ray.remote(num_cpus=trial_cpus, max_retries=0)(run_trial)
    pending: dict[Any, tuple[str, dict[str, Any], TrainConfig]] = {}
    where: dict[str, dict[str, Any]] = {}
    for name, params, cfg in todo:
        if (out / name / "model.zip").exists():
            log(f"  {name}: already in {out / name}, not run again")
            continue
        pending[task.remote(cfg.to_dict(), f"{command} [trial {name}]")] = (name, params, cfg)
    log(f"sweep: {len(todo)} trials, {len(pending)} to run on "
        f"{ray.cluster_resources().get('CPU', 0):g} CPUs")
    while pending:
        done, _ = ray.wait(list(pending), num_returns=1)
        name, _, _ = pending.pop(done[0])
        data, info = ray.get(done[0])
        _unpack(data, out / name)
        where[name] = info
        log(f"  {name}: done in {info['wall_time']:.0f} s on node {info['node'][:8]}")
    rows = [{"trial": name, "seed": cfg.seed, "params": params, **where.get(name, {}),
             **last_evaluation(out / name)} for name, params, cfg in todo]
    write_summary(out, rows, list(grid))
    return rows


def _mean(xs: list[Any]) -> float:
    vals = [float(x) for x in xs if x is not None and math.isfinite(float(x))]
    return sum(vals) / len(vals) if vals else float("nan")


def write_summary(out: Path, rows: list[dict[str, Any]], keys: list[str]) -> None:
    """``summary.json`` (every trial) and ``summary.md`` (every trial, then each grid point's
    mean over its seeds)."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(rows, indent=1, default=str))
    head = ["trial", "seed", *keys, "step", *SUMMARY_KEYS]
    lines = ["# Sweep summary", "", "Last evaluation of every trial (its `eval.json`):", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def fmt(v: Any) -> str:
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    for r in rows:
        cells = [r["trial"], r["seed"], *(r["params"].get(k) for k in keys), r.get("step"),
                 *(r.get(k) for k in SUMMARY_KEYS)]
        lines.append("| " + " | ".join(fmt(c) for c in cells) + " |")
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(json.dumps([r["params"].get(k) for k in keys]), []).append(r)
    lines += ["", "Mean over seeds per grid point:", "",
              "| " + " | ".join([*keys, "seeds", *SUMMARY_KEYS]) + " |",
              "|" + "---|" * (len(keys) + 1 + len(SUMMARY_KEYS))]
    for g in groups.values():
        cells = [*(g[0]["params"].get(k) for k in keys), len(g),
                 *(_mean([r.get(k) for r in g]) for k in SUMMARY_KEYS)]
        lines.append("| " + " | ".join(fmt(c) for c in cells) + " |")
    (out / "summary.md").write_text("\n".join(lines) + "\n")


__all__ = ["SUMMARY_KEYS", "last_evaluation", "run_sweep", "run_trial", "set_dotted",
           "trials", "write_summary"]
