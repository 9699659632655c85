"""Per-episode navigation metrics of the paper's Table I, and their summary over episodes.

All metrics use the **true** robot positions p_t = (x_t, y_t) [m] and the true obstacle centres
o_j [m], sampled once per control tick t = 0..T (t = 0 is the reset state), with the keep-out
radius r_pen [m] (default 1.0 m):

* path length        L = sum_{t=1..T} ||p_t - p_{t-1}||                                  [m]
* time to completion  t_T - t_0 for a successful episode, ``None`` otherwise              [s]
* max penetration     P = max_t max_j max(0, r_pen - ||p_t - o_j||)   (>= 0)              [m]
* min clearance       C = min_t min_j (||p_t - o_j|| - r_pen)   (negative inside a circle) [m]
* success, fall       as reported by the environment at the end of the episode.

Note ``P == max(0, -C)``. With no obstacles (K = 0), P = 0 and C = +inf.

:class:`MetricsTracker` accumulates them incrementally, one tick at a time (what an environment
does); :func:`episode_metrics` computes them from a whole trajectory at once (vectorised, what an
offline evaluation does). :func:`summarize` averages over episodes; :func:`table_rows` and
:func:`format_table` lay summaries out like the paper's table.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from raven_gym._validation import require_array, require_finite_scalar, require_positive


@dataclass(frozen=True)
class EpisodeMetrics:
    """Metrics of one episode (see the module docstring for the definitions).

    Attributes:
        path_length: L [m], over the true positions.
        time_to_completion: [s] from reset to the tick the goal was reached; ``None`` when the
            episode did not succeed (so it can never be averaged in by mistake).
        max_penetration: P [m] >= 0.
        min_clearance: C [m]; negative when the robot entered a keep-out circle, +inf if K = 0.
        success: the goal pose was reached within tolerance.
        fell: the robot fell (or touched an obstacle, which counts as a fall).
        duration: t_T - t_0 [s], the episode's length whatever its outcome.
        n_steps: number of ticks T after the reset state.
    """

    path_length: float
    time_to_completion: float | None
    max_penetration: float
    min_clearance: float
    success: bool
    fell: bool
    duration: float
    n_steps: int

    def as_dict(self) -> dict[str, Any]:
        """Plain ``dict`` of the fields (for logging / JSON)."""
        return asdict(self)


def _check_outcome(success: Any, fell: Any) -> tuple[bool, bool]:
    if not isinstance(success, (bool, np.bool_)):
        raise ValueError(f"success must be a bool, got {success!r}")
    if not isinstance(fell, (bool, np.bool_)):
        raise ValueError(f"fell must be a bool, got {fell!r}")
    if success and fell:
        raise ValueError(
            f"success and fell cannot both be True (an episode ends on one of them), "
            f"got success={success!r}, fell={fell!r}"
        )
    return bool(success), bool(fell)


def _position(name: str, pose: Any) -> tuple[float, float]:
    """Position (x, y) from a pose (3,) = (x, y, psi) or a position (2,), validated."""
    if type(pose) is np.ndarray and pose.shape in ((2,), (3,)) and pose.dtype == np.float64:
        x, y = float(pose[0]), float(pose[1])
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(float(pose[-1])):
            return x, y
    arr = np.asarray(pose, dtype=np.float64)
    if arr.shape not in ((2,), (3,)):
        raise ValueError(f"{name} must have shape (3,) (x, y, psi) or (2,), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite values, got {arr.tolist()!r}")
    return float(arr[0]), float(arr[1])


def _centers_list(centers: Any) -> list[list[float]]:
    """Obstacle centres (K, 2) as a list of [x, y], validated."""
    if type(centers) is np.ndarray and centers.ndim == 2 and centers.shape[1] == 2:
        out = centers.tolist()
        if all(math.isfinite(v) for row in out for v in row):
            return out
    return require_array("centers", centers, (None, 2)).tolist()


class MetricsTracker:
    """Incremental per-episode metrics, one :meth:`update` per control tick.

    Usage::

        tracker = MetricsTracker(r_pen=1.0)
        tracker.reset(pose0, centers)            # t = 0, the reset state
        for each tick: tracker.update(pose_t, centers_t, time_t)
        metrics = tracker.finish(success, fell)

    The reset state counts towards penetration and clearance; the path starts at it. Poses and
    centres must be the **true** ones (not the estimate). ``time`` is the simulation time [s]
    (non-decreasing); the time to completion is the last update's time minus the reset time.

    Args:
        r_pen: keep-out radius r_pen [m] > 0.
    """

    def __init__(self, r_pen: float = 1.0) -> None:
        self.r_pen = require_positive("r_pen", r_pen)
        self._started = False
        self._prev = (0.0, 0.0)
        self._t0 = 0.0
        self._t = 0.0
        self._n = 0
        self._length = 0.0
        self._min_dist = math.inf

    def _observe(self, p: tuple[float, float], centers: Any) -> None:
        # K is small (a handful of obstacles): plain floats beat numpy's per-call overhead.
        x, y = p
        for cx, cy in _centers_list(centers):
            d = math.hypot(cx - x, cy - y)
            if d < self._min_dist:
                self._min_dist = d

    def reset(self, pose: Any, centers: Any, time: float = 0.0) -> None:
        """Start an episode at the reset state: ``pose`` (3,) or (2,), ``centers`` (K, 2) [m],
        ``time`` [s]."""
        p = _position("pose", pose)
        self._t0 = self._t = require_finite_scalar("time", time)
        self._prev = p
        self._n = 0
        self._length = 0.0
        self._min_dist = math.inf
        self._observe(p, centers)
        self._started = True

    def update(self, pose: Any, centers: Any, time: float) -> None:
        """Add the state after one tick: ``pose`` (3,) or (2,), ``centers`` (K, 2) [m], and the
        simulation ``time`` [s] of that state."""
        x, y = _position("pose", pose)
        d_min = math.inf
        for cx, cy in _centers_list(centers):
            d_min = min(d_min, math.hypot(cx - x, cy - y))
        self.record(x, y, d_min, time)

    def record(self, x: float, y: float, min_distance: float, time: float) -> None:
        """:meth:`update` for a caller that already has the distances (the environment, every
        tick): position ``(x, y)`` [m], the smallest distance to an obstacle centre [m]
        (``inf`` without obstacles) and the simulation ``time`` [s]."""
        if not self._started:
            raise RuntimeError("MetricsTracker.update called before reset()")
        t = require_finite_scalar("time", time)
        if t < self._t:
            raise ValueError(f"time must be non-decreasing, got {t} after {self._t}")
        self._length += math.hypot(x - self._prev[0], y - self._prev[1])
        if min_distance < self._min_dist:
            self._min_dist = min_distance
        self._prev = (x, y)
        self._t = t
        self._n += 1

    @property
    def path_length(self) -> float:
        """Path length so far [m]."""
        return self._length

    @property
    def max_penetration(self) -> float:
        """Max penetration so far [m]."""
        return max(0.0, self.r_pen - self._min_dist)

    @property
    def min_clearance(self) -> float:
        """Min clearance so far [m] (+inf with no obstacles)."""
        return self._min_dist - self.r_pen

    def finish(self, success: bool, fell: bool) -> EpisodeMetrics:
        """The episode's :class:`EpisodeMetrics`; ``success`` and ``fell`` are not both True."""
        if not self._started:
            raise RuntimeError("MetricsTracker.finish called before reset()")
        success, fell = _check_outcome(success, fell)
        duration = self._t - self._t0
        return EpisodeMetrics(
            path_length=float(self._length),
            time_to_completion=float(duration) if success else None,
            max_penetration=float(self.max_penetration),
            min_clearance=float(self.min_clearance),
            success=success,
            fell=fell,
            duration=float(duration),
            n_steps=int(self._n),
        )


def episode_metrics(
    positions: Any,
    centers: Any,
    times: Any,
    *,
    r_pen: float = 1.0,
    success: bool,
    fell: bool,
) -> EpisodeMetrics:
    """Metrics of a whole trajectory at once (vectorised; same definitions as the tracker).

    Args:
        positions: (T+1, 2) true positions, or (T+1, 3) poses (x, y, psi) [m]; row 0 is the
            reset state.
        centers: (K, 2) static obstacle centres or (T+1, K, 2) per tick [m].
        times: (T+1,) simulation times [s], non-decreasing.
        r_pen: keep-out radius [m] > 0.
        success, fell: episode outcome (not both True).
    """
    r_pen = require_positive("r_pen", r_pen)
    success, fell = _check_outcome(success, fell)
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] not in (2, 3) or pos.shape[0] < 1:
        raise ValueError(f"positions must have shape (T+1, 2) or (T+1, 3), got shape {pos.shape}")
    if not np.all(np.isfinite(pos)):
        raise ValueError("positions must contain only finite values")
    p = pos[:, :2]
    n = p.shape[0]
    t = require_array("times", times, (n,))
    if np.any(np.diff(t) < 0.0):
        raise ValueError(f"times must be non-decreasing, got {t.tolist()!r}")
    c = np.asarray(centers, dtype=np.float64)
    if c.ndim == 2:
        c = require_array("centers", c, (None, 2))[None, :, :]
    else:
        c = require_array("centers", c, (n, None, 2))
    length = float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
    if c.shape[1]:
        dist = np.linalg.norm(p[:, None, :] - c, axis=2)  # (T+1, K)
        min_dist = float(np.min(dist))
    else:
        min_dist = math.inf
    duration = float(t[-1] - t[0])
    return EpisodeMetrics(
        path_length=length,
        time_to_completion=duration if success else None,
        max_penetration=float(max(0.0, r_pen - min_dist)),
        min_clearance=float(min_dist - r_pen),
        success=success,
        fell=fell,
        duration=duration,
        n_steps=n - 1,
    )


def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values)) if len(values) else math.nan


def summarize(episodes: Sequence[EpisodeMetrics]) -> dict[str, float | int]:
    """Aggregate episodes like the paper's table (averages over episodes).

    Returns a dict with:

    * ``n_episodes``, ``n_success``, ``n_fall`` — counts;
    * ``success_rate = n_success / n_episodes``, ``fall_rate = n_fall / n_episodes``;
    * ``mean_path_length`` — mean of L over **all** episodes (the paper's "Average Path
      Length"); ``mean_path_length_success`` — over successful episodes only;
    * ``mean_time_to_completion`` — mean over **successful** episodes only (undefined otherwise);
    * ``mean_max_penetration`` — mean of P over all episodes (the paper's "Ave. Max Obstacle
      Penetration Depth"); ``max_max_penetration`` — worst episode;
    * ``mean_min_clearance`` — mean of C over all episodes; ``min_min_clearance`` — worst.

    A mean over an empty set is NaN (e.g. no successes -> ``mean_time_to_completion`` NaN; an
    empty ``episodes`` list gives zero counts and NaN everywhere else).
    """
    for i, e in enumerate(episodes):
        if not isinstance(e, EpisodeMetrics):
            raise ValueError(f"episodes[{i}] must be an EpisodeMetrics, got {type(e).__name__}")
    n = len(episodes)
    succ = [e for e in episodes if e.success]
    n_fall = sum(e.fell for e in episodes)
    pen = [e.max_penetration for e in episodes]
    clr = [e.min_clearance for e in episodes]
    return {
        "n_episodes": n,
        "n_success": len(succ),
        "n_fall": int(n_fall),
        "success_rate": len(succ) / n if n else math.nan,
        "fall_rate": n_fall / n if n else math.nan,
        "mean_path_length": _mean([e.path_length for e in episodes]),
        "mean_path_length_success": _mean([e.path_length for e in succ]),
        "mean_time_to_completion": _mean([e.time_to_completion for e in succ]),  # type: ignore[misc]
        "mean_max_penetration": _mean(pen),
        "max_max_penetration": float(max(pen)) if n else math.nan,
        "mean_min_clearance": _mean(clr),
        "min_min_clearance": float(min(clr)) if n else math.nan,
    }


#: (label, summary key, format) of the rows of the paper-style table, in order.
TABLE_ROWS: tuple[tuple[str, str, str], ...] = (
    ("Average Path Length (m)", "mean_path_length", "{:.3f}"),
    ("Average Time to Completion (s)", "mean_time_to_completion", "{:.2f}"),
    ("Ave. Max Obstacle Penetration Depth (m)", "mean_max_penetration", "{:.3f}"),
    ("Success rate", "success_rate", "{:.1%}"),
    ("Fall rate", "fall_rate", "{:.1%}"),
    ("Ave. Min Clearance (m)", "mean_min_clearance", "{:.3f}"),
    ("Episodes (success / total)", "", ""),
)


def table_rows(summaries: Mapping[str, Mapping[str, float | int]]) -> list[list[str]]:
    """Paper-style table: a header row ``["Metric", method, ...]`` then one row per metric.

    Args:
        summaries: method name -> :func:`summarize` output, in column order.
    """
    methods = list(summaries)
    rows = [["Metric", *methods]]
    for label, key, fmt in TABLE_ROWS:
        row = [label]
        for m in methods:
            s = summaries[m]
            if not key:
                row.append(f"{s['n_success']} / {s['n_episodes']}")
                continue
            v = float(s[key])
            row.append("n/a" if math.isnan(v) else fmt.format(v))
        rows.append(row)
    return rows


def format_table(summaries: Mapping[str, Mapping[str, float | int]]) -> str:
    """:func:`table_rows` as a Markdown table."""
    rows = table_rows(summaries)
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = []
    for k, r in enumerate(rows):
        lines.append("| " + " | ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) + " |")
        if k == 0:
            lines.append("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


__all__ = [
    "TABLE_ROWS",
    "EpisodeMetrics",
    "MetricsTracker",
    "episode_metrics",
    "format_table",
    "summarize",
    "table_rows",
]
