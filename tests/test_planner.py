"""DAVG planner vs independent oracles.

Oracles (none of them uses the planner's code):
* a brute-force vertex visibility graph of convex polygons + Dijkstra written here, used
  (a) to bracket the exact circle answer between inscribed and circumscribed 64-gons and
  (b) as the exact answer of polygon mode (with an edge-state Dijkstra for the turning cost);
* extremitypathfinder (an independent library) on non-overlapping hexagon scenes, which also
  validates the brute-force oracle;
* dense sampling for clearance and heading change;
* ``tests/davg_reference.py``: a second, vectorised implementation of circle mode (exhaustive
  Bellman–Ford over a dense state layout, no A*, no laziness, no duplicate removal), for exact
  route-by-route comparison.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest
from davg_reference import reference_plan
from path_numpy_oracle import project_numpy, sample_numpy

from raven_gym.config import PlannerConfig
from raven_gym.planning.davg import (
    PATH_STATUSES,
    ArcSegment,
    LineSegment,
    Path,
    VisibilityGraphPlanner,
)

# ---------------------------------------------------------------------------------------------
# oracle: brute-force polygon visibility graph
# ---------------------------------------------------------------------------------------------


def _ngon(center: np.ndarray, circumradius: float, n: int, phase: float) -> np.ndarray:
    k = np.arange(n)
    ang = phase + 2 * np.pi * k / n
    return center + circumradius * np.stack((np.cos(ang), np.sin(ang)), 1)


def _blocked(a: np.ndarray, b: np.ndarray, polys: list[np.ndarray], eps: float = 1e-9):
    """(m,) whether segment a_m b_m has a point strictly inside some convex CCW polygon.

    For polygon edge k (v_k -> v_k+1), the signed cross product with x(t) = a + t(b-a) is
    affine in t; strictly inside means all of them > eps, an interval in t.
    """
    out = np.zeros(a.shape[0], dtype=bool)
    d = b - a
    for v in polys:
        e = np.roll(v, -1, axis=0) - v
        e = e / np.hypot(e[:, 0], e[:, 1])[:, None]
        # g_k(t) = cross(e_k, a - v_k) + t cross(e_k, d)
        g0 = e[None, :, 0] * (a[:, None, 1] - v[None, :, 1]) - e[None, :, 1] * (
            a[:, None, 0] - v[None, :, 0]
        ) - eps
        g1 = e[None, :, 0] * d[:, None, 1] - e[None, :, 1] * d[:, None, 0]
        lo = np.zeros(a.shape[0])
        hi = np.ones(a.shape[0])
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -g0 / g1
        lo = np.maximum(lo, np.max(np.where(g1 > 0, t, -np.inf), axis=1))
        hi = np.minimum(hi, np.min(np.where(g1 < 0, t, np.inf), axis=1))
        never = np.any((g1 == 0) & (g0 <= 0), axis=1)
        out |= (lo < hi) & ~never
    return out


def _vg_graph(start, goal, polys):
    nodes = np.concatenate([np.asarray(start)[None], np.asarray(goal)[None], *polys])
    n = nodes.shape[0]
    iu, ju = np.triu_indices(n, 1)
    ok = ~_blocked(nodes[iu], nodes[ju], polys)
    w = np.full((n, n), np.inf)
    d = np.hypot(*(nodes[iu] - nodes[ju]).T)
    w[iu[ok], ju[ok]] = d[ok]
    w[ju[ok], iu[ok]] = d[ok]
    return nodes, w


def _dijkstra_length(start, goal, polys) -> float:
    """Shortest length from node 0 to node 1 (inf if unreachable), dense O(N^2) Dijkstra."""
    nodes, w = _vg_graph(start, goal, polys)
    n = nodes.shape[0]
    dist = np.full(n, np.inf)
    dist[0] = 0.0
    done = np.zeros(n, dtype=bool)
    for _ in range(n):
        u = int(np.argmin(np.where(done, np.inf, dist)))
        if not np.isfinite(dist[u]) or u == 1:
            break
        done[u] = True
        dist = np.minimum(dist, dist[u] + w[u])
    return float(dist[1])


def _dijkstra_turn_cost(start_pose, goal_pose, polys, w_turn: float) -> float:
    """Min of length + w·heading change over (node, incoming node) states, heapq Dijkstra."""
    nodes, w = _vg_graph(start_pose[:2], goal_pose[:2], polys)
    n = nodes.shape[0]
    head = np.arctan2(nodes[None, :, 1] - nodes[:, None, 1], nodes[None, :, 0] - nodes[:, None, 0])

    def turn(a: float, b: float) -> float:
        return abs((b - a + math.pi) % (2 * math.pi) - math.pi)

    best = {}
    heap = []
    for v in range(1, n):
        if np.isfinite(w[0, v]):
            c0 = w[0, v] + w_turn * turn(start_pose[2], head[0, v])
            heapq.heappush(heap, (c0, 0, v))
    result = math.inf
    while heap:
        cost, u, v = heapq.heappop(heap)
        if (u, v) in best:
            continue
        best[(u, v)] = cost
        if v == 1:
            result = min(result, cost + w_turn * turn(head[u, v], goal_pose[2]))
            continue
        if cost >= result:
            break
        for x in range(1, n):
            if x != u and x != v and np.isfinite(w[v, x]) and (v, x) not in best:
                c = cost + w[v, x] + w_turn * turn(head[u, v], head[v, x])
                heapq.heappush(heap, (c, v, x))
    return result


# ---------------------------------------------------------------------------------------------
# scenes
# ---------------------------------------------------------------------------------------------


def _random_scene(
    rng: np.random.Generator, k: int, clearance: float = 1.02, overlap: bool = False
):
    """K random (possibly overlapping) discs; start/goal outside every disc by a margin.

    ``overlap=True`` places every disc after the first so that it overlaps the previous one.
    """
    c = rng.uniform([1.0, -2.0], [6.0, 2.0], (k, 2))
    r = rng.uniform(0.4, 1.1, k)
    if overlap:
        for j in range(1, k):
            ang = rng.uniform(-np.pi, np.pi)
            dist = rng.uniform(0.4, 0.95) * (r[j] + r[j - 1])
            c[j] = c[j - 1] + dist * np.array([np.cos(ang), np.sin(ang)])
    pts = []
    while len(pts) < 2:
        p = rng.uniform([-0.5, -2.5], [7.5, 2.5])
        if k == 0 or np.all(np.hypot(*(p - c).T) > clearance * r / np.cos(np.pi / 64) + 0.02):
            pts.append(p)
    psi = rng.uniform(-np.pi, np.pi, 2)
    return np.r_[pts[0], psi[0]], np.r_[pts[1], psi[1]], c, r


def _assert_clear(path: Path, c: np.ndarray, r: np.ndarray, tol: float = 1e-6) -> None:
    pts = path.points(0.01)
    if c.shape[0]:
        d = np.hypot(pts[:, None, 0] - c[None, :, 0], pts[:, None, 1] - c[None, :, 1])
        assert np.all(d >= r[None, :] - tol), (d - r).min()


def _assert_clear_polygons(path: Path, c: np.ndarray, r: np.ndarray, sides: int) -> None:
    pts = path.points(0.01)
    for k in range(c.shape[0]):
        v = _ngon(c[k], r[k] / np.cos(np.pi / sides), sides, np.pi / sides)
        e = np.roll(v, -1, axis=0) - v
        e = e / np.hypot(*e.T)[:, None]
        cr = e[None, :, 0] * (pts[:, None, 1] - v[None, :, 1]) - e[None, :, 1] * (
            pts[:, None, 0] - v[None, :, 0]
        )
        assert not np.any(np.all(cr > 1e-6, axis=1))


# ---------------------------------------------------------------------------------------------
# optimality
# ---------------------------------------------------------------------------------------------


def test_oracle_matches_extremitypathfinder() -> None:
    """The brute-force oracle itself agrees with an independent library (disjoint hexagons)."""
    epf = pytest.importorskip("extremitypathfinder")
    rng = np.random.default_rng(10)
    checked = 0
    while checked < 4:
        s, g, c, r = _random_scene(rng, 3)
        if np.any(np.hypot(*(c[:, None] - c[None]).transpose(2, 0, 1))[np.triu_indices(3, 1)]
                  < (r[:, None] + r[None])[np.triu_indices(3, 1)] * 1.2):
            continue
        polys = [_ngon(c[k], r[k] / np.cos(np.pi / 6), 6, np.pi / 6) for k in range(3)]
        env = epf.PolygonEnvironment()
        env.store([(-50, -50), (50, -50), (50, 50), (-50, 50)], [p[::-1] for p in polys])
        _, length = env.find_shortest_path(tuple(s[:2]), tuple(g[:2]))
        assert length == pytest.approx(_dijkstra_length(s[:2], g[:2], polys), abs=1e-9)
        planner = VisibilityGraphPlanner("polygon", sides=6, turn_weight=0.0)
        assert planner.plan(s, g, c, r).length == pytest.approx(length, abs=1e-9)
        checked += 1


@pytest.mark.parametrize("seed", range(16))
def test_circle_shortest_path_bracketed_by_64gons(seed: int) -> None:
    rng = np.random.default_rng(seed)
    s, g, c, r = _random_scene(rng, int(rng.integers(1, 5)), overlap=seed % 2 == 1)
    planner = VisibilityGraphPlanner("circle", turn_weight=0.0)
    path = planner.plan(s, g, c, r)
    n = 64
    inner = [_ngon(c[k], r[k], n, 0.0) for k in range(c.shape[0])]
    outer = [_ngon(c[k], r[k] / np.cos(np.pi / n), n, 0.0) for k in range(c.shape[0])]
    lo = _dijkstra_length(s[:2], g[:2], inner)
    hi = _dijkstra_length(s[:2], g[:2], outer)
    if not np.isfinite(lo):
        assert path.status == "no_path"
        return
    assert path.ok
    assert lo - 1e-9 <= path.length <= hi + 1e-9, (lo, path.length, hi)
    _assert_clear(path, c, r)


@pytest.mark.parametrize("seed", range(12))
def test_polygon_mode_matches_brute_force(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    s, g, c, r = _random_scene(rng, int(rng.integers(1, 5)), clearance=1.2, overlap=seed % 2 == 1)
    sides = 6 if seed % 3 else 5
    polys = [_ngon(c[k], r[k] / np.cos(np.pi / sides), sides, np.pi / sides)
             for k in range(c.shape[0])]
    path = VisibilityGraphPlanner("polygon", sides=sides, turn_weight=0.0).plan(s, g, c, r)
    want = _dijkstra_length(s[:2], g[:2], polys)
    if not np.isfinite(want):
        assert path.status == "no_path"
        return
    assert path.ok and path.length == pytest.approx(want, abs=1e-9)
    _assert_clear_polygons(path, c, r, sides)
    # With a turning cost: exact edge-state Dijkstra.
    tw = 0.3
    path_w = VisibilityGraphPlanner("polygon", sides=sides, turn_weight=tw).plan(s, g, c, r)
    assert path_w.cost == pytest.approx(_dijkstra_turn_cost(s, g, polys, tw), abs=1e-9)
    assert path_w.length >= path.length - 1e-9


@pytest.mark.parametrize("shape", ["circle", "polygon"])
def test_turning_cost_is_consistent(shape: str) -> None:
    """cost = length + w·heading_change, heading change matches dense sampling, and the
    optimum with turning is no worse than the shortest path re-costed with turning."""
    rng = np.random.default_rng(7)
    for _ in range(15):
        s, g, c, r = _random_scene(rng, 3)
        p0 = VisibilityGraphPlanner(shape, turn_weight=0.0).plan(s, g, c, r)
        pw = VisibilityGraphPlanner(shape, turn_weight=0.5).plan(s, g, c, r)
        for p, w in ((p0, 0.0), (pw, 0.5)):
            assert p.cost == pytest.approx(p.length + w * p.heading_change, abs=1e-9)
            if p.length > 0:
                q = p.points(0.002)
                step = np.diff(q, axis=0)
                step = step[np.hypot(*step.T) > 1e-9]
                h = np.arctan2(step[:, 1], step[:, 0])
                dh = np.abs((np.diff(h) + np.pi) % (2 * np.pi) - np.pi).sum()
                dh += abs((h[0] - s[2] + np.pi) % (2 * np.pi) - np.pi)
                dh += abs((g[2] - h[-1] + np.pi) % (2 * np.pi) - np.pi)
                assert p.heading_change == pytest.approx(dh, abs=2e-3)
        assert pw.cost <= p0.length + 0.5 * p0.heading_change + 1e-9
        assert pw.length >= p0.length - 1e-9


@pytest.mark.parametrize("shape", ["circle", "polygon"])
def test_turning_cost_changes_the_route(shape: str) -> None:
    """Obstacle slightly above the start-goal line: the route below is shorter, but starting
    with heading +y it needs a much larger initial turn, so w_turn = 0.3 picks the top."""
    start, goal = (0.0, 0.0, np.pi / 2), (6.0, 0.0, 0.0)
    c, r = np.array([[3.0, 0.08]]), np.array([1.0])
    below = VisibilityGraphPlanner(shape, turn_weight=0.0).plan(start, goal, c, r)
    above = VisibilityGraphPlanner(shape, turn_weight=0.3).plan(start, goal, c, r)
    assert below.waypoints[1:-1, 1].max() < 0.0
    assert above.waypoints[1:-1, 1].min() > 0.0
    assert above.length > below.length


# ---------------------------------------------------------------------------------------------
# pruning
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("shape", ["circle", "polygon"])
def test_pruning_never_changes_the_answer(shape: str) -> None:
    rng = np.random.default_rng(42)
    full = VisibilityGraphPlanner(shape, turn_weight=0.3)
    pruned = VisibilityGraphPlanner(shape, turn_weight=0.3, prune=True)
    fewer = 0
    for trial in range(120):
        k = int(rng.integers(0, 9))
        s, g, c, r = _random_scene(rng, k)
        if trial % 4 == 0 and k:
            r = r * 1.6  # more overlap, sometimes the start or goal ends up inside
        a = full.plan(s, g, c, r)
        b = pruned.plan(s, g, c, r)
        assert a.status == b.status
        assert b.cost == pytest.approx(a.cost, abs=1e-9)
        assert b.length == pytest.approx(a.length, abs=1e-6)
        np.testing.assert_array_equal(a.radii, b.radii)
        fewer += len(b.edges) < len(a.edges)
    assert fewer > 30  # pruning actually removed something


# ---------------------------------------------------------------------------------------------
# statuses and robustness
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("shape", ["circle", "polygon"])
def test_no_obstacles(shape: str) -> None:
    p = VisibilityGraphPlanner(shape, turn_weight=0.3).plan(
        (0, 0, 0), (3, 4, 0), np.zeros((0, 2)), np.zeros(0)
    )
    assert p.status == "ok" and p.ok
    assert p.length == pytest.approx(5.0)
    turn = np.arctan2(4, 3)
    assert p.heading_change == pytest.approx(2 * turn)
    assert p.cost == pytest.approx(5.0 + 0.3 * 2 * turn)
    assert p.radii.shape == (0,)
    np.testing.assert_allclose(p.waypoints, [[0, 0], [3, 4]])
    assert VisibilityGraphPlanner(shape).plan((0, 0, 0), (1, 0, 0), [], []).ok


@pytest.mark.parametrize("shape", ["circle", "polygon"])
def test_start_goal_inside_are_shrunk_and_reported(shape: str) -> None:
    c = np.array([[0.0, 0.0], [5.0, 0.0], [2.5, 3.0]])
    r = np.array([1.0, 1.0, 0.5])
    planner = VisibilityGraphPlanner(shape, turn_weight=0.3)
    s_in, g_in = (0.3, 0.1, 0.0), (5.2, -0.4, 0.0)
    s_out, g_out = (-2.0, -2.0, 0.0), (7.0, 2.0, 0.0)
    cases = [
        (s_in, g_out, "start_inside"),
        (s_out, g_in, "goal_inside"),
        (s_in, g_in, "start_goal_inside"),
        (s_out, g_out, "ok"),
    ]
    for s, g, status in cases:
        p = planner.plan(s, g, c, r)
        assert p.status == status
        assert p.status in PATH_STATUSES
        assert np.all(p.radii <= r) and p.radii[2] == r[2]
        if status in ("start_inside", "start_goal_inside"):
            assert 0.0 < r[0] - p.radii[0] and p.radii[0] < np.hypot(0.3, 0.1)
        if status == "ok":
            np.testing.assert_array_equal(p.radii, r)
        if shape == "circle":
            _assert_clear(p, c, p.radii)
        else:
            _assert_clear_polygons(p, c, p.radii, 6)
        assert np.allclose(p.points(0.05)[[0, -1]], [s[:2], g[:2]])


def test_start_and_goal_inside_the_same_disc() -> None:
    c, r = np.array([[0.0, 0.0]]), np.array([2.0])
    p = VisibilityGraphPlanner().plan((0.5, 0.0, 0.0), (1.5, 0.0, 0.0), c, r)
    assert p.status == "start_goal_inside"
    assert p.radii[0] == pytest.approx(0.5 - 1e-6)
    assert p.length == pytest.approx(1.0)
    # Opposite sides: the shrunk disc (radius 0.5) is in the way and the path goes around it.
    q = VisibilityGraphPlanner().plan((0.5, 0.0, 0.0), (-1.0, 0.0, 0.0), c, r)
    assert q.status == "start_goal_inside" and q.length > 1.5
    _assert_clear(q, c, q.radii)


@pytest.mark.parametrize("shape", ["circle", "polygon"])
def test_enclosed_start_gives_straight_line_fallback(shape: str) -> None:
    ang = np.linspace(0, 2 * np.pi, 9)[:-1]
    ring = 2.0 * np.stack((np.cos(ang), np.sin(ang)), 1)
    p = VisibilityGraphPlanner(shape).plan((0, 0, 0), (5, 1, 0), ring, np.full(8, 0.9))
    assert p.status == "no_path" and not p.ok
    assert len(p.segments) == 1 and isinstance(p.segments[0], LineSegment)
    assert p.length == pytest.approx(np.hypot(5, 1))


@pytest.mark.parametrize("shape", ["circle", "polygon"])
def test_start_equals_goal(shape: str) -> None:
    c, r = np.array([[2.0, 0.0]]), np.array([1.0])
    p = VisibilityGraphPlanner(shape, turn_weight=0.3).plan((0, 0, 0), (0, 0, 1.0), c, r)
    assert p.ok and p.length == 0.0 and p.segments == ()
    assert p.heading_change == pytest.approx(1.0) and p.cost == pytest.approx(0.3)
    pts, head = p.sample([0.0, 1.0])
    np.testing.assert_allclose(pts, [[0, 0], [0, 0]])
    assert p.project((3.0, 3.0)) == 0.0
    assert p.points(0.1).shape == (1, 2)


def test_overlapping_discs_path_goes_around_the_union() -> None:
    # Two overlapping discs form a wall; the shortest path must go around both, never
    # through the lens where they overlap.
    c = np.array([[3.0, -0.6], [3.0, 0.6]])
    r = np.array([1.0, 1.0])
    p = VisibilityGraphPlanner(turn_weight=0.0).plan((0, 0, 0), (6, 0, 0), c, r)
    assert p.ok
    _assert_clear(p, c, r)
    inner = [_ngon(c[k], r[k], 128, 0.0) for k in range(2)]
    outer = [_ngon(c[k], r[k] / np.cos(np.pi / 128), 128, 0.0) for k in range(2)]
    lo = _dijkstra_length((0, 0), (6, 0), inner)
    hi = _dijkstra_length((0, 0), (6, 0), outer)
    assert lo - 1e-9 <= p.length <= hi + 1e-9


def test_arc_may_not_cut_through_an_overlapping_disc() -> None:
    # A small disc overlaps the bottom of a big one between the two tangent points of the
    # natural route: following the big circle's bottom arc would cross the small disc, so the
    # path must also bend around the small one.
    c = np.array([[3.0, 0.0], [3.0, -1.0]])
    r = np.array([1.0, 0.12])
    s, g = (0.0, -0.5, 0.0), (6.0, -0.5, 0.0)
    p = VisibilityGraphPlanner(turn_weight=0.0).plan(s, g, c, r)
    assert p.ok
    _assert_clear(p, c, r)
    assert p.points(0.01)[:, 1].min() < -1.1  # under the small disc
    inner = [_ngon(c[k], r[k], 128, 0.0) for k in range(2)]
    outer = [_ngon(c[k], r[k] / np.cos(np.pi / 128), 128, 0.0) for k in range(2)]
    lo = _dijkstra_length(s[:2], g[:2], inner)
    hi = _dijkstra_length(s[:2], g[:2], outer)
    assert lo - 1e-9 <= p.length <= hi + 1e-9


def test_nested_disc_is_harmless() -> None:
    c = np.array([[3.0, 0.0], [3.2, 0.1]])
    r = np.array([1.0, 0.3])
    p = VisibilityGraphPlanner(turn_weight=0.0).plan((0, 0, 0), (6, 0, 0), c, r)
    q = VisibilityGraphPlanner(turn_weight=0.0).plan((0, 0, 0), (6, 0, 0), c[:1], r[:1])
    assert p.ok and p.length == pytest.approx(q.length, abs=1e-12)


# ---------------------------------------------------------------------------------------------
# Path methods
# ---------------------------------------------------------------------------------------------


def _example_path() -> Path:
    c = np.array([(5.4, -1.4), (4.4, 1.0), (3.0, 1.5)])
    return VisibilityGraphPlanner().plan((3.0, -1.0, -1.57), (6.0, 1.8, 0.0), c, np.ones(3))


def test_single_disc_exact_length() -> None:
    p = VisibilityGraphPlanner(turn_weight=0.0).plan((0, 0, 0), (4, 0, 0), [[2.0, 0.0]], [1.0])
    assert p.length == pytest.approx(2 * np.sqrt(3) + np.pi / 3, abs=1e-12)
    kinds = [type(seg) for seg in p.segments]
    assert kinds == [LineSegment, ArcSegment, LineSegment]
    arc = p.segments[1]
    assert arc.radius == 1.0 and abs(arc.sweep) == pytest.approx(np.pi / 3)
    assert p.heading_change == pytest.approx(np.pi / 6 + np.pi / 3 + np.pi / 6)


def test_sample_project_points_are_consistent() -> None:
    p = _example_path()
    assert p.ok and any(isinstance(seg, ArcSegment) for seg in p.segments)
    s = np.linspace(-1.0, p.length + 1.0, 400)
    pts, head = p.sample(s)
    assert pts.shape == (400, 2) and head.shape == (400,)
    np.testing.assert_allclose(pts[0], p.start[:2], atol=1e-12)
    np.testing.assert_allclose(pts[-1], p.goal[:2], atol=1e-12)
    # Arc-length parametrisation: consecutive samples are |Δs| apart (up to chord error).
    inner = (s > 0) & (s < p.length)
    d = np.hypot(*np.diff(pts[inner], axis=0).T)
    assert np.allclose(d, np.diff(s[inner]), rtol=1e-3)
    # Tangent heading = direction of the finite difference.
    ds = 1e-6
    s_mid = np.linspace(0.01, p.length - 0.01, 97)
    a, h = p.sample(s_mid)
    b, _ = p.sample(s_mid + ds)
    fd = np.arctan2(b[:, 1] - a[:, 1], b[:, 0] - a[:, 0])
    assert np.allclose(np.cos(fd - h), 1.0, atol=1e-6)
    # project inverts sample on the path, and moves off-path points to their foot.
    assert all(abs(p.project(x) - si) < 1e-7 for x, si in zip(a, s_mid))
    dense = p.points(0.001)
    rng = np.random.default_rng(3)
    for q in rng.uniform([2, -2], [7, 3], (40, 2)):
        sq = p.project(q)
        foot, _ = p.sample([sq])
        best = np.hypot(*(dense - q).T).min()
        assert np.hypot(*(foot[0] - q)) <= best + 1e-6
    # points(): both ends, spacing bound, on the path.
    pts = p.points(0.05)
    np.testing.assert_allclose(pts[[0, -1]], [p.start[:2], p.goal[:2]], atol=1e-12)
    assert np.hypot(*np.diff(pts, axis=0).T).max() <= 0.05 + 1e-12
    with pytest.raises(ValueError, match="ds"):
        p.points(0.0)


def test_path_is_frozen_and_arrays_read_only() -> None:
    p = _example_path()
    with pytest.raises(AttributeError):
        p.length = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        p.waypoints[0, 0] = 1.0
    assert p.edges.ndim == 3 and p.edges.shape[1:] == (2, 2)
    assert p.waypoints.shape[1] == 2 and p.radii.shape == (3,)


# ---------------------------------------------------------------------------------------------
# construction and validation
# ---------------------------------------------------------------------------------------------


def test_from_config() -> None:
    cfg = PlannerConfig(shape="polygon", sides=8, turn_weight=0.1, prune=True)
    planner = VisibilityGraphPlanner.from_config(cfg)
    assert (planner.shape, planner.sides, planner.turn_weight, planner.prune) == (
        "polygon", 8, 0.1, True
    )


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"shape": "square"}, "shape"),
        ({"sides": 2}, "sides"),
        ({"sides": 6.0}, "sides"),
        ({"turn_weight": -1.0}, "turn_weight"),
        ({"turn_weight": float("nan")}, "turn_weight"),
        ({"prune": "yes"}, "prune"),
    ],
)
def test_bad_planner_arguments(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        VisibilityGraphPlanner(**kwargs)


@pytest.mark.parametrize(
    ("args", "name"),
    [
        (((0, 0), (1, 0, 0), [[2, 0]], [1]), "start"),
        (((0, 0, 0), (1, 0, np.nan), [[2, 0]], [1]), "goal"),
        (((0, 0, 0), (1, 0, 0), [[2, 0, 0]], [1]), "centers"),
        (((0, 0, 0), (1, 0, 0), [[2, np.inf]], [1]), "centers"),
        (((0, 0, 0), (1, 0, 0), [[2, 0]], [1, 2]), "radii"),
        (((0, 0, 0), (1, 0, 0), [[2, 0]], [-1]), "radii"),
        (((0, 0, 0), (1, 0, 0), [[2, 0]], ["a"]), "radii"),
    ],
)
def test_bad_plan_arguments(args: tuple, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        VisibilityGraphPlanner().plan(*args)


# ---------------------------------------------------------------------------------------------
# the circle search vs the reference implementation
# ---------------------------------------------------------------------------------------------


def _equivalence_scene(rng: np.random.Generator, k: int, mode: int):
    """Scenes for the planner-vs-reference comparison. ``mode``: 0 random discs (any overlap),
    1 a chain of overlapping discs, 2 start inside disc 0, 3 goal inside the last disc,
    4 start and goal inside (possibly the same) discs."""
    c = rng.uniform([0.0, -3.0], [7.0, 3.0], (k, 2))
    r = rng.uniform(0.3, 1.6, k)
    if mode == 1:
        for j in range(1, k):
            ang = rng.uniform(-np.pi, np.pi)
            c[j] = c[j - 1] + rng.uniform(0.3, 1.0) * (r[j] + r[j - 1]) * np.array(
                [np.cos(ang), np.sin(ang)])
    s = np.r_[rng.uniform([-1.0, -3.0], [8.0, 3.0]), rng.uniform(-np.pi, np.pi)]
    g = np.r_[rng.uniform([-1.0, -3.0], [8.0, 3.0]), rng.uniform(-np.pi, np.pi)]
    if k and mode in (2, 4):
        s[:2] = c[0] + rng.uniform(-0.6, 0.6, 2) * r[0]
    if k and mode in (3, 4):
        g[:2] = c[-1] + rng.uniform(-0.6, 0.6, 2) * r[-1]
    return s, g, c, r


def _assert_same_path(a: Path, b: Path, tol: float = 1e-9) -> None:
    assert a.status == b.status
    assert a.cost == pytest.approx(b.cost, abs=tol)
    assert a.length == pytest.approx(b.length, abs=tol)
    assert a.heading_change == pytest.approx(b.heading_change, abs=tol)
    np.testing.assert_allclose(a.radii, b.radii, rtol=0.0, atol=1e-12)
    # Same route: same waypoints and the same sequence of lines and arcs.
    assert a.waypoints.shape == b.waypoints.shape
    np.testing.assert_allclose(a.waypoints, b.waypoints, rtol=0.0, atol=tol)
    assert [type(x) for x in a.segments] == [type(x) for x in b.segments]
    for x, y in zip(a.segments, b.segments):
        if isinstance(x, ArcSegment):
            np.testing.assert_allclose((x.radius, x.sweep), (y.radius, y.sweep), atol=tol)
    np.testing.assert_array_equal(a.start, b.start)
    np.testing.assert_array_equal(a.goal, b.goal)


@pytest.mark.parametrize("prune", [False, True])
@pytest.mark.parametrize("turn_weight", [0.0, 0.3])
def test_circle_planner_matches_reference(turn_weight: float, prune: bool) -> None:
    """The A* circle search gives the reference Bellman–Ford's answer, route by route:
    100 scenes per setting, K in {0, 1, 2, 3, 5, 8}, overlapping discs, start/goal inside,
    start == goal (the reference never prunes: pruning must not change the route)."""
    rng = np.random.default_rng(int(1000 * turn_weight) + prune)
    planner = VisibilityGraphPlanner(turn_weight=turn_weight, prune=prune)
    statuses = set()
    for trial in range(100):
        k = (0, 1, 2, 3, 3, 5, 8)[trial % 7]
        s, g, c, r = _equivalence_scene(rng, k, trial % 5)
        if trial == 50:
            g = s + np.array([0.0, 0.0, 1.0])  # start == goal
        a = planner.plan(s, g, c, r)
        b = reference_plan(s, g, c, r, turn_weight)
        _assert_same_path(a, b)
        statuses.add(a.status)
        if trial % 10 == 0 and not prune:  # the lazily built graph edges too
            np.testing.assert_allclose(a.edges, b.edges, rtol=0.0, atol=1e-12)
    assert {"ok", "start_inside", "goal_inside", "start_goal_inside"} <= statuses


def test_circle_planner_matches_reference_on_benchmark_like_scenes() -> None:
    """Disjoint unit discs far apart and the enclosed-start case (no_path)."""
    rng = np.random.default_rng(5)
    planner = VisibilityGraphPlanner()
    for _ in range(40):
        k = int(rng.integers(1, 7))
        c = rng.uniform(0.0, 8.0, (k, 2))
        s = np.r_[rng.uniform(-1.0, 9.0, 2), rng.uniform(-np.pi, np.pi)]
        g = np.r_[rng.uniform(-1.0, 9.0, 2), rng.uniform(-np.pi, np.pi)]
        _assert_same_path(planner.plan(s, g, c, np.ones(k)), reference_plan(s, g, c, np.ones(k)))
    ang = np.linspace(0, 2 * np.pi, 9)[:-1]
    ring = 2.0 * np.stack((np.cos(ang), np.sin(ang)), 1)
    args = ((0, 0, 0), (5, 1, 0), ring, np.full(8, 0.9))
    a, b = planner.plan(*args), reference_plan(*args)
    assert a.status == "no_path"
    _assert_same_path(a, b)


def test_path_sample_and_project_match_the_numpy_oracle() -> None:
    """The compiled sample/project give the vectorised numpy results (the oracle), for single
    samples, many samples and split batches."""
    rng = np.random.default_rng(11)
    planner = VisibilityGraphPlanner()
    checked = 0
    while checked < 25:
        s, g, c, r = _random_scene(rng, int(rng.integers(1, 6)), overlap=checked % 2 == 1)
        p = planner.plan(s, g, c, r)
        if not p.segments:
            continue
        checked += 1
        ss = np.concatenate(([-1.0, 0.0, p.length, p.length + 1.0],
                             rng.uniform(0.0, p.length, 30), np.linspace(0, p.length, 14)))
        pts, head = p.sample(ss)
        pts_np, head_np = sample_numpy(p, np.clip(ss, 0.0, p.length))
        np.testing.assert_allclose(pts, pts_np, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(np.cos(head - head_np), 1.0, rtol=0.0, atol=1e-12)
        big, big_h = p.sample(np.linspace(0.0, p.length, 200))
        small = np.concatenate([p.sample(part)[0] for part in
                                np.split(np.linspace(0.0, p.length, 200), 8)])
        np.testing.assert_allclose(big, small, rtol=0.0, atol=1e-12)
        for q in rng.uniform([-1.0, -3.0], [8.0, 3.0], (20, 2)):
            assert p.project(q) == pytest.approx(project_numpy(p, q), abs=1e-12)
        pt, _ = p.sample([p.length / 3])
        assert p.project(pt[0]) == pytest.approx(p.length / 3, abs=1e-9)


# ---------------------------------------------------------------------------------------------
# duplicate, near-duplicate, nested and tangent obstacles
# ---------------------------------------------------------------------------------------------


def test_duplicate_disc_reproduction() -> None:
    """Two detections of one disc plan like one disc (exact length), also with a third disc."""
    one = VisibilityGraphPlanner(turn_weight=0.0).plan((0, 0, 0), (4, 0, 0), [[2, 0]], [1])
    two = VisibilityGraphPlanner(turn_weight=0.0).plan((0, 0, 0), (4, 0, 0),
                                                       [[2, 0], [2, 0]], [1, 1])
    assert two.ok and two.length == pytest.approx(2 * np.sqrt(3) + np.pi / 3, abs=1e-12)
    assert two.length == one.length
    np.testing.assert_array_equal(two.radii, [1.0, 1.0])
    c3, r3 = [[2, 0], [2, 0], [2, 2.5]], [1, 1, 1]
    three = VisibilityGraphPlanner(turn_weight=0.0).plan((0, 0, 0), (4, 0, 0), c3, r3)
    assert three.ok and three.length == pytest.approx(one.length, abs=1e-12)  # goes below
    _assert_clear(three, np.array(c3, float), np.array(r3, float))
    for shape in ("circle", "polygon"):
        p = VisibilityGraphPlanner(shape).plan((0, 0, 0), (4, 0, 0), [[2, 0], [2, 0]], [1, 1])
        q = VisibilityGraphPlanner(shape).plan((0, 0, 0), (4, 0, 0), [[2, 0]], [1])
        assert p.ok and p.cost == q.cost


def _closest_on_segment(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``(K, 2)`` the points of segment ``[a, b]`` closest to the points ``p`` ``(K, 2)``."""
    t = np.clip((p - a) @ (b - a) / max(float((b - a) @ (b - a)), 1e-300), 0.0, 1.0)
    return a + t[:, None] * (b - a)


def _duplicated_scene(rng: np.random.Generator):
    """A random scene plus copies of some of its discs: exact duplicates, near-duplicates
    (centre offset and radius change from 1e-14 m to 1e-2 m), a disc nested inside another,
    an internally tangent disc and an externally tangent one. Returns the base scene's discs
    too (what the exact duplicates collapse to)."""
    s, g, c, r = _random_scene(rng, int(rng.integers(1, 4)), clearance=1.25)
    base_c, base_r = c.copy(), r.copy()
    extra_c, extra_r = [], []
    # Mostly copies of a disc in the way (the straight start-goal line enters it).
    in_way = np.flatnonzero(np.hypot(*(c - _closest_on_segment(s[:2], g[:2], c)).T) < r)
    for _ in range(int(rng.integers(1, 4))):
        pool = in_way if in_way.size and rng.random() < 0.8 else np.arange(c.shape[0])
        j = int(rng.choice(pool))
        kind = rng.integers(5)
        ang = rng.uniform(-np.pi, np.pi)
        u = np.array([np.cos(ang), np.sin(ang)])
        if kind == 0:  # exact duplicate
            extra_c.append(c[j]), extra_r.append(r[j])
        elif kind == 1:  # near-duplicate
            delta, dr = 10.0 ** rng.uniform(-14, -2, 2)
            extra_c.append(c[j] + delta * u), extra_r.append(r[j] + rng.choice([-1, 1]) * dr)
        elif kind == 2:  # nested strictly inside
            rr = rng.uniform(0.1, 0.9) * r[j]
            extra_c.append(c[j] + rng.uniform(0, 0.9) * (r[j] - rr) * u), extra_r.append(rr)
        elif kind == 3:  # internally tangent
            rr = rng.uniform(0.1, 0.9) * r[j]
            extra_c.append(c[j] + (r[j] - rr) * u), extra_r.append(rr)
        else:  # externally tangent, small (stays clear of start and goal by the margin)
            rr = 0.2
            extra_c.append(c[j] + (r[j] + rr) * u), extra_r.append(rr)
    c = np.concatenate((c, extra_c))
    r = np.concatenate((r, extra_r))
    order = rng.permutation(c.shape[0])  # duplicates before and after their original
    return s, g, c[order], r[order], base_c, base_r


@pytest.mark.parametrize("seed", range(30))
def test_duplicate_and_nested_discs_circle(seed: int) -> None:
    """Against the 32-gon bracketing (brute force on the full, duplicated set) and dense
    clearance sampling; scenes whose extras are exact duplicates or nested discs must give
    exactly the reference solver's answer on the base set."""
    rng = np.random.default_rng(5000 + seed)
    s, g, c, r, base_c, base_r = _duplicated_scene(rng)
    # An externally tangent extra disc may have swallowed the start or the goal.
    if not all(np.all(np.hypot(*(p[None, :2] - c).T) > r) for p in (s, g)):
        return
    p = VisibilityGraphPlanner(turn_weight=0.0).plan(s, g, c, r)
    n = 32
    lo = _dijkstra_length(s[:2], g[:2], [_ngon(c[k], r[k], n, 0.0) for k in range(len(r))])
    hi = _dijkstra_length(s[:2], g[:2], [_ngon(c[k], r[k] / np.cos(np.pi / n), n, 0.0)
                                         for k in range(len(r))])
    if not np.isfinite(lo):
        assert p.status == "no_path"
        return
    assert p.ok, p.status
    assert lo - 1e-9 <= p.length <= hi + 1e-9, (lo, p.length, hi)
    _assert_clear(p, c, r)
    np.testing.assert_array_equal(p.radii, r)
    # Every extra disc inside a base disc: the free space is the base scene's.
    d = np.hypot(c[:, None, 0] - base_c[None, :, 0], c[:, None, 1] - base_c[None, :, 1])
    if np.all(np.any(d + r[:, None] <= base_r[None, :] + 1e-12, axis=1)):
        want = reference_plan(s, g, base_c, base_r, 0.0)
        assert p.length == pytest.approx(want.length, abs=1e-9)
        for w in (0.3,):
            assert VisibilityGraphPlanner(turn_weight=w).plan(s, g, c, r).cost == pytest.approx(
                reference_plan(s, g, base_c, base_r, w).cost, abs=1e-9)


@pytest.mark.parametrize("seed", range(12))
def test_duplicate_and_nested_polygons(seed: int) -> None:
    """Polygon mode on the same scenes: exact brute-force vertex graph on the full set."""
    rng = np.random.default_rng(7000 + seed)
    s, g, c, r, _, _ = _duplicated_scene(rng)
    sides = 6
    gauge = lambda p: np.max((p - c) @ regular_normals(sides).T, axis=1)  # noqa: E731
    if not (np.all(gauge(s[:2]) > r) and np.all(gauge(g[:2]) > r)):
        return
    polys = [_ngon(c[k], r[k] / np.cos(np.pi / sides), sides, np.pi / sides)
             for k in range(c.shape[0])]
    want = _dijkstra_length(s[:2], g[:2], polys)
    p = VisibilityGraphPlanner("polygon", sides=sides, turn_weight=0.0).plan(s, g, c, r)
    if not np.isfinite(want):
        assert p.status == "no_path"
        return
    assert p.ok and p.length == pytest.approx(want, abs=1e-7)
    _assert_clear_polygons(p, c, r, sides)


def regular_normals(sides: int) -> np.ndarray:
    """Unit outward normals of the planner's regular polygons (edge midpoints at angles
    2πk/n, as the vertices of ``_ngon(.., phase=π/n)`` imply)."""
    ang = 2 * np.pi * np.arange(sides) / sides
    return np.stack((np.cos(ang), np.sin(ang)), 1)


@pytest.mark.parametrize("shape", ["circle", "polygon"])
def test_sides_is_bounded(shape: str) -> None:
    from raven_gym.planning.davg import MAX_POLYGON_SIDES

    assert VisibilityGraphPlanner(shape, sides=MAX_POLYGON_SIDES).sides == MAX_POLYGON_SIDES
    with pytest.raises(ValueError, match=r"sides .*\[3, "):
        VisibilityGraphPlanner(shape, sides=MAX_POLYGON_SIDES + 1)
    with pytest.raises(ValueError, match="sides"):
        VisibilityGraphPlanner(shape, sides=10**12)


@pytest.mark.parametrize("shape", ["circle", "polygon"])
def test_plan_checked_matches_plan_and_leaves_inputs_alone(shape: str) -> None:
    rng = np.random.default_rng(21)
    planner = VisibilityGraphPlanner(shape)
    for _ in range(20):
        s, g, c, r = _random_scene(rng, int(rng.integers(0, 5)), overlap=True)
        copies = [x.copy() for x in (s, g, c, r)]
        a = planner.plan_checked(s, g, c, r)
        for x, y in zip((s, g, c, r), copies):
            np.testing.assert_array_equal(x, y)
            assert x.flags.writeable
        _assert_same_path(a, planner.plan(s, g, c, r), tol=0.0)
