"""Geometry primitives vs brute-force sampling (independent oracles, fixed seeds).

Covers the production polygon primitives of :mod:`raven_gym.planning.geometry` and the
vectorised disc primitives of ``geometry_reference.py`` (the circle-mode oracle's geometry).
"""

from __future__ import annotations

import geometry_reference as gref
import numpy as np
import pytest

from raven_gym.planning import geometry as gm


def _rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


# ---------------------------------------------------------------------------------------------
# angles
# ---------------------------------------------------------------------------------------------


def test_wrap_angle_range_and_equivalence() -> None:
    a = _rng().uniform(-50.0, 50.0, 1000)
    w = gm.wrap_angle(a)
    assert np.all(w >= -np.pi) and np.all(w < np.pi)
    k = (a - w) / (2 * np.pi)
    assert np.allclose(k, np.round(k), atol=1e-9)
    assert gm.wrap_angle(np.pi) == pytest.approx(-np.pi)
    w2 = gref.wrap_to_2pi(a)
    assert np.all(w2 >= 0.0) and np.all(w2 < 2 * np.pi)
    assert np.allclose(np.cos(w2), np.cos(a)) and np.allclose(np.sin(w2), np.sin(a))


# ---------------------------------------------------------------------------------------------
# tangents
# ---------------------------------------------------------------------------------------------


def test_tangent_points_touch_the_circle_and_label_directions() -> None:
    rng = _rng(1)
    c = rng.uniform(-3, 3, (200, 2))
    r = rng.uniform(0.1, 2.0, 200)
    ang = rng.uniform(-np.pi, np.pi, 200)
    p = c + (r * rng.uniform(1.05, 5.0, 200))[:, None] * np.stack((np.cos(ang), np.sin(ang)), 1)
    theta, pts, valid = gref.tangent_points(p, c, r)
    assert valid.all()
    for k in range(2):
        t = pts[:, k]
        # On the circle.
        assert np.allclose(np.hypot(*(t - c).T), r, atol=1e-12)
        # The line p -> t is at distance r from the centre (brute force: densely sampled line).
        s = np.linspace(-3.0, 3.0, 20001)
        line = p[:, None, :] + s[None, :, None] * (t - p)[:, None, :]
        dmin = np.min(np.hypot(*(line - c[:, None, :]).transpose(2, 0, 1)), axis=1)
        assert np.allclose(dmin, r, atol=1e-4)
        # Direction label: arriving from p, index 0 continues CCW (centre on the left).
        side = _cross(t - c, t - p)
        assert np.all(side > 0) if k == 0 else np.all(side < 0)
    ang_pts = np.arctan2(pts[..., 1] - c[:, None, 1], pts[..., 0] - c[:, None, 0])
    assert np.allclose(gm.wrap_angle(theta - ang_pts), 0.0, atol=1e-9)
    _, _, valid_in = gref.tangent_points(c + 0.5 * r[:, None] * np.array([1.0, 0.0]), c, r)
    assert not valid_in.any()


def _count_tangent_lines(c1, r1, c2, r2, inner: bool) -> int:
    """Brute force: lines tangent to circle 1 at θ are at signed distance f(θ) from c2."""
    th = np.linspace(0.0, 2 * np.pi, 200001)
    u = np.stack((np.cos(th), np.sin(th)), 1)
    f = (c2 - c1) @ u.T - (r1 + r2 if inner else r1 - r2)
    return int(np.sum(np.sign(f[1:]) != np.sign(f[:-1])))


def test_bitangents_vs_brute_force() -> None:
    rng = _rng(2)
    for _ in range(60):
        c1, c2 = rng.uniform(-2, 2, (2, 2))
        r1, r2 = rng.uniform(0.1, 1.5, 2)
        th1, th2, length, valid = gref.bitangents(c1, r1, c2, r2)
        d = np.hypot(*(c2 - c1))
        if abs(d - abs(r1 - r2)) < 1e-3 or abs(d - (r1 + r2)) < 1e-3:
            continue
        assert valid[0, 0] == valid[1, 1] == (_count_tangent_lines(c1, r1, c2, r2, False) == 2)
        assert valid[0, 1] == valid[1, 0] == (_count_tangent_lines(c1, r1, c2, r2, True) == 2)
        sig = np.array([1.0, -1.0])
        for a in range(2):
            for b in range(2):
                if not valid[a, b]:
                    continue
                p1 = c1 + r1 * np.array([np.cos(th1[a, b]), np.sin(th1[a, b])])
                p2 = c2 + r2 * np.array([np.cos(th2[a, b]), np.sin(th2[a, b])])
                t = p2 - p1
                assert np.hypot(*t) == pytest.approx(length[a, b], abs=1e-9)
                # Tangent to both circles: perpendicular to both radii.
                assert abs(np.dot(t, p1 - c1)) < 1e-9 * max(1.0, np.hypot(*t))
                assert abs(np.dot(t, p2 - c2)) < 1e-9 * max(1.0, np.hypot(*t))
                # Direction of travel around each circle matches its label.
                assert sig[a] * _cross(p1 - c1, t) > 0
                assert sig[b] * _cross(p2 - c2, t) > 0


# ---------------------------------------------------------------------------------------------
# segment tests
# ---------------------------------------------------------------------------------------------


def test_point_segment_distance_vs_sampling() -> None:
    rng = _rng(3)
    a, b, p = rng.uniform(-2, 2, (3, 300, 2))
    t = np.linspace(0.0, 1.0, 20001)
    seg = a[:, None] + t[None, :, None] * (b - a)[:, None]
    brute = np.min(np.hypot(*(seg - p[:, None]).transpose(2, 0, 1)), axis=1)
    assert np.allclose(gref.point_segment_distance(a, b, p), brute, atol=1e-3)
    assert np.all(gref.point_segment_distance(a, b, p) <= brute + 1e-12)
    assert gref.point_segment_distance([1.0, 1.0], [1.0, 1.0], [4.0, 5.0]) == pytest.approx(5.0)


def test_segment_enters_disc_vs_sampling() -> None:
    rng = _rng(4)
    a, b, c = rng.uniform(-2, 2, (3, 2000, 2))
    r = rng.uniform(0.1, 1.5, 2000)
    t = np.linspace(0.0, 1.0, 4001)
    seg = a[:, None] + t[None, :, None] * (b - a)[:, None]
    dmin = np.min(np.hypot(*(seg - c[:, None]).transpose(2, 0, 1)), axis=1)
    clear_cut = np.abs(dmin - r) > 1e-3
    got = gref.segment_enters_disc(a, b, c, r)
    assert np.array_equal(got[clear_cut], (dmin < r)[clear_cut])
    assert clear_cut.sum() > 1900 and 0.1 < got.mean() < 0.9
    # Exactly tangent segments do not enter.
    th, pts, _ = gref.tangent_points(np.array([3.0, 0.5]), np.zeros(2), 1.0)
    assert not gref.segment_enters_disc(np.array([3.0, 0.5]), pts[0], np.zeros(2), 1.0)


def _inside_convex(x: np.ndarray, verts: np.ndarray, eps: float) -> np.ndarray:
    """Point strictly inside a CCW convex polygon by more than eps (brute force)."""
    e = np.roll(verts, -1, axis=0) - verts
    rel = x[..., None, :] - verts
    cr = _cross(e / np.hypot(*e.T)[:, None], rel)
    return np.all(cr > eps, axis=-1)


def test_segment_enters_polygon_vs_sampling() -> None:
    rng = _rng(5)
    verts = gm.regular_polygon(np.array([0.3, -0.2]), 1.0, 6)
    n, h = gm.polygon_halfplanes(verts)
    a, b = rng.uniform(-2.5, 2.5, (2, 1000, 2))
    t = np.linspace(0.0, 1.0, 2001)
    seg = a[:, None] + t[None, :, None] * (b - a)[:, None]
    inside_deep = _inside_convex(seg, verts, 1e-3).any(axis=1)
    inside_any = _inside_convex(seg, verts, -1e-3).any(axis=1)
    sure = inside_deep == inside_any
    got = gm.segment_enters_polygon(a, b, n, h)
    assert np.array_equal(got[sure], inside_deep[sure])
    assert sure.sum() > 900 and 0.1 < got.mean() < 0.9
    # Along an edge, through a vertex only, and diagonals.
    v = verts
    assert not gm.segment_enters_polygon(v[0], v[1], n, h)
    assert not gm.segment_enters_polygon(v[0] * 2 - v[1], v[0], n, h)
    assert gm.segment_enters_polygon(v[0], v[2], n, h)
    assert gm.segment_enters_polygon(v[0], v[3], n, h)
    outside_dir = v[0] + 2.0 * (v[0] - np.array([0.3, -0.2]))
    tangent_dir = v[0] + (v[1] - v[5])  # parallel to the v5-v1 diagonal: touches v0 only
    assert not gm.segment_enters_polygon(v[0] - (v[1] - v[5]), tangent_dir, n, h)
    assert not gm.segment_enters_polygon(v[0], outside_dir, n, h)


# ---------------------------------------------------------------------------------------------
# arcs
# ---------------------------------------------------------------------------------------------


def test_arc_sweep_length_points() -> None:
    assert gref.arc_sweep(0.1, 0.4, 1.0) == pytest.approx(0.3)
    assert gref.arc_sweep(0.1, 0.4, -1.0) == pytest.approx(2 * np.pi - 0.3)
    assert gref.arc_sweep(1.0, 1.0 + 2 * np.pi, 1.0) == 0.0
    assert gref.arc_length(2.0, -0.5) == pytest.approx(1.0)
    pts = gref.arc_points(np.array([1.0, 2.0]), 2.0, 0.5, -1.2, 0.05)
    assert np.allclose(pts[0], [1 + 2 * np.cos(0.5), 2 + 2 * np.sin(0.5)])
    assert np.allclose(pts[-1], [1 + 2 * np.cos(-0.7), 2 + 2 * np.sin(-0.7)])
    steps = np.hypot(*np.diff(pts, axis=0).T)
    assert steps.max() <= 0.05 + 1e-12
    assert np.allclose(np.hypot(*(pts - [1.0, 2.0]).T), 2.0)
    # Clockwise: the cross product of consecutive radius vectors is negative.
    rel = pts - [1.0, 2.0]
    assert np.all(_cross(rel[:-1], rel[1:]) < 0)
    with pytest.raises(ValueError, match="ds"):
        gref.arc_points(np.zeros(2), 1.0, 0.0, 1.0, 0.0)


def test_arc_enters_disc_vs_sampling() -> None:
    rng = _rng(6)
    m = 3000
    c = rng.uniform(-1, 1, (m, 2))
    r = rng.uniform(0.3, 1.5, m)
    th0 = rng.uniform(-np.pi, np.pi, m)
    sw = rng.uniform(-2 * np.pi + 0.01, 2 * np.pi - 0.01, m)
    cj = rng.uniform(-2, 2, (m, 2))
    rj = rng.uniform(0.1, 1.5, m)
    t = np.linspace(0.0, 1.0, 4001)
    ang = th0[:, None] + sw[:, None] * t
    pts = c[:, None] + r[:, None, None] * np.stack((np.cos(ang), np.sin(ang)), -1)
    dmin = np.min(np.hypot(*(pts - cj[:, None]).transpose(2, 0, 1)), axis=1)
    sure = np.abs(dmin - rj) > 2e-3
    got = gref.arc_enters_disc(c, r, th0, sw, cj, rj)
    assert np.array_equal(got[sure], (dmin < rj)[sure])
    assert sure.sum() > 2800 and 0.1 < got.mean() < 0.9


def test_circle_blocked_intervals_vs_sampling() -> None:
    rng = _rng(7)
    for _ in range(30):
        k = 4
        c = rng.uniform(-1.5, 1.5, (k, 2))
        r = rng.uniform(0.2, 1.2, k)
        phi, alpha, inside = gref.circle_blocked_intervals(c, r)
        th = np.linspace(-np.pi, np.pi, 20001)
        for i in range(k):
            p = c[i] + r[i] * np.stack((np.cos(th), np.sin(th)), 1)
            for j in range(k):
                if i == j:
                    assert alpha[i, j] == 0.0 and not inside[i, j]
                    continue
                in_j = np.hypot(*(p - c[j]).T) < r[j] - 1e-9
                predicted = np.abs(gm.wrap_angle(th - phi[i, j])) < alpha[i, j]
                near_edge = np.abs(np.abs(gm.wrap_angle(th - phi[i, j])) - alpha[i, j]) < 1e-3
                assert np.array_equal(in_j[~near_edge], predicted[~near_edge])
                assert inside[i, j] == bool(in_j.all())


# ---------------------------------------------------------------------------------------------
# polygons
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("sides", [3, 4, 6, 11])
def test_regular_polygon_circumscribes_the_disc(sides: int) -> None:
    c = np.array([[1.0, -2.0], [0.0, 0.5]])
    r = np.array([0.7, 1.3])
    v = gm.regular_polygon(c, r, sides)
    assert v.shape == (2, sides, 2)
    for k in range(2):
        # Vertices at the circumradius r / cos(π/n), edges tangent to the circle (edge
        # midpoints at distance r and no point of an edge closer than r).
        assert np.allclose(np.hypot(*(v[k] - c[k]).T), r[k] / np.cos(np.pi / sides))
        mid = 0.5 * (v[k] + np.roll(v[k], -1, axis=0))
        assert np.allclose(np.hypot(*(mid - c[k]).T), r[k])
        t = np.linspace(0, 1, 501)[:, None, None]
        edge_pts = v[k] + t * (np.roll(v[k], -1, axis=0) - v[k])
        assert np.hypot(*(edge_pts - c[k]).transpose(2, 0, 1)).min() >= r[k] - 1e-12
        # CCW (positive area) and the documented orientation: last edge midpoint on +x.
        area = 0.5 * np.sum(_cross(v[k], np.roll(v[k], -1, axis=0)))
        assert area > 0
        assert np.allclose(mid[-1], c[k] + [r[k], 0.0])
    n, h = gm.polygon_halfplanes(v)
    assert np.allclose(np.hypot(*n.transpose(2, 0, 1)), 1.0)
    assert np.allclose(h - np.einsum("kns,ks->kn", n, c), r[:, None])
    with pytest.raises(ValueError, match="sides"):
        gm.regular_polygon(c, r, 2)


def test_fast_variants_match_the_general_tests() -> None:
    rng = _rng(8)
    a, b = rng.uniform(-3, 3, (2, 500, 2))
    c = rng.uniform(-2, 2, (4, 2))
    r = rng.uniform(0.3, 1.2, 4)
    want = gref.segment_enters_disc(a[:, None], b[:, None], c, r).any(axis=1)
    got = gref.segments_enter_any_disc(a[:, 0], a[:, 1], b[:, 0], b[:, 1], c, r)
    np.testing.assert_array_equal(got, want)
    verts = gm.regular_polygon(c, r, 6)
    n, h = gm.polygon_halfplanes(verts)
    want = gm.segment_enters_polygon(a[:, None], b[:, None], n, h)
    # Include exact polygon edges and vertex-to-vertex diagonals.
    v = verts.reshape(-1, 2)
    a2 = np.concatenate((a, v, v))
    b2 = np.concatenate((b, np.roll(verts, -1, axis=1).reshape(-1, 2), np.roll(v, 7, axis=0)))
    want = gm.segment_enters_polygon(a2[:, None], b2[:, None], n, h)
    got = gm.segments_enter_polygons_shared_normals(a2, b2, n[0], h)
    np.testing.assert_array_equal(got, want)
    assert 0.1 < want.mean() < 0.9
