"""Columns of the result tables as picklable jobs, and the process pool that runs them.

A :class:`MethodSpec` names a method by kind and parameters (it is built inside the worker
process); a :class:`Job` is a spec at some env settings on some seeds. Episodes are independent
(each is reset with its own seed), so :func:`run_jobs` cuts every job into chunks that run in a
``spawn`` pool; the results are put back in seed order and equal a serial run bit for bit.
"""

from __future__ import annotations

import contextlib
import contextvars
import hashlib
import multiprocessing
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from raven_gym._validation import require_int, require_non_negative, require_positive
from raven_gym.baselines import FixedRadiusMpc, InflationHeuristic, format_radius
from raven_gym.evaluation.distributed import run_seeds
from raven_gym.evaluation.methods import LearnedPolicy
from raven_gym.evaluation.runner import EpisodeResult


@dataclass(frozen=True)
class MethodSpec:
    """A method to build in a worker: ``kind`` is ``"mpc"`` (``radius``), ``"heuristic"``
    (``gain`` and the other :class:`~raven_gym.evaluation.methods.InflationHeuristic`
    arguments), ``"rl"`` or ``"raven"`` (``model_dir``); ``label`` names its column."""

    kind: str
    label: str
    params: tuple[tuple[str, Any], ...] = ()

    def build(self) -> Any:
        p = dict(self.params)
        if self.kind == "mpc":
            return FixedRadiusMpc(p["radius"], lookahead=p.get("lookahead", 0), name=self.label,
                                  predict=p.get("predict", True))
        if self.kind == "heuristic":
            return InflationHeuristic(**p, name=self.label)
        if self.kind in ("rl", "raven"):
            env_id = "RavenMeta-v0" if self.kind == "raven" else "DirectNav-v0"
            return LearnedPolicy(p["model_dir"], env_id, name=self.label)
        raise ValueError(f"method kind must be mpc, heuristic, rl or raven, got {self.kind!r}")

    def as_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "label": self.label, **dict(self.params)}


def mpc_spec(radius: float, label: str | None = None, lookahead: int = 0,
             predict: bool = True) -> MethodSpec:
    """MPC with every radius ``radius`` [m]; ``lookahead`` j > 0: the lead-compensated MPC
    (``MpcConfig.command_lookahead``); ``predict=False``: no constant-velocity prediction of
    moving obstacles (each parameter is recorded only when set)."""
    radius = require_positive("radius", radius)
    lookahead = require_int("lookahead", lookahead, minimum=0)
    params: tuple[tuple[str, Any], ...] = (("radius", radius),)
    name = f"MPC {format_radius(radius)} m"
    if lookahead:
        params += (("lookahead", lookahead),)
        name += f", lead {lookahead}"
    if not predict:
        params += (("predict", False),)
        name += ", no prediction"
    return MethodSpec("mpc", label or name, params)


def heuristic_spec(gain: float, label: str | None = None, **kwargs: float) -> MethodSpec:
    gain = require_non_negative("gain", gain)
    params = (("gain", gain), *sorted(kwargs.items()))
    return MethodSpec("heuristic", label or f"Heuristic k={gain:g}", params)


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
    return index, run_seeds(method, delay, {**kwargs, **method.env_kwargs()}, seeds)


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


#: The pool every pipeline of this process runs on instead of its own (:func:`shared_pool`).
_SHARED_POOL: contextvars.ContextVar[Any] = contextvars.ContextVar("shared_pool", default=None)


@contextlib.contextmanager
def shared_pool(pool: Any):
    """Within the block, :func:`worker_pool` gives ``pool`` (anything with
    ``imap_unordered``, e.g. a Ray pool: ``docs/make_results.py --ray``) instead of starting
    its own, and leaves it open."""
    token = _SHARED_POOL.set(pool)
    try:
        yield pool
    finally:
        _SHARED_POOL.reset(token)


@contextlib.contextmanager
def worker_pool(workers: int):
    """A ``spawn`` process pool of ``workers`` processes (``None`` for 1: run here), closed on
    exit and terminated at once on an error or an interrupt (not after its queue); inside
    :func:`shared_pool`, that pool."""
    shared = _SHARED_POOL.get()
    if shared is not None:
        yield shared
        return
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


def job_id(job: Job) -> Job:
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


def run_or_reuse(jobs: Sequence[Job], known: dict[Job, list[EpisodeResult]], **kwargs: Any
                 ) -> tuple[list[list[EpisodeResult]], int, int]:
    """The columns of ``jobs``: those whose :func:`job_id` is in ``known`` are taken, the others
    run once each (jobs equal up to their label run once) through :func:`run_jobs` (``kwargs``)
    and are added to ``known``. Returns the columns in job order, and how many distinct columns
    and how many episodes were taken from ``known``."""
    unique: dict[Job, Job] = {}
    for j in jobs:
        unique.setdefault(job_id(j), j)
    taken = [k for k in unique if k in known]
    todo = [k for k in unique if k not in known]
    n_taken = sum(len(known[k]) for k in taken)
    if todo:
        known.update(zip(todo, run_jobs([unique[k] for k in todo], **kwargs)))
    return [known[job_id(j)] for j in jobs], len(taken), n_taken


__all__ = [
    "MODEL_FILES",
    "Job",
    "MethodSpec",
    "heuristic_spec",
    "job_id",
    "model_fingerprint",
    "mpc_spec",
    "progress_logger",
    "run_jobs",
    "run_or_reuse",
    "shared_pool",
    "worker_pool",
]
