"""Confidence intervals for evaluation results (95 % by default).

* Rates (success, fall): the **Wilson score interval** of k successes in n trials,

      centre = (p̂ + z²/2n) / (1 + z²/n),
      half   = z / (1 + z²/n) · sqrt(p̂ (1 − p̂)/n + z²/4n²),

  with p̂ = k/n and z the standard-normal quantile (1.95996 for 95 %). It never leaves
  [0, 1] and stays informative at p̂ = 0 or 1, where the normal-approximation interval collapses.
* Means (path length, time to completion, penetration, clearance): the **Student-t interval**
  x̄ ± t_{1−α/2, n−1} · s / √n (s the sample standard deviation), or a seeded percentile
  **bootstrap** (:func:`bootstrap_interval`) for skewed metrics.
* **Paired differences** against a reference method on the same seeds: for each seed both ran,
  d_i = x_i − x_ref,i; the interval is the t interval of the mean of d. Pairing removes the
  scenario-to-scenario variation both methods share, so it is much tighter than comparing two
  independent intervals. Binary metrics are paired as 0/1 values (for n in the hundreds the t
  interval of the mean difference is accurate); time to completion is paired over seeds where
  both methods succeeded.

An interval over no data, or a t interval over one value, has NaN bounds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats as _sps

from raven_gym.evaluation.runner import EpisodeResult


@dataclass(frozen=True)
class Interval:
    """A point estimate with a confidence interval [low, high] over ``n`` values."""

    estimate: float
    low: float
    high: float
    n: int

    def as_dict(self) -> dict[str, float | int]:
        return {"estimate": self.estimate, "low": self.low, "high": self.high, "n": self.n}

    def contains(self, value: float) -> bool:
        return self.low <= value <= self.high


_NAN = math.nan


def _z(confidence: float) -> float:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    return float(_sps.norm.ppf(0.5 + confidence / 2.0))


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> Interval:
    """Wilson score interval of the rate ``successes / n`` (see the module docstring)."""
    if n < 0 or not 0 <= successes <= max(n, 0):
        raise ValueError(f"need 0 <= successes <= n, got successes={successes}, n={n}")
    if n == 0:
        return Interval(_NAN, _NAN, _NAN, 0)
    z = _z(confidence)
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n))
    # Exact at the edges (the formula gives them up to rounding).
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return Interval(p, low, high, n)


def t_interval(values: Sequence[float], confidence: float = 0.95) -> Interval:
    """Student-t interval of the mean of ``values`` (non-finite values are an error)."""
    x = np.asarray(values, dtype=np.float64).ravel()
    if not np.all(np.isfinite(x)):
        raise ValueError("values must be finite")
    n = x.size
    if n == 0:
        return Interval(_NAN, _NAN, _NAN, 0)
    mean = float(np.mean(x))
    if n == 1:
        return Interval(mean, _NAN, _NAN, 1)
    _z(confidence)
    t = float(_sps.t.ppf(0.5 + confidence / 2.0, n - 1))
    half = t * float(np.std(x, ddof=1)) / math.sqrt(n)
    return Interval(mean, mean - half, mean + half, n)


def bootstrap_interval(
    values: Sequence[float],
    confidence: float = 0.95,
    resamples: int = 10_000,
    seed: int = 0,
) -> Interval:
    """Percentile bootstrap interval of the mean: ``resamples`` resamples with replacement
    drawn from ``numpy.random.default_rng(seed)`` (so the interval is reproducible)."""
    x = np.asarray(values, dtype=np.float64).ravel()
    if not np.all(np.isfinite(x)):
        raise ValueError("values must be finite")
    _z(confidence)
    if x.size == 0:
        return Interval(_NAN, _NAN, _NAN, 0)
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, x.size, size=(int(resamples), x.size))].mean(axis=1)
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(means, [alpha, 1.0 - alpha])
    return Interval(float(np.mean(x)), float(low), float(high), int(x.size))


#: Metrics with intervals: (name, kind) with kind "rate" (Wilson) or "mean" (t).
METRICS: tuple[tuple[str, str], ...] = (
    ("path_length", "mean"),
    ("time_to_completion", "mean"),
    ("max_penetration", "mean"),
    ("success", "rate"),
    ("fell", "rate"),
    ("min_clearance", "mean"),
)


def _values(results: Sequence[EpisodeResult], metric: str) -> list[float]:
    """Per-episode values of ``metric``, leaving out undefined ones (time to completion of a
    failed episode; infinite clearance without obstacles)."""
    out = []
    for r in results:
        v = getattr(r.metrics, metric)
        if v is None:
            continue
        v = float(v)
        if math.isfinite(v):
            out.append(v)
    return out


def column_intervals(
    results: Sequence[EpisodeResult], confidence: float = 0.95
) -> dict[str, Interval]:
    """Interval of every metric in :data:`METRICS` over one column's episodes: Wilson for
    success and fall rates, t for the means (time to completion over successful episodes)."""
    out: dict[str, Interval] = {}
    for metric, kind in METRICS:
        if kind == "rate":
            k = sum(bool(getattr(r.metrics, metric)) for r in results)
            out[metric] = wilson_interval(k, len(results), confidence)
        else:
            out[metric] = t_interval(_values(results, metric), confidence)
    return out


def paired_difference(
    values: Sequence[float], reference: Sequence[float], confidence: float = 0.95
) -> Interval:
    """t interval of the mean of ``values[i] − reference[i]`` (equal lengths, aligned pairs)."""
    x = np.asarray(values, dtype=np.float64).ravel()
    y = np.asarray(reference, dtype=np.float64).ravel()
    if x.shape != y.shape:
        raise ValueError(f"values and reference must have equal lengths, got {x.size}, {y.size}")
    return t_interval(x - y, confidence)


def paired_differences(
    results: Sequence[EpisodeResult],
    reference: Sequence[EpisodeResult],
    confidence: float = 0.95,
) -> dict[str, Interval]:
    """Paired difference (method − reference) of every metric in :data:`METRICS`, over the
    seeds both result lists hold (matched by seed, whatever their order)."""
    ref = {r.seed: r.metrics for r in reference}
    pairs = [(r.metrics, ref[r.seed]) for r in results if r.seed in ref]
    out: dict[str, Interval] = {}
    for metric, _ in METRICS:
        xs, ys = [], []
        for a, b in pairs:
            va, vb = getattr(a, metric), getattr(b, metric)
            if va is None or vb is None:
                continue
            va, vb = float(va), float(vb)
            if math.isfinite(va) and math.isfinite(vb):
                xs.append(va)
                ys.append(vb)
        out[metric] = paired_difference(xs, ys, confidence)
    return out


__all__ = [
    "METRICS",
    "Interval",
    "bootstrap_interval",
    "column_intervals",
    "paired_difference",
    "paired_differences",
    "t_interval",
    "wilson_interval",
]
