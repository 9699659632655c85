"""Circle mode of the DAVG planner: exact shortest paths among discs (Python floats).

The *tangent visibility graph* of the discs: tangent segments from the start to every disc and
from every disc to the goal, the (up to four) bitangents between every pair of discs, and arcs
along each disc boundary between tangent points. Overlapping discs are handled by discarding
every segment and arc that enters another open disc. With ``turn_weight = 0`` the path found
is the true shortest path in the free space. :class:`CircleSearch` searches it with A* over
states augmented with the direction of travel around each disc.

Everything here runs on Python floats: at the planner's sizes (a handful of discs) numpy's
per-call overhead (about 1 µs per operation) would dominate, and the lazy search touches
only the part of the graph it needs.

A disc that lies inside another one (the two detections of one object, a small disc inside a
large one, a disc internally tangent to another) has no free boundary and does not change the
free space; :func:`drop_contained` removes such discs before the search, which needs every
disc to have a free boundary.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from raven_gym._angles import wrap_scalar
from raven_gym.planning.davg.path import MIN_SEGMENT, ArcSegment, LineSegment, Segment
from raven_gym.planning.geometry import ANGLE_TOL, GEOM_TOL, TWO_PI

__all__ = ["CircleSearch", "direct_line", "drop_contained", "graph_edges", "min_turn",
           "solve_circles"]

_HALF_PI = 0.5 * np.pi

_Edge = tuple[float, float, float, float, float, float, float, int, int]


def min_turn(delta: float) -> float:
    """``|wrap(delta)|`` [rad]: the smaller of the two in-place turns
    ``(±delta) mod 2π``, with values within :data:`ANGLE_TOL` of 2π counting as 0."""
    t = delta % TWO_PI
    if t > TWO_PI - ANGLE_TOL or TWO_PI - t > TWO_PI - ANGLE_TOL:
        return 0.0
    return t if t <= TWO_PI - t else TWO_PI - t


class CircleSearch:
    """Exact search on the tangent visibility graph of discs, on Python floats.

    The start and the goal are points with an in-place turn ``w·|wrap(Δψ)|``; paths never pass
    through the start or the goal again (by the triangle inequality on angles such a loop
    never costs less). A tangent point is reached with a fixed direction of travel around
    its disc, CCW or CW, and lines join arcs tangentially, so the only turns are the arcs
    (``|sweep|``) and the two end turns; an arc costs ``(r + w)·|sweep|``.

    States are *arrivals*: disc group ``q = 2i + σ`` (disc i, σ = 0 CCW / 1 CW) entered by the
    one line from group ``src`` (``-1`` = the start), id ``q·(Q + 1) + src + 1`` with
    ``Q = 2K``; goal arrivals come after them, id ``Q·(Q + 1) + src + 1``. A popped arrival
    expands along its disc (sweep in its direction, valid up to the first interval blocked by
    another disc) to every departure line of its group. A* with the heuristic ``|p - goal|``
    (admissible and consistent: every edge costs at least its chord) and lazy work:

    * a line is tested against the discs only when its arrival state is popped (each arrival
      state has exactly one incoming line, so a blocked line kills the state);
    * the bitangents of a disc pair, the goal tangents and the blocked intervals of a disc are
      computed the first time a state of that disc is expanded;
    * the search stops when the goal is popped; when the straight start-goal line is free
      most states are never expanded.

    Args:
        sx, sy, spsi, gx, gy, gpsi: start and goal poses [m, m, rad].
        cx, cy, cr: disc centres and radii [m]. Every radius must exceed ``GEOM_TOL`` and no
            disc may lie inside another (``|c_i - c_j| <= r_j - r_i + GEOM_TOL``): such a disc
            has no free boundary; :func:`drop_contained` removes them.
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
        # Squared blocking radii max(r - tol, 0)², as in _segment_enters.
        self.rr = [(ri - GEOM_TOL) ** 2 if ri > GEOM_TOL else 0.0 for ri in cr]
        self._pairs: dict[int, tuple[float, float]] = {}  # (d, φ) of c_j - c_i, i < j
        self._lines: dict[int, _Edge | None] = {}
        self._deps: dict[int, list[tuple[float, float, float, int, _Edge]]] = {}
        self._blocks: dict[int, list[tuple[float, float]]] = {}

    # -- geometry (all cached) ------------------------------------------------------------

    def blocked(self, e: _Edge) -> bool:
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

    def bitangent(self, i: int, ki: int, j: int, kj: int) -> _Edge | None:
        """The directed bitangent from group ``(i, ki)`` to ``(j, kj)``, ``i < j``, leaving
        disc ``i`` in direction σi and arriving on disc ``j`` in direction σj (``d, φ`` the
        length and angle of ``cj - ci``): ``θ1 = φ - σi γ``,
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
        # To the goal: leave at θ = β - σα (β the angle of goal - centre, α = acos(r / d)),
        # then turn in place at the goal.
        dxg, dyg = gx - cxi, gy - cyi
        dg = math.hypot(dxg, dyg)
        beta = math.atan2(dyg, dxg)
        alpha = math.acos(min(ri / dg, 1.0))
        th = beta - sig * alpha
        e: _Edge = (th, 0.0, math.sqrt(max(dg * dg - ri * ri, 0.0)),
                    cxi + ri * math.cos(th), cyi + ri * math.sin(th), gx, gy, i, -1)
        end_turn = self.w * min_turn(self.gpsi - (th + sig * _HALF_PI))
        out.append((th, e[2] + end_turn, 0.0, self.Q * Q1 + q + 1, e))
        # To every other disc, both directions (the reverse of j -> i with flipped senses).
        bitangent, hypot, q1 = self.bitangent, math.hypot, q + 1
        for j in range(self.K):
            if j == i:
                continue
            for kj in (0, 1):
                if i < j:
                    e = bitangent(i, k, j, kj)
                else:
                    f = bitangent(j, 1 - kj, i, 1 - k)
                    e = None if f is None else (f[1], f[0], f[2], f[5], f[6], f[3], f[4], i, j)
                if e is None:
                    continue
                out.append((e[0], e[2], hypot(gx - e[5], gy - e[6]), (2 * j + kj) * Q1 + q1, e))
        self._deps[q] = out
        return out

    def _intervals(self, i: int) -> list[tuple[float, float]]:
        """``(φ_ij, α_ij)`` of the arcs of circle i inside other discs: the arc of angles
        ``φ_ij ± α_ij`` with ``φ_ij`` the angle of ``c_j - c_i`` and
        ``cos α_ij = (r_i² + d² - r_j²) / (2 r_i d)`` (law of cosines)."""
        if i in self._blocks:
            return self._blocks[i]
        cxi, cyi, ri = self.cx[i], self.cy[i], self.cr[i]
        out: list[tuple[float, float]] = []
        for j in range(self.K):
            if j == i:
                continue
            rj = self.cr[j]
            dx, dy = self.cx[j] - cxi, self.cy[j] - cyi
            d = math.hypot(dx, dy)
            if abs(ri - rj) + GEOM_TOL < d < ri + rj - GEOM_TOL:
                ca = (ri * ri + d * d - rj * rj) / (2.0 * ri * d)
                alpha = math.acos(-1.0 if ca < -1.0 else (1.0 if ca > 1.0 else ca))
                if alpha > 0.0:
                    out.append((math.atan2(dy, dx), alpha))
        self._blocks[i] = out
        return out

    # -- search ---------------------------------------------------------------------------

    def solve(self) -> tuple[bool, list[Segment], float]:
        """Run the search: ``(found, segments, heading change [rad])`` of the cheapest path
        (no segments when none is found)."""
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
        blocked, intervals, departures = self.blocked, self._intervals, self._departures

        # From the start: the direct line ...
        dx, dy = gx - sx, gy - sy
        phi = math.atan2(dy, dx)
        e: _Edge = (0.0, 0.0, hypot(dx, dy), sx, sy, gx, gy, -1, -1)
        g0 = w * min_turn(phi - self.spsi) + e[2] + w * min_turn(self.gpsi - phi)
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
            if blocked(edge[sid]):
                continue
            if sid >= goal0:
                return True, *self._backtrack(sid, pred, edge, goal0)
            q = sid // Q1
            i, k = divmod(q, 2)
            blocks = intervals(i)
            sig = 1.0 - 2.0 * k
            th_a = edge[sid][1]
            # First angle (travelled from θ_a in direction σ) that enters another disc.
            limit = inf
            for phi_j, alpha_j in blocks:
                entry = (sig * (phi_j - th_a) - alpha_j) % TWO_PI
                if entry < limit:
                    limit = entry
            limit += ANGLE_TOL
            rate = cr[i] + w  # arc cost per radian: length r + turning w
            for th_d, add, h, tid, e in departures(q):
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
        angle ``θ = β + σα`` for direction σ (``β`` the angle of start - centre,
        ``α = acos(r / d)``), cost = initial turn + tangent length ``sqrt(d² - r²)``."""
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
            g1 = w * min_turn(th + sig * _HALF_PI - self.spsi) + length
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
            heading = min_turn(math.atan2(first[6] - first[4], first[5] - first[3]) - self.spsi)
        else:
            sig0 = 1.0 - 2.0 * ((chain[0] // Q1) % 2)
            heading = min_turn(first[1] + sig0 * _HALF_PI - self.spsi)
        segments: list[Segment] = []
        prev = (self.sx, self.sy)
        for n, sid in enumerate(chain):
            e = edge[sid]
            pt = (e[5], e[6])
            if abs(pt[0] - prev[0]) + abs(pt[1] - prev[1]) > MIN_SEGMENT:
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
            if ri * sw > MIN_SEGMENT:
                segments.append(ArcSegment((self.cx[i], self.cy[i]), ri, e[1], sig * sw))
            prev = (nxt[3], nxt[4])
        last = edge[chain[-1]]
        if chain[-1] == goal0:
            h_end = math.atan2(last[6] - last[4], last[5] - last[3])
        else:
            sig_l = 1.0 - 2.0 * ((chain[-1] - goal0 - 1) % 2)
            h_end = last[0] + sig_l * _HALF_PI
        heading += min_turn(self.gpsi - h_end)
        return segments, heading


def direct_line(
    sx: float, sy: float, spsi: float, gx: float, gy: float, gpsi: float
) -> tuple[list[Segment], float]:
    """Segments and heading change of the straight start-goal line (the fallback)."""
    dx, dy = gx - sx, gy - sy
    d = math.hypot(dx, dy)
    if d < GEOM_TOL:
        turn = abs(wrap_scalar(gpsi - spsi))
    else:
        h = math.atan2(dy, dx)
        turn = abs(wrap_scalar(h - spsi)) + abs(wrap_scalar(gpsi - h))
    segs: list[Segment] = [LineSegment((sx, sy), (gx, gy))] if d > MIN_SEGMENT else []
    return segs, turn


def _segment_enters(
    ax: float, ay: float, bx: float, by: float, cx: float, cy: float, r: float
) -> bool:
    """Whether the segment ``[a, b]`` enters the open disc ``(c, r)``:
    ``dist(c, [a, b]) < r - GEOM_TOL`` (tangent segments do not count)."""
    abx, aby = bx - ax, by - ay
    px, py = cx - ax, cy - ay
    den = abx * abx + aby * aby
    t = (px * abx + py * aby) / (den if den > 0.0 else 1.0)
    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
    px -= t * abx
    py -= t * aby
    rr = r - GEOM_TOL if r > GEOM_TOL else 0.0
    return px * px + py * py < rr * rr


def _arc_enters(arc: ArcSegment, cx: float, cy: float, rj: float) -> bool:
    """Whether the arc enters the open disc ``(c, rj)`` (touching does not count).

    With ``d, φ`` the distance and angle of ``c`` from the arc's centre, the arc's circle is
    inside the disc on ``(φ - α, φ + α)``, ``cos α = (r² + d² - rj²) / (2 r d)`` (law of
    cosines), shrunk by ``GEOM_TOL / r``; the arc covers ``[0, |sweep|]`` of travelled angle
    from ``θ0`` and meets the interval centred at ``o = (s (φ - θ0)) mod 2π`` iff
    ``o - α < |sweep|`` or ``o + α > 2π``. A circle wholly inside the disc always enters.
    """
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


def _segment_hits(
    sx: float, sy: float, gx: float, gy: float, cl: list[list[float]], r: list[float],
    candidates: list[int],
) -> list[int]:
    """The candidate obstacles (all with ``r > 0``) that the segment start-goal enters."""
    return [k for k in candidates
            if _segment_enters(sx, sy, gx, gy, cl[k][0], cl[k][1], r[k])]


def _path_hits(
    segments: list[Segment], cl: list[list[float]], r: list[float], candidates: list[int]
) -> list[int]:
    """The candidate obstacles (all with ``r > 0``) that some segment enters."""
    out = []
    for k in candidates:
        x, y, rk = cl[k][0], cl[k][1], r[k]
        for seg in segments:
            if isinstance(seg, ArcSegment):
                hit = _arc_enters(seg, x, y, rk)
            else:
                hit = _segment_enters(*seg.start, *seg.end, x, y, rk)
            if hit:
                out.append(k)
                break
    return out



def drop_contained(cl: list[list[float]], r: list[float], active: list[int]) -> list[int]:
    """The obstacles of ``active`` (indices into ``cl`` (K ``[x, y]``) and ``r`` (K,), all
    with ``r > GEOM_TOL``) that are not inside another one, in their original order.

    Disc i is inside disc k when ``|c_i - c_k| <= r_k - r_i + GEOM_TOL`` (it pokes out by
    at most ``GEOM_TOL``, the tolerance of every collision test). Greedy, largest radius
    first (ties by index): a disc is kept unless it is inside a disc already kept, so of two
    equal discs the first is kept, and a chain of near-duplicates keeps one disc.
    """
    n = len(active)
    if n < 2:
        return active
    hypot = math.hypot
    for a in range(n):  # fast exit: nothing contained (the usual case)
        i = active[a]
        xi, yi, ri = cl[i][0], cl[i][1], r[i]
        for b in range(a + 1, n):
            k = active[b]
            d = hypot(cl[k][0] - xi, cl[k][1] - yi)
            rk = r[k]
            if d <= rk - ri + GEOM_TOL or d <= ri - rk + GEOM_TOL:
                break
        else:
            continue
        break
    else:
        return active
    kept: list[int] = []
    for i in sorted(active, key=lambda j: (-r[j], j)):
        xi, yi, ri = cl[i][0], cl[i][1], r[i]
        if not any(hypot(cl[k][0] - xi, cl[k][1] - yi) <= r[k] - ri + GEOM_TOL for k in kept):
            kept.append(i)
    keep = set(kept)
    return [i for i in active if i in keep]


def solve_circles(
    start: list[float], goal: list[float], cl: list[list[float]], r: list[float],
    active: list[int], w: float, prune: bool,
) -> tuple[bool, list[Segment], float, list[int]]:
    """Cheapest path among the discs ``active`` (indices into ``cl``, ``r``; radii >
    ``GEOM_TOL``, none inside another).

    Args:
        start, goal: ``[x, y, ψ]`` poses [m, m, rad].
        cl: K ``[x, y]`` centres [m]; r: (K,) radii [m].
        active: the obstacles to plan around.
        w: turning weight [m/rad].
        prune: DAVG's active-obstacle set: search only among the discs that the straight
            start-goal segment enters; while the path found enters a disc left out, add those
            and search again. The final path is collision-free for all discs and optimal for
            a relaxed problem, hence optimal for the full one.

    Returns:
        ``(found, segments, heading change [rad], discs searched last)``; when nothing is
        found the straight start-goal line (the fallback).
    """
    (sx, sy, spsi), (gx, gy, gpsi) = start, goal
    selected = active
    if math.hypot(gx - sx, gy - sy) < GEOM_TOL:
        # start == goal: only the turn in place (a path of length zero).
        return True, [], min_turn(gpsi - spsi), selected

    def search(sel: list[int]) -> tuple[bool, list[Segment], float]:
        return CircleSearch(sx, sy, spsi, gx, gy, gpsi, [cl[k][0] for k in sel],
                            [cl[k][1] for k in sel], [r[k] for k in sel], w).solve()

    if not prune:
        found, segments, heading = search(selected)
    else:
        chosen = set(_segment_hits(sx, sy, gx, gy, cl, r, active))
        while True:
            selected = [k for k in active if k in chosen]
            found, segments, heading = search(selected)
            if not found:
                break  # no path among a subset => none among all discs
            rest = [k for k in active if k not in chosen]
            hit = _path_hits(segments, cl, r, rest) if rest else []
            if not hit:
                break
            chosen.update(hit)
    if not found:
        segments, heading = direct_line(sx, sy, spsi, gx, gy, gpsi)
    return found, segments, heading, selected


def graph_edges(
    start: list[float], goal: list[float], cl: list[list[float]], r: list[float],
    selected: list[int],
) -> np.ndarray:
    """``(E, 2, 2)`` the usable straight edges [m] of the tangent graph of the discs
    ``selected``, for visualisation: per pair of circles ``i < j`` (the discs in order, then
    the start and the goal as circles of radius 0) the bitangents in direction order
    (CCW/CW on i, CCW/CW on j; one per zero-radius end) that exist and enter no open disc,
    each from its point on circle i to its point on circle j."""
    (sx, sy, _), (gx, gy, _) = start, goal
    if math.hypot(gx - sx, gy - sy) < GEOM_TOL:
        return np.zeros((0, 2, 2))
    K = len(selected)
    cx = [cl[k][0] for k in selected]
    cy = [cl[k][1] for k in selected]
    cr = [r[k] for k in selected]
    search = CircleSearch(sx, sy, 0.0, gx, gy, 0.0, cx, cy, cr, 0.0)
    out: list[tuple[float, float, float, float]] = []

    def add(e: _Edge | None) -> None:
        if e is not None and not search.blocked(e):
            out.append((e[3], e[4], e[5], e[6]))

    for i in range(K):
        for j in range(i + 1, K):
            for ki in (0, 1):
                for kj in (0, 1):
                    add(search.bitangent(i, ki, j, kj))
        for px, py, skip in ((sx, sy, -1), (gx, gy, -2)):
            # Disc i to a point: θ = φ - σα, cos α = r / d (tangent from an outside point).
            dx, dy = px - cx[i], py - cy[i]
            d = math.hypot(dx, dy)
            if not cr[i] < d:
                continue
            phi = math.atan2(dy, dx)
            gamma = math.acos(min(cr[i] / d, 1.0))
            for sig in (1.0, -1.0):
                th = phi - sig * gamma
                add((th, 0.0, d * math.sin(gamma), cx[i] + cr[i] * math.cos(th),
                     cy[i] + cr[i] * math.sin(th), px, py, i, skip))
    add((0.0, 0.0, 0.0, sx, sy, gx, gy, -1, -1))
    return np.array(out, dtype=np.float64).reshape(-1, 2, 2)
