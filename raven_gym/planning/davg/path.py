"""The planned path: straight and circular segments, parametrised by arc length.

:class:`Path` is what :class:`~raven_gym.planning.davg.VisibilityGraphPlanner` returns. Its
:meth:`Path.sample` and :meth:`Path.project` run every control tick: compiled loops over the
path's segment table (:mod:`raven_gym.planning.davg.path_kernels`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from raven_gym.planning.davg.path_kernels import project_table, sample_table

__all__ = ["PATH_STATUSES", "ArcSegment", "LineSegment", "Path", "Segment", "build_path",
           "path_status"]

#: Every value :attr:`Path.status` can take.
PATH_STATUSES = ("ok", "start_inside", "goal_inside", "start_goal_inside", "no_path")

#: [m] segments shorter than this are dropped from a path.
MIN_SEGMENT = 1e-12

@dataclass(frozen=True)
class LineSegment:
    """Straight piece of a path from ``start`` to ``end`` [m]."""

    start: tuple[float, float]
    end: tuple[float, float]

    @property
    def length(self) -> float:
        """Length [m]."""
        return math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1])

    @property
    def heading(self) -> float:
        """Direction of travel [rad]."""
        return math.atan2(self.end[1] - self.start[1], self.end[0] - self.start[0])


@dataclass(frozen=True)
class ArcSegment:
    """Circular piece of a path: ``center + radius · u(theta0 + t · sweep)``, t ∈ [0, 1].

    ``sweep`` is signed [rad]: > 0 is counter-clockwise. The heading of a point moving along
    the arc is ``θ + sign(sweep) π/2`` and changes by ``|sweep|`` in total.
    """

    center: tuple[float, float]
    radius: float
    theta0: float
    sweep: float

    @property
    def length(self) -> float:
        """Length ``r |sweep|`` [m]."""
        return abs(self.radius * self.sweep)

    @property
    def direction(self) -> str:
        """``"ccw"`` or ``"cw"``."""
        return "ccw" if self.sweep >= 0.0 else "cw"

    @property
    def theta1(self) -> float:
        """End angle ``theta0 + sweep`` [rad]."""
        return self.theta0 + self.sweep

    @property
    def start(self) -> tuple[float, float]:
        """Point at ``theta0`` [m]."""
        return (
            self.center[0] + self.radius * math.cos(self.theta0),
            self.center[1] + self.radius * math.sin(self.theta0),
        )

    @property
    def end(self) -> tuple[float, float]:
        """Point at ``theta1`` [m]."""
        return (
            self.center[0] + self.radius * math.cos(self.theta1),
            self.center[1] + self.radius * math.sin(self.theta1),
        )


Segment = LineSegment | ArcSegment



@dataclass(frozen=True, eq=False)
class Path:
    """A planned path, parametrised by arc length ``s ∈ [0, length]``.

    Attributes:
        status: ``"ok"``; ``"start_inside"`` / ``"goal_inside"`` / ``"start_goal_inside"``
            (the point was inside an obstacle, which was shrunk for planning, see ``radii``);
            ``"no_path"`` (no collision-free path exists; the straight start-goal line is
            returned). ``"no_path"`` takes precedence over the ``*_inside`` values.
        length: path length [m].
        cost: ``length + turn_weight · heading_change`` [m].
        heading_change: total absolute heading change [rad], including the turn from the start
            heading onto the path and from the path onto the goal heading.
        waypoints: ``(M, 2)`` start, tangent points (or polygon vertices), goal [m].
        segments: the lines and arcs of the path in order (zero-length pieces omitted).
        radii: ``(K,)`` planning radii actually used [m] (after shrinking; polygon apothems in
            polygon mode; 0 for an obstacle dropped because the start or goal is at its
            centre). An obstacle lying inside another one (e.g. a second detection of the
            same object) keeps its radius here: it does not change the free space, so the
            search leaves it out, and the path clears it.
        edges: ``(E, 2, 2)`` the straight edges of the (last) visibility graph searched, for
            visualisation [m].
        start, goal: ``(3,)`` the poses ``(x, y, ψ)`` the path was planned for.

    ``sample`` and ``project`` run every control tick (the tracking reference); their segment
    tables are built lazily, once per path.
    """

    status: str
    length: float
    cost: float
    heading_change: float
    waypoints: np.ndarray
    segments: tuple[Segment, ...]
    radii: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    # The graph's edges, an (E, 2, 2) array or a callable producing it (read via .edges).
    _edges: Any = field(default=None, repr=False)

    def __post_init__(self) -> None:
        for value in (self.waypoints, self.radii, self.start, self.goal):
            if isinstance(value, np.ndarray):
                value.flags.writeable = False

    # -- lazily built segment tables (cached_property writes the instance __dict__ directly,
    # -- which a frozen dataclass allows)

    @cached_property
    def _rows(self) -> tuple[list[float], list[float]]:
        """The ``n`` per-segment rows (the columns of :attr:`segment_table`) flattened, ``n * 11``
        floats (one flat list converts to an array faster than nested tuples), and the arc
        length at each segment start [m]."""
        flat: list[float] = []
        s0: list[float] = []
        acc = 0.0
        for seg in self.segments:
            s0.append(acc)
            if isinstance(seg, ArcSegment):
                L = seg.length
                flat += (1.0, seg.center[0], seg.center[1], 0.0, 0.0, L, seg.radius,
                         seg.theta0, 1.0 if seg.sweep >= 0.0 else -1.0, abs(seg.sweep), 0.0)
            else:
                (x0, y0), (x1, y1) = seg.start, seg.end
                L = seg.length
                inv = 1.0 / L if L > 0.0 else 0.0
                dx, dy = (x1 - x0) * inv, (y1 - y0) * inv
                flat += (0.0, x0, y0, dx, dy, L, 0.0, 0.0, 0.0, 0.0, math.atan2(dy, dx))
            acc += L
        return flat, s0

    @cached_property
    def _arrays(self) -> dict[str, np.ndarray]:
        """The rows as numpy arrays for the vectorised code paths (``n`` segments):
        ``is_arc`` (n,), ``s0`` (n,) [m], ``p0`` (n, 2) line start / arc centre [m], ``dir``
        (n, 2) line unit direction, ``geo`` (n, 4) arc radius, θ0, sign, |sweep|, ``len``
        (n,) [m]."""
        flat, s0_list = self._rows
        n = len(s0_list)
        table = np.array(flat, dtype=np.float64).reshape(n, 11)
        lengths = table[:, 5]
        s0 = np.zeros(n)
        if n > 1:
            np.cumsum(lengths[:-1], out=s0[1:])
        return {
            "is_arc": table[:, 0] > 0.0, "s0": s0, "p0": table[:, 1:3], "dir": table[:, 3:5],
            "geo": table[:, 6:10], "len": lengths,
        }

    @property
    def edges(self) -> np.ndarray:
        """``(E, 2, 2)`` straight edges of the (last) visibility graph searched [m]."""
        raw = self._edges
        if raw is None:
            raw = np.zeros((0, 2, 2))
        elif callable(raw):
            raw = raw()
        if raw is not self._edges:
            raw.setflags(write=False)
            object.__setattr__(self, "_edges", raw)
        return raw

    @property
    def ok(self) -> bool:
        """``status == "ok"``."""
        return self.status == "ok"

    @cached_property
    def segment_table(self) -> tuple[np.ndarray, np.ndarray]:
        """``(table, s0)``: (n, 11) rows ``(is_arc, x0, y0, dx, dy, L, r, theta0, sign,
        |sweep|, heading)`` of the n segments (a line from ``(x0, y0)`` along the unit direction
        ``(dx, dy)``; an arc about the centre ``(x0, y0)``) and (n,) the arc length [m] at each
        segment start; read-only, built once per path."""
        flat, s0 = self._rows
        table = np.array(flat, dtype=np.float64).reshape(len(s0), 11)
        starts = np.array(s0, dtype=np.float64)
        table.setflags(write=False)
        starts.setflags(write=False)
        return table, starts

    def sample(self, s: Any) -> tuple[np.ndarray, np.ndarray]:
        """Points and tangent headings at arc lengths ``s``.

        Args:
            s: ``(n,)`` (or scalar) arc lengths [m], clamped to ``[0, length]``.

        Returns:
            ``points`` ``(n, 2)`` [m] and ``heading`` ``(n,)`` [rad] (direction of travel; at a
            joint between segments the later segment's). A path without segments
            (``start == goal``) returns the start point and the goal heading.
        """
        s_arr = np.ascontiguousarray(np.atleast_1d(np.asarray(s, dtype=np.float64)).ravel())
        table, s0 = self.segment_table
        pts = np.empty((s_arr.shape[0], 2))
        heads = np.empty(s_arr.shape[0])
        sample_table(table, s0, self.length, s_arr, self.start.item(0), self.start.item(1),
                     self.goal.item(2), pts, heads)
        return pts, heads

    def project(self, p: Any) -> float:
        """Arc length ``s`` [m] of the point of the path closest to ``p`` ``(2,)`` [m].

        Ties are broken towards the smaller ``s``.
        """
        q = np.asarray(p, dtype=np.float64).reshape(-1)
        table, s0 = self.segment_table
        if not table.shape[0]:
            return 0.0
        return project_table(table, s0, self.length, q.item(0), q.item(1))

    def points(self, ds: float) -> np.ndarray:
        """Dense samples ``(n, 2)`` [m] along every segment with spacing at most ``ds`` [m].

        Both path ends and every segment joint are included; a path without segments returns
        the start point.
        """
        if not np.isfinite(ds) or ds <= 0.0:
            raise ValueError(f"ds must be a finite number > 0, got {ds!r}")
        chunks = [self.start[None, :2]]
        a = self._arrays
        lengths, p0 = a["len"], a["p0"]
        for k in range(lengths.shape[0]):
            n = max(1, int(np.ceil(lengths[k] / ds)))
            local = lengths[k] * np.arange(1, n + 1) / n
            if a["is_arc"][k]:
                r, th0, sign, _ = a["geo"][k]
                theta = th0 + sign * local / r
                chunks.append(p0[k] + r * np.stack((np.cos(theta), np.sin(theta)), -1))
            else:
                chunks.append(p0[k] + local[:, None] * a["dir"][k])
        return np.concatenate(chunks, axis=0)


def path_status(found: bool, inside_s: bool, inside_g: bool) -> str:
    """:attr:`Path.status` from the search outcome and the shrink flags."""
    if not found:
        return "no_path"
    if inside_s and inside_g:
        return "start_goal_inside"
    if inside_s:
        return "start_inside"
    if inside_g:
        return "goal_inside"
    return "ok"


def build_path(
    status: str, start: np.ndarray, goal: np.ndarray, radii: np.ndarray,
    segments: list[Segment], heading_change: float, turn_weight: float,
    edges: np.ndarray | Callable[[], np.ndarray] | None,
) -> Path:
    """The :class:`Path` of ``segments``; takes ownership of the (fresh) arrays ``start``,
    ``goal`` ``(3,)`` and ``radii`` ``(K,)`` (they become read-only). ``edges`` is the
    ``(E, 2, 2)`` graph edge array or a callable that builds it on first access."""
    length = 0.0
    pts = [(float(start[0]), float(start[1]))]
    for seg in segments:
        length += seg.length
        if isinstance(seg, ArcSegment):
            pts.append(seg.start)
        pts.append(seg.end)
    if not segments:
        pts.append((float(goal[0]), float(goal[1])))
    # Drop consecutive duplicates (a line ending where an arc starts).
    kept = [pts[0]]
    for q in pts[1:]:
        if abs(q[0] - kept[-1][0]) + abs(q[1] - kept[-1][1]) > MIN_SEGMENT:
            kept.append(q)
    if len(kept) == 1:
        kept.append(pts[-1])
    return Path(
        status=status,
        length=length,
        cost=length + turn_weight * heading_change,
        heading_change=heading_change,
        waypoints=np.array(kept, dtype=np.float64),
        segments=tuple(segments),
        radii=radii,
        _edges=edges,
        start=start,
        goal=goal,
    )
