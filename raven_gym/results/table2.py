"""Table II and the transfer table: every method under the robust profile.

Under ``profile="robust"`` (:class:`~raven_gym.config.RobustProfile`) each episode draws its
own command delay (0-0.3 s), noise (σ 0-0.05), locomotion response and scenario kind (random
or a narrow gap), and no method is told the draw, except the oracle reference. Protocol (the
defaults of :class:`RobustConfig`):

1. **Tuning** on seeds ``tuning_seed + i`` (400000, ...), under the profile, by the selection
   rule of Table I (:func:`~raven_gym.results.table1.select_best`: the shortest mean path
   among the candidates with mean max penetration ≤ ρ · MPC 1.0 m's, success ≥ 99 % and falls
   ≤ 1 %; else the smallest penetration):

   * the best fixed radius over ``sweep_radii``;
   * the heuristic *without* the true delay: it assumes ``heuristic_assumed_delay`` (the
     profile's mean delay) and its gain k is tuned (k scales k · (delay + lag), so tuning k
     also tunes what it assumes);
   * the heuristic told the true delay (the oracle: a reference, not a competitor), its gain
     tuned alike;
   * the classical delay compensation: the MPC with a command lead j (``command_lookahead``)
     at 1.0 m and at the best fixed radius, j over ``lookaheads``.

2. **Evaluation** on seeds ``eval_seed + i`` (500000, ...), disjoint from the tuning seeds,
   from Table I's (100000+, 200000+) and from the trainer's: every method above, MPC 1.0 m and
   the learned models that exist, each column on the same seeds (paired differences), and the
   fixed-radius curve. Each episode's draw is known from its seed (the env draws it first), so
   the results are also broken down by the drawn delay (:data:`DELAY_BINS`).

3. **The room** the profile leaves: the best non-oracle method (by the selection rule, on the
   evaluation columns) against the oracle.

4. **Transfer** (optional): the ``base``-trained learned models and the ``base``-tuned
   classical methods on ``transfer_locomotion`` (``legged``) under the same profile, without
   retraining, beside the models trained there.

Outputs in ``out`` (``docs/results/<backend>/robust/``): ``table2.md``, ``results.json``
(selections, per-episode metrics and draws), ``tradeoff.png`` and, with transfer,
``transfer.md`` / ``transfer.json``.
"""

from __future__ import annotations

import pickle
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

from raven_gym._validation import require_int, require_non_negative, require_positive
from raven_gym.baselines import format_radius
from raven_gym.config import RobustProfile, profile_from
from raven_gym.evaluation.runner import EpisodeResult, episode_seeds
from raven_gym.results.goals import BARS, REFERENCE, Selection, Summary, select_best
from raven_gym.results.jobs import (
    Job,
    MethodSpec,
    heuristic_spec,
    mpc_spec,
    progress_logger,
    run_or_reuse,
    worker_pool,
)
from raven_gym.results.table1 import learned_specs

#: First evaluation and tuning seeds of the robust tables.
ROBUST_EVAL_SEED = 500_000
ROBUST_TUNING_SEED = 400_000
#: Drawn-delay bins [s] of the breakdown (low inclusive, high exclusive; the last one closed).
DELAY_BINS = ((0.0, 0.1), (0.1, 0.2), (0.2, 0.3))
ORACLE = "oracle"


@dataclass
class RobustConfig:
    """Everything one backend's Table II depends on (module docstring).

    ``models`` maps ``"rl"`` / ``"raven"`` to a model directory (missing: skipped with a note);
    ``transfer_models`` maps a column label to ``(kind, model_dir)`` for the transfer table.
    """

    locomotion: str = "base"
    out: Path = Path("docs/results/base/robust")
    profile: str | dict | RobustProfile = "robust"
    episodes: int = 200
    tuning_episodes: int = 100
    eval_seed: int = ROBUST_EVAL_SEED
    tuning_seed: int = ROBUST_TUNING_SEED
    sweep_radii: tuple[float, ...] = (1.0, 1.05, 1.1, 1.15, 1.2, 1.25, 1.3, 1.35, 1.4)
    heuristic_gains: tuple[float, ...] = (0.25, 0.5, 1.0, 2.0)
    heuristic_assumed_delay: float = 0.15
    heuristic_shape: dict[str, float] = field(default_factory=lambda: {
        "turn_lever": 1.0, "reach": 2.0, "reach_ramp": 1.0, "keep_gaps": 1.0})
    lookaheads: tuple[int, ...] = (1, 2, 3, 4, 5, 6)
    pen_ratio: float = BARS.pen_ratio
    models: dict[str, Path | None] = field(default_factory=dict)
    transfer_locomotion: str | None = None
    transfer_episodes: int = 200
    transfer_models: dict[str, tuple[str, Path]] = field(default_factory=dict)
    workers: int = 2
    chunk: int = 10
    command: str = ""

    def __post_init__(self) -> None:
        self.out = Path(self.out)
        if profile_from(self.profile) is None:
            raise ValueError(f"profile must be a robustness profile, got {self.profile!r}")
        self.episodes = require_int("episodes", self.episodes, minimum=1)
        self.tuning_episodes = require_int("tuning_episodes", self.tuning_episodes, minimum=1)
        self.transfer_episodes = require_int("transfer_episodes", self.transfer_episodes,
                                             minimum=1)
        if set(episode_seeds(self.eval_seed, self.episodes)) & set(
                episode_seeds(self.tuning_seed, self.tuning_episodes)):
            raise ValueError(f"tuning seeds {self.tuning_seed}.. overlap the evaluation seeds "
                             f"{self.eval_seed}..")
        self.sweep_radii = tuple(require_positive("sweep_radii", r) for r in self.sweep_radii)
        if 1.0 not in self.sweep_radii:
            raise ValueError(f"sweep_radii must contain the reference 1.0 m, got "
                             f"{self.sweep_radii}")
        self.heuristic_gains = tuple(require_non_negative("heuristic_gains", k)
                                     for k in self.heuristic_gains)
        self.heuristic_assumed_delay = require_non_negative("heuristic_assumed_delay",
                                                            self.heuristic_assumed_delay)
        self.lookaheads = tuple(require_int("lookaheads", j, minimum=1) for j in self.lookaheads)
        self.pen_ratio = require_positive("pen_ratio", self.pen_ratio)
        self.workers = require_int("workers", self.workers, minimum=1)
        self.chunk = require_int("chunk", self.chunk, minimum=1)

    def setting(self, locomotion: str | None = None) -> dict[str, Any]:
        """The env kwargs every column shares (the profile draws delay and noise). The profile
        is resolved to its :class:`RobustProfile`, so that a job's key holds its ranges."""
        return {"scenario": "random", "locomotion": locomotion or self.locomotion,
                "profile": profile_from(self.profile)}


@dataclass
class RobustResult:
    """What :func:`run_table2` computed (``table``: label -> episodes, in column order)."""

    config: RobustConfig
    selections: dict[str, Selection]
    tuning: dict[str, dict[float, Summary]]
    table: dict[str, list[EpisodeResult]]
    oracle: str
    curve: dict[float, list[EpisodeResult]]
    draws: dict[int, dict[str, float]]
    transfer: dict[str, list[EpisodeResult]]
    transfer_draws: dict[int, dict[str, float]]
    notes: list[str]
    wall_s: float = 0.0
    files: list[Path] = field(default_factory=list)


def profile_draws(setting: Mapping[str, Any], seeds: Sequence[int]) -> dict[int, dict]:
    """``info["profile"]`` of every seed's episode in ``setting`` (a reset each; the draw comes
    first and does not depend on the method)."""
    env = gym.make("DirectNav-v0", **setting)
    try:
        return {int(s): env.reset(seed=int(s))[1]["profile"] for s in seeds}
    finally:
        env.close()


def delay_bin(delay: float) -> int:
    """Index of the :data:`DELAY_BINS` bin of a drawn delay [s] (the last bin is closed)."""
    for i, (lo, hi) in enumerate(DELAY_BINS):
        if lo - 1e-9 <= delay < hi - 1e-9:
            return i
    return len(DELAY_BINS) - 1


def _summaries(columns: Mapping[Any, list[EpisodeResult]]) -> dict[Any, Summary]:
    return {k: Summary.of(v) for k, v in columns.items()}


def _select(candidates: Mapping[float, list[EpisodeResult]], ref: list[EpisodeResult],
            pen_ratio: float) -> Selection:
    return select_best(_summaries(candidates), Summary.of(ref), pen_ratio=pen_ratio)


def run_table2(config: RobustConfig, *, log: Callable[[str], None] = print,
               cache: Path | None = None, job_cache: Path | None = None,
               reuse: bool = False) -> RobustResult:
    """Run the protocol of the module docstring (the artifacts are written by
    :func:`raven_gym.results.table2_report.write_all`; ``make_table2`` there runs and writes).

    ``cache``: the whole result is pickled there before the artifacts are written.
    ``job_cache``: every finished column is added to this pickle (keyed by the label-free job:
    method, settings with the profile's ranges, seeds) after each phase; with ``reuse`` the
    columns already there are taken instead of run (an interrupted or partly changed run
    resumes; take columns of the same code and library versions only)."""
    t0 = time.perf_counter()
    cfg = config
    notes: list[str] = []
    setting = cfg.setting()
    eval_seeds = episode_seeds(cfg.eval_seed, cfg.episodes)
    gym.make("RavenMeta-v0", **setting).close()  # a bad setting fails before the workers
    with worker_pool(cfg.workers) as pool:
        run = _ColumnRunner(cfg, pool, job_cache, reuse, log, t0)
        # 1. Tuning.
        tuned, sel = _tune(cfg, setting, run, notes, log)
        # 2. Evaluation and the curve.
        methods, oracle_label = _methods(cfg, sel, notes)
        curve_specs = {r: mpc_spec(r) for r in cfg.sweep_radii}
        jobs = [Job.make(s, setting, eval_seeds) for s in methods]
        jobs += [Job.make(s, setting, eval_seeds) for s in curve_specs.values()]
        log(f"evaluation: {len(jobs)} columns x {len(eval_seeds)} episodes")
        res = run(jobs, "evaluation")
        table = {m.label: r for m, r in zip(methods, res[: len(methods)])}
        curve = dict(zip(curve_specs, res[len(methods):]))
        # 4. Transfer.
        transfer, transfer_draws = _transfer(cfg, methods[:3], run, notes, log)
    draws = profile_draws(setting, eval_seeds)
    tuning = {name: _summaries(c) for name, c in tuned.items()}
    result = RobustResult(cfg, sel, tuning, table, oracle_label, curve, draws, transfer,
                          transfer_draws, notes)
    result.wall_s = time.perf_counter() - t0
    if cache is not None:
        cache.parent.mkdir(parents=True, exist_ok=True)
        cache.write_bytes(pickle.dumps(result))
        log(f"results cached in {cache}")
    return result


class _ColumnRunner:
    """``run(jobs, phase)``: the columns of ``jobs``, each job equal up to its label run once
    in the pool; with ``reuse`` the columns already in ``job_cache`` are taken, and every new
    one is added to it after each phase."""

    def __init__(self, cfg: RobustConfig, pool: Any, job_cache: Path | None, reuse: bool,
                 log: Callable[[str], None], t0: float) -> None:
        self.cfg, self.pool, self.job_cache, self.log, self.t0 = cfg, pool, job_cache, log, t0
        self.known: dict[Job, list[EpisodeResult]] = {}
        if reuse and job_cache is not None and job_cache.is_file():
            self.known = pickle.loads(job_cache.read_bytes())
            log(f"reuse: {len(self.known)} columns in {job_cache}")

    def __call__(self, jobs: list[Job], phase: str) -> list[list[EpisodeResult]]:
        before = len(self.known)
        res, n_taken, _ = run_or_reuse(jobs, self.known, workers=self.cfg.workers,
                                       chunk=self.cfg.chunk, pool=self.pool,
                                       progress=progress_logger(phase, self.log, self.t0))
        n_cols = n_taken + len(self.known) - before
        if n_taken:
            self.log(f"  {phase}: {n_taken} of {n_cols} columns reused")
        if len(self.known) > before and self.job_cache is not None:
            self.job_cache.parent.mkdir(parents=True, exist_ok=True)
            self.job_cache.write_bytes(pickle.dumps(self.known))
        return res


def _tune(cfg: RobustConfig, setting: Mapping[str, Any], run: _ColumnRunner,
          notes: list[str], log: Callable[[str], None]
          ) -> tuple[dict[str, dict[float, list[EpisodeResult]]], dict[str, Selection]]:
    """Every tuning group under the profile (fixed radius, delay-blind and oracle heuristic,
    the lead at 1.0 m, then the lead at the best radius) and its selection."""
    tune_seeds = episode_seeds(cfg.tuning_seed, cfg.tuning_episodes)
    shape = dict(cfg.heuristic_shape)
    radii = {r: mpc_spec(r) for r in cfg.sweep_radii}
    blind = {k: heuristic_spec(k, delay=cfg.heuristic_assumed_delay, **shape)
             for k in cfg.heuristic_gains}
    oracle = {k: heuristic_spec(k, **shape) for k in cfg.heuristic_gains}
    lead = {float(j): mpc_spec(1.0, lookahead=j) for j in cfg.lookaheads}
    groups = {"radius": radii, "heuristic": blind, "oracle": oracle, "lead": lead}
    specs = [s for g in groups.values() for s in g.values()]
    log(f"tuning: {len(specs)} candidates x {len(tune_seeds)} episodes")
    res = iter(run([Job.make(s, setting, tune_seeds) for s in specs], "tuning"))
    tuned = {name: {k: next(res) for k in g} for name, g in groups.items()}
    ref = tuned["radius"][1.0]
    sel = {name: _select(c, ref, cfg.pen_ratio) for name, c in tuned.items()}
    r_best = sel["radius"].value
    if r_best == 1.0:
        notes.append("the best fixed radius is the reference 1.0 m itself")
    best_lead = {float(j): mpc_spec(r_best, lookahead=j) for j in cfg.lookaheads}
    res2 = run([Job.make(s, setting, tune_seeds) for s in best_lead.values()], "tuning 2")
    tuned["best_lead"] = dict(zip(best_lead, res2))
    sel["best_lead"] = _select(tuned["best_lead"], ref, cfg.pen_ratio)
    for name, s in sel.items():
        log(f"{name}: {s.value:g} ({s.reason})")
    return tuned, sel


def _methods(cfg: RobustConfig, sel: Mapping[str, Selection], notes: list[str]
             ) -> tuple[list[MethodSpec], str]:
    """Table II's columns from the selections (MPC 1.0 m first, then the best fixed radius
    and the delay-blind heuristic: the three the transfer table keeps), and the oracle's
    label."""
    shape = dict(cfg.heuristic_shape)
    r_best = sel["radius"].value
    rb = format_radius(r_best)
    k_b, k_o = sel["heuristic"].value, sel["oracle"].value
    j1, j2 = int(sel["lead"].value), int(sel["best_lead"].value)
    d_assumed = cfg.heuristic_assumed_delay
    oracle_label = f"Heuristic k={k_o:g}, true delay ({ORACLE})"
    methods = [
        mpc_spec(1.0, REFERENCE),
        mpc_spec(r_best, f"Best fixed {rb} m"),
        heuristic_spec(k_b, f"Heuristic k={k_b:g} (assumes {d_assumed:g} s)",
                       delay=d_assumed, **shape),
        heuristic_spec(k_o, oracle_label, **shape),
        mpc_spec(1.0, f"MPC 1.0 m, lead {j1}", lookahead=j1),
        mpc_spec(r_best, f"Best fixed {rb} m, lead {j2}", lookahead=j2),
    ]
    for spec in learned_specs(cfg.models, notes):
        methods.append(MethodSpec(spec.kind, f"{spec.label} (shipped)", spec.params))
    return methods, oracle_label


def _transfer(cfg: RobustConfig, classical: Sequence[MethodSpec], run: _ColumnRunner,
              notes: list[str], log: Callable[[str], None]
              ) -> tuple[dict[str, list[EpisodeResult]], dict[int, dict[str, float]]]:
    """The ``classical`` columns (kept as tuned on this backend) and the learned models of
    ``cfg.transfer_models`` on ``cfg.transfer_locomotion`` under the same profile (none
    without a transfer backend), and the episodes' draws there."""
    if cfg.transfer_locomotion is None:
        return {}, {}
    tset = cfg.setting(cfg.transfer_locomotion)
    tseeds = episode_seeds(cfg.eval_seed, cfg.transfer_episodes)
    tmethods = list(classical)
    for label, (kind, d) in cfg.transfer_models.items():
        got = learned_specs({kind: d}, notes)
        if got:
            tmethods.append(MethodSpec(kind, label, got[0].params))
    log(f"transfer ({cfg.transfer_locomotion}): {len(tmethods)} columns x "
        f"{len(tseeds)} episodes")
    tres = run([Job.make(s, tset, tseeds) for s in tmethods], "transfer")
    return {m.label: r for m, r in zip(tmethods, tres)}, profile_draws(tset, tseeds)


def by_delay_bin(results: Sequence[EpisodeResult], draws: Mapping[int, Mapping[str, float]]
                 ) -> list[list[EpisodeResult]]:
    """``results`` split by the :data:`DELAY_BINS` bin of each episode's drawn delay."""
    out: list[list[EpisodeResult]] = [[] for _ in DELAY_BINS]
    for r in results:
        out[delay_bin(draws[r.seed]["command_delay"])].append(r)
    return out


def room(result: RobustResult) -> dict[str, Any]:
    """The best non-oracle column (the selection rule against MPC 1.0 m on the evaluation
    columns) and its mean differences to the oracle: path [m], penetration [m], falls."""
    table = result.table
    ref = Summary.of(table[REFERENCE])
    rivals = {i: Summary.of(v) for i, (lab, v) in enumerate(table.items())
              if lab != result.oracle}
    sel = select_best(rivals, ref, pen_ratio=result.config.pen_ratio)
    label = list(table)[int(sel.value)]
    reason = sel.reason.split("; it lies at the edge")[0]  # column indices are no grid
    best, orc = Summary.of(table[label]), Summary.of(table[result.oracle])
    return {"best": label, "rule": reason, "path_m": best.path_length - orc.path_length,
            "penetration_m": best.max_penetration - orc.max_penetration,
            "fall": best.fall - orc.fall, "success": best.success - orc.success,
            "best_summary": asdict(best), "oracle_summary": asdict(orc)}


__all__ = [
    "DELAY_BINS",
    "ROBUST_EVAL_SEED",
    "ROBUST_TUNING_SEED",
    "RobustConfig",
    "RobustResult",
    "by_delay_bin",
    "delay_bin",
    "profile_draws",
    "room",
    "run_table2",
]
