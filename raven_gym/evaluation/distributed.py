"""An evaluation's episodes on a process pool: Ray's (``eval.py --ray``) or ``multiprocessing``'s.

Episodes are independent (each is reset with its own seed), so every column is cut into
chunks of seeds; a chunk runs in a worker with its own copy of the column's method (pickled
before any episode ran here) and its own env, and the results go back into each column in seed
order, equal to a serial run bit for bit. The pool is anything with ``imap_unordered`` —
:func:`ray_pool` gives ``ray.util.multiprocessing.Pool`` on the Ray that
:func:`raven_gym.cluster.connect` joins (a local instance, ``RAY_ADDRESS`` or ``address``), one
worker per cluster CPU unless told; what crosses the network is the pickled method (a learned
policy's weights included) and the env arguments out, the episodes' metrics back.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from raven_gym._validation import require_int
from raven_gym.evaluation.runner import Column, EpisodeResult, run_column


def run_seeds(method: Any, delay: float | str, env_kwargs: dict[str, Any],
              seeds: Sequence[int]) -> list[EpisodeResult]:
    """``method`` on the episodes ``seeds`` in an env of its own (closed after)."""
    column = Column(method, delay, dict(env_kwargs))
    try:
        run_column(column, seeds)
    finally:
        if column.env is not None:
            column.env.close()
    return column.results


def _run_chunk(task: tuple[int, Any, float | str, dict[str, Any], tuple[int, ...]]
               ) -> tuple[int, list[EpisodeResult]]:
    """Worker: one chunk of a column's seeds with the task's copy of the method."""
    index, method, delay, env_kwargs, seeds = task
    return index, run_seeds(method, delay, env_kwargs, seeds)


def run_columns(
    columns: Sequence[Column],
    seeds: Sequence[Sequence[int]],
    pool: Any,
    *,
    chunk: int = 10,
    progress: Any = None,
    stop: Callable[[], bool] | None = None,
) -> bool:
    """Run ``seeds[i]`` of every ``columns[i]`` on ``pool`` (appending to ``column.results``,
    in seed order). ``progress.update(n)`` after each chunk; ``stop()`` polled between chunks:
    when it returns True the chunks not yet finished are dropped and the function returns
    False (the columns keep the finished chunks, still in seed order)."""
    chunk = require_int("chunk", chunk, minimum=1)
    tasks = [(i, c.method, c.delay, dict(c.env_kwargs),
              tuple(int(s) for s in seeds[i][k:k + chunk]))
             for i, c in enumerate(columns) for k in range(0, len(seeds[i]), chunk)]
    got: list[dict[int, EpisodeResult]] = [{} for _ in columns]
    finished = True
    it = pool.imap_unordered(_run_chunk, tasks)
    for _ in tasks:
        if stop is not None and stop():
            finished = False
            break
        index, results = next(it)
        for r in results:
            got[index][r.seed] = r
        if progress is not None:
            progress.update(len(results))
    for i, c in enumerate(columns):
        c.results.extend(got[i][s] for s in seeds[i] if s in got[i])
    return finished


def run_evaluation(ev: Any, pool: Any, *, observers: Sequence[Any] = (), local_episodes: int = 0,
                   chunk: int = 10, progress: Any = None,
                   stop: Callable[[], bool] | None = None) -> bool:
    """Run an :class:`~raven_gym.evaluation.runner.Evaluation` on ``pool``: the first
    ``local_episodes`` seeds of every column here, with the ``observers`` (recordings and
    figures watch them tick by tick), then the rest on the pool; every column ends with its
    results in seed order, the serial run's. False (and ``ev.interrupted``) if ``stop()``
    ended it early."""
    local = ev.seeds[:local_episodes]
    for c in ev.columns:
        if not run_column(c, local, observers=observers, stop=stop, progress=progress):
            ev.interrupted = True
            return False
    rest = ev.seeds[len(local):]
    if rest and not run_columns(ev.columns, [rest] * len(ev.columns), pool, chunk=chunk,
                                progress=progress, stop=stop):
        ev.interrupted = True
        return False
    return True


@contextlib.contextmanager
def ray_pool(address: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """``ray.util.multiprocessing.Pool`` on the joined Ray (``workers`` processes of one CPU
    each, spread over the nodes; default one per CPU of the cluster), terminated on exit."""
    from raven_gym.cluster import connect

    ray = connect(address, feature="--ray")
    from ray.util.multiprocessing import Pool

    cpus = int(ray.cluster_resources().get("CPU", 1))
    n = workers if workers is not None else max(1, cpus)
    if n > cpus:
        raise ValueError(f"--workers {n} exceeds the {cpus} CPUs of the Ray cluster (each pool "
                         f"process takes one); use at most {cpus}, or add nodes")
    # one CPU each, spread over the nodes (Ray's pool actors reserve none by default, which
    # would stack them on one node)
    pool = Pool(processes=require_int("workers", n, minimum=1),
                ray_remote_args={"num_cpus": 1, "scheduling_strategy": "SPREAD"})
    try:
        yield pool
    finally:
        pool.terminate()


__all__ = ["ray_pool", "run_columns", "run_evaluation", "run_seeds"]
