"""Paper-style result tables with 95 % confidence intervals (Markdown).

:func:`format_ci_table` lays out one column per (method, delay) with the rows of the paper's
Table I; each cell is ``estimate [low, high]`` (Wilson intervals for rates, t intervals for
means; see :mod:`raven_gym.evaluation.stats`). :func:`format_paired_table` shows, for every
column, the paired difference (column − its reference column, same seeds) with its interval;
rates are differences in percentage points.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from raven_gym.evaluation.runner import EpisodeResult
from raven_gym.evaluation.stats import Interval, column_intervals, paired_differences

#: (label, metric, number format, is a rate) of the table rows, in the paper's order.
ROWS: tuple[tuple[str, str, str, bool], ...] = (
    ("Average Path Length (m)", "path_length", "{:.3f}", False),
    ("Average Time to Completion (s)", "time_to_completion", "{:.2f}", False),
    ("Ave. Max Obstacle Penetration Depth (m)", "max_penetration", "{:.3f}", False),
    ("Success rate", "success", "{:.1f}", True),
    ("Fall rate", "fell", "{:.1f}", True),
    ("Ave. Min Clearance (m)", "min_clearance", "{:.3f}", False),
)


def _num(fmt: str, v: float) -> str:
    return "n/a" if math.isnan(v) else fmt.format(v)


def format_interval(iv: Interval, fmt: str = "{:.3f}", rate: bool = False, signed=False) -> str:
    """``"estimate [low, high]"``; a rate in percent (``"99.0% [97.1, 99.7]"``), a signed
    rate difference in percentage points (``"+1.0 pp [...]"``)."""
    if iv.n == 0 or math.isnan(iv.estimate):
        return "n/a"
    scale = 100.0 if rate else 1.0
    est_fmt = ("{:+" + fmt[2:]) if signed else fmt
    est = est_fmt.format(iv.estimate * scale)
    unit = (" pp" if signed else "%") if rate else ""
    if math.isnan(iv.low):
        return f"{est}{unit}"
    return f"{est}{unit} [{_num(fmt, iv.low * scale)}, {_num(fmt, iv.high * scale)}]"


def markdown(rows: Sequence[Sequence[str]]) -> str:
    """A list of rows (the first one the header) as an aligned Markdown table."""
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = []
    for k, r in enumerate(rows):
        lines.append("| " + " | ".join(c.ljust(w) for c, w in zip(r, widths)) + " |")
        if k == 0:
            lines.append("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


def ci_table(
    columns: Mapping[str, Sequence[EpisodeResult]], confidence: float = 0.95
) -> list[list[str]]:
    """Rows of the table: header ``["Metric", label, ...]``, one row per metric, then
    ``Episodes (success / total)``."""
    labels = list(columns)
    intervals = {c: column_intervals(columns[c], confidence) for c in labels}
    rows = [["Metric", *labels]]
    for label, metric, fmt, rate in ROWS:
        rows.append([label, *(format_interval(intervals[c][metric], fmt, rate) for c in labels)])
    counts = []
    for c in labels:
        n_succ = sum(r.metrics.success for r in columns[c])
        counts.append(f"{n_succ} / {len(columns[c])}")
    rows.append(["Episodes (success / total)", *counts])
    return rows


def format_ci_table(
    columns: Mapping[str, Sequence[EpisodeResult]], confidence: float = 0.95
) -> str:
    """:func:`ci_table` as Markdown."""
    return markdown(ci_table(columns, confidence))


def paired_table(
    columns: Mapping[str, Sequence[EpisodeResult]],
    references: Mapping[str, str],
    confidence: float = 0.95,
) -> list[list[str]]:
    """Rows of the paired-difference table.

    Args:
        columns: label -> results.
        references: label -> label of the column it is compared with (same delay, same seeds);
            columns that are their own reference, or have none, are left out.
    """
    labels = [c for c in columns if references.get(c) not in (None, c)]
    diffs = {c: paired_differences(columns[c], columns[references[c]], confidence) for c in labels}
    rows = [["Δ (column − reference)", *(f"{c} − {references[c]}" for c in labels)]]
    for label, metric, fmt, rate in ROWS:
        cells = [format_interval(diffs[c][metric], fmt, rate, signed=True) for c in labels]
        rows.append([label, *cells])
    rows.append(["Pairs (same seeds)", *(str(diffs[c]["path_length"].n) for c in labels)])
    return rows


def format_paired_table(
    columns: Mapping[str, Sequence[EpisodeResult]],
    references: Mapping[str, str],
    confidence: float = 0.95,
) -> str:
    """:func:`paired_table` as Markdown (an empty string when there is nothing to compare)."""
    rows = paired_table(columns, references, confidence)
    return markdown(rows) if len(rows[0]) > 1 else ""


__all__ = [
    "ROWS",
    "ci_table",
    "format_ci_table",
    "format_interval",
    "format_paired_table",
    "markdown",
    "paired_table",
]
