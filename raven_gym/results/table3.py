"""Table III: every method against moving obstacles (``docs/make_results.py --motion ...``).

Settings: each ``obstacle_motion`` of :attr:`MotionConfig.motions` (``constant_velocity``,
``pursuit``) at speeds up to ``max_obstacle_speed`` (0.5 m/s), the command delay ``delay``
(0.06 s) and the training-default noise (σ 0.02 m / 0.02 rad / 0.02 m, velocity σ 0.05 m/s),
random scenarios. Protocol:

1. **Tuning** on seeds ``tuning_seed + i`` (650000, ...), per setting: the best fixed radius
   (with prediction) over ``sweep_radii`` by Table I's selection rule against MPC 1.0 m on
   the same seeds (:func:`~raven_gym.results.goals.select_best`).
2. **Evaluation** on seeds ``eval_seed + i`` (600000, ...), disjoint from every other table's
   and the trainer's: MPC 1.0 m with the constant-velocity prediction (the reference), MPC
   1.0 m without it (the ablation: obstacles planned where last seen), the best fixed radius,
   the delay-aware heuristic (its defaults), the learned models given in ``models`` (the
   shipped ones are trained on static obstacles: they read the paper's entries of the
   observation, not the velocity field, and are labelled as such) and those given in
   ``moving_models``, trained on moving obstacles (they read the velocity field; labelled
   "(moving-trained)").

The goals checked: the MPC's (success and falls with prediction, the ablation measurably
worse) and, for ``RAVEN (moving-trained)`` where it is given, success >= 98 % and a shorter
mean path than the heuristic at no more mean max penetration (the fixed-radius curve of the
issue's third goal is not evaluated on these seeds: only its tuned point is).

Outputs in ``out`` (``docs/results/<backend>/motion/``): ``table3.md`` and ``results.json``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from raven_gym._validation import require_int, require_non_negative, require_positive
from raven_gym.baselines import InflationHeuristic, format_radius
from raven_gym.config import OBSTACLE_MOTIONS
from raven_gym.evaluation.formatting import markdown
from raven_gym.evaluation.records import dump_json
from raven_gym.evaluation.runner import EpisodeResult, episode_seeds
from raven_gym.evaluation.stats import column_intervals, paired_difference
from raven_gym.results.goals import REFERENCE, Summary, select_best
from raven_gym.results.jobs import (
    Job,
    MethodSpec,
    heuristic_spec,
    mpc_spec,
    progress_logger,
    run_jobs,
    worker_pool,
)
from raven_gym.results.table1 import learned_specs

MOTION_EVAL_SEED = 600_000
MOTION_TUNING_SEED = 650_000
NO_PREDICTION = "MPC 1.0 m, no prediction"
#: The goals of the moving-obstacle issue for the MPC with prediction (constant velocity).
MPC_SUCCESS, MPC_FALL = 0.95, 0.03
#: The goal of the moving-obstacle issue for RAVEN trained on moving obstacles.
RAVEN_MOVING_SUCCESS = 0.98
MOVING = "moving-trained"
HEURISTIC = "Heuristic"


@dataclass
class MotionConfig:
    """Everything Table III depends on (module docstring)."""

    locomotion: str = "base"
    out: Path = Path("docs/results/base/motion")
    motions: tuple[str, ...] = ("constant_velocity", "pursuit")
    max_obstacle_speed: float = 0.5
    delay: float = 0.06
    episodes: int = 200
    tuning_episodes: int = 100
    eval_seed: int = MOTION_EVAL_SEED
    tuning_seed: int = MOTION_TUNING_SEED
    sweep_radii: tuple[float, ...] = (1.0, 1.1, 1.2, 1.3, 1.4)
    models: dict[str, Path | None] = field(default_factory=dict)
    moving_models: dict[str, Path | None] = field(default_factory=dict)
    workers: int = 2
    chunk: int = 10
    command: str = ""

    def __post_init__(self) -> None:
        self.out = Path(self.out)
        for m in self.motions:
            if m not in OBSTACLE_MOTIONS or m == "static":
                raise ValueError(f"motions must be among {OBSTACLE_MOTIONS[1:]}, got {m!r}")
        require_positive("max_obstacle_speed", self.max_obstacle_speed)
        require_non_negative("delay", self.delay)
        for name in ("episodes", "tuning_episodes", "workers", "chunk"):
            require_int(name, getattr(self, name), minimum=1)
        if not self.sweep_radii:
            raise ValueError("sweep_radii must hold at least one radius")
        for r in self.sweep_radii:
            require_positive("sweep_radii", r)

    def env_kwargs(self, motion: str) -> dict[str, Any]:
        return {"obstacle_motion": motion, "max_obstacle_speed": self.max_obstacle_speed,
                "delay": self.delay, "locomotion": self.locomotion}


@dataclass
class MotionResult:
    config: MotionConfig
    selections: dict[str, dict[str, Any]]
    columns: dict[str, dict[str, list[EpisodeResult]]]  # motion -> label -> episodes
    notes: list[str]
    seconds: float


def _label_learned(spec: MethodSpec, trained_on: str = "static-trained") -> MethodSpec:
    return MethodSpec(spec.kind, f"{spec.label} ({trained_on})", spec.params)


def run_table3(cfg: MotionConfig, *, log: Callable[[str], None] = print) -> MotionResult:
    t0 = time.perf_counter()
    notes: list[str] = []
    tune_seeds = episode_seeds(cfg.tuning_seed, cfg.tuning_episodes)
    eval_seeds = episode_seeds(cfg.eval_seed, cfg.episodes)
    learned = [_label_learned(s) for s in learned_specs(cfg.models, notes)]
    learned += [_label_learned(s, MOVING) for s in learned_specs(cfg.moving_models, notes)]
    selections: dict[str, dict[str, Any]] = {}
    columns: dict[str, dict[str, list[EpisodeResult]]] = {}
    with worker_pool(cfg.workers) as pool:
        for motion in cfg.motions:
            kw = cfg.env_kwargs(motion)
            radii = sorted(set(cfg.sweep_radii) | {1.0})
            jobs = [Job.make(mpc_spec(r), kw, tune_seeds) for r in radii]
            log(f"{motion}: tuning the fixed radius on {len(tune_seeds)} seeds")
            res = run_jobs(jobs, workers=cfg.workers, chunk=cfg.chunk, pool=pool,
                           progress=progress_logger(f"{motion} tuning", log, t0))
            sums = {r: Summary.of(x) for r, x in zip(radii, res)}
            sel = select_best(sums, sums[1.0])
            selections[motion] = {"radius": sel.value, "reason": sel.reason,
                                  "candidates": {format_radius(r): asdict(s)
                                                 for r, s in sums.items()}}
            best = mpc_spec(sel.value, f"best fixed radius ({format_radius(sel.value)} m)")
            specs = [mpc_spec(1.0), mpc_spec(1.0, NO_PREDICTION, predict=False), best,
                     heuristic_spec(InflationHeuristic().gain, HEURISTIC), *learned]
            log(f"{motion}: {len(specs)} columns on {len(eval_seeds)} seeds")
            res = run_jobs([Job.make(s, kw, eval_seeds) for s in specs], workers=cfg.workers,
                           chunk=cfg.chunk, pool=pool,
                           progress=progress_logger(f"{motion} evaluation", log, t0))
            columns[motion] = {s.label: r for s, r in zip(specs, res)}
    return MotionResult(cfg, selections, columns, notes, time.perf_counter() - t0)


def _fmt(iv: Any, scale: float = 1.0, digits: int = 3) -> str:
    return (f"{scale * iv.estimate:.{digits}f} [{scale * iv.low:.{digits}f}, "
            f"{scale * iv.high:.{digits}f}]")


def goal_lines(result: MotionResult) -> list[str]:
    """The MPC goals of the moving-obstacle issue, checked on the evaluation columns."""
    out = []
    for motion, cols in result.columns.items():
        ref, nopred = cols[REFERENCE], cols[NO_PREDICTION]
        s = Summary.of(ref)
        if motion == "constant_velocity":
            ok = s.success >= MPC_SUCCESS and s.fall <= MPC_FALL
            out.append(f"- {'met' if ok else 'MISSED'}: MPC 1.0 m with prediction on "
                       f"{motion}: success {100 * s.success:.1f} % (goal >= "
                       f"{100 * MPC_SUCCESS:g} %), falls {100 * s.fall:.1f} % (goal <= "
                       f"{100 * MPC_FALL:g} %)")
        by_seed = {r.seed: r.metrics for r in nopred}
        pairs = [(r.metrics, by_seed[r.seed]) for r in ref if r.seed in by_seed]
        d_s = paired_difference([float(a.success) for a, _ in pairs],
                                [float(b.success) for _, b in pairs])
        d_f = paired_difference([float(a.fell) for a, _ in pairs],
                                [float(b.fell) for _, b in pairs])
        worse = d_s.low > 0 or d_f.high < 0
        out.append(f"- {'met' if worse else 'not resolved'}: without prediction measurably "
                   f"worse on {motion}: success with − without {_fmt(d_s, 100, 1)} pp, falls "
                   f"{_fmt(d_f, 100, 1)} pp (95 % paired t intervals)")
        out += _moving_raven_lines(motion, cols)
    return out


def _moving_raven_lines(motion: str, cols: dict[str, list[EpisodeResult]]) -> list[str]:
    label = f"RAVEN ({MOVING})"
    if label not in cols:
        return []
    s, h = Summary.of(cols[label]), Summary.of(cols[HEURISTIC])
    ok = s.success >= RAVEN_MOVING_SUCCESS
    shorter, no_more = s.path_length < h.path_length, s.max_penetration <= h.max_penetration
    return [
        f"- {'met' if ok else 'MISSED'}: {label} on {motion}: success {100 * s.success:.1f} % "
        f"(goal >= {100 * RAVEN_MOVING_SUCCESS:g} %), falls {100 * s.fall:.1f} %",
        f"- {'met' if shorter and no_more else 'MISSED'}: {label} on {motion} shorter than "
        f"the heuristic at no more penetration: path {s.path_length:.3f} m vs "
        f"{h.path_length:.3f} m, max penetration {s.max_penetration:.3f} m vs "
        f"{h.max_penetration:.3f} m",
    ]


def write_markdown(result: MotionResult) -> Path:
    cfg = result.config
    cfg.out.mkdir(parents=True, exist_ok=True)
    lines = [
        "# Table III: moving obstacles",
        "",
        f"Backend `{cfg.locomotion}`, obstacle speeds up to {cfg.max_obstacle_speed:g} m/s, "
        f"command delay {cfg.delay:g} s, training-default noise, random scenarios; "
        f"{cfg.episodes} evaluation episodes per column on seeds {cfg.eval_seed}+ (the same "
        f"seeds in every column), the fixed radius tuned on {cfg.tuning_episodes} seeds "
        f"{cfg.tuning_seed}+. 95 % intervals: Wilson for the rates, t for the means. "
        f"Generated by `{cfg.command or 'docs/make_results.py --motion'}` in "
        f"{result.seconds / 60:.1f} min.",
        "",
    ]
    for motion, cols in result.columns.items():
        lines += [f"## `{motion}`", ""]
        rows = [["method", "success %", "falls %", "path m", "max penetration m",
                 "min clearance m"]]
        for label, res in cols.items():
            iv = column_intervals(res)
            rows.append([label, _fmt(iv["success"], 100, 1), _fmt(iv["fell"], 100, 1),
                         _fmt(iv["path_length"]), _fmt(iv["max_penetration"]),
                         _fmt(iv["min_clearance"])])
        sel = result.selections[motion]
        lines += [markdown(rows), "",
                  f"Best fixed radius {sel['radius']:g} m: {sel['reason']}.", ""]
    lines += ["## Goals", "", *goal_lines(result), ""]
    if result.notes:
        lines += ["## Notes", "", *(f"- {n}" for n in result.notes), ""]
    path = cfg.out / "table3.md"
    path.write_text("\n".join(lines))
    return path


def write_json(result: MotionResult) -> Path:
    cfg = result.config
    data = {
        "config": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items()
                   if k not in ("models", "moving_models")},
        "models": {k: None if v is None else str(v) for k, v in cfg.models.items()},
        "moving_models": {k: None if v is None else str(v)
                          for k, v in cfg.moving_models.items()},
        "selections": result.selections,
        "columns": {m: {label: [r.as_dict() for r in res]
                        for label, res in cols.items()}
                    for m, cols in result.columns.items()},
        "notes": result.notes,
        "seconds": result.seconds,
    }
    return dump_json(cfg.out / "results.json", data)


def make_table3(cfg: MotionConfig, *, log: Callable[[str], None] = print) -> list[Path]:
    result = run_table3(cfg, log=log)
    paths = [write_markdown(result), write_json(result)]
    for p in paths:
        log(f"wrote {p}")
    return paths


__all__ = [
    "MOTION_EVAL_SEED",
    "MOTION_TUNING_SEED",
    "NO_PREDICTION",
    "MotionConfig",
    "MotionResult",
    "goal_lines",
    "make_table3",
    "run_table3",
]
