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

The search is a vectorised Bellman–Ford iteration run to its fixed point (exact, like Dijkstra,
because all costs are non-negative), which is far cheaper in numpy than a heap-based Dijkstra
for graphs of this size.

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

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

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
        return float(np.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1]))

    @property
    def heading(self) -> float:
        """Direction of travel [rad]."""
        return float(np.arctan2(self.end[1] - self.start[1], self.end[0] - self.start[0]))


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
            self.center[0] + self.radius * float(np.cos(self.theta0)),
            self.center[1] + self.radius * float(np.sin(self.theta0)),
        )

    @property
    def end(self) -> tuple[float, float]:
        return (
            self.center[0] + self.radius * float(np.cos(self.theta1)),
            self.center[1] + self.radius * float(np.sin(self.theta1)),
        )


Segment = LineSegment | ArcSegment


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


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
    # Packed per-segment arrays for vectorised sampling/projection (n = len(segments)).
    _is_arc: np.ndarray = field(init=False, repr=False)  # (n,) bool
    _s0: np.ndarray = field(init=False, repr=False)  # (n,) arc length at segment start [m]
    _p0: np.ndarray = field(init=False, repr=False)  # (n, 2) line start / arc centre [m]
    _dir: np.ndarray = field(init=False, repr=False)  # (n, 2) line unit direction
    _geo: np.ndarray = field(init=False, repr=False)  # (n, 4) arc radius, θ0, sign, |sweep|
    _len: np.ndarray = field(init=False, repr=False)  # (n,) segment lengths [m]

    def __post_init__(self) -> None:
        n = len(self.segments)
        # One row per segment: line (x0, y0, dx, dy, L, 0, 0, 0) with unit direction (dx, dy);
        # arc (cx, cy, 0, 0, L, r, θ0, sign) with |sweep| = L / r.
        rows = []
        for seg in self.segments:
            if isinstance(seg, ArcSegment):
                rows.append((seg.center[0], seg.center[1], 0.0, 0.0, seg.length, seg.radius,
                             seg.theta0, 1.0 if seg.sweep >= 0.0 else -1.0, abs(seg.sweep)))
            else:
                L = seg.length
                rows.append((seg.start[0], seg.start[1], (seg.end[0] - seg.start[0]) / L,
                             (seg.end[1] - seg.start[1]) / L, L, 0.0, 0.0, 0.0, 0.0))
        table = np.array(rows, dtype=np.float64).reshape(n, 9)
        is_arc = table[:, 5] > 0.0
        p0 = table[:, 0:2]
        direction = table[:, 2:4]
        lengths = table[:, 4]
        geo = table[:, 5:9]
        s0 = np.zeros(n)
        if n > 1:
            np.cumsum(lengths[:-1], out=s0[1:])
        for name, value in (
            ("_is_arc", is_arc), ("_s0", s0), ("_p0", p0), ("_dir", direction), ("_geo", geo),
            ("_len", lengths),
        ):
            object.__setattr__(self, name, _readonly(value))
        for name in ("waypoints", "radii", "start", "goal"):
            value = getattr(self, name)
            if isinstance(value, np.ndarray) and value.flags.writeable:
                value.setflags(write=False)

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
        s_arr = np.clip(np.atleast_1d(np.asarray(s, dtype=np.float64)), 0.0, self.length)
        n_seg = self._s0.shape[0]
        if n_seg == 0:
            pts = np.broadcast_to(self.start[:2], (s_arr.shape[0], 2)).copy()
            return pts, np.full(s_arr.shape[0], float(self.goal[2]))
        k = np.clip(np.searchsorted(self._s0, s_arr, side="right") - 1, 0, n_seg - 1)
        local = s_arr - self._s0[k]
        is_arc = self._is_arc[k]
        p0 = self._p0[k]
        # Lines: p = a + local · d.
        d = self._dir[k]
        pts = p0 + local[:, None] * d
        heading = np.arctan2(d[:, 1], d[:, 0])
        if np.any(is_arc):
            r, th0, sign = self._geo[k, 0], self._geo[k, 1], self._geo[k, 2]
            theta = th0 + sign * local / np.where(r > 0.0, r, 1.0)
            arc_pts = p0 + r[:, None] * np.stack((np.cos(theta), np.sin(theta)), axis=-1)
            pts = np.where(is_arc[:, None], arc_pts, pts)
            heading = np.where(is_arc, wrap_angle(theta + sign * _HALF_PI), heading)
        return pts, heading

    def project(self, p: Any) -> float:
        """Arc length ``s`` [m] of the point of the path closest to ``p`` ``(2,)`` [m].

        Ties are broken towards the smaller ``s``.
        """
        q = np.asarray(p, dtype=np.float64).reshape(-1)[:2]
        if self._s0.shape[0] == 0:
            return 0.0
        # Lines: t* = clip((q - a)·d, 0, L).
        rel = q - self._p0
        t_line = np.clip(np.sum(rel * self._dir, axis=1), 0.0, self._len)
        foot = self._p0 + t_line[:, None] * self._dir
        dist_line = np.hypot(q[0] - foot[:, 0], q[1] - foot[:, 1])
        # Arcs: angle of q about the centre in arc coordinates o = sign·(φ - θ0) mod 2π; inside
        # [0, |sweep|] the closest point is radial, otherwise one of the two end points.
        r, th0, sign, sweep = self._geo.T
        phi = np.arctan2(rel[:, 1], rel[:, 0])
        o = np.mod(sign * (phi - th0), TWO_PI)
        rho = np.hypot(rel[:, 0], rel[:, 1])
        d_radial = np.abs(rho - r)
        th1 = th0 + sign * sweep
        d_start = np.hypot(rel[:, 0] - r * np.cos(th0), rel[:, 1] - r * np.sin(th0))
        d_end = np.hypot(rel[:, 0] - r * np.cos(th1), rel[:, 1] - r * np.sin(th1))
        within = o <= sweep
        arc_dist = np.where(within, d_radial, np.minimum(d_start, d_end))
        arc_local = np.where(within, r * o, np.where(d_start <= d_end, 0.0, self._len))
        dist = np.where(self._is_arc, arc_dist, dist_line)
        local = np.where(self._is_arc, arc_local, t_line)
        k = int(np.argmin(dist))
        return float(min(self._s0[k] + local[k], self.length))

    def points(self, ds: float) -> np.ndarray:
        """Dense samples ``(n, 2)`` [m] along every segment with spacing at most ``ds`` [m].

        Both path ends and every segment joint are included; a path without segments returns
        the start point.
        """
        if not np.isfinite(ds) or ds <= 0.0:
            raise ValueError(f"ds must be a finite number > 0, got {ds!r}")
        chunks = [self.start[None, :2]]
        for k in range(self._s0.shape[0]):
            n = max(1, int(np.ceil(self._len[k] / ds)))
            local = self._len[k] * np.arange(1, n + 1) / n
            if self._is_arc[k]:
                r, th0, sign, _ = self._geo[k]
                theta = th0 + sign * local / r
                chunks.append(self._p0[k] + r * np.stack((np.cos(theta), np.sin(theta)), -1))
            else:
                chunks.append(self._p0[k] + local[:, None] * self._dir[k])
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
        s, g, c, r = _parse_inputs(start, goal, centers, radii)
        used, inside_s, inside_g = self._shrink(s, g, c, r)
        active = used > 0.0
        sol = self._search(s, g, c, used, active)
        if not sol.found:
            status = "no_path"
        elif inside_s and inside_g:
            status = "start_goal_inside"
        elif inside_s:
            status = "start_inside"
        elif inside_g:
            status = "goal_inside"
        else:
            status = "ok"
        return self._make_path(status, s, g, used, sol)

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
        length = 0.0
        pts = [(float(s[0]), float(s[1]))]
        for seg in sol.segments:
            length += seg.length
            if isinstance(seg, ArcSegment):
                pts.append(seg.start)
            pts.append(seg.end)
        if not sol.segments:
            pts.append((float(g[0]), float(g[1])))
        # Drop consecutive duplicates (a line ending where an arc starts).
        kept = [pts[0]]
        for q in pts[1:]:
            if abs(q[0] - kept[-1][0]) + abs(q[1] - kept[-1][1]) > _MIN_SEGMENT:
                kept.append(q)
        if len(kept) == 1:
            kept.append(pts[-1])
        waypoints = np.array(kept, dtype=np.float64)
        return Path(
            status=status,
            length=length,
            cost=length + self.turn_weight * sol.heading_change,
            heading_change=sol.heading_change,
            waypoints=waypoints,
            segments=tuple(sol.segments),
            radii=used.copy(),
            _edges=sol.edges,
            start=s.copy(),
            goal=g.copy(),
        )


def _parse_inputs(
    start: Any, goal: Any, centers: Any, radii: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Boundary validation of ``plan``'s arguments (fresh float64 arrays).

    Fast path for well-formed input; anything unusual goes through the ``_validation``
    helpers, which raise ``ValueError`` naming the argument.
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
            and np.isfinite(s @ s + g @ g + np.sum(c * c) + r @ r)
        )
    except (TypeError, ValueError):
        fast = False
    if not fast:
        s = require_array("start", start, (3,))
        g = require_array("goal", goal, (3,))
        if np.size(centers) == 0:
            centers = np.zeros((0, 2))
        c = require_array("centers", centers, (None, 2))
        r = require_array("radii", radii, (c.shape[0],))
    if (r < 0.0).any():
        raise ValueError(f"radii must be >= 0, got {r.tolist()!r}")
    return s, g, c, r


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Wrap to [-π, π) (inline version of geometry.wrap_angle for arrays already float)."""
    return np.mod(angle + np.pi, TWO_PI) - np.pi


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
