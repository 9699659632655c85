"""Column summaries, the selection rule of the tuned baselines, and the goals the tables check.

The bars are one dataclass, :class:`Bars`: the selection rule applies RAVEN's safety and
reliability bars to the candidates, and the goal checks apply them to the methods.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from raven_gym.evaluation.runner import EpisodeResult


@dataclass(frozen=True)
class Bars:
    """The bars of the result tables, in one place: RAVEN's reliability (success ≥
    ``success``, falls ≤ ``fall`` in every column), its safety and cost against MPC 1.0 m
    (mean max penetration ≤ ``pen_ratio`` × MPC 1.0 m's with a mean path ≤ (1 + ``path_ratio``)
    × MPC 1.0 m's) and RL's (success ≥ ``rl_success``, falls ≤ ``rl_fall``). The selection rule
    of the tuned baselines applies RAVEN's bars to every candidate."""

    success: float = 0.99
    fall: float = 0.01
    pen_ratio: float = 0.25
    path_ratio: float = 0.01
    rl_success: float = 0.90
    rl_fall: float = 0.05


#: The bars of the shipped tables.
BARS = Bars()


def _pct0(x: float) -> str:
    return f"{100.0 * x:g} %"

#: Label of the reference column of the paired differences and the goals.
REFERENCE = "MPC 1.0 m"


RAVEN = "RAVEN"


RL = "RL"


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
    pen_ratio: float = BARS.pen_ratio,
    min_success: float = BARS.success,
    max_fall: float = BARS.fall,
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
    bars: Bars = BARS,
) -> list[GoalCheck]:
    """The results' goals, each checked on the point estimates of every setting.

    Args:
        table: (setting name, delay [s]) -> method label -> summary.
        curves: (setting name, delay) -> radius -> summary of the fixed-radius curve (same seeds).

    Goals (the numbers are :data:`BARS`'): RAVEN success >= 99 % and falls <= 1 % (every
    setting); at ``goal_delays`` RAVEN's P <= 25 % of MPC 1.0 m's with L <= 1.01 x MPC 1.0 m's;
    RAVEN strictly below the fixed-radius curve (:func:`curve_path_at`); RL success >= 90 % and
    falls <= 5 %. A goal whose method is
    missing from a setting is ``"not evaluated"``.
    """
    out: list[GoalCheck] = []
    name = _setting

    def rates(goal: str, label: str, s_min: float, f_max: float) -> None:
        for key, cols in table.items():
            s = cols.get(label)
            if s is None:
                out.append(GoalCheck(goal, name(key), "not evaluated", f"no {label} column"))
                continue
            ok = s.success >= s_min and s.fall <= f_max
            detail = f"success {_pct(s.success)}, falls {_pct(s.fall)} (n = {s.n})"
            out.append(GoalCheck(goal, name(key), "met" if ok else "missed", detail))

    b = bars
    rates(f"RAVEN success >= {_pct0(b.success)}, falls <= {_pct0(b.fall)}", raven, b.success,
          b.fall)
    out += _pen_path_goals(table, raven, reference, goal_delays, b)
    out += _curve_goals(table, curves, raven)
    rates(f"RL success >= {_pct0(b.rl_success)}, falls <= {_pct0(b.rl_fall)}", rl,
          b.rl_success, b.rl_fall)
    return out


def _setting(key: tuple[str, float]) -> str:
    return f"{key[0]}, {key[1]:g} s"


def _pen_path_goals(table: Mapping[tuple[str, float], Mapping[str, Summary]], raven: str,
                    reference: str, goal_delays: Sequence[float], b: Bars) -> list[GoalCheck]:
    """RAVEN's penetration and path against MPC 1.0 m at ``goal_delays``."""
    out: list[GoalCheck] = []
    name = _setting
    goal = (f"RAVEN penetration <= {_pct0(b.pen_ratio)} of MPC 1.0 m, "
            f"path <= +{_pct0(b.path_ratio)}")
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
        ok = ratio <= b.pen_ratio and dl <= b.path_ratio
        detail = (
            f"P {s.max_penetration:.4f} m = {_pct(ratio)} of {ref.max_penetration:.4f} m; "
            f"L {s.path_length:.3f} m = {100 * dl:+.2f} % vs {ref.path_length:.3f} m"
        )
        out.append(GoalCheck(goal, name(key), "met" if ok else "missed", detail))
    return out


def _curve_goals(table: Mapping[tuple[str, float], Mapping[str, Summary]],
                 curves: Mapping[tuple[str, float], Mapping[float, Summary]],
                 raven: str) -> list[GoalCheck]:
    """RAVEN strictly below the fixed-radius curve of every setting."""
    out: list[GoalCheck] = []
    name = _setting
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
    return out


def summaries(groups: Mapping[Any, Mapping[Any, list[EpisodeResult]]]):
    return {k: {m: Summary.of(r) for m, r in v.items()} for k, v in groups.items()}


__all__ = [
    "BARS",
    "RAVEN",
    "REFERENCE",
    "RL",
    "Bars",
    "GoalCheck",
    "Selection",
    "Summary",
    "check_goals",
    "curve_path_at",
    "select_best",
    "summaries",
]
