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

import contextlib
import hashlib
import itertools
import json
import math
import multiprocessing
import pickle
import shutil
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from raven_gym._validation import require_int, require_non_negative, require_positive
from raven_gym.evaluation.runner import Column, EpisodeResult, episode_seeds, run_column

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
#: Label of the reference column of the paired differences and the goals.
REFERENCE = "MPC 1.0 m"
RAVEN = "RAVEN"
RL = "RL"


# --------------------------------------------------------------------------------------------
# Methods as picklable specifications (built inside the worker processes)


@dataclass(frozen=True)
class MethodSpec:
    """A method to build in a worker: ``kind`` is ``"mpc"`` (``radius``), ``"heuristic"``
    (``gain`` and the other :class:`~raven_gym.evaluation.methods.InflationHeuristic`
    arguments), ``"rl"`` or ``"raven"`` (``model_dir``); ``label`` names its column."""

    kind: str
    label: str
    params: tuple[tuple[str, Any], ...] = ()

    def build(self) -> Any:
        from raven_gym.evaluation.methods import FixedRadiusMpc, InflationHeuristic, LearnedPolicy

        p = dict(self.params)
        if self.kind == "mpc":
            return FixedRadiusMpc(p["radius"], lookahead=p.get("lookahead", 0), name=self.label)
        if self.kind == "heuristic":
            return InflationHeuristic(**p, name=self.label)
        if self.kind in ("rl", "raven"):
            env_id = "RavenMeta-v0" if self.kind == "raven" else "DirectNav-v0"
            return LearnedPolicy(p["model_dir"], env_id, name=self.label)
        raise ValueError(f"method kind must be mpc, heuristic, rl or raven, got {self.kind!r}")

    def as_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "label": self.label, **dict(self.params)}


def mpc_spec(radius: float, label: str | None = None, lookahead: int = 0) -> MethodSpec:
    """MPC with every radius ``radius`` [m]; ``lookahead`` j > 0: the lead-compensated MPC
    (``MpcConfig.command_lookahead``; the parameter is recorded only when set)."""
    from raven_gym.evaluation.methods import format_radius

    radius = require_positive("radius", radius)
    lookahead = require_int("lookahead", lookahead, minimum=0)
    params: tuple[tuple[str, Any], ...] = (("radius", radius),)
    name = f"MPC {format_radius(radius)} m"
    if lookahead:
        params += (("lookahead", lookahead),)
        name += f", lead {lookahead}"
    return MethodSpec("mpc", label or name, params)


def heuristic_spec(gain: float, label: str | None = None, **kwargs: float) -> MethodSpec:
    gain = require_non_negative("gain", gain)
    params = (("gain", gain), *sorted(kwargs.items()))
    return MethodSpec("heuristic", label or f"Heuristic k={gain:g}", params)


# --------------------------------------------------------------------------------------------
# Parallel execution


@dataclass(frozen=True)
class Job:
    """``spec`` run at ``env_kwargs`` (its delay included) on ``seeds``."""

    spec: MethodSpec
    env_kwargs: tuple[tuple[str, Any], ...]
    seeds: tuple[int, ...]

    @staticmethod
    def make(spec: MethodSpec, env_kwargs: Mapping[str, Any], seeds: Sequence[int]) -> Job:
        return Job(spec, tuple(sorted(env_kwargs.items())), tuple(int(s) for s in seeds))


_WORKER_METHODS: dict[MethodSpec, Any] = {}


def _run_chunk(task: tuple[int, MethodSpec, tuple[tuple[str, Any], ...], tuple[int, ...]]):
    """Worker: run one chunk of a job's seeds; returns (job index, results)."""
    index, spec, env_kwargs, seeds = task
    method = _WORKER_METHODS.get(spec)
    if method is None:
        method = _WORKER_METHODS[spec] = spec.build()
    kwargs = dict(env_kwargs)
    delay = float(kwargs["delay"]) if "delay" in kwargs else "profile"
    column = Column(method, delay, {**kwargs, **method.env_kwargs()})
    try:
        run_column(column, seeds)
    finally:
        if column.env is not None:
            column.env.close()
    return index, column.results


def run_jobs(
    jobs: Sequence[Job],
    *,
    workers: int = 2,
    chunk: int = 10,
    progress: Callable[[int, int], None] | None = None,
    pool: Any = None,
) -> list[list[EpisodeResult]]:
    """Run every job; returns, per job, its results in the order of ``job.seeds``.

    Each job is cut into chunks of ``chunk`` seeds that run in ``workers`` processes (a
    ``spawn`` pool, or ``pool`` if given); ``workers=1`` runs them here, one after the other.
    Every episode is reset with its own seed, so the results do not depend on the chunking or
    the number of workers. ``progress(done, total)`` is called after every chunk (episodes).
    """
    workers = require_int("workers", workers, minimum=1)
    chunk = require_int("chunk", chunk, minimum=1)
    tasks = []
    for i, job in enumerate(jobs):
        for k in range(0, len(job.seeds), chunk):
            tasks.append((i, job.spec, job.env_kwargs, job.seeds[k : k + chunk]))
    # Longest first would need timings; interleaving jobs keeps the two workers balanced.
    total = sum(len(j.seeds) for j in jobs)
    got: list[dict[int, EpisodeResult]] = [{} for _ in jobs]
    done = 0

    def take(index: int, results: list[EpisodeResult]) -> None:
        nonlocal done
        for r in results:
            got[index][r.seed] = r
        done += len(results)
        if progress is not None:
            progress(done, total)

    if workers == 1 and pool is None:
        for t in tasks:
            take(*_run_chunk(t))
    else:
        own = pool is None
        if own:
            pool = multiprocessing.get_context("spawn").Pool(workers)
        try:
            for index, results in pool.imap_unordered(_run_chunk, tasks):
                take(index, results)
        except BaseException:
            if own:
                pool.terminate()
            raise
        finally:
            if own:
                pool.close()
                pool.join()
    out = []
    for job, results in zip(jobs, got):
        missing = [s for s in job.seeds if s not in results]
        if missing:
            raise RuntimeError(f"{job.spec.label}: no result for seeds {missing[:5]}")
        out.append([results[s] for s in job.seeds])
    return out


# --------------------------------------------------------------------------------------------
# Summaries, selection rule and goals


@dataclass(frozen=True)
class Summary:
    """Means over one column: path length L [m], max penetration P [m], success and fall rates,
    over ``n`` episodes."""

    path_length: float
    max_penetration: float
    success: float
    fall: float
    n: int

    @staticmethod
    def of(results: Sequence[EpisodeResult]) -> Summary:
        if not results:
            raise ValueError("a summary needs at least one episode")
        ms = [r.metrics for r in results]
        return Summary(
            float(np.mean([m.path_length for m in ms])),
            float(np.mean([m.max_penetration for m in ms])),
            float(np.mean([m.success for m in ms])),
            float(np.mean([m.fell for m in ms])),
            len(ms),
        )


@dataclass(frozen=True)
class Selection:
    """Outcome of :func:`select_best`: the chosen parameter, why, and which were admissible."""

    value: float
    reason: str
    admissible: tuple[float, ...]
    reference_penetration: float


def select_best(
    candidates: Mapping[float, Summary],
    reference: Summary,
    *,
    pen_ratio: float = 0.25,
    min_success: float = 0.99,
    max_fall: float = 0.01,
) -> Selection:
    """The selection rule of the module docstring.

    Args:
        candidates: parameter (radius [m] or gain) -> its summary on the tuning seeds.
        reference: MPC 1.0 m's summary on the same seeds and setting.
        pen_ratio: ρ, the largest admissible P_c / P_ref.
        min_success, max_fall: the reliability bars (rates in [0, 1]).
    """
    if not candidates:
        raise ValueError("candidates must hold at least one candidate")
    bound = pen_ratio * reference.max_penetration
    reliable = [c for c, s in candidates.items() if s.success >= min_success and s.fall <= max_fall]
    admissible = sorted(c for c in reliable if candidates[c].max_penetration <= bound)
    if admissible:
        best = min(admissible, key=lambda c: (candidates[c].path_length, c))
        reason = (
            f"shortest mean path among the {len(admissible)} candidates with mean max "
            f"penetration <= {pen_ratio:g} x {reference.max_penetration:.4f} m = {bound:.4f} m, "
            f"success >= {min_success:.0%} and falls <= {max_fall:.0%}"
        )
    else:
        pool = reliable or list(candidates)
        best = min(pool, key=lambda c: (candidates[c].max_penetration, c))
        bars = "meeting the success and fall bars" if reliable else "(none meets the bars)"
        reason = (
            f"no candidate reaches mean max penetration <= {bound:.4f} m; fallback: the "
            f"smallest penetration among those {bars}"
        )
    if len(candidates) > 1 and best in (min(candidates), max(candidates)):
        reason += "; it lies at the edge of the candidate grid, so extend the grid past it"
    return Selection(float(best), reason, tuple(float(c) for c in admissible), bound)


def curve_path_at(curve: Mapping[float, Summary], penetration: float) -> float:
    """Shortest mean path length of the fixed-radius curve at mean penetration <= ``penetration``.

    The curve joins the radii's (P, L) points in radius order by straight segments; the value is
    the minimum of L over every curve point (vertices and points on segments) with
    P <= ``penetration``, ``inf`` when the whole curve is less safe. A method at (P, L) lies
    strictly below the curve when L < ``curve_path_at(curve, P)``.
    """
    pts = [(curve[r].max_penetration, curve[r].path_length) for r in sorted(curve)]
    best = math.inf
    for p, length in pts:
        if p <= penetration:
            best = min(best, length)
    for (p1, l1), (p2, l2) in itertools.pairwise(pts):
        lo, hi = min(p1, p2), max(p1, p2)
        if lo < penetration < hi:
            t = (penetration - p1) / (p2 - p1)
            best = min(best, l1 + t * (l2 - l1))
    return best


@dataclass(frozen=True)
class GoalCheck:
    """One goal in one setting: ``status`` is ``"met"``, ``"missed"`` or ``"not evaluated"``."""

    goal: str
    setting: str
    status: str
    detail: str

    def line(self) -> str:
        mark = {"met": "MET", "missed": "MISSED"}.get(self.status, "n/a")
        return f"[{mark:6s}] {self.goal} — {self.setting}: {self.detail}"


def _pct(x: float) -> str:
    return f"{100.0 * x:.1f} %"


def check_goals(
    table: Mapping[tuple[str, float], Mapping[str, Summary]],
    curves: Mapping[tuple[str, float], Mapping[float, Summary]],
    *,
    raven: str = RAVEN,
    rl: str = RL,
    reference: str = REFERENCE,
    goal_delays: Sequence[float] = (0.06, 0.12),
) -> list[GoalCheck]:
    """The results' goals, each checked on the point estimates of every setting.

    Args:
        table: (setting name, delay [s]) -> method label -> summary.
        curves: (setting name, delay) -> radius -> summary of the fixed-radius curve (same seeds).

    Goals: RAVEN success >= 99 % and falls <= 1 % (every setting); at ``goal_delays`` RAVEN's
    P <= 25 % of MPC 1.0 m's with L <= 1.01 x MPC 1.0 m's; RAVEN strictly below the fixed-radius
    curve (:func:`curve_path_at`); RL success >= 90 % and falls <= 5 %. A goal whose method is
    missing from a setting is ``"not evaluated"``.
    """
    out: list[GoalCheck] = []

    def name(key: tuple[str, float]) -> str:
        return f"{key[0]}, {key[1]:g} s"

    def rates(goal: str, label: str, s_min: float, f_max: float) -> None:
        for key, cols in table.items():
            s = cols.get(label)
            if s is None:
                out.append(GoalCheck(goal, name(key), "not evaluated", f"no {label} column"))
                continue
            ok = s.success >= s_min and s.fall <= f_max
            detail = f"success {_pct(s.success)}, falls {_pct(s.fall)} (n = {s.n})"
            out.append(GoalCheck(goal, name(key), "met" if ok else "missed", detail))

    rates("RAVEN success >= 99 %, falls <= 1 %", raven, 0.99, 0.01)
    goal = "RAVEN penetration <= 25 % of MPC 1.0 m, path <= +1 %"
    for key, cols in table.items():
        if not any(abs(key[1] - d) < 1e-9 for d in goal_delays):
            continue
        s, ref = cols.get(raven), cols.get(reference)
        if s is None or ref is None:
            missing = raven if s is None else reference
            out.append(GoalCheck(goal, name(key), "not evaluated", f"no {missing} column"))
            continue
        ratio = s.max_penetration / ref.max_penetration if ref.max_penetration > 0 else math.inf
        if s.max_penetration == 0.0:
            ratio = 0.0
        dl = s.path_length / ref.path_length - 1.0
        ok = ratio <= 0.25 and dl <= 0.01
        detail = (
            f"P {s.max_penetration:.4f} m = {_pct(ratio)} of {ref.max_penetration:.4f} m; "
            f"L {s.path_length:.3f} m = {100 * dl:+.2f} % vs {ref.path_length:.3f} m"
        )
        out.append(GoalCheck(goal, name(key), "met" if ok else "missed", detail))
    goal = "RAVEN strictly below the fixed-radius curve"
    for key, curve in curves.items():
        s = table.get(key, {}).get(raven)
        if s is None or not curve:
            out.append(GoalCheck(goal, name(key), "not evaluated", f"no {raven} column"))
            continue
        bound = curve_path_at(curve, s.max_penetration)
        if math.isinf(bound):
            detail = (
                f"P {s.max_penetration:.4f} m is below every radius's "
                f"(min {min(c.max_penetration for c in curve.values()):.4f} m)"
            )
            out.append(GoalCheck(goal, name(key), "met", detail))
            continue
        ok = s.path_length < bound
        detail = (
            f"L {s.path_length:.3f} m vs {bound:.3f} m of the curve at P <= "
            f"{s.max_penetration:.4f} m"
        )
        out.append(GoalCheck(goal, name(key), "met" if ok else "missed", detail))
    rates("RL success >= 90 %, falls <= 5 %", rl, 0.90, 0.05)
    return out


# --------------------------------------------------------------------------------------------
# The pipeline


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
    pen_ratio: float = 0.25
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
        from raven_gym.evaluation.runner import setting_env_kwargs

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
    from raven_gym.evaluation.methods import LearnedMethodUnavailable, load_policy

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


#: The files of a model directory that decide its actions (:func:`model_fingerprint`).
MODEL_FILES = ("model.zip", "vecnormalize.pkl", "config.json")


def model_fingerprint(model_dir: Path | str) -> str:
    """SHA-256 (16 hex digits) of the :data:`MODEL_FILES` that ``model_dir`` holds: equal for
    a byte-for-byte copy of the model, different once it is retrained."""
    h = hashlib.sha256()
    for name in MODEL_FILES:
        f = Path(model_dir) / name
        if f.is_file():
            h.update(name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()[:16]


def episodes_by_job(result: Table1Result) -> dict[Job, list[EpisodeResult]]:
    """Every column of ``result`` (tuning, table, curve) keyed by the job that ran it
    (:func:`_job_id`: label-free, learned models by their fingerprint), rebuilt from its
    config, so that :func:`run_table1` ``reuse`` can take the columns a new run shares."""
    cfg = result.config
    settings = cfg.settings()
    tune_kwargs = {**settings["noise"], "delay": cfg.tuning_delay}
    tuning_seeds = episode_seeds(cfg.tuning_seed, cfg.tuning_episodes)
    eval_seeds = episode_seeds(cfg.eval_seed, cfg.episodes)
    shape = cfg.heuristic_shape()
    out: dict[Job, list[EpisodeResult]] = {}
    for r, res in result.tuning_radii.items():
        out[_job_id(Job.make(mpc_spec(r), tune_kwargs, tuning_seeds))] = res
    for k, res in result.tuning_gains.items():
        out[_job_id(Job.make(heuristic_spec(k, **shape), tune_kwargs, tuning_seeds))] = res
    specs = {m.label: m for m in result.methods}
    for (sname, d), columns in result.table.items():
        for label, res in columns.items():
            job = Job.make(specs[label], {**settings[sname], "delay": d}, eval_seeds)
            out[_job_id(job)] = res
    for (sname, d), columns in result.curves.items():
        for r, res in columns.items():
            out[_job_id(Job.make(mpc_spec(r), {**settings[sname], "delay": d}, eval_seeds))] = res
    return out


def episodes_from_results(out: Path | str) -> dict[Job, list[EpisodeResult]]:
    """Every column of the raw per-episode JSON that :func:`run_table1` wrote to ``out``
    (``tuning.json``, ``table_*.json``, ``curve.json``; e.g. the committed ``docs/results/base``)
    keyed like :func:`episodes_by_job`, so that ``run_table1(reuse=...)`` can start from them in
    a fresh clone, without the cache of the last run. A learned column is taken only if its
    method records the model's fingerprint (a result written before fingerprints were recorded
    names a directory whose model may have been replaced since: it reruns). Missing files give
    no columns; a malformed one raises ValueError naming it."""
    from raven_gym.metrics import EpisodeMetrics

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
        known[_job_id(Job.make(spec, env_kwargs, seeds(rng)))] = episodes(column)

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


def _summaries(groups: Mapping[Any, Mapping[Any, list[EpisodeResult]]]):
    return {k: {m: Summary.of(r) for m, r in v.items()} for k, v in groups.items()}


@contextlib.contextmanager
def worker_pool(workers: int):
    """A ``spawn`` process pool of ``workers`` processes (``None`` for 1: run here), closed on
    exit and terminated at once on an error or an interrupt (not after its queue)."""
    pool = multiprocessing.get_context("spawn").Pool(workers) if workers > 1 else None
    try:
        yield pool
    except BaseException:
        if pool is not None:
            pool.terminate()
        raise
    finally:
        if pool is not None:
            pool.close()
            pool.join()


def progress_logger(phase: str, log: Callable[[str], None], t0: float,
                    every: float = 30.0) -> Callable[[int, int], None]:
    """A ``progress(done, total)`` callback for :func:`run_jobs` that logs
    ``"  phase: done/total episodes, s"`` at most every ``every`` seconds and at the end
    (seconds since ``t0``, a ``time.perf_counter()`` reading)."""
    last = [0.0]

    def report(done: int, total: int) -> None:
        now = time.perf_counter()
        if done == total or now - last[0] > every:
            last[0] = now
            log(f"  {phase}: {done}/{total} episodes, {now - t0:.0f} s")

    return report


def run_table1(
    config: Table1Config,
    *,
    log: Callable[[str], None] = print,
    cache: Path | None = None,
    reuse: Table1Result | Mapping[Job, list[EpisodeResult]] | None = None,
) -> Table1Result:
    """Run the whole protocol of the module docstring and write every artifact to
    ``config.out``; returns what was computed (``files`` lists what was written). With
    ``cache``, the result is pickled there before the artifacts are written (so that
    :func:`raven_gym.evaluation.report.write_all` can redo them without rerunning).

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
        known: Mapping[Job, list[EpisodeResult]] = {}
    else:
        known = episodes_by_job(reuse) if isinstance(reuse, Table1Result) else reuse
    reused: list[int] = []
    settings = cfg.settings()
    noisy = settings["noise"]
    tuning_seeds = episode_seeds(cfg.tuning_seed, cfg.tuning_episodes)
    eval_seeds = episode_seeds(cfg.eval_seed, cfg.episodes)

    def progress(phase: str) -> Callable[[int, int], None]:
        return progress_logger(phase, log, t0)

    import gymnasium as gym

    for name, kwargs in settings.items():  # bad settings fail here, before any worker starts
        try:
            gym.make("RavenMeta-v0", **kwargs, delay=max(cfg.delays)).close()
        except ValueError as exc:
            raise ValueError(f"setting {name!r}: {exc}") from None
    ctx = multiprocessing.get_context("spawn")
    pool = ctx.Pool(cfg.workers) if cfg.workers > 1 else None
    try:
        # 1. Tuning.
        tune_kwargs = {**noisy, "delay": cfg.tuning_delay}
        radius_specs = {r: mpc_spec(r) for r in cfg.sweep_radii}
        shape = cfg.heuristic_shape()  # fixed while the gain is tuned
        gain_specs = {k: heuristic_spec(k, **shape) for k in cfg.heuristic_gains}
        jobs = [Job.make(s, tune_kwargs, tuning_seeds) for s in radius_specs.values()]
        jobs += [Job.make(s, tune_kwargs, tuning_seeds) for s in gain_specs.values()]
        log(f"tuning: {len(jobs)} candidates x {len(tuning_seeds)} episodes")
        res = _run_or_reuse(jobs, known, reused, workers=cfg.workers, chunk=cfg.chunk,
                            pool=pool, progress=progress("tuning"))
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

        # 2. Evaluation and 3. the curve, in one batch (shared columns run once).
        from raven_gym.evaluation.methods import format_radius

        methods = [
            mpc_spec(1.0, REFERENCE),
            mpc_spec(radius.value, f"Best fixed {format_radius(radius.value)} m"),
            heuristic_spec(gain.value, f"Heuristic k={gain.value:g}", **shape),
            *learned_specs(cfg.models, notes),
        ]
        for n in notes:
            log(f"note: {n}")
        wanted: dict[Job, list[tuple[str, tuple[str, float], Any]]] = {}
        runs: dict[Job, Job] = {}
        for sname, skw in settings.items():
            for d in cfg.delays:
                for spec in methods:
                    job = Job.make(spec, {**skw, "delay": d}, eval_seeds)
                    runs.setdefault(_job_id(job), job)
                    wanted.setdefault(_job_id(job), []).append(("table", (sname, d), spec.label))
        curve_radii = sorted({*cfg.curve_radii, radius.value})
        for d in cfg.curve_delays:
            for r in curve_radii:
                job = Job.make(mpc_spec(r), {**noisy, "delay": d}, eval_seeds)
                runs.setdefault(_job_id(job), job)
                wanted.setdefault(_job_id(job), []).append(("curve", ("noise", d), r))
        job_list = list(wanted)  # label-free ids; runs[id] is a job to run for each
        log(f"evaluation: {len(job_list)} columns x {len(eval_seeds)} episodes")
        res = _run_or_reuse([runs[j] for j in job_list], known, reused, workers=cfg.workers,
                            chunk=cfg.chunk, pool=pool, progress=progress("evaluation"))
        if reuse is not None:
            notes.append(f"{sum(reused)} episodes taken from an earlier run (reuse); the "
                         f"other columns ran afresh")
            log(f"note: {notes[-1]}")
    except BaseException:  # interrupted or failed: stop the workers now, not after their queue
        if pool is not None:
            pool.terminate()
        raise
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    table: dict[tuple[str, float], dict[str, list[EpisodeResult]]] = {}
    curves: dict[tuple[str, float], dict[float, list[EpisodeResult]]] = {}
    for job, results in zip(job_list, res):
        for kind, key, name in wanted[job]:
            if kind == "table":
                table.setdefault(key, {})[name] = results
            else:
                curves.setdefault(key, {})[name] = results
    # Columns in method order.
    order = [m.label for m in methods]
    table = {k: {m: v[m] for m in order if m in v} for k, v in table.items()}
    goals = check_goals(_summaries(table), _summaries(curves))
    result = Table1Result(
        cfg, tuning_radii, tuning_gains, radius, gain, methods, table, curves, notes, goals,
        [], 0.0,
    )  # fmt: skip
    result.wall_s = time.perf_counter() - t0
    if cache is not None:  # the episodes survive a failure while the artifacts are written
        cache.parent.mkdir(parents=True, exist_ok=True)
        cache.write_bytes(pickle.dumps(result))
        log(f"results cached in {cache}")
    log("figures: paper scenario traces")
    from raven_gym.evaluation import report

    result.files = report.write_all(result, log=log)
    return result


def _job_id(job: Job) -> Job:
    """Jobs equal up to the method's label run the same episodes: key them without it. A
    learned method is keyed by its model's fingerprint, not by where the model lies; a spec
    from before fingerprints were recorded keeps its directory, which no new spec matches (its
    model may have been replaced since), so its columns are never reused."""
    params = job.spec.params
    if job.spec.kind in ("rl", "raven"):
        p = dict(params)
        fp = p.get("fingerprint")
        params = (("fingerprint", fp),) if fp is not None else (("model_dir", p["model_dir"]),)
    return Job(MethodSpec(job.spec.kind, "", params), job.env_kwargs, job.seeds)


def _run_or_reuse(jobs: Sequence[Job], known: Mapping[Job, list[EpisodeResult]],
                  reused: list[int], **kwargs: Any) -> list[list[EpisodeResult]]:
    """:func:`run_jobs` for the jobs not in ``known`` (by :func:`_job_id`); the others are
    taken from it. Appends the number of episodes taken to ``reused``."""
    ids = [_job_id(j) for j in jobs]
    todo = [j for j, i in zip(jobs, ids) if i not in known]
    ran = iter(run_jobs(todo, **kwargs) if todo else [])
    out = [known[i] if i in known else next(ran) for i in ids]
    reused.append(sum(len(known[i]) for i in ids if i in known))
    return out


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


def dump_json(path: Path, data: Any) -> Path:
    """Strict JSON (NaN -> null, ±inf -> "inf"/"-inf")."""
    path.write_text(json.dumps(jsonable(data), allow_nan=False, separators=(",", ":")) + "\n")
    return path


def jsonable(x: Any) -> Any:
    """``x`` as strict-JSON data: NaN becomes null, ±inf the strings "inf"/"-inf", paths
    strings, numpy scalars Python numbers (recursively through dicts, lists and tuples)."""
    if isinstance(x, float):
        if math.isnan(x):
            return None
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return x
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    if hasattr(x, "item") and callable(x.item):
        return jsonable(x.item())
    return x


__all__ = [
    "DELAYS",
    "EVAL_SEED",
    "HEURISTIC_GAINS",
    "HEURISTIC_REACH",
    "HEURISTIC_TURN_LEVER",
    "SWEEP_RADII",
    "TRAINING_NOISE",
    "TUNING_SEED",
    "GoalCheck",
    "Job",
    "MethodSpec",
    "Selection",
    "Summary",
    "Table1Config",
    "Table1Result",
    "check_goals",
    "curve_path_at",
    "episodes_by_job",
    "heuristic_spec",
    "jsonable",
    "model_fingerprint",
    "mpc_spec",
    "progress_logger",
    "run_jobs",
    "run_table1",
    "select_best",
    "worker_pool",
]
