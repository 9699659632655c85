"""DAVG visibility-graph planner among circular obstacles (numpy only).

The robot is a point; obstacle ``j`` is the open disc of centre ``c_j`` and planning radius
``r_j`` (the inflated keep-out circle chosen by the meta-policy). Two obstacle shapes share one
API (DESIGN.md §3 "DAVG"):

``shape="circle"`` (default)
    The exact *tangent visibility graph* of the discs: tangent segments from the start to every
    disc and from every disc to the goal, the (up to four) bitangents between every pair of
    discs, and arcs along each disc boundary between tangent points. Overlapping discs are
    handled by discarding every segment and arc that enters another open disc. With
    ``turn_weight = 0`` the returned path is the true shortest path in the free space.

``shape="polygon"``
    Each disc is replaced by its circumscribed regular ``sides``-gon (apothem ``r_j``, see
    :func:`~raven_gym.planning.geometry.regular_polygon` for the orientation). Vertex
    visibility graph: start, goal and all vertices, an edge wherever the segment does not pass
    through the interior of any polygon (edges along polygon sides are allowed).

**Cost.** ``J = L + w_turn · Θ`` with ``L`` the path length [m] and ``Θ`` the total heading
change [rad]: the turn from the start heading onto the first segment, the turning along the
path, and the turn from the last segment onto the goal heading (each point turn counts its
absolute wrapped angle). The search runs over states augmented with the incoming direction:

* circles — a tangent point is reached with a fixed direction of travel around its disc
  (CCW or CW); lines join tangentially, so the only turns are the arcs (``Θ_arc = |sweep|``)
  and the two end turns;
* polygons — the state is (vertex, incoming edge); the turn at a vertex is the angle between
  the incoming and outgoing edge.

Circle mode searches on Python floats (:class:`_FastCircles`): A* with the heuristic
``|p - goal|`` and lazy work — an edge is tested against the obstacles only when the state it
leads to is popped, tangents and bitangents are computed the first time they are needed. At
these sizes numpy's per-call overhead (~1 µs per operation) dominates, so this is several
times faster than the vectorised solver at every K measured (3 to 60). The vectorised solver
— a Bellman–Ford iteration over the whole graph run to its fixed point (exact, like Dijkstra,
because all costs are non-negative) — is kept: it builds :attr:`Path.edges` on demand and is
the reference the fast search is tested against. Polygon mode uses a vectorised Bellman–Ford
over edge states.

**Robustness** (never an exception inside ``plan`` for these; see :class:`Path` ``status``):

* ``K = 0`` and ``start == goal`` are ordinary inputs.
* If the start or the goal lies inside an obstacle, that obstacle's planning radius is shrunk
  to ``distance - margin`` (``margin`` = 1e-6 m by default; in polygon mode the apothem is
  shrunk to the polygon gauge ``max_k n_k·(p - c) - margin``) so the point lies just outside;
  the status reports it and :attr:`Path.radii` holds the radii actually used. Points within
  ``margin`` of a boundary (but outside) are shrunk by less than ``margin`` without a status
  change. An obstacle whose shrunk radius would be below ``margin`` (the point is at its
  centre) is dropped (radius 0).
* If no path exists (e.g. the start is enclosed by overlapping obstacles) the straight
  start-goal line is returned with status ``"no_path"``.

**Pruning** (``prune=True``, DAVG's active-obstacle set): plan only among the obstacles that the
straight start-goal segment enters; while the resulting path enters an obstacle outside the set,
add those and replan. The final path is collision-free for all obstacles and optimal for a
relaxed problem, hence optimal for the full one: the answer (cost) never changes.
"""

from __future__ import annotations

import heapq
import math
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property, partial
from typing import Any

import numpy as np

from raven_gym._angles import wrap_scalar
from raven_gym._validation import require_array, require_choice, require_int
from raven_gym.config import PLANNER_SHAPES, PlannerConfig
from raven_gym.planning.geometry import (
    ANGLE_TOL,
    GEOM_TOL,
    TWO_PI,
    arc_enters_disc,
    bitangents,
    circle_blocked_intervals,
    polygon_halfplanes,
    regular_polygon,
    segment_enters_disc,
    segment_enters_polygon,
    segments_enter_any_disc,
    segments_enter_polygons_shared_normals,
    wrap_angle,
)

__all__ = [
    "PATH_STATUSES",
    "ArcSegment",
    "LineSegment",
    "Path",
    "VisibilityGraphPlanner",
]

#: Every value :attr:`Path.status` can take.
PATH_STATUSES = ("ok", "start_inside", "goal_inside", "start_goal_inside", "no_path")

_SIGNS = np.array([1.0, -1.0])  # direction index 0 = CCW (+1), 1 = CW (-1)
_HALF_PI = 0.5 * np.pi
_MIN_SEGMENT = 1e-12  # [m] segments shorter than this are dropped from a path
#: Circle mode uses the Python-float search up to this K, above it the vectorised solver. The
#: Python search was faster at every K measured (3-60, random and dense/no-path scenes, 2.5-40x)
#: and needs O(K²) memory against the vectorised solver's O(K³), so the limit only bounds
#: its O(K³) worst-case time for absurd K.
_FAST_MAX_K = 1000


# ---------------------------------------------------------------------------------------------
# path
# ---------------------------------------------------------------------------------------------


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
        return (
            self.center[0] + self.radius * math.cos(self.theta0),
            self.center[1] + self.radius * math.sin(self.theta0),
        )

    @property
    def end(self) -> tuple[float, float]:
        return (
            self.center[0] + self.radius * math.cos(self.theta1),
            self.center[1] + self.radius * math.sin(self.theta1),
        )


Segment = LineSegment | ArcSegment


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


# Per-segment row of the pure-Python table (see Path._rows): a line is
# (False, x0, y0, dx, dy, L, 0, 0, 0, 0, heading) with unit direction (dx, dy); an arc is
# (True, cx, cy, 0, 0, L, r, θ0, sign, |sweep|, 0).
#: Plan inputs as Python floats: start (3), goal (3), centres (K lists [x, y]), radii (K).
_Floats = tuple[list[float], list[float], list[list[float]], list[float]]

_Row = tuple[bool, float, float, float, float, float, float, float, float, float, float]

#: Up to this many samples (and segments, for ``project``) ``Path`` works on Python floats;
#: above it the vectorised numpy code is cheaper (numpy's per-call overhead, ~1 µs per
#: operation, is paid once per call instead of once per element).
_PY_SAMPLE_MAX = 48
_PY_PROJECT_MAX_SEGMENTS = 24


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
            polygon mode; 0 for a dropped obstacle).
        edges: ``(E, 2, 2)`` the straight edges of the (last) visibility graph searched, for
            visualisation [m].
        start, goal: ``(3,)`` the poses ``(x, y, ψ)`` the path was planned for.

    ``sample`` and ``project`` run every control tick (``reference.py``); for the handful of
    segments of a typical path they work on Python floats (tables built lazily, once per
    path), switching to vectorised numpy for many samples or segments. Both give the same
    numbers up to rounding.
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
        for name in ("waypoints", "radii", "start", "goal"):
            value = getattr(self, name)
            if isinstance(value, np.ndarray) and value.flags.writeable:
                value.setflags(write=False)

    # -- lazily built segment tables (cached_property writes the instance __dict__ directly,
    # -- which a frozen dataclass allows)

    @cached_property
    def _rows(self) -> tuple[tuple[_Row, ...], tuple[float, ...]]:
        """Per-segment rows (see ``_Row``) and the arc length at each segment start [m]."""
        rows: list[_Row] = []
        s0: list[float] = []
        acc = 0.0
        for seg in self.segments:
            s0.append(acc)
            if isinstance(seg, ArcSegment):
                L = seg.length
                rows.append((True, seg.center[0], seg.center[1], 0.0, 0.0, L, seg.radius,
                             seg.theta0, 1.0 if seg.sweep >= 0.0 else -1.0, abs(seg.sweep), 0.0))
            else:
                (x0, y0), (x1, y1) = seg.start, seg.end
                L = seg.length
                inv = 1.0 / L if L > 0.0 else 0.0
                dx, dy = (x1 - x0) * inv, (y1 - y0) * inv
                rows.append((False, x0, y0, dx, dy, L, 0.0, 0.0, 0.0, 0.0, math.atan2(dy, dx)))
            acc += L
        return tuple(rows), tuple(s0)

    @cached_property
    def _arrays(self) -> dict[str, np.ndarray]:
        """The rows as numpy arrays for the vectorised code paths (``n`` segments):
        ``is_arc`` (n,), ``s0`` (n,) [m], ``p0`` (n, 2) line start / arc centre [m], ``dir``
        (n, 2) line unit direction, ``geo`` (n, 4) arc radius, θ0, sign, |sweep|, ``len``
        (n,) [m]."""
        rows, _ = self._rows
        n = len(rows)
        table = np.array([row[:10] for row in rows], dtype=np.float64).reshape(n, 10)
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

    def sample(self, s: Any) -> tuple[np.ndarray, np.ndarray]:
        """Points and tangent headings at arc lengths ``s``.

        Args:
            s: ``(n,)`` (or scalar) arc lengths [m], clamped to ``[0, length]``.

        Returns:
            ``points`` ``(n, 2)`` [m] and ``heading`` ``(n,)`` [rad] (direction of travel; at a
            joint between segments the later segment's). A path without segments
            (``start == goal``) returns the start point and the goal heading.
        """
        s_arr = np.atleast_1d(np.asarray(s, dtype=np.float64))
        rows, s0 = self._rows
        if not rows:
            n = s_arr.shape[0]
            pts = np.broadcast_to(self.start[:2], (n, 2)).copy()
            return pts, np.full(n, float(self.goal[2]))
        if s_arr.ndim != 1 or s_arr.shape[0] > _PY_SAMPLE_MAX:
            return self._sample_numpy(np.clip(s_arr, 0.0, self.length))
        # Python floats: p = p0 + local·d on a line, c + r·u(θ0 + sign·local/r) on an arc.
        # Segment index k = the last with s0[k] <= s (searchsorted 'right' - 1, clipped);
        # sorted input (the reference's case) only ever walks forward.
        length = self.length
        last = len(rows) - 1
        cos, sin, pi = math.cos, math.sin, math.pi
        xy: list[float] = []
        heads: list[float] = []
        k = 0
        for v in s_arr.tolist():
            v = 0.0 if v < 0.0 else (length if v > length else v)
            if v < s0[k]:
                k = max(bisect_right(s0, v) - 1, 0)
            while k < last and s0[k + 1] <= v:
                k += 1
            is_arc, x0, y0, dx, dy, _, r, th0, sign, _, h = rows[k]
            local = v - s0[k]
            if is_arc:
                theta = th0 + sign * local / r
                xy.append(x0 + r * cos(theta))
                xy.append(y0 + r * sin(theta))
                heads.append((theta + sign * _HALF_PI + pi) % TWO_PI - pi)
            else:
                xy.append(x0 + local * dx)
                xy.append(y0 + local * dy)
                heads.append(h)
        return (np.array(xy, dtype=np.float64).reshape(-1, 2),
                np.array(heads, dtype=np.float64))

    def _sample_numpy(self, s_arr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Vectorised :meth:`sample` for clamped ``s_arr`` ``(n,)`` (at least one segment)."""
        a = self._arrays
        s0_arr = a["s0"]
        n_seg = s0_arr.shape[0]
        k = np.clip(np.searchsorted(s0_arr, s_arr, side="right") - 1, 0, n_seg - 1)
        local = s_arr - s0_arr[k]
        is_arc = a["is_arc"][k]
        p0 = a["p0"][k]
        # Lines: p = a + local · d.
        d = a["dir"][k]
        pts = p0 + local[:, None] * d
        heading = np.arctan2(d[:, 1], d[:, 0])
        if np.any(is_arc):
            geo = a["geo"]
            r, th0, sign = geo[k, 0], geo[k, 1], geo[k, 2]
            theta = th0 + sign * local / np.where(r > 0.0, r, 1.0)
            arc_pts = p0 + r[:, None] * np.stack((np.cos(theta), np.sin(theta)), axis=-1)
            pts = np.where(is_arc[:, None], arc_pts, pts)
            heading = np.where(is_arc, wrap_angle(theta + sign * _HALF_PI), heading)
        return pts, heading

    def project(self, p: Any) -> float:
        """Arc length ``s`` [m] of the point of the path closest to ``p`` ``(2,)`` [m].

        Ties are broken towards the smaller ``s``.
        """
        q = np.asarray(p, dtype=np.float64).reshape(-1)
        rows, s0 = self._rows
        if not rows:
            return 0.0
        if len(rows) > _PY_PROJECT_MAX_SEGMENTS:
            return self._project_numpy(q[:2])
        qx, qy = float(q[0]), float(q[1])
        best = math.inf
        best_s = 0.0
        for k, (is_arc, x0, y0, dx, dy, L, r, th0, sign, sweep, _) in enumerate(rows):
            rx, ry = qx - x0, qy - y0
            if is_arc:
                # Angle of q about the centre in arc coordinates o = sign·(φ - θ0) mod 2π;
                # inside [0, |sweep|] the closest point is radial, otherwise an end point.
                o = (sign * (math.atan2(ry, rx) - th0)) % TWO_PI
                if o <= sweep:
                    dist = abs(math.hypot(rx, ry) - r)
                    local = r * o
                else:
                    th1 = th0 + sign * sweep
                    d_start = math.hypot(rx - r * math.cos(th0), ry - r * math.sin(th0))
                    d_end = math.hypot(rx - r * math.cos(th1), ry - r * math.sin(th1))
                    dist, local = (d_start, 0.0) if d_start <= d_end else (d_end, L)
            else:
                # t* = clip((q - a)·d, 0, L).
                local = min(max(rx * dx + ry * dy, 0.0), L)
                dist = math.hypot(rx - local * dx, ry - local * dy)
            if dist < best:  # strict: the first (smallest s) of equal distances wins
                best = dist
                best_s = s0[k] + local
        return min(best_s, self.length)

    def _project_numpy(self, q: np.ndarray) -> float:
        """Vectorised :meth:`project` for ``q`` ``(2,)`` (at least one segment)."""
        a = self._arrays
        p0, direction, lengths, is_arc = a["p0"], a["dir"], a["len"], a["is_arc"]
        # Lines: t* = clip((q - a)·d, 0, L).
        rel = q - p0
        t_line = np.clip(np.sum(rel * direction, axis=1), 0.0, lengths)
        foot = p0 + t_line[:, None] * direction
        dist_line = np.hypot(q[0] - foot[:, 0], q[1] - foot[:, 1])
        # Arcs: as in the Python loop of project().
        r, th0, sign, sweep = a["geo"].T
        phi = np.arctan2(rel[:, 1], rel[:, 0])
        o = np.mod(sign * (phi - th0), TWO_PI)
        rho = np.hypot(rel[:, 0], rel[:, 1])
        d_radial = np.abs(rho - r)
        th1 = th0 + sign * sweep
        d_start = np.hypot(rel[:, 0] - r * np.cos(th0), rel[:, 1] - r * np.sin(th0))
        d_end = np.hypot(rel[:, 0] - r * np.cos(th1), rel[:, 1] - r * np.sin(th1))
        within = o <= sweep
        arc_dist = np.where(within, d_radial, np.minimum(d_start, d_end))
        arc_local = np.where(within, r * o, np.where(d_start <= d_end, 0.0, lengths))
        dist = np.where(is_arc, arc_dist, dist_line)
        local = np.where(is_arc, arc_local, t_line)
        k = int(np.argmin(dist))
        return float(min(a["s0"][k] + local[k], self.length))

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


# ---------------------------------------------------------------------------------------------
# internal search results
# ---------------------------------------------------------------------------------------------


@dataclass
class _Solution:
    found: bool
    segments: list[Segment]
    heading_change: float
    edges: Any  # (E, 2, 2) array or a _LazyEdges


def _end_turns(start: np.ndarray, goal: np.ndarray) -> tuple[float, float]:
    """Absolute turns [rad] at the start and the goal for the straight start-goal line."""
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    if np.hypot(dx, dy) < GEOM_TOL:
        # No line to follow: the robot only turns in place to the goal heading.
        return abs(float(wrap_angle(goal[2] - start[2]))), 0.0
    h = float(np.arctan2(dy, dx))
    return abs(float(wrap_angle(h - start[2]))), abs(float(wrap_angle(goal[2] - h)))


def _line(a: Sequence[float], b: Sequence[float]) -> LineSegment:
    return LineSegment((float(a[0]), float(a[1])), (float(b[0]), float(b[1])))


# ---------------------------------------------------------------------------------------------
# planner
# ---------------------------------------------------------------------------------------------


class VisibilityGraphPlanner:
    """DAVG planner: shortest path (length + turning cost) around circular obstacles.

    Args:
        shape: ``"circle"`` (exact tangent graph) or ``"polygon"`` (circumscribed polygons).
        sides: polygon sides (>= 3), used with ``shape="polygon"``.
        turn_weight: ``w_turn`` [m/rad] in ``cost = length + w_turn · heading_change``.
        prune: DAVG active-obstacle pruning (same answer, fewer obstacles in the graph).
        margin: [m] how far outside a shrunk obstacle the start/goal ends up (see module doc).

    Example:
        >>> planner = VisibilityGraphPlanner(turn_weight=0.0)
        >>> path = planner.plan((0, 0, 0), (4, 0, 0), [[2.0, 0.0]], [1.0])
        >>> round(path.length, 4)  # 2 tangents of sqrt(3) + arc of pi/3
        4.5113
    """

    def __init__(
        self,
        shape: str = "circle",
        sides: int = 6,
        turn_weight: float = 0.3,
        prune: bool = False,
        margin: float = 1e-6,
    ) -> None:
        self.shape = require_choice("shape", shape, PLANNER_SHAPES)
        self.sides = require_int("sides", sides, minimum=3)
        tw = float(turn_weight) if np.ndim(turn_weight) == 0 else np.nan
        if not np.isfinite(tw) or tw < 0.0:
            raise ValueError(f"turn_weight must be a finite number >= 0, got {turn_weight!r}")
        self.turn_weight = tw
        if not isinstance(prune, (bool, np.bool_)):
            raise ValueError(f"prune must be a bool, got {prune!r}")
        self.prune = bool(prune)
        mg = float(margin) if np.ndim(margin) == 0 else np.nan
        if not np.isfinite(mg) or not 10.0 * GEOM_TOL <= mg <= 0.1:
            raise ValueError(f"margin must be a number in [{10 * GEOM_TOL}, 0.1] m, got {margin!r}")
        self.margin = mg
        # Polygon mode: every polygon shares the same unit outward normals (regular, same
        # orientation), so offsets are n_k·c + apothem; computed once here.
        unit_poly = regular_polygon(np.zeros(2), 1.0, self.sides)
        self._normals, _ = polygon_halfplanes(unit_poly)
        self._layouts: dict[int, _CircleLayout] = {}
        # Circle mode with at most this many obstacles runs on Python floats (_FastCircles);
        # tests set it to -1 to force the vectorised path they compare against.
        self._fast_max_k = _FAST_MAX_K

    def _layout(self, K: int) -> _CircleLayout:
        lay = self._layouts.get(K)
        if lay is None:
            lay = self._layouts[K] = _CircleLayout(K)
        return lay

    @classmethod
    def from_config(cls, config: PlannerConfig) -> VisibilityGraphPlanner:
        """Build a planner from a :class:`~raven_gym.config.PlannerConfig`."""
        if not isinstance(config, PlannerConfig):
            raise ValueError(f"config must be a PlannerConfig, got {config!r}")
        return cls(
            shape=config.shape,
            sides=config.sides,
            turn_weight=config.turn_weight,
            prune=config.prune,
        )

    def __repr__(self) -> str:
        return (
            f"VisibilityGraphPlanner(shape={self.shape!r}, sides={self.sides}, "
            f"turn_weight={self.turn_weight}, prune={self.prune})"
        )

    # -- public -----------------------------------------------------------------------------

    def plan(self, start: Any, goal: Any, centers: Any, radii: Any) -> Path:
        """Plan from ``start`` to ``goal`` around the obstacles.

        Args:
            start, goal: ``(3,)`` poses ``(x [m], y [m], ψ [rad])``.
            centers: ``(K, 2)`` obstacle centres [m] (``K = 0`` allowed).
            radii: ``(K,)`` planning radii [m], ``>= 0`` (0 means no obstacle).

        Returns:
            :class:`Path`. Expected failures are reported in ``Path.status``, never raised.

        Raises:
            ValueError: wrong shapes, non-finite values or negative radii.
        """
        s, g, c, r, lists = _parse_inputs(start, goal, centers, radii)
        if self.shape == "circle" and c.shape[0] <= self._fast_max_k:
            return self._plan_fast(s, g, lists)
        used, inside_s, inside_g = self._shrink(s, g, c, r)
        active = used > 0.0
        sol = self._search(s, g, c, used, active)
        return self._make_path(_status(sol.found, inside_s, inside_g), s, g, used, sol)

    # -- steps ------------------------------------------------------------------------------

    def _gauge(self, p: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Per obstacle, the radius at which ``p`` would lie on the boundary [m], ``(K,)``.

        Circle: ``|p - c|``; polygon: ``max_k n_k·(p - c)`` (the apothem of the similar
        polygon through ``p``).
        """
        rel = p[:2] - c
        if self.shape == "circle":
            return np.hypot(rel[:, 0], rel[:, 1])
        return np.max(rel @ self._normals.T, axis=1)

    def _shrink(
        self, s: np.ndarray, g: np.ndarray, c: np.ndarray, r: np.ndarray
    ) -> tuple[np.ndarray, bool, bool]:
        if c.shape[0] == 0:
            return r.copy(), False, False
        gs = self._gauge(s, c)
        gg = self._gauge(g, c)
        inside_s = bool(np.any(gs < r))
        inside_g = bool(np.any(gg < r))
        # Shrink so that both points lie at least `margin` outside; drop obstacles that would
        # be smaller than `margin` (the point sits at the centre).
        used = np.minimum(r, np.minimum(gs, gg) - self.margin)
        used = np.where(used < self.margin, 0.0, used)
        return used, inside_s, inside_g

    def _search(
        self, s: np.ndarray, g: np.ndarray, c: np.ndarray, r: np.ndarray, active: np.ndarray
    ) -> _Solution:
        solve = self._solve_circles if self.shape == "circle" else self._solve_polygons
        if not self.prune:
            if active.all():
                return solve(s, g, c, r)
            return solve(s, g, c[active], r[active])
        # DAVG active set: obstacles the straight corridor enters, grown until the path is
        # clear of every obstacle left out.
        selected = active & self._segments_hit(s[None, :2], g[None, :2], c, r)
        while True:
            sol = solve(s, g, c[selected], r[selected])
            if not sol.found:
                return sol  # no path among a subset => none among all obstacles
            hit = active & ~selected & self._path_hits(sol.segments, c, r)
            if not np.any(hit):
                return sol
            selected |= hit

    def _segments_hit(
        self, a: np.ndarray, b: np.ndarray, c: np.ndarray, r: np.ndarray
    ) -> np.ndarray:
        """``(K,)`` whether any segment ``[a_m, b_m]`` (``(m, 2)``) enters obstacle k."""
        if self.shape == "circle":
            hit = segment_enters_disc(a[:, None], b[:, None], c[None], r[None])
        else:
            offsets = c @ self._normals.T + r[:, None]
            hit = segment_enters_polygon(a[:, None], b[:, None], self._normals, offsets)
        return np.any(hit, axis=0) & (r > 0.0)

    def _path_hits(self, segments: list[Segment], c: np.ndarray, r: np.ndarray) -> np.ndarray:
        lines = [seg for seg in segments if isinstance(seg, LineSegment)]
        arcs = [seg for seg in segments if isinstance(seg, ArcSegment)]
        hit = np.zeros(c.shape[0], dtype=bool)
        if lines:
            a = np.array([seg.start for seg in lines])
            b = np.array([seg.end for seg in lines])
            hit |= self._segments_hit(a, b, c, r)
        if arcs:
            ac = np.array([seg.center for seg in arcs])[:, None]
            ar = np.array([seg.radius for seg in arcs])[:, None]
            at = np.array([seg.theta0 for seg in arcs])[:, None]
            aw = np.array([seg.sweep for seg in arcs])[:, None]
            hit |= np.any(arc_enters_disc(ac, ar, at, aw, c[None], r[None]), axis=0) & (r > 0.0)
        return hit

    # -- circle mode, small K: Python floats ------------------------------------------------

    def _plan_fast(self, s: np.ndarray, g: np.ndarray, lists: _Floats) -> Path:
        """:meth:`plan` for circle mode on Python floats (see :class:`_FastCircles`).

        Same steps as the general path — shrink, (pruned) search, path — with the same
        formulas, so the result agrees with it up to rounding (tested on random scenes).
        ``s``, ``g`` (3,) are the fresh pose arrays, ``lists`` their values and the obstacles
        as Python floats (from :func:`_parse_inputs`).
        """
        (sx, sy, spsi), (gx, gy, gpsi), cl, rl = lists
        margin = self.margin
        # Shrink (as _shrink): both points at least `margin` outside; drop what gets too small.
        used: list[float] = []
        inside_s = inside_g = False
        for (x, y), ri in zip(cl, rl):
            ds = math.hypot(sx - x, sy - y)
            dg = math.hypot(gx - x, gy - y)
            if ds < ri:
                inside_s = True
            if dg < ri:
                inside_g = True
            u = (ds if ds < dg else dg) - margin
            if ri < u:
                u = ri
            used.append(0.0 if u < margin else u)
        active = [k for k, u in enumerate(used) if u > 0.0]
        w = self.turn_weight
        same_point = math.hypot(gx - sx, gy - sy) < GEOM_TOL

        def solve(sel: list[int]) -> tuple[bool, list[Segment], float]:
            if same_point:
                # start == goal: only the turn in place (a path of length zero).
                return True, [], _min_turn(gpsi - spsi)
            search = _FastCircles(sx, sy, spsi, gx, gy, gpsi, [cl[k][0] for k in sel],
                                  [cl[k][1] for k in sel], [used[k] for k in sel], w)
            return search.solve()

        if not self.prune:
            selected = active
            found, segments, heading = solve(selected)
        else:
            # DAVG active set, as _search: grow until the path clears every obstacle left out.
            chosen = set(_py_segment_hits(sx, sy, gx, gy, cl, used, active))
            while True:
                selected = [k for k in active if k in chosen]
                found, segments, heading = solve(selected)
                if not found:
                    break
                rest = [k for k in active if k not in chosen]
                hit = _py_path_hits(segments, cl, used, rest) if rest else []
                if not hit:
                    break
                chosen.update(hit)
        if not found:
            segments, heading = _py_direct(sx, sy, spsi, gx, gy, gpsi)
        edges = partial(_general_circle_edges, self, s, g, cl, used, selected)
        return self._build_path(_status(found, inside_s, inside_g), s, g,
                                np.array(used, dtype=np.float64), segments, heading, edges)

    # -- circle mode ------------------------------------------------------------------------

    def _solve_circles(
        self, s: np.ndarray, g: np.ndarray, c: np.ndarray, r: np.ndarray
    ) -> _Solution:
        """Tangent visibility graph of discs + Bellman–Ford over direction-augmented states.

        The start and the goal are treated as two extra circles of radius 0 (indices K and
        K + 1), so every straight edge — start tangents, goal tangents, bitangents and the
        direct start-goal line — is a bitangent between two of the ``M = K + 2`` circles, and
        the turns in place at the start and the goal are "arcs" of radius 0 (pure turning).

        Layout. Group ``(i, σ)`` = circle i traversed in direction σ (index 0 CCW, 1 CW). Each
        group has ``A = 1 + 2M`` arrival and departure slots: slot ``1 + 2j + σ'`` is the
        bitangent from (arrival) / to (departure) group ``(j, σ')``; slot 0 is virtual: the
        start pose (arrival at the start, at the angle whose tangent heading is ψ_start) and
        the goal pose (departure at the goal, heading ψ_goal). Every arrival has exactly one
        incoming line and every departure one outgoing line, so one Bellman–Ford round is a
        batched min-plus product over each group's arcs followed by a gather along the lines:

            dep[i,σ,d] = min_a arr[i,σ,a] + arc[i,σ,a,d]
            arr[j,σ',1+2i+σ] = dep[i,σ,1+2j+σ'] + |line (i,σ) -> (j,σ')|

        with ``arc = (r_i + w)·sweep`` (length plus turning; lines join tangentially and add
        no turning). Iterated to the fixed point this is exact (all costs are non-negative).
        """
        K = c.shape[0]
        M = K + 2
        w = self.turn_weight
        lay = self._layout(K)
        A = lay.A
        inf = np.inf
        if float(np.hypot(g[0] - s[0], g[1] - s[1])) < GEOM_TOL:
            # start == goal: only the turn in place (a path of length zero).
            return self._direct_solution(s, g, True, _LazyEdges(None))
        C = lay.centers
        C[:K] = c
        C[K] = s[:2]
        C[K + 1] = g[:2]
        R = lay.radii
        R[:K] = r

        # Every directed line between two circles (i, j, σi, σj): angles, length, existence.
        th1, th2, length, exists = bitangents(lay.ci, lay.ri, lay.cj, lay.rj)
        cos1, sin1 = np.cos(th1), np.sin(th1)
        cos2, sin2 = np.cos(th2), np.sin(th2)
        p1x = lay.cix + lay.ri4 * cos1
        p1y = lay.ciy + lay.ri4 * sin1
        p2x = lay.cjx + lay.rj4 * cos2
        p2y = lay.cjy + lay.rj4 * sin2
        # A line is usable iff it exists, is not a self-loop and enters no open disc (tangency
        # allowed; the zero-radius start/goal circles block nothing).
        blocked = segments_enter_any_disc(p1x.ravel(), p1y.ravel(), p2x.ravel(), p2y.ravel(), c, r)
        usable = exists & lay.not_self & ~blocked.reshape(M, M, 2, 2)
        line_len = np.where(usable, length, inf)

        # Slot angles: departures in layout (i, σi, j, σj), arrivals in (j, σj, i, σi).
        dep_th = lay.dep_th
        arr_th = lay.arr_th
        dep_th[:, :, 1:].reshape(M, 2, M, 2)[...] = th1.transpose(0, 2, 1, 3)
        arr_th[:, :, 1:].reshape(M, 2, M, 2)[...] = th2.transpose(1, 3, 0, 2)
        # Virtual poses: at angle θ on a circle, the heading in direction σ is θ + σπ/2.
        arr_th[K, :, 0] = s[2] - lay.half_pi_sigma
        dep_th[K + 1, :, 0] = g[2] - lay.half_pi_sigma

        # Arcs (M, 2, A, A): unsigned sweep from each arrival to each departure in the group's
        # direction; valid iff it ends before the first interval blocked by another disc.
        sweep = np.mod(lay.sigma4 * (dep_th[:, :, None, :] - arr_th[:, :, :, None]), TWO_PI)
        sweep[sweep > TWO_PI - ANGLE_TOL] = 0.0
        arc_cost = (lay.radii4 + w) * sweep
        if K > 1:
            phi, alpha, inside = circle_blocked_intervals(c, r)
            entry = np.mod(
                lay.sigma4[:K] * (phi[:, None, None, :] - arr_th[:K, :, :, None])
                - alpha[:, None, None, :],
                TWO_PI,
            )
            entry += np.where(alpha > 0.0, 0.0, inf)[:, None, None, :]
            first_block = entry.min(axis=3)
            first_block[inside.any(axis=1)] = -inf
            arc_cost[:K][sweep[:K] > first_block[..., None] + ANGLE_TOL] = inf

        # Bellman–Ford to the fixed point (values only decrease; at most one round per state).
        line_out = lay.line_out
        line_out[:, :, 1:].reshape(M, 2, M, 2)[...] = line_len.transpose(0, 2, 1, 3)
        arr = lay.arr_init.copy()
        new = lay.arr_init.copy()
        cand = np.empty((M, 2, A, A))
        dep = np.empty((M, 2, A))
        out = np.empty((M, 2, A))
        out_bits = out[:, :, 1:].reshape(M, 2, M, 2).transpose(2, 3, 0, 1)
        prev = arr.tobytes()
        for _ in range(2 * M * A + 1):
            np.add(arr[:, :, :, None], arc_cost, out=cand)
            np.minimum.reduce(cand, axis=2, out=dep)
            np.add(dep, line_out, out=out)
            new[:, :, 1:].reshape(M, 2, M, 2)[...] = out_bits
            cur = new.tobytes()
            if cur == prev:
                break
            prev = cur
            arr, new = new, arr
        edges = _LazyEdges((p1x, p1y, p2x, p2y, usable, K))
        goal_cost = dep[K + 1, :, 0]
        si = int(goal_cost.argmin())
        if not goal_cost[si] < inf:
            return self._direct_solution(s, g, False, edges)

        # Backtrack from the goal's virtual departure to the start's virtual arrival.
        pred = cand.argmin(axis=2)
        i, d_slot = K + 1, 0
        chain: list[tuple[int, int, int, int]] = []  # (circle, σ index, arrival, departure)
        for _ in range(2 * M * A + 1):
            a_slot = int(pred[i, si, d_slot])
            chain.append((i, si, a_slot, d_slot))
            if a_slot == 0:
                break
            j, sj = divmod(a_slot - 1, 2)
            d_slot = 1 + 2 * i + si
            i, si = j, sj
        chain.reverse()

        segments: list[Segment] = []
        heading = 0.0
        prev_pt: tuple[float, float] | None = None
        for i, si, a_slot, d_slot in chain:
            sw = float(sweep[i, si, a_slot, d_slot])
            ri = float(R[i])
            # A turn in place (zero radius: start or goal) counts its smaller angle; with
            # w = 0 both directions tie and the search may have kept the long one.
            heading += sw if ri > 0.0 else min(sw, TWO_PI - sw)
            if a_slot:
                j, sj = divmod(a_slot - 1, 2)
                q = (float(p2x[j, i, sj, si]), float(p2y[j, i, sj, si]))
                gap = abs(q[0] - prev_pt[0]) + abs(q[1] - prev_pt[1]) if prev_pt else 0.0
                if gap > _MIN_SEGMENT:
                    segments.append(LineSegment(prev_pt, q))
            if ri > 0.0 and ri * sw > _MIN_SEGMENT:
                segments.append(
                    ArcSegment((float(C[i, 0]), float(C[i, 1])), ri,
                               float(arr_th[i, si, a_slot]), sw if si == 0 else -sw)
                )
            if d_slot:
                j, sj = divmod(d_slot - 1, 2)
                prev_pt = (float(p1x[i, j, si, sj]), float(p1y[i, j, si, sj]))
        return _Solution(True, segments, heading, edges)

    def _direct_solution(
        self, s: np.ndarray, g: np.ndarray, found: bool, edges: np.ndarray
    ) -> _Solution:
        t0, t1 = _end_turns(s, g)
        segs: list[Segment] = []
        if np.hypot(g[0] - s[0], g[1] - s[1]) > _MIN_SEGMENT:
            segs.append(_line(s, g))
        return _Solution(found, segs, t0 + t1, edges)

    # -- polygon mode -----------------------------------------------------------------------

    def _solve_polygons(
        self, s: np.ndarray, g: np.ndarray, c: np.ndarray, r: np.ndarray
    ) -> _Solution:
        """Vertex visibility graph of the circumscribed polygons; search over edge states.

        Nodes: 0 = start, 1 = goal, then the ``K·n`` vertices. State = directed edge
        ``(u -> v)``; the transition ``(u -> v) -> (v -> x)`` costs
        ``|e_vx| + w · |wrap(h_vx - h_uv)|``.
        """
        K = c.shape[0]
        w = self.turn_weight
        S, G = s[:2], g[:2]
        if K == 0:
            return self._direct_solution(s, g, True, np.array([[S, G]]))
        verts = regular_polygon(c, r, self.sides).reshape(-1, 2)
        nodes = np.concatenate((S[None], G[None], verts))
        N = nodes.shape[0]
        offsets = c @ self._normals.T + r[:, None]  # (K, n)
        iu, ju = np.triu_indices(N, k=1)
        blocked = segments_enter_polygons_shared_normals(
            nodes[iu], nodes[ju], self._normals, offsets
        ).any(axis=1)
        iu, ju = iu[~blocked], ju[~blocked]
        edges = np.stack((nodes[iu], nodes[ju]), axis=1)
        # Directed edges, none into the start nor out of the goal.
        src = np.concatenate((iu, ju))
        dst = np.concatenate((ju, iu))
        keep = (dst != 0) & (src != 1)
        src, dst = src[keep], dst[keep]
        vec = nodes[dst] - nodes[src]
        length = np.hypot(vec[:, 0], vec[:, 1])
        head = np.arctan2(vec[:, 1], vec[:, 0])
        is_direct = (src == 0) & (dst == 1)
        if np.any(is_direct):
            # A zero-length direct edge (start == goal) has no heading of its own.
            head = np.where(is_direct & (length < GEOM_TOL), s[2], head)

        # Transitions e1 -> e2 where head(e1) = tail(e2), no immediate U-turn.
        order = np.argsort(src, kind="stable")
        src_sorted = src[order]
        ptr = np.searchsorted(src_sorted, np.arange(N + 1))
        out_count = ptr[dst + 1] - ptr[dst]  # (E,) out-degree of each edge's head
        t_from = np.repeat(np.arange(src.shape[0]), out_count)
        starts = np.repeat(ptr[dst], out_count)
        offs = np.arange(t_from.shape[0]) - np.repeat(np.cumsum(out_count) - out_count, out_count)
        t_to = order[starts + offs]
        keep = dst[t_to] != src[t_from]
        t_from, t_to = t_from[keep], t_to[keep]
        t_cost = length[t_to] + w * np.abs(wrap_angle(head[t_to] - head[t_from]))
        # Group transitions by target state for a segmented min (np.minimum.reduceat).
        order_t = np.argsort(t_to, kind="stable")
        t_from, t_to, t_cost = t_from[order_t], t_to[order_t], t_cost[order_t]
        group_start = np.flatnonzero(np.r_[True, t_to[1:] != t_to[:-1]]) if t_to.size else t_to
        group_target = t_to[group_start]

        inf = np.inf
        from_start = src == 0
        d0 = np.where(from_start, length + w * np.abs(wrap_angle(head - s[2])), inf)
        dist = d0
        for _ in range(src.shape[0] + 1):
            if t_to.size == 0:
                break
            cand = dist[t_from] + t_cost
            new = d0.copy()
            new[group_target] = np.minimum(new[group_target],
                                           np.minimum.reduceat(cand, group_start))
            if np.array_equal(new, dist):
                break
            dist = new

        into_goal = dst == 1
        final = np.where(into_goal, dist + w * np.abs(wrap_angle(g[2] - head)), inf)
        if np.any(is_direct & (length < GEOM_TOL)):
            final = np.where(is_direct & (length < GEOM_TOL), dist, final)
        e = int(np.argmin(final))
        if not np.isfinite(final[e]):
            return self._direct_solution(s, g, False, edges)
        # Backtrack along the transitions that realise dist[e].
        chain = [e]
        for _ in range(src.shape[0] + 1):
            if src[e] == 0:
                break
            lo = np.searchsorted(t_to, e, side="left")
            hi = np.searchsorted(t_to, e, side="right")
            k = lo + int(np.argmin(dist[t_from[lo:hi]] + t_cost[lo:hi]))
            e = int(t_from[k])
            chain.append(e)
        chain.reverse()
        segments: list[Segment] = []
        heading = float(np.abs(wrap_angle(head[chain[0]] - s[2])))
        for k, e in enumerate(chain):
            if length[e] > _MIN_SEGMENT:
                segments.append(_line(nodes[src[e]], nodes[dst[e]]))
            if k > 0:
                heading += float(np.abs(wrap_angle(head[e] - head[chain[k - 1]])))
        if not (is_direct[chain[-1]] and length[chain[-1]] < GEOM_TOL):
            heading += float(np.abs(wrap_angle(g[2] - head[chain[-1]])))
        else:
            heading = float(np.abs(wrap_angle(g[2] - s[2])))
        return _Solution(True, segments, heading, edges)

    # -- result -----------------------------------------------------------------------------

    def _make_path(
        self, status: str, s: np.ndarray, g: np.ndarray, used: np.ndarray, sol: _Solution
    ) -> Path:
        return self._build_path(status, s, g, used.copy(), sol.segments, sol.heading_change,
                                sol.edges)

    def _build_path(
        self, status: str, s: np.ndarray, g: np.ndarray, used: np.ndarray,
        segments: list[Segment], heading_change: float, edges: Any,
    ) -> Path:
        """The :class:`Path` of ``segments``; takes ownership of the (fresh) arrays."""
        length = 0.0
        pts = [(float(s[0]), float(s[1]))]
        for seg in segments:
            length += seg.length
            if isinstance(seg, ArcSegment):
                pts.append(seg.start)
            pts.append(seg.end)
        if not segments:
            pts.append((float(g[0]), float(g[1])))
        # Drop consecutive duplicates (a line ending where an arc starts).
        kept = [pts[0]]
        for q in pts[1:]:
            if abs(q[0] - kept[-1][0]) + abs(q[1] - kept[-1][1]) > _MIN_SEGMENT:
                kept.append(q)
        if len(kept) == 1:
            kept.append(pts[-1])
        return Path(
            status=status,
            length=length,
            cost=length + self.turn_weight * heading_change,
            heading_change=heading_change,
            waypoints=np.array(kept, dtype=np.float64),
            segments=tuple(segments),
            radii=used,
            _edges=edges,
            start=s,
            goal=g,
        )


def _status(found: bool, inside_s: bool, inside_g: bool) -> str:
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


def _parse_inputs(
    start: Any, goal: Any, centers: Any, radii: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, _Floats]:
    """Boundary validation of ``plan``'s arguments.

    Returns fresh float64 arrays ``s`` (3,), ``g`` (3,), ``c`` (K, 2), ``r`` (K,) and the same
    values as Python floats ``(s, g, c, r)`` lists (``c`` as K ``[x, y]`` lists) for the
    Python-float fast path. Fast path for well-formed input (the finiteness and sign checks
    run on the Python floats: a dozen numpy reductions would cost more than the planning);
    anything unusual goes through the ``_validation`` helpers, which raise ``ValueError``
    naming the argument.
    """
    try:
        s = np.array(start, dtype=np.float64)
        g = np.array(goal, dtype=np.float64)
        c = np.array(centers, dtype=np.float64)
        r = np.array(radii, dtype=np.float64)
        if c.size == 0:
            c = c.reshape(0, 2)
        fast = (
            s.shape == (3,) and g.shape == (3,) and c.ndim == 2 and c.shape[1] == 2
            and r.shape == (c.shape[0],)
        )
        if fast:
            lists = (s.tolist(), g.tolist(), c.tolist(), r.tolist())
            # inf and nan propagate through the sum (an overflow to inf only takes the slow
            # path, which accepts the finite values).
            total = sum(map(abs, lists[0])) + sum(map(abs, lists[1])) + sum(map(abs, lists[3]))
            for xy in lists[2]:
                total += abs(xy[0]) + abs(xy[1])
            fast = math.isfinite(total)
    except (TypeError, ValueError):
        fast = False
    if not fast:
        s = require_array("start", start, (3,))
        g = require_array("goal", goal, (3,))
        if np.size(centers) == 0:
            centers = np.zeros((0, 2))
        c = require_array("centers", centers, (None, 2))
        r = require_array("radii", radii, (c.shape[0],))
        lists = (s.tolist(), g.tolist(), c.tolist(), r.tolist())
    if lists[3] and min(lists[3]) < 0.0:
        raise ValueError(f"radii must be >= 0, got {lists[3]!r}")
    return s, g, c, r, lists


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Wrap to [-π, π) (inline version of geometry.wrap_angle for arrays already float)."""
    return np.mod(angle + np.pi, TWO_PI) - np.pi


def _py_direct(
    sx: float, sy: float, spsi: float, gx: float, gy: float, gpsi: float
) -> tuple[list[Segment], float]:
    """Segments and heading change of the straight start-goal line (``_direct_solution``)."""
    dx, dy = gx - sx, gy - sy
    d = math.hypot(dx, dy)
    if d < GEOM_TOL:
        turn = abs(wrap_scalar(gpsi - spsi))
    else:
        h = math.atan2(dy, dx)
        turn = abs(wrap_scalar(h - spsi)) + abs(wrap_scalar(gpsi - h))
    segs: list[Segment] = [LineSegment((sx, sy), (gx, gy))] if d > _MIN_SEGMENT else []
    return segs, turn


def _py_segment_enters(
    ax: float, ay: float, bx: float, by: float, cx: float, cy: float, r: float
) -> bool:
    """:func:`~raven_gym.planning.geometry.segment_enters_disc` on floats."""
    abx, aby = bx - ax, by - ay
    px, py = cx - ax, cy - ay
    den = abx * abx + aby * aby
    t = (px * abx + py * aby) / (den if den > 0.0 else 1.0)
    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
    px -= t * abx
    py -= t * aby
    rr = r - GEOM_TOL if r > GEOM_TOL else 0.0
    return px * px + py * py < rr * rr


def _py_arc_enters(arc: ArcSegment, cx: float, cy: float, rj: float) -> bool:
    """:func:`~raven_gym.planning.geometry.arc_enters_disc` on floats."""
    (ax, ay), r, th0, sw = arc.center, arc.radius, arc.theta0, arc.sweep
    dx, dy = cx - ax, cy - ay
    d = math.hypot(dx, dy)
    if d <= rj - r + GEOM_TOL and rj > GEOM_TOL:
        return True
    if not (abs(r - rj) + GEOM_TOL < d < r + rj - GEOM_TOL and r > 0.0):
        return False
    ca = (r * r + d * d - rj * rj) / (2.0 * r * d)
    alpha = math.acos(-1.0 if ca < -1.0 else (1.0 if ca > 1.0 else ca)) - GEOM_TOL / r
    if not alpha > 0.0:
        return False
    o = ((1.0 if sw >= 0.0 else -1.0) * (math.atan2(dy, dx) - th0)) % TWO_PI
    return o - alpha < abs(sw) or o + alpha > TWO_PI


def _py_segment_hits(
    sx: float, sy: float, gx: float, gy: float, cl: list[list[float]], r: list[float],
    candidates: list[int],
) -> list[int]:
    """The candidate obstacles (all with ``r > 0``) that the segment start-goal enters."""
    return [k for k in candidates
            if _py_segment_enters(sx, sy, gx, gy, cl[k][0], cl[k][1], r[k])]


def _py_path_hits(
    segments: list[Segment], cl: list[list[float]], r: list[float], candidates: list[int]
) -> list[int]:
    """The candidate obstacles (all with ``r > 0``) that some segment enters
    (``_path_hits`` on floats)."""
    out = []
    for k in candidates:
        x, y, rk = cl[k][0], cl[k][1], r[k]
        for seg in segments:
            if isinstance(seg, ArcSegment):
                hit = _py_arc_enters(seg, x, y, rk)
            else:
                hit = _py_segment_enters(*seg.start, *seg.end, x, y, rk)
            if hit:
                out.append(k)
                break
    return out


def _general_circle_edges(
    planner: VisibilityGraphPlanner, s: np.ndarray, g: np.ndarray, cl: list[list[float]],
    used: list[float], selected: list[int],
) -> np.ndarray:
    """:attr:`Path.edges` of a fast-path plan (obstacles ``selected`` of ``cl`` with radii
    ``used``), built on demand by the vectorised code."""
    c = np.array([cl[k] for k in selected], dtype=np.float64).reshape(-1, 2)
    r = np.array([used[k] for k in selected], dtype=np.float64)
    edges = planner._solve_circles(s, g, c, r).edges
    return edges() if callable(edges) else edges


class _CircleLayout:
    """Buffers and index tables of the circle-mode state layout for one K (M = K + 2 circles,
    the last two being the zero-radius start and goal). Reused between calls of one planner,
    so a planner instance must not be shared between threads."""

    def __init__(self, K: int) -> None:
        M = K + 2
        self.A = 1 + 2 * M
        self.centers = np.zeros((M, 2))
        self.radii = np.zeros(M)
        self.ci = self.centers[:, None, :]
        self.cj = self.centers
        self.ri = self.radii[:, None]
        self.rj = self.radii
        self.cix = self.centers[:, None, None, None, 0]
        self.ciy = self.centers[:, None, None, None, 1]
        self.cjx = self.centers[None, :, None, None, 0]
        self.cjy = self.centers[None, :, None, None, 1]
        self.ri4 = self.radii[:, None, None, None]
        self.rj4 = self.radii[None, :, None, None]
        self.radii4 = self.radii[:, None, None, None]
        self.not_self = ~np.eye(M, dtype=bool)[:, :, None, None]
        self.half_pi_sigma = _SIGNS * _HALF_PI
        self.sigma4 = _SIGNS[None, :, None, None]
        self.arr_th = np.zeros((M, 2, self.A))
        self.dep_th = np.zeros((M, 2, self.A))
        self.line_out = np.zeros((M, 2, self.A))
        self.arr_init = np.full((M, 2, self.A), np.inf)
        self.arr_init[K, :, 0] = 0.0  # the start pose, either turning direction


class _LazyEdges:
    """Straight graph edges, materialised only when :attr:`Path.edges` is read."""

    def __init__(self, raw: tuple | np.ndarray | None) -> None:
        self.raw = raw

    def __call__(self) -> np.ndarray:
        if self.raw is None:
            return np.zeros((0, 2, 2))
        if isinstance(self.raw, np.ndarray):
            return self.raw
        p1x, p1y, p2x, p2y, usable, K = self.raw
        # One copy per undirected line: i < j, and one label of each zero-radius end.
        m = usable & np.triu(np.ones(usable.shape[:2], dtype=bool), 1)[:, :, None, None]
        m[K:, :, 1, :] = False
        m[:, K:, :, 1] = False
        out = np.empty((int(m.sum()), 2, 2))
        out[:, 0, 0], out[:, 0, 1] = p1x[m], p1y[m]
        out[:, 1, 0], out[:, 1, 1] = p2x[m], p2y[m]
        return out


# ---------------------------------------------------------------------------------------------
# circle mode on Python floats (small K)
# ---------------------------------------------------------------------------------------------

# A directed straight edge of the circle graph, as the fast search stores it:
# (θ_dep [rad] on the source disc (unused for the start), θ_arr [rad] on the target disc
# (unused for the goal), length [m], x1, y1, x2, y2 [m], source disc, target disc); the start
# and the goal are "disc" -1 for the blocking test (they block nothing).
_Edge = tuple[float, float, float, float, float, float, float, int, int]


def _min_turn(delta: float) -> float:
    """``|wrap(delta)|`` [rad] as the search computes it: the smaller of the two in-place turns
    ``(±delta) mod 2π``, with values within :data:`ANGLE_TOL` of 2π counting as 0."""
    t = delta % TWO_PI
    if t > TWO_PI - ANGLE_TOL or TWO_PI - t > TWO_PI - ANGLE_TOL:
        return 0.0
    return t if t <= TWO_PI - t else TWO_PI - t


class _FastCircles:
    """Exact circle-mode search on Python floats: A* with lazy edge validation.

    Same graph and costs as :meth:`VisibilityGraphPlanner._solve_circles` (see its docstring),
    without the redundant copies of the zero-radius start and goal circles: the start and the
    goal are plain points with an in-place turn ``w·|wrap(Δψ)|`` (the better of the two
    turning directions the general layout keeps), and paths never pass through the start or
    the goal again (by the triangle inequality on angles such a loop never costs less).

    States are *arrivals*: disc group ``q = 2i + σ`` (disc i, σ = 0 CCW / 1 CW) entered by the
    one line from group ``src`` (``-1`` = the start), id ``q·(Q + 1) + src + 1`` with
    ``Q = 2K``; goal arrivals come after them, id ``Q·(Q + 1) + src + 1``. A popped arrival
    expands along its disc (sweep in its direction, valid up to the first interval blocked by
    another disc) to every departure line of its group. Work is lazy throughout, which is why
    this beats the vectorised Bellman–Ford for small K despite Python's per-operation cost:

    * a line is tested against the discs only when its arrival state is popped (each arrival
      state has exactly one incoming line, so a blocked line kills the state);
    * the bitangents of a disc pair, the goal tangents and the blocked intervals of a disc are
      computed the first time a state of that disc is expanded;
    * the heuristic ``|p - goal|`` (admissible and consistent: every edge costs at least its
      chord) stops the search as soon as the goal is popped; when the straight start-goal
      line is free most states are never expanded.

    Args:
        sx, sy, spsi, gx, gy, gpsi: start and goal poses [m, m, rad].
        cx, cy, cr: disc centres and radii [m] (all radii > 0).
        w: turning weight [m/rad].
    """

    def __init__(
        self, sx: float, sy: float, spsi: float, gx: float, gy: float, gpsi: float,
        cx: list[float], cy: list[float], cr: list[float], w: float,
    ) -> None:
        self.sx, self.sy, self.spsi = sx, sy, spsi
        self.gx, self.gy, self.gpsi = gx, gy, gpsi
        self.cx, self.cy, self.cr = cx, cy, cr
        self.w = w
        K = len(cr)
        self.K = K
        self.Q = 2 * K
        # Squared blocking radii max(r - tol, 0)², as segments_enter_any_disc.
        self.rr = [(ri - GEOM_TOL) ** 2 if ri > GEOM_TOL else 0.0 for ri in cr]
        self._pairs: dict[int, tuple[float, float]] = {}  # (d, φ) of c_j - c_i, i < j
        self._lines: dict[int, _Edge | None] = {}
        self._deps: dict[int, list[tuple[float, float, float, int, _Edge]]] = {}
        self._blocks: dict[int, list[tuple[float, float]] | None] = {}

    # -- geometry (all cached) ------------------------------------------------------------

    def _blocked(self, e: _Edge) -> bool:
        """Whether the segment of ``e`` enters an open disc other than its own end discs
        (their tangency is exact up to rounding, far inside ``GEOM_TOL``)."""
        ax, ay, bx, by = e[3], e[4], e[5], e[6]
        skip1, skip2 = e[7], e[8]
        abx, aby = bx - ax, by - ay
        den = abx * abx + aby * aby
        if den == 0.0:
            den = 1.0
        cx, cy, rr = self.cx, self.cy, self.rr
        for k in range(self.K):
            if k == skip1 or k == skip2:
                continue
            px, py = cx[k] - ax, cy[k] - ay
            t = (px * abx + py * aby) / den
            t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            px -= t * abx
            py -= t * aby
            if px * px + py * py < rr[k]:
                return True
        return False

    def _bitangent(self, i: int, ki: int, j: int, kj: int) -> _Edge | None:
        """The directed bitangent from group ``(i, ki)`` to ``(j, kj)``, ``i < j`` (see
        :func:`~raven_gym.planning.geometry.bitangents`): ``θ1 = φ - σi γ``,
        ``γ = arccos((ri - σi σj rj) / d)``, ``θ2 = θ1`` (+π for an inner tangent), length
        ``d sin γ``; ``None`` where it does not exist (``|ri - σi σj rj| >= d``). Cached."""
        key = (((i * self.K) + j) * 2 + ki) * 2 + kj
        cache = self._lines
        if key in cache:
            return cache[key]
        pair = i * self.K + j
        geo = self._pairs.get(pair)
        cxi, cyi, ri = self.cx[i], self.cy[i], self.cr[i]
        cxj, cyj, rj = self.cx[j], self.cy[j], self.cr[j]
        if geo is None:
            dx, dy = cxj - cxi, cyj - cyi
            geo = self._pairs[pair] = (math.hypot(dx, dy), math.atan2(dy, dx))
        d, phi = geo
        same = ki == kj
        num = ri - rj if same else ri + rj
        out: _Edge | None = None
        if abs(num) < d:
            ratio = num / d
            gamma = math.acos(-1.0 if ratio < -1.0 else (1.0 if ratio > 1.0 else ratio))
            th1 = phi - gamma if ki == 0 else phi + gamma
            th2 = th1 if same else th1 + math.pi
            out = (th1, th2, d * math.sin(gamma),
                   cxi + ri * math.cos(th1), cyi + ri * math.sin(th1),
                   cxj + rj * math.cos(th2), cyj + rj * math.sin(th2), i, j)
        cache[key] = out
        return out

    def _departures(self, q: int) -> list[tuple[float, float, float, int, _Edge]]:
        """Departure lines of group ``q``: ``(θ_dep, added cost, heuristic at the arrival,
        arrival state id, edge)``; the added cost is the line length, plus the final turn
        for the goal line."""
        out = self._deps.get(q)
        if out is not None:
            return out
        i, k = divmod(q, 2)
        sig = 1.0 - 2.0 * k
        cxi, cyi, ri = self.cx[i], self.cy[i], self.cr[i]
        gx, gy = self.gx, self.gy
        Q1 = self.Q + 1
        out = []
        # To the goal: leave at θ = β - σα (tangent_points), then turn in place at the goal.
        dxg, dyg = gx - cxi, gy - cyi
        dg = math.hypot(dxg, dyg)
        beta = math.atan2(dyg, dxg)
        alpha = math.acos(min(ri / dg, 1.0))
        th = beta - sig * alpha
        e: _Edge = (th, 0.0, math.sqrt(max(dg * dg - ri * ri, 0.0)),
                    cxi + ri * math.cos(th), cyi + ri * math.sin(th), gx, gy, i, -1)
        end_turn = self.w * _min_turn(self.gpsi - (th + sig * _HALF_PI))
        out.append((th, e[2] + end_turn, 0.0, self.Q * Q1 + q + 1, e))
        # To every other disc, both directions (the reverse of j -> i with flipped senses).
        for j in range(self.K):
            if j == i:
                continue
            for kj in (0, 1):
                if i < j:
                    e = self._bitangent(i, k, j, kj)
                else:
                    f = self._bitangent(j, 1 - kj, i, 1 - k)
                    e = None if f is None else (f[1], f[0], f[2], f[5], f[6], f[3], f[4], i, j)
                if e is None:
                    continue
                h = math.hypot(gx - e[5], gy - e[6])
                out.append((e[0], e[2], h, (2 * j + kj) * Q1 + q + 1, e))
        self._deps[q] = out
        return out

    def _intervals(self, i: int) -> list[tuple[float, float]] | None:
        """``(φ_ij, α_ij)`` of the arcs of circle i inside other discs
        (:func:`~raven_gym.planning.geometry.circle_blocked_intervals`); ``None`` if circle
        i lies entirely inside another disc (then no arc of it is usable)."""
        if i in self._blocks:
            return self._blocks[i]
        cxi, cyi, ri = self.cx[i], self.cy[i], self.cr[i]
        out: list[tuple[float, float]] | None = []
        for j in range(self.K):
            if j == i:
                continue
            rj = self.cr[j]
            dx, dy = self.cx[j] - cxi, self.cy[j] - cyi
            d = math.hypot(dx, dy)
            if d <= rj - ri + GEOM_TOL and rj > GEOM_TOL:
                out = None
                break
            if abs(ri - rj) + GEOM_TOL < d < ri + rj - GEOM_TOL:
                ca = (ri * ri + d * d - rj * rj) / (2.0 * ri * d)
                alpha = math.acos(-1.0 if ca < -1.0 else (1.0 if ca > 1.0 else ca))
                if alpha > 0.0:
                    out.append((math.atan2(dy, dx), alpha))
        self._blocks[i] = out
        return out

    # -- search ---------------------------------------------------------------------------

    def solve(self) -> tuple[bool, list[Segment], float]:
        """Run the search; ``(found, segments, heading change [rad])``, the segments and
        heading change exactly as the general solver builds them (empty when not found)."""
        sx, sy, gx, gy, w = self.sx, self.sy, self.gx, self.gy, self.w
        K, Q = self.K, self.Q
        Q1 = Q + 1
        goal0 = Q * Q1  # goal-arrival ids start here
        seed0 = goal0 + Q1  # then one "seed" per disc (below)
        inf = math.inf
        best = [inf] * seed0
        pred = [-1] * seed0
        edge: list[_Edge | None] = [None] * seed0
        closed = [False] * seed0
        heap: list[tuple[float, float, int]] = []
        push, pop = heapq.heappush, heapq.heappop
        hypot, cx, cy, cr = math.hypot, self.cx, self.cy, self.cr

        # From the start: the direct line ...
        dx, dy = gx - sx, gy - sy
        phi = math.atan2(dy, dx)
        e: _Edge = (0.0, 0.0, hypot(dx, dy), sx, sy, gx, gy, -1, -1)
        g0 = w * _min_turn(phi - self.spsi) + e[2] + w * _min_turn(self.gpsi - phi)
        best[goal0] = g0
        edge[goal0] = e
        push(heap, (g0, g0, goal0))
        # ... and, per disc, a seed standing for its two start tangents, with the lower bound
        # dist(start, disc) + dist(disc, goal) <= f of either tangent's arrival state (so the
        # A* order is kept): the tangents of discs far from the start-goal line are never
        # computed when a cheaper path reaches the goal first.
        for j in range(K):
            lb = (hypot(sx - cx[j], sy - cy[j]) + hypot(gx - cx[j], gy - cy[j])
                  - 2.0 * cr[j])
            push(heap, (lb, 0.0, seed0 + j))

        while heap:
            _, gc, sid = pop(heap)
            if sid >= seed0:
                self._start_tangents(sid - seed0, best, edge, heap)
                continue
            if closed[sid] or gc > best[sid]:
                continue
            closed[sid] = True
            if self._blocked(edge[sid]):
                continue
            if sid >= goal0:
                return True, *self._backtrack(sid, pred, edge, goal0)
            q = sid // Q1
            i, k = divmod(q, 2)
            blocks = self._intervals(i)
            if blocks is None:
                continue
            sig = 1.0 - 2.0 * k
            th_a = edge[sid][1]
            # First angle (travelled from θ_a in direction σ) that enters another disc.
            limit = inf
            for phi_j, alpha_j in blocks:
                entry = (sig * (phi_j - th_a) - alpha_j) % TWO_PI
                if entry < limit:
                    limit = entry
            limit += ANGLE_TOL
            rate = self.cr[i] + w  # arc cost per radian: length r + turning w
            for th_d, add, h, tid, e in self._departures(q):
                if closed[tid]:
                    continue
                sw = (sig * (th_d - th_a)) % TWO_PI
                if sw > TWO_PI - ANGLE_TOL:
                    sw = 0.0
                elif sw > limit:
                    continue
                ng = gc + rate * sw + add
                if ng < best[tid]:
                    best[tid] = ng
                    pred[tid] = sid
                    edge[tid] = e
                    push(heap, (ng + h, ng, tid))
        return False, [], 0.0

    def _start_tangents(
        self, j: int, best: list[float], edge: list[_Edge | None],
        heap: list[tuple[float, float, int]],
    ) -> None:
        """Push the arrivals on disc ``j`` along its two tangents from the start: arrival
        angle ``θ = β + σα`` for direction σ (:func:`~raven_gym.planning.geometry.
        tangent_points`), cost = initial turn + tangent length."""
        sx, sy, gx, gy, w = self.sx, self.sy, self.gx, self.gy, self.w
        cxj, cyj, rj = self.cx[j], self.cy[j], self.cr[j]
        ddx, ddy = sx - cxj, sy - cyj
        d = math.hypot(ddx, ddy)
        beta = math.atan2(ddy, ddx)
        alpha = math.acos(min(rj / d, 1.0))
        length = math.sqrt(max(d * d - rj * rj, 0.0))
        Q1 = self.Q + 1
        for kj in (0, 1):
            sig = 1.0 - 2.0 * kj
            th = beta + sig * alpha
            x2, y2 = cxj + rj * math.cos(th), cyj + rj * math.sin(th)
            g1 = w * _min_turn(th + sig * _HALF_PI - self.spsi) + length
            sid = (2 * j + kj) * Q1
            if g1 < best[sid]:
                best[sid] = g1
                edge[sid] = (0.0, th, length, sx, sy, x2, y2, -1, j)
                heapq.heappush(heap, (g1 + math.hypot(gx - x2, gy - y2), g1, sid))

    def _backtrack(
        self, sid: int, pred: list[int], edge: list[_Edge | None], goal0: int
    ) -> tuple[list[Segment], float]:
        """Segments and heading change of the path ending in goal arrival ``sid``."""
        chain = [sid]
        while pred[sid] >= 0:
            sid = pred[sid]
            chain.append(sid)
        chain.reverse()
        Q1 = self.Q + 1
        first = edge[chain[0]]
        if chain[0] >= goal0:  # the direct line
            heading = _min_turn(math.atan2(first[6] - first[4], first[5] - first[3]) - self.spsi)
        else:
            sig0 = 1.0 - 2.0 * ((chain[0] // Q1) % 2)
            heading = _min_turn(first[1] + sig0 * _HALF_PI - self.spsi)
        segments: list[Segment] = []
        prev = (self.sx, self.sy)
        for n, sid in enumerate(chain):
            e = edge[sid]
            pt = (e[5], e[6])
            if abs(pt[0] - prev[0]) + abs(pt[1] - prev[1]) > _MIN_SEGMENT:
                segments.append(LineSegment(prev, pt))
            if sid >= goal0:
                break
            i, k = divmod(sid // Q1, 2)
            sig = 1.0 - 2.0 * k
            nxt = edge[chain[n + 1]]
            sw = (sig * (nxt[0] - e[1])) % TWO_PI
            if sw > TWO_PI - ANGLE_TOL:
                sw = 0.0
            heading += sw
            ri = self.cr[i]
            if ri * sw > _MIN_SEGMENT:
                segments.append(ArcSegment((self.cx[i], self.cy[i]), ri, e[1], sig * sw))
            prev = (nxt[3], nxt[4])
        last = edge[chain[-1]]
        if chain[-1] == goal0:
            h_end = math.atan2(last[6] - last[4], last[5] - last[3])
        else:
            sig_l = 1.0 - 2.0 * ((chain[-1] - goal0 - 1) % 2)
            h_end = last[0] + sig_l * _HALF_PI
        heading += _min_turn(self.gpsi - h_end)
        return segments, heading
