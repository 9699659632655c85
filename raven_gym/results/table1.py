"""The paper's Table I, end to end: tuning, evaluation, goals, tables and figures.

Protocol (all numbers are the defaults of :class:`Table1Config`):

1. **Tuning** on seeds ``tuning_seed + i`` (200000, 200001, ...), in the tuning setting (delay
   0.06 s, the training-default estimation noise σ = 0.02 m / 0.02 rad / 0.02 m):

   * a fixed-radius sweep (MPC with every planning radius r, r = 0.90, 0.95, ..., 1.40 m);
   * the delay-aware inflation heuristic for every gain k of a grid.

   Each candidate c gets its mean max penetration P_c, mean path length L_c, success rate S_c and
   fall rate F_c. With P_ref the penetration of MPC 1.0 m on the same seeds, the selection rule
   (:func:`select_best`) is

       admissible(c)  ⇔  P_c ≤ ρ · P_ref  and  S_c ≥ S_min  and  F_c ≤ F_max
       best           =  argmin_{admissible c} L_c      (ties: the smaller parameter)

   with ρ = 0.25, S_min = 0.99, F_max = 0.01 — the safety and reliability bars RAVEN must clear
   itself — so the "best fixed radius" is the *cheapest fixed radius that is as safe as RAVEN
   has to be*, and RAVEN can only beat it by a shorter path. When no candidate is admissible the
   rule falls back to the smallest P_c among those meeting the success and fall bars (then among
   all), and says so.

2. **Evaluation** on seeds ``eval_seed + i`` (100000, ...), disjoint from the tuning seeds and
   from the trainer's seeds (training envs start at seed 0 + env index; its periodic
   evaluations use 1000000 + i): every method at every delay, without and with the noise, each
   column on the same seeds so that columns compare pair by pair.

3. **The fixed-radius curve** on the evaluation seeds at the curve delays (0.06, 0.12 s, with
   noise): mean (P, L) of every swept radius, against which every method's point is placed.

4. **Goals** (:func:`check_goals`), figures (:mod:`raven_gym.viz.figures`), Markdown and the raw
   per-episode JSON.

Episodes are independent (each is reset with its own seed), so they run in a process pool
(:func:`run_jobs`); results are put back in seed order and are bit-identical to a serial run.
"""

from __future__ import annotations

import json
import math
import pickle
import shutil
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

from raven_gym._validation import require_int, require_non_negative, require_positive
from raven_gym.baselines import format_radius
from raven_gym.evaluation.methods import LearnedMethodUnavailable, load_policy
from raven_gym.evaluation.runner import EpisodeResult, episode_seeds, setting_env_kwargs
from raven_gym.metrics import EpisodeMetrics
from raven_gym.results.goals import (
    BARS,
    RAVEN,
    REFERENCE,
    RL,
    GoalCheck,
    Selection,
    Summary,
    check_goals,
    select_best,
    summaries,
)
from raven_gym.results.jobs import (
    Job,
    MethodSpec,
    heuristic_spec,
    job_id,
    model_fingerprint,
    mpc_spec,
    progress_logger,
    run_or_reuse,
    worker_pool,
)

#: First evaluation seed (episode i of every column is reset with EVAL_SEED + i).
EVAL_SEED = 100_000
#: First tuning seed (disjoint from the evaluation seeds for any episode count below 100000).
TUNING_SEED = 200_000
#: Command delays of the table [s].
DELAYS = (0.0, 0.06, 0.12)
#: The training-default estimation noise (σ_pos [m], σ_ψ [rad], σ_obs [m]).
TRAINING_NOISE = (0.02, 0.02, 0.02)
#: Fixed radii of the sweep [m].
SWEEP_RADII = tuple(round(0.9 + 0.05 * i, 2) for i in range(11))
#: Gains k of the heuristic tried on the tuning seeds.
HEURISTIC_GAINS = (0.1, 0.25, 0.5, 1.0, 2.0, 3.0)
#: Turn lever c [m] of the heuristic (its yaw-rate term, fixed while k is tuned).
HEURISTIC_TURN_LEVER = 1.0
#: Only obstacles ahead within this distance [m] are inflated by the Table I heuristic
#: (``InflationHeuristic.reach``); ``None`` (the default): every obstacle ahead.
HEURISTIC_REACH: float | None = None


def heuristic_shape(h: Mapping[str, Any]) -> dict[str, float]:
    """:meth:`Table1Config.heuristic_shape` from its record in ``tuning.json`` (``reach`` and
    ``keep_gaps`` given only when set, so that a record written before ``keep_gaps`` existed
    names the same jobs)."""
    shape = {"turn_lever": h["turn_lever"]}
    if h.get("reach") is not None:
        shape.update(reach=h["reach"], reach_ramp=h["reach_ramp"])
    if h.get("keep_gaps") is not None:
        shape.update(keep_gaps=h["keep_gaps"])
    return shape


@dataclass
class Table1Config:
    """Everything one backend's Table I depends on (see the module docstring).

    ``models`` maps ``"rl"`` / ``"raven"`` to a model directory; a missing directory skips that
    method with a note. ``out`` is the folder of this backend's outputs.
    """

    locomotion: str = "base"
    out: Path = Path("docs/results/base")
    episodes: int = 200
    tuning_episodes: int = 200
    eval_seed: int = EVAL_SEED
    tuning_seed: int = TUNING_SEED
    delays: tuple[float, ...] = DELAYS
    noise: tuple[float, float, float] = TRAINING_NOISE
    tuning_delay: float = 0.06
    sweep_radii: tuple[float, ...] = SWEEP_RADII
    curve_radii: tuple[float, ...] = SWEEP_RADII
    curve_delays: tuple[float, ...] = (0.06, 0.12)
    heuristic_gains: tuple[float, ...] = HEURISTIC_GAINS
    heuristic_turn_lever: float = HEURISTIC_TURN_LEVER
    heuristic_reach: float | None = HEURISTIC_REACH
    heuristic_reach_ramp: float = 0.0
    heuristic_keep_gaps: float | None = None
    pen_ratio: float = BARS.pen_ratio
    models: dict[str, Path | None] = field(default_factory=dict)
    paper_scenario: str = "paper"
    confidence: float = 0.95
    workers: int = 2
    chunk: int = 10
    command: str = ""

    def __post_init__(self) -> None:
        self.out = Path(self.out)
        self.episodes = require_int("episodes", self.episodes, minimum=1)
        self.tuning_episodes = require_int("tuning_episodes", self.tuning_episodes, minimum=1)
        eval_seeds = set(episode_seeds(self.eval_seed, self.episodes))
        if eval_seeds & set(episode_seeds(self.tuning_seed, self.tuning_episodes)):
            raise ValueError(
                f"tuning seeds {self.tuning_seed}.. overlap the evaluation seeds "
                f"{self.eval_seed}..{self.eval_seed + self.episodes - 1}"
            )
        for name in ("delays", "curve_delays", "sweep_radii", "curve_radii", "heuristic_gains"):
            values = tuple(float(v) for v in getattr(self, name))
            if not values:
                raise ValueError(f"{name} must hold at least one value")
            if len(set(values)) != len(values):
                raise ValueError(f"{name} has duplicates: {values}")
            setattr(self, name, values)
        if 1.0 not in self.sweep_radii:
            raise ValueError(
                f"sweep_radii must contain the reference 1.0 m, got {self.sweep_radii}"
            )
        for d in self.curve_delays:
            if d not in self.delays:
                raise ValueError(f"curve delay {d} is not one of the delays {self.delays}")
        self.tuning_delay = require_non_negative("tuning_delay", self.tuning_delay)
        self.pen_ratio = require_positive("pen_ratio", self.pen_ratio)
        self.heuristic_turn_lever = require_non_negative(
            "heuristic_turn_lever", self.heuristic_turn_lever
        )
        if self.heuristic_reach is not None:
            self.heuristic_reach = require_positive("heuristic_reach", self.heuristic_reach)
        self.heuristic_reach_ramp = require_non_negative(
            "heuristic_reach_ramp", self.heuristic_reach_ramp
        )
        if self.heuristic_reach_ramp > 0 and self.heuristic_reach is None:
            raise ValueError("heuristic_reach_ramp needs heuristic_reach")
        if self.heuristic_keep_gaps is not None:
            self.heuristic_keep_gaps = require_positive("heuristic_keep_gaps",
                                                        self.heuristic_keep_gaps)
        self.workers = require_int("workers", self.workers, minimum=1)
        self.chunk = require_int("chunk", self.chunk, minimum=1)

    def heuristic_shape(self) -> dict[str, float]:
        """The heuristic's arguments other than the gain (fixed while the gain is tuned)."""
        return heuristic_shape({"turn_lever": self.heuristic_turn_lever,
                                "reach": self.heuristic_reach,
                                "reach_ramp": self.heuristic_reach_ramp,
                                "keep_gaps": self.heuristic_keep_gaps})

    def settings(self) -> dict[str, dict[str, Any]]:
        """Setting name -> env kwargs (delay excluded) of the two table halves."""
        loco = {"locomotion": self.locomotion}
        return {
            "no noise": setting_env_kwargs("random", (0.0, 0.0, 0.0), **loco),
            "noise": setting_env_kwargs("random", self.noise, **loco),
        }


@dataclass
class Table1Result:
    """Everything :func:`run_table1` computed (results keyed like :func:`check_goals`'s input)."""

    config: Table1Config
    tuning_radii: dict[float, list[EpisodeResult]]
    tuning_gains: dict[float, list[EpisodeResult]]
    radius: Selection
    gain: Selection
    methods: list[MethodSpec]
    table: dict[tuple[str, float], dict[str, list[EpisodeResult]]]
    curves: dict[tuple[str, float], dict[float, list[EpisodeResult]]]
    notes: list[str]
    goals: list[GoalCheck]
    files: list[Path]
    wall_s: float


def learned_specs(models: Mapping[str, Path | None], notes: list[str]) -> list[MethodSpec]:
    """RL and RAVEN specs for the model directories that exist (a note for each one skipped)."""
    out = []
    for kind, label in (("rl", RL), ("raven", RAVEN)):
        if kind not in models:  # not asked for
            continue
        d = models[kind]
        if d is None or not Path(d).is_dir():
            notes.append(f"{label} skipped: no model directory {d}")
            continue
        try:
            load_policy(d)
        except LearnedMethodUnavailable as exc:
            notes.append(f"{label} skipped: {exc}")
            continue
        out.append(MethodSpec(kind, label, (("model_dir", str(d)),
                                            ("fingerprint", model_fingerprint(d)))))
    return out


def episodes_by_job(result: Table1Result) -> dict[Job, list[EpisodeResult]]:
    """Every column of ``result`` (tuning, table, curve) keyed by the job that ran it
    (:func:`job_id`: label-free, learned models by their fingerprint), rebuilt from its
    config, so that :func:`run_table1` ``reuse`` can take the columns a new run shares."""
    cfg = result.config
    settings = cfg.settings()
    tune_kwargs = {**settings["noise"], "delay": cfg.tuning_delay}
    tuning_seeds = episode_seeds(cfg.tuning_seed, cfg.tuning_episodes)
    eval_seeds = episode_seeds(cfg.eval_seed, cfg.episodes)
    shape = cfg.heuristic_shape()
    out: dict[Job, list[EpisodeResult]] = {}
    for r, res in result.tuning_radii.items():
        out[job_id(Job.make(mpc_spec(r), tune_kwargs, tuning_seeds))] = res
    for k, res in result.tuning_gains.items():
        out[job_id(Job.make(heuristic_spec(k, **shape), tune_kwargs, tuning_seeds))] = res
    specs = {m.label: m for m in result.methods}
    for (sname, d), columns in result.table.items():
        for label, res in columns.items():
            job = Job.make(specs[label], {**settings[sname], "delay": d}, eval_seeds)
            out[job_id(job)] = res
    for (sname, d), columns in result.curves.items():
        for r, res in columns.items():
            out[job_id(Job.make(mpc_spec(r), {**settings[sname], "delay": d}, eval_seeds))] = res
    return out


def episodes_from_results(out: Path | str) -> dict[Job, list[EpisodeResult]]:
    """Every column of the raw per-episode JSON that :func:`run_table1` wrote to ``out``
    (``tuning.json``, ``table_*.json``, ``curve.json``; e.g. the committed ``docs/results/base``)
    keyed like :func:`episodes_by_job`, so that ``run_table1(reuse=...)`` can start from them in
    a fresh clone, without the cache of the last run. A learned column is taken only if its
    method records the model's fingerprint (a result written before fingerprints were recorded
    names a directory whose model may have been replaced since: it reruns). Missing files give
    no columns; a malformed one raises ValueError naming it."""
    out = Path(out)
    known: dict[Job, list[EpisodeResult]] = {}

    def read(name: str) -> dict[str, Any] | None:
        f = out / name
        if not f.is_file():
            return None
        try:
            return json.loads(f.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{f}: not JSON ({exc})") from None

    def seeds(rng: str) -> tuple[int, ...]:
        lo, _, hi = str(rng).partition("..")
        return tuple(range(int(lo), int(hi) + 1))

    def number(x: Any) -> float:
        return math.nan if x is None else float(x)  # dump_json's null / "inf" / "-inf"

    def episodes(column: Mapping[str, Any]) -> list[EpisodeResult]:
        res = []
        for e in column["episodes"]:
            e = dict(e)
            seed = int(e.pop("seed"))
            for k in ("path_length", "max_penetration", "min_clearance", "duration"):
                e[k] = number(e[k])
            if e["time_to_completion"] is not None:
                e["time_to_completion"] = float(e["time_to_completion"])
            res.append(EpisodeResult(seed, EpisodeMetrics(**e)))
        return res

    def put(spec: MethodSpec, env_kwargs: Mapping[str, Any], rng: str, column: Mapping) -> None:
        known[job_id(Job.make(spec, env_kwargs, seeds(rng)))] = episodes(column)

    try:
        tuning = read("tuning.json")
        if tuning is not None:
            shape = heuristic_shape(tuning["heuristic"])
            for r, col in tuning["radii"].items():
                put(mpc_spec(float(r)), tuning["setting"], tuning["tuning_seeds"], col)
            for k, col in tuning["gains"].items():
                put(heuristic_spec(float(k), **shape), tuning["setting"],
                    tuning["tuning_seeds"], col)
        for f in sorted(out.glob("table_*.json")):
            data = read(f.name)
            assert data is not None
            specs = {}
            for m in data["methods"]:
                m = dict(m)
                kind, label = m.pop("kind"), m.pop("label")
                if kind in ("rl", "raven") and "fingerprint" not in m:
                    continue
                specs[label] = MethodSpec(kind, label, tuple(m.items()))
            setting = data["settings"][data["setting"]]
            for col in data["columns"]:
                if col["label"] in specs:
                    put(specs[col["label"]], {**setting, "delay": col["delay"]},
                        data["eval_seeds"], col)
        curve = read("curve.json")
        if curve is not None:
            for c in curve["curves"]:
                for r, col in c["radii"].items():
                    put(mpc_spec(float(r)), {**curve["settings"][c["setting"]],
                                             "delay": c["delay"]}, curve["eval_seeds"], col)
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, ValueError) and str(exc).startswith(str(out)):
            raise
        raise ValueError(f"{out}: not a Table I result written by run_table1 "
                         f"({type(exc).__name__}: {exc})") from None
    return known


def run_table1(
    config: Table1Config,
    *,
    log: Callable[[str], None] = print,
    cache: Path | None = None,
    reuse: Table1Result | Mapping[Job, list[EpisodeResult]] | None = None,
) -> Table1Result:
    """Run the whole protocol of the module docstring; returns what was computed (the
    artifacts are written by :func:`raven_gym.results.table1_report.write_all`, or run and
    written in one call by :func:`raven_gym.results.table1_report.make_table1`). With
    ``cache``, the result is pickled there (so that the artifacts can be redone without
    rerunning).

    ``reuse`` (an earlier result, e.g. the cache of the last run, or the columns of
    :func:`episodes_from_results`) supplies every column this run shares with it: the same
    method (learned models by :func:`model_fingerprint`, so a retrained model reruns and a
    copied one does not), env settings and seeds (:func:`episodes_by_job`); the rest runs, and
    a note says how many episodes were taken.
    Episodes are taken as they are: reuse a result of the same code and library versions."""
    t0 = time.perf_counter()
    cfg = config
    notes: list[str] = []
    if reuse is None:
        known: dict[Job, list[EpisodeResult]] = {}
    else:  # a copy: the columns this run adds do not go into the caller's mapping
        known = dict(episodes_by_job(reuse) if isinstance(reuse, Table1Result) else reuse)
    reused: list[int] = []
    settings = cfg.settings()
    _check_settings(cfg, settings)  # bad settings fail here, before any worker starts
    with worker_pool(cfg.workers) as pool:

        def run(jobs: Sequence[Job], phase: str) -> list[list[EpisodeResult]]:
            res, _, n_taken = run_or_reuse(jobs, known, workers=cfg.workers, chunk=cfg.chunk,
                                           pool=pool, progress=progress_logger(phase, log, t0))
            reused.append(n_taken)
            return res

        # 1. Tuning.
        tuning_radii, tuning_gains, radius, gain = _tune(cfg, settings["noise"], run, log)
        # 2. Evaluation and 3. the curve, in one batch (shared columns run once).
        methods = [
            mpc_spec(1.0, REFERENCE),
            mpc_spec(radius.value, f"Best fixed {format_radius(radius.value)} m"),
            heuristic_spec(gain.value, f"Heuristic k={gain.value:g}", **cfg.heuristic_shape()),
            *learned_specs(cfg.models, notes),
        ]
        for n in notes:
            log(f"note: {n}")
        wanted, runs = _evaluation_jobs(cfg, settings, methods, radius.value)
        job_list = list(wanted)  # label-free ids; runs[id] is a job to run for each
        log(f"evaluation: {len(job_list)} columns x {cfg.episodes} episodes")
        res = run([runs[j] for j in job_list], "evaluation")
        if reuse is not None:
            notes.append(f"{sum(reused)} episodes taken from an earlier run (reuse); the "
                         f"other columns ran afresh")
            log(f"note: {notes[-1]}")
    table, curves = _columns(job_list, res, wanted, methods)
    goals = check_goals(summaries(table), summaries(curves))
    result = Table1Result(
        cfg, tuning_radii, tuning_gains, radius, gain, methods, table, curves, notes, goals,
        [], 0.0,
    )  # fmt: skip
    result.wall_s = time.perf_counter() - t0
    if cache is not None:  # the episodes survive a failure while the artifacts are written
        cache.parent.mkdir(parents=True, exist_ok=True)
        cache.write_bytes(pickle.dumps(result))
        log(f"results cached in {cache}")
    return result


def _check_settings(cfg: Table1Config, settings: Mapping[str, Mapping[str, Any]]) -> None:
    """Every setting makes an env (at the longest delay), or ``ValueError`` naming it."""
    for name, kwargs in settings.items():
        try:
            gym.make("RavenMeta-v0", **kwargs, delay=max(cfg.delays)).close()
        except ValueError as exc:
            raise ValueError(f"setting {name!r}: {exc}") from None


def _tune(cfg: Table1Config, noisy: Mapping[str, Any],
          run: Callable[[Sequence[Job], str], list[list[EpisodeResult]]],
          log: Callable[[str], None]) -> tuple[dict, dict, Selection, Selection]:
    """The tuning sweeps (radii and heuristic gains at the tuning delay, with noise) and the
    two selections against MPC 1.0 m on the same seeds."""
    tuning_seeds = episode_seeds(cfg.tuning_seed, cfg.tuning_episodes)
    tune_kwargs = {**noisy, "delay": cfg.tuning_delay}
    radius_specs = {r: mpc_spec(r) for r in cfg.sweep_radii}
    shape = cfg.heuristic_shape()  # fixed while the gain is tuned
    gain_specs = {k: heuristic_spec(k, **shape) for k in cfg.heuristic_gains}
    jobs = [Job.make(s, tune_kwargs, tuning_seeds) for s in radius_specs.values()]
    jobs += [Job.make(s, tune_kwargs, tuning_seeds) for s in gain_specs.values()]
    log(f"tuning: {len(jobs)} candidates x {len(tuning_seeds)} episodes")
    res = run(jobs, "tuning")
    n_r = len(radius_specs)
    tuning_radii = dict(zip(radius_specs, res[:n_r]))
    tuning_gains = dict(zip(gain_specs, res[n_r:]))
    ref = Summary.of(tuning_radii[1.0])
    radius = select_best(
        {r: Summary.of(v) for r, v in tuning_radii.items() if r != 1.0} or {1.0: ref},
        ref,
        pen_ratio=cfg.pen_ratio,
    )
    gain = select_best(
        {k: Summary.of(v) for k, v in tuning_gains.items()}, ref, pen_ratio=cfg.pen_ratio
    )
    log(f"best fixed radius {radius.value:g} m ({radius.reason})")
    log(f"heuristic gain {gain.value:g} ({gain.reason})")
    return tuning_radii, tuning_gains, radius, gain


def _evaluation_jobs(cfg: Table1Config, settings: Mapping[str, Mapping[str, Any]],
                     methods: Sequence[MethodSpec], radius: float
                     ) -> tuple[dict[Job, list[tuple[str, tuple[str, float], Any]]],
                                dict[Job, Job]]:
    """The table's columns and the curve's, keyed by label-free job id (a column the table
    and the curve share runs once): id -> [(kind, (setting, delay), label or radius)], and
    id -> a job to run for it."""
    eval_seeds = episode_seeds(cfg.eval_seed, cfg.episodes)
    wanted: dict[Job, list[tuple[str, tuple[str, float], Any]]] = {}
    runs: dict[Job, Job] = {}
    for sname, skw in settings.items():
        for d in cfg.delays:
            for spec in methods:
                job = Job.make(spec, {**skw, "delay": d}, eval_seeds)
                runs.setdefault(job_id(job), job)
                wanted.setdefault(job_id(job), []).append(("table", (sname, d), spec.label))
    for d in cfg.curve_delays:
        for r in sorted({*cfg.curve_radii, radius}):
            job = Job.make(mpc_spec(r), {**settings["noise"], "delay": d}, eval_seeds)
            runs.setdefault(job_id(job), job)
            wanted.setdefault(job_id(job), []).append(("curve", ("noise", d), r))
    return wanted, runs


def _columns(job_list: Sequence[Job], res: Sequence[list[EpisodeResult]],
             wanted: Mapping[Job, list[tuple[str, tuple[str, float], Any]]],
             methods: Sequence[MethodSpec]) -> tuple[dict, dict]:
    """The results put in place: the table (setting, delay) -> label -> episodes, in method
    order, and the curves (setting, delay) -> radius -> episodes."""
    table: dict[tuple[str, float], dict[str, list[EpisodeResult]]] = {}
    curves: dict[tuple[str, float], dict[float, list[EpisodeResult]]] = {}
    for job, results in zip(job_list, res):
        for kind, key, name in wanted[job]:
            if kind == "table":
                table.setdefault(key, {})[name] = results
            else:
                curves.setdefault(key, {})[name] = results
    order = [m.label for m in methods]
    table = {k: {m: v[m] for m in order if m in v} for k, v in table.items()}
    return table, curves


def copy_learning_curves(models: Mapping[str, Path | None], out: Path) -> dict[str, Path]:
    """Copy ``curves.png`` of every existing model directory to ``out/curves_<kind>.png``."""
    got = {}
    for kind, d in models.items():
        if d is None:
            continue
        src = Path(d) / "curves.png"
        if src.is_file():
            dst = out / f"curves_{kind}.png"
            shutil.copyfile(src, dst)
            got[kind] = dst
    return got


__all__ = [
    "DELAYS",
    "EVAL_SEED",
    "HEURISTIC_GAINS",
    "HEURISTIC_REACH",
    "HEURISTIC_TURN_LEVER",
    "SWEEP_RADII",
    "TRAINING_NOISE",
    "TUNING_SEED",
    "Table1Config",
    "Table1Result",
    "copy_learning_curves",
    "episodes_by_job",
    "episodes_from_results",
    "heuristic_shape",
    "learned_specs",
    "run_table1",
]
