"""Reference oracle for the circle planner: a vectorised Bellman–Ford on the tangent graph.

A second, independent implementation of ``shape="circle"`` used only by the tests: the same
graph as :mod:`raven_gym.planning.davg.circles`, built with numpy's vectorised geometry
(``bitangents``, ``circle_blocked_intervals``, ``segments_enter_any_disc`` of
``geometry_reference.py``) and searched exhaustively (no A*, no laziness) over a dense state
layout. Production code never imports this module.

It does no pruning and no removal of duplicate discs: a disc inside another simply has no
usable arc (``circle_blocked_intervals`` reports it inside), so on scenes without exact
duplicates it is an oracle for the planner as a whole; tests give it the de-duplicated set
where the planner's own removal is under test.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from geometry_reference import bitangents, circle_blocked_intervals, segments_enter_any_disc

from raven_gym.planning.davg.path import (
    MIN_SEGMENT,
    ArcSegment,
    LineSegment,
    Path,
    Segment,
    build_path,
    path_status,
)
from raven_gym.planning.geometry import ANGLE_TOL, GEOM_TOL, TWO_PI, wrap_angle

_SIGNS = np.array([1.0, -1.0])  # direction index 0 = CCW (+1), 1 = CW (-1)
_HALF_PI = 0.5 * np.pi


@dataclass
class _Solution:
    found: bool
    segments: list[Segment]
    heading_change: float
    edges: Any  # a _LazyEdges


def _direct_solution(s: np.ndarray, g: np.ndarray, found: bool, edges: Any) -> _Solution:
    dx, dy = g[0] - s[0], g[1] - s[1]
    if np.hypot(dx, dy) < GEOM_TOL:
        turn = abs(float(wrap_angle(g[2] - s[2])))
    else:
        h = float(np.arctan2(dy, dx))
        turn = abs(float(wrap_angle(h - s[2]))) + abs(float(wrap_angle(g[2] - h)))
    segs: list[Segment] = []
    if np.hypot(dx, dy) > MIN_SEGMENT:
        segs.append(LineSegment((float(s[0]), float(s[1])), (float(g[0]), float(g[1]))))
    return _Solution(found, segs, turn, edges)


def reference_plan(
    start: Any, goal: Any, centers: Any, radii: Any, turn_weight: float = 0.3,
    margin: float = 1e-6,
) -> Path:
    """The circle planner's answer computed by the reference: shrink (start/goal inside a
    disc -> radius ``distance - margin``, below ``margin`` -> dropped), then Bellman–Ford."""
    s = np.array(start, dtype=np.float64)
    g = np.array(goal, dtype=np.float64)
    c = np.array(centers, dtype=np.float64).reshape(-1, 2)
    r = np.array(radii, dtype=np.float64).reshape(-1)
    if c.shape[0]:
        ds = np.hypot(*(s[:2] - c).T)
        dg = np.hypot(*(g[:2] - c).T)
        inside_s, inside_g = bool(np.any(ds < r)), bool(np.any(dg < r))
        used = np.minimum(r, np.minimum(ds, dg) - margin)
        used = np.where(used < margin, 0.0, used)
    else:
        used, inside_s, inside_g = r.copy(), False, False
    active = used > 0.0
    sol = solve_circles_bellman_ford(s, g, c[active], used[active], turn_weight)
    return build_path(path_status(sol.found, inside_s, inside_g), s, g, used, sol.segments,
                      sol.heading_change, turn_weight, sol.edges)


def solve_circles_bellman_ford(
    s: np.ndarray, g: np.ndarray, c: np.ndarray, r: np.ndarray, w: float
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
    lay = _CircleLayout(K)
    A = lay.A
    inf = np.inf
    if float(np.hypot(g[0] - s[0], g[1] - s[1])) < GEOM_TOL:
        # start == goal: only the turn in place (a path of length zero).
        return _direct_solution(s, g, True, _LazyEdges(None))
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
        return _direct_solution(s, g, False, edges)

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
            if gap > MIN_SEGMENT:
                segments.append(LineSegment(prev_pt, q))
        if ri > 0.0 and ri * sw > MIN_SEGMENT:
            segments.append(
                ArcSegment((float(C[i, 0]), float(C[i, 1])), ri,
                           float(arr_th[i, si, a_slot]), sw if si == 0 else -sw)
            )
        if d_slot:
            j, sj = divmod(d_slot - 1, 2)
            prev_pt = (float(p1x[i, j, si, sj]), float(p1y[i, j, si, sj]))
    return _Solution(True, segments, heading, edges)


class _CircleLayout:
    """Buffers and index tables of the circle-mode state layout for one K (M = K + 2 circles,
    the last two being the zero-radius start and goal)."""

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

