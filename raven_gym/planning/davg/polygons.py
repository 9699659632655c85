"""Polygon mode of the DAVG planner: vertex visibility graph of circumscribed polygons (numpy).

Each disc is replaced by its circumscribed regular ``sides``-gon (apothem ``r_j``, see
:func:`~raven_gym.planning.geometry.regular_polygon` for the orientation). Nodes are the start,
the goal and all vertices; an edge joins two nodes wherever the segment does not pass through
the interior of any polygon (edges along polygon sides are allowed). The search runs over edge
states ``(u -> v)`` so that the turn at a vertex, the angle between the incoming and the
outgoing edge, can be charged: a Bellman–Ford iteration to its fixed point (exact, like
Dijkstra, because all costs are non-negative), vectorised over the transitions.

All polygons share the same unit outward normals ``n_k`` (regular, same orientation), so the
polygon of centre ``c`` and apothem ``r`` is ``{x : n_k·(x - c) <= r for all k}`` and its
*gauge* ``max_k n_k·(x - c)`` is the apothem of the similar polygon through ``x``.

Memory and time grow as ``(K·sides)³`` (every pair of nodes is tested against every side, and
the transitions of the edge states are enumerated), which is why the planner bounds ``sides``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from raven_gym.config import MAX_POLYGON_SIDES
from raven_gym.planning.davg.path import MIN_SEGMENT, LineSegment, Segment
from raven_gym.planning.geometry import (
    GEOM_TOL,
    polygon_halfplanes,
    regular_polygon,
    segment_enters_polygon,
    segments_enter_polygons_shared_normals,
    wrap_angle,
)

__all__ = ["MAX_POLYGON_SIDES", "PolygonSolver"]


@dataclass
class _Solution:
    found: bool
    segments: list[Segment]
    heading_change: float
    edges: np.ndarray  # (E, 2, 2) the graph's straight edges [m]


def _end_turns(start: np.ndarray, goal: np.ndarray) -> tuple[float, float]:
    """Absolute turns [rad] at the start and the goal for the straight start-goal line."""
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    if np.hypot(dx, dy) < GEOM_TOL:
        # No line to follow: the robot only turns in place to the goal heading.
        return abs(float(wrap_angle(goal[2] - start[2]))), 0.0
    h = float(np.arctan2(dy, dx))
    return abs(float(wrap_angle(h - start[2]))), abs(float(wrap_angle(goal[2] - h)))


def _line(a: np.ndarray, b: np.ndarray) -> LineSegment:
    return LineSegment((float(a[0]), float(a[1])), (float(b[0]), float(b[1])))


def _direct_solution(s: np.ndarray, g: np.ndarray, found: bool, edges: np.ndarray) -> _Solution:
    """The straight start-goal line (the path without obstacles, or the fallback)."""
    t0, t1 = _end_turns(s, g)
    segs: list[Segment] = []
    if np.hypot(g[0] - s[0], g[1] - s[1]) > MIN_SEGMENT:
        segs.append(_line(s, g))
    return _Solution(found, segs, t0 + t1, edges)


class PolygonSolver:
    """Shortest path (length + turning cost) among circumscribed regular polygons.

    Args:
        sides: number of sides of every polygon (>= 3; the planner checks the bounds).
    """

    def __init__(self, sides: int) -> None:
        self.sides = sides
        unit_poly = regular_polygon(np.zeros(2), 1.0, sides)
        #: ``(sides, 2)`` unit outward normals shared by every polygon.
        self.normals, _ = polygon_halfplanes(unit_poly)

    def gauge(self, p: np.ndarray, c: np.ndarray) -> np.ndarray:
        """``(K,)`` per polygon centre ``c`` ``(K, 2)``, the apothem [m] of the similar
        polygon through ``p`` ``(2,)``: ``max_k n_k·(p - c)``."""
        return np.max((p - c) @ self.normals.T, axis=1)

    def drop_contained(self, c: np.ndarray, r: np.ndarray, active: np.ndarray) -> np.ndarray:
        """``active`` ``(K,)`` bool without the polygons that lie inside another active one.

        Polygon i lies inside polygon k iff ``max_m n_m·(c_i - c_k) <= r_k - r_i`` (same
        normals); with ``+ GEOM_TOL`` as in every collision test. Greedy, largest apothem
        first (ties by index), so of duplicates the first is kept.
        """
        idx = np.flatnonzero(active)
        if idx.size < 2:
            return active
        rel = c[idx][:, None, :] - c[idx][None, :, :]  # (n, n, 2): c_i - c_k
        ri = r[idx]
        inside = np.max(rel @ self.normals.T, axis=2) <= ri[None, :] - ri[:, None] + GEOM_TOL
        np.fill_diagonal(inside, False)
        if not inside.any():
            return active
        out = active.copy()
        kept: list[int] = []
        for a in sorted(range(idx.size), key=lambda m: (-r[idx[m]], idx[m])):
            if any(inside[a, b] for b in kept):
                out[idx[a]] = False
            else:
                kept.append(a)
        return out

    def solve(
        self, s: np.ndarray, g: np.ndarray, c: np.ndarray, r: np.ndarray, active: np.ndarray,
        w: float, prune: bool,
    ) -> _Solution:
        """Cheapest path around the polygons ``active`` ``(K,)`` of centres ``c`` ``(K, 2)``
        and apothems ``r`` ``(K,)`` from ``s`` to ``g`` ``(3,)``, turning weight ``w``
        [m/rad]. ``prune``: DAVG's active-obstacle set (polygons that the straight start-goal
        segment enters, grown until the path clears every polygon left out; the answer is
        that of the full set). No path: the straight line with ``found = False``."""
        if not prune:
            if active.all():
                return self._search(s, g, c, r, w)
            return self._search(s, g, c[active], r[active], w)
        selected = active & self._segments_hit(s[None, :2], g[None, :2], c, r)
        while True:
            sol = self._search(s, g, c[selected], r[selected], w)
            if not sol.found:
                return sol  # no path among a subset => none among all obstacles
            hit = active & ~selected & self._path_hits(sol.segments, c, r)
            if not np.any(hit):
                return sol
            selected |= hit

    def _segments_hit(
        self, a: np.ndarray, b: np.ndarray, c: np.ndarray, r: np.ndarray
    ) -> np.ndarray:
        """``(K,)`` whether any segment ``[a_m, b_m]`` (``(m, 2)``) enters polygon k."""
        offsets = c @ self.normals.T + r[:, None]
        hit = segment_enters_polygon(a[:, None], b[:, None], self.normals, offsets)
        return np.any(hit, axis=0) & (r > 0.0)

    def _path_hits(self, segments: list[Segment], c: np.ndarray, r: np.ndarray) -> np.ndarray:
        lines = [seg for seg in segments if isinstance(seg, LineSegment)]
        hit = np.zeros(c.shape[0], dtype=bool)
        if lines:
            a = np.array([seg.start for seg in lines])
            b = np.array([seg.end for seg in lines])
            hit |= self._segments_hit(a, b, c, r)
        return hit

    def _search(
        self, s: np.ndarray, g: np.ndarray, c: np.ndarray, r: np.ndarray, w: float
    ) -> _Solution:
        """Vertex visibility graph of the circumscribed polygons; search over edge states.

        Nodes: 0 = start, 1 = goal, then the ``K·n`` vertices. State = directed edge
        ``(u -> v)``; the transition ``(u -> v) -> (v -> x)`` costs
        ``|e_vx| + w · |wrap(h_vx - h_uv)|``.
        """
        K = c.shape[0]
        S, G = s[:2], g[:2]
        if K == 0:
            return _direct_solution(s, g, True, np.array([[S, G]]))
        nodes, edges, src, dst, length, head, is_direct = self._edges(s, g, c, r)
        tr = _transitions(src, dst, length, head, nodes.shape[0], w)
        d0 = np.where(src == 0, length + w * np.abs(wrap_angle(head - s[2])), np.inf)
        dist = _relax(d0, tr, src.shape[0] + 1)
        final = np.where(dst == 1, dist + w * np.abs(wrap_angle(g[2] - head)), np.inf)
        if np.any(is_direct & (length < GEOM_TOL)):
            final = np.where(is_direct & (length < GEOM_TOL), dist, final)
        e = int(np.argmin(final))
        if not np.isfinite(final[e]):
            return _direct_solution(s, g, False, edges)
        chain = _backtrack(e, src, dist, tr)
        segments: list[Segment] = []
        heading = float(np.abs(wrap_angle(head[chain[0]] - s[2])))
        for k, e in enumerate(chain):
            if length[e] > MIN_SEGMENT:
                segments.append(_line(nodes[src[e]], nodes[dst[e]]))
            if k > 0:
                heading += float(np.abs(wrap_angle(head[e] - head[chain[k - 1]])))
        if not (is_direct[chain[-1]] and length[chain[-1]] < GEOM_TOL):
            heading += float(np.abs(wrap_angle(g[2] - head[chain[-1]])))
        else:
            heading = float(np.abs(wrap_angle(g[2] - s[2])))
        return _Solution(True, segments, heading, edges)

    def _edges(self, s: np.ndarray, g: np.ndarray, c: np.ndarray, r: np.ndarray
               ) -> tuple[np.ndarray, ...]:
        """Nodes (0 = start, 1 = goal, then the ``K·n`` vertices), the visible undirected
        edges, and the directed ones (none into the start nor out of the goal): source,
        destination, length, heading and whether it is the direct start-goal edge."""
        S, G = s[:2], g[:2]
        verts = regular_polygon(c, r, self.sides).reshape(-1, 2)
        nodes = np.concatenate((S[None], G[None], verts))
        N = nodes.shape[0]
        offsets = c @ self.normals.T + r[:, None]  # (K, n)
        iu, ju = np.triu_indices(N, k=1)
        blocked = segments_enter_polygons_shared_normals(
            nodes[iu], nodes[ju], self.normals, offsets
        ).any(axis=1)
        iu, ju = iu[~blocked], ju[~blocked]
        edges = np.stack((nodes[iu], nodes[ju]), axis=1)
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
        return nodes, edges, src, dst, length, head, is_direct


class _Transitions(NamedTuple):
    """Transitions e1 -> e2 between directed edges (head(e1) = tail(e2), no immediate U-turn),
    sorted and grouped by target for a segmented min (``np.minimum.reduceat``)."""

    t_from: np.ndarray
    t_to: np.ndarray
    t_cost: np.ndarray
    group_start: np.ndarray
    group_target: np.ndarray


def _transitions(src: np.ndarray, dst: np.ndarray, length: np.ndarray, head: np.ndarray,
                 n_nodes: int, w: float) -> _Transitions:
    """Every transition and its cost ``|e2| + w · |wrap(h2 - h1)|``."""
    order = np.argsort(src, kind="stable")
    src_sorted = src[order]
    ptr = np.searchsorted(src_sorted, np.arange(n_nodes + 1))
    out_count = ptr[dst + 1] - ptr[dst]  # (E,) out-degree of each edge's head
    t_from = np.repeat(np.arange(src.shape[0]), out_count)
    starts = np.repeat(ptr[dst], out_count)
    offs = np.arange(t_from.shape[0]) - np.repeat(np.cumsum(out_count) - out_count, out_count)
    t_to = order[starts + offs]
    keep = dst[t_to] != src[t_from]
    t_from, t_to = t_from[keep], t_to[keep]
    t_cost = length[t_to] + w * np.abs(wrap_angle(head[t_to] - head[t_from]))
    order_t = np.argsort(t_to, kind="stable")
    t_from, t_to, t_cost = t_from[order_t], t_to[order_t], t_cost[order_t]
    group_start = np.flatnonzero(np.r_[True, t_to[1:] != t_to[:-1]]) if t_to.size else t_to
    return _Transitions(t_from, t_to, t_cost, group_start, t_to[group_start])


def _relax(d0: np.ndarray, tr: _Transitions, max_sweeps: int) -> np.ndarray:
    """Bellman-Ford over the edge states from the start costs ``d0`` until nothing changes."""
    dist = d0
    for _ in range(max_sweeps):
        if tr.t_to.size == 0:
            break
        cand = dist[tr.t_from] + tr.t_cost
        new = d0.copy()
        new[tr.group_target] = np.minimum(new[tr.group_target],
                                          np.minimum.reduceat(cand, tr.group_start))
        if np.array_equal(new, dist):
            break
        dist = new
    return dist


def _backtrack(e: int, src: np.ndarray, dist: np.ndarray, tr: _Transitions) -> list[int]:
    """The edge chain from the start to edge ``e`` along the transitions that realise
    ``dist[e]``."""
    chain = [e]
    for _ in range(src.shape[0] + 1):
        if src[e] == 0:
            break
        lo = np.searchsorted(tr.t_to, e, side="left")
        hi = np.searchsorted(tr.t_to, e, side="right")
        k = lo + int(np.argmin(dist[tr.t_from[lo:hi]] + tr.t_cost[lo:hi]))
        e = int(tr.t_from[k])
        chain.append(e)
    chain.reverse()
    return chain
