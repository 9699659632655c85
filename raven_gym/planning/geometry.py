"""Vectorised plane geometry for the DAVG planner (numpy only).

Conventions used throughout:

* Points are ``(..., 2)`` float arrays in metres; angles are radians, measured
  counter-clockwise (CCW) from the +x axis.
* ``u(θ) = (cos θ, sin θ)`` is the unit vector at angle θ; a point on the circle of centre
  ``c`` and radius ``r`` is ``c + r u(θ)``.
* Direction of travel along a circle: ``s = +1`` is CCW (centre on the left of the direction
  of travel), ``s = -1`` is CW. Moving along the circle at angle θ in direction ``s`` the
  heading is ``θ + s π/2``.
* An arc is ``(centre, radius, θ0, sweep)`` with a *signed* sweep: it runs from angle θ0 to
  ``θ0 + sweep`` (CCW when ``sweep > 0``). Its length is ``r |sweep|`` and the heading of a
  point moving along it turns by exactly ``|sweep|``.
* "Enters the disc" always means enters the *open* disc ``|x - c| < r``: touching the boundary
  (tangent lines, arcs on the boundary) is allowed. Every test takes a tolerance ``tol`` [m]
  (or [rad] for angular tests) so that tangency computed in floating point counts as touching.

All functions broadcast over leading dimensions as documented in each docstring.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from raven_gym._angles import wrap_angle

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

TWO_PI = 2.0 * np.pi

# Direction-pair tables for bitangents, axes (s1, s2), index 0 = CCW (+1), 1 = CW (-1).
_S1 = np.array([[1.0, 1.0], [-1.0, -1.0]])
_S1S2 = np.array([[1.0, -1.0], [-1.0, 1.0]])
_INNER_PI = np.array([[0.0, np.pi], [np.pi, 0.0]])

#: Default geometric tolerance [m]: anything closer than this to a boundary counts as on it.
GEOM_TOL = 1e-9
#: Default angular tolerance [rad].
ANGLE_TOL = 1e-9

__all__ = [
    "ANGLE_TOL",
    "GEOM_TOL",
    "TWO_PI",
    "arc_enters_disc",
    "arc_length",
    "arc_points",
    "arc_sweep",
    "bitangents",
    "circle_blocked_intervals",
    "circle_point",
    "point_segment_distance",
    "polygon_halfplanes",
    "regular_polygon",
    "segment_enters_disc",
    "segment_enters_polygon",
    "segments_enter_any_disc",
    "segments_enter_polygons_shared_normals",
    "tangent_angles",
    "tangent_points",
    "unit",
    "wrap_angle",
    "wrap_to_2pi",
]


def wrap_to_2pi(angle: ArrayLike) -> FloatArray:
    """Wrap angles to ``[0, 2π)``; shape is preserved."""
    return np.mod(np.asarray(angle, dtype=np.float64), TWO_PI)


def unit(angle: ArrayLike) -> FloatArray:
    """Unit vectors ``u(θ) = (cos θ, sin θ)``: shape ``(...,)`` -> ``(..., 2)``."""
    a = np.asarray(angle, dtype=np.float64)
    out = np.empty((*a.shape, 2))
    np.cos(a, out=out[..., 0])
    np.sin(a, out=out[..., 1])
    return out


def circle_point(centers: ArrayLike, radii: ArrayLike, theta: ArrayLike) -> FloatArray:
    """Points ``c + r u(θ)``: centers ``(..., 2)``, radii and theta ``(...)`` -> ``(..., 2)``."""
    r = np.asarray(radii, dtype=np.float64)
    return np.asarray(centers, dtype=np.float64) + r[..., None] * unit(theta)


# ---------------------------------------------------------------------------------------------
# tangents
# ---------------------------------------------------------------------------------------------


def tangent_angles(
    point: ArrayLike, centers: ArrayLike, radii: ArrayLike
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Angles of the tangent points from an external point to circles (see
    :func:`tangent_points` for the math).

    Returns:
        ``theta`` ``(..., 2)`` = (``β + α``, ``β - α``) [rad], ``length`` ``(...)`` the tangent
        length ``sqrt(d² - r²)`` [m] (0 where invalid), ``valid`` ``(...)`` (``d > r``).
    """
    p = np.asarray(point, dtype=np.float64)
    c = np.asarray(centers, dtype=np.float64)
    r = np.asarray(radii, dtype=np.float64)
    dx = p[..., 0] - c[..., 0]
    dy = p[..., 1] - c[..., 1]
    d = np.hypot(dx, dy)
    valid = d > r
    beta = np.arctan2(dy, dx)
    ratio = r / np.where(d > 0.0, d, 1.0)
    alpha = np.arccos(np.minimum(ratio, 1.0))
    theta = np.empty((*beta.shape, 2))
    np.add(beta, alpha, out=theta[..., 0])
    np.subtract(beta, alpha, out=theta[..., 1])
    length = np.sqrt(np.maximum(d * d - r * r, 0.0))
    return theta, length, valid


def tangent_points(
    point: ArrayLike, centers: ArrayLike, radii: ArrayLike
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Tangent points from an external point to circles.

    For a point ``p`` and a circle ``(c, r)`` with ``d = |p - c| > r``, let ``β`` be the angle
    of ``p - c`` and ``α = arccos(r / d)``. The two tangent points are ``c + r u(β ± α)``;
    the tangent length is ``sqrt(d² - r²)``.

    Travelling *from* ``p`` to the tangent point at ``β + s α`` and continuing along the
    circle, the direction of travel is ``s`` (``+1`` CCW, ``-1`` CW). Travelling *from* the
    tangent point at ``β - s α`` *to* ``p`` means leaving a circle that was traversed in
    direction ``s``.

    Args:
        point: ``(..., 2)`` the external point(s) [m].
        centers: ``(..., 2)`` circle centres [m] (broadcast against ``point``).
        radii: ``(...,)`` radii [m], ``>= 0``.

    Returns:
        ``theta`` ``(..., 2)``: the angles ``β + α`` (index 0, CCW arrival) and ``β - α``
        (index 1, CW arrival) [rad]; ``points`` ``(..., 2, 2)``: the tangent points [m];
        ``valid`` ``(...,)``: ``d > r`` (outside the circle). Invalid entries hold finite
        but meaningless numbers.
    """
    theta, _, valid = tangent_angles(point, centers, radii)
    c = np.asarray(centers, dtype=np.float64)
    r = np.asarray(radii, dtype=np.float64)
    points = c[..., None, :] + r[..., None, None] * unit(theta)
    return theta, points, valid


def bitangents(
    c1: ArrayLike, r1: ArrayLike, c2: ArrayLike, r2: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
    """Directed bitangent segments from circle 1 to circle 2 (outer and inner).

    A directed line leaving circle 1 in travel direction ``s1`` and arriving on circle 2 in
    direction ``s2`` (``±1``, +1 = CCW) touches circle 1 at ``θ1`` and circle 2 at ``θ2`` with

        θ1 = φ - s1 γ,   γ = arccos((r1 - s1 s2 r2) / d),
        θ2 = θ1 (outer tangent, s1 = s2)   or   θ1 + π (inner tangent, s1 = -s2),

    where ``d, φ`` are the length and angle of ``c2 - c1``. It exists iff ``|r1 - s1 s2 r2| < d``
    (outer: the circles are not nested; inner: the discs are disjoint). Its length is
    ``d sin γ``. The last two axes enumerate ``(s1, s2)`` with index 0 = CCW, 1 = CW, so
    ``[..., 0, 0]`` and ``[..., 1, 1]`` are the outer tangents and the others the inner ones.

    Args:
        c1, c2: ``(..., 2)`` centres [m]; r1, r2: ``(...,)`` radii [m] (all broadcast).

    Returns:
        ``theta1, theta2`` ``(..., 2, 2)`` [rad], ``length`` ``(..., 2, 2)`` [m],
        ``valid`` ``(..., 2, 2)``.
    """
    a = np.asarray(c1, dtype=np.float64)
    b = np.asarray(c2, dtype=np.float64)
    ra = np.asarray(r1, dtype=np.float64)[..., None, None]
    rb = np.asarray(r2, dtype=np.float64)[..., None, None]
    delta = b - a
    d = np.hypot(delta[..., 0], delta[..., 1])[..., None, None]
    phi = np.arctan2(delta[..., 1], delta[..., 0])[..., None, None]
    num = ra - _S1S2 * rb
    valid = np.abs(num) < d
    ratio = num / np.where(d > 0.0, d, 1.0)
    gamma = np.arccos(np.minimum(np.maximum(ratio, -1.0), 1.0))
    theta1 = phi - _S1 * gamma
    theta2 = theta1 + _INNER_PI
    length = d * np.sin(gamma)
    return theta1, theta2, length, valid


# ---------------------------------------------------------------------------------------------
# segment tests
# ---------------------------------------------------------------------------------------------


def point_segment_distance(a: ArrayLike, b: ArrayLike, p: ArrayLike) -> FloatArray:
    """Euclidean distance from points ``p`` to segments ``[a, b]``.

    With ``t* = clip(((p - a)·(b - a)) / |b - a|², 0, 1)`` the closest point is
    ``a + t* (b - a)``. Degenerate segments (``a = b``) give ``|p - a|``.

    Args:
        a, b: ``(..., 2)`` segment end points [m]; p: ``(..., 2)`` points [m] (broadcast).

    Returns:
        ``(...)`` distances [m].
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    p = np.asarray(p, dtype=np.float64)
    ab = b - a
    ap = p - a
    den = ab[..., 0] ** 2 + ab[..., 1] ** 2
    t = (ap[..., 0] * ab[..., 0] + ap[..., 1] * ab[..., 1]) / np.where(den > 0.0, den, 1.0)
    t = np.clip(t, 0.0, 1.0)
    dx = ap[..., 0] - t * ab[..., 0]
    dy = ap[..., 1] - t * ab[..., 1]
    return np.hypot(dx, dy)


def segment_enters_disc(
    a: ArrayLike, b: ArrayLike, centers: ArrayLike, radii: ArrayLike, tol: float = GEOM_TOL
) -> BoolArray:
    """Whether segments ``[a, b]`` enter open discs: ``dist(c, [a, b]) < r - tol``.

    Tangent segments (distance exactly ``r`` up to rounding) do not count as entering.

    Args:
        a, b: ``(..., 2)`` [m]; centers ``(..., 2)`` [m]; radii ``(...)`` [m] (all broadcast).
        tol: tolerance [m].

    Returns:
        ``(...)`` bool.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    p = np.asarray(centers, dtype=np.float64)
    # Squared distance of the closest point, compared with (r - tol)² (no square roots).
    abx = b[..., 0] - a[..., 0]
    aby = b[..., 1] - a[..., 1]
    apx = p[..., 0] - a[..., 0]
    apy = p[..., 1] - a[..., 1]
    den = abx * abx + aby * aby
    t = (apx * abx + apy * aby) / np.where(den > 0.0, den, 1.0)
    t = np.minimum(np.maximum(t, 0.0), 1.0)
    dx = apx - t * abx
    dy = apy - t * aby
    rr = np.maximum(np.asarray(radii, dtype=np.float64) - tol, 0.0)
    return dx * dx + dy * dy < rr * rr


def polygon_halfplanes(vertices: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Outward unit edge normals and offsets of convex CCW polygons.

    The open interior of a convex polygon with CCW vertices ``v_k`` is
    ``{x : n_k·x < h_k for all k}`` with ``n_k`` the outward unit normal of edge
    ``v_k -> v_{k+1}`` and ``h_k = n_k·v_k``.

    Args:
        vertices: ``(..., n, 2)`` CCW vertices [m].

    Returns:
        ``normals`` ``(..., n, 2)`` (unit), ``offsets`` ``(..., n)`` [m].
    """
    v = np.asarray(vertices, dtype=np.float64)
    e = np.roll(v, -1, axis=-2) - v
    # The outward normal of a CCW edge (ex, ey) is (ey, -ex).
    n = np.stack((e[..., 1], -e[..., 0]), axis=-1)
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    h = np.sum(n * v, axis=-1)
    return n, h


def segment_enters_polygon(
    a: ArrayLike,
    b: ArrayLike,
    normals: ArrayLike,
    offsets: ArrayLike,
    tol: float = GEOM_TOL,
) -> BoolArray:
    """Whether segments ``[a, b]`` pass through the open interior of convex polygons.

    Cyrus–Beck clipping: with ``x(t) = a + t (b - a)``, ``t ∈ [0, 1]``, each half-plane
    ``n_k·x < h_k - tol`` holds on an open ``t``-interval; the segment enters the interior iff
    the intersection of these intervals (and of ``(0, 1)``) is non-empty. This covers both a
    proper crossing of the boundary and a segment lying in the interior; running along an edge
    or touching a vertex is not entering. Only convex polygons are supported.

    Args:
        a, b: ``(..., 2)`` [m]; normals ``(..., n, 2)``, offsets ``(..., n)`` from
            :func:`polygon_halfplanes` (leading dims broadcast against ``a``/``b``).
        tol: tolerance [m]; the polygon is shrunk by it before testing.

    Returns:
        ``(...)`` bool.
    """
    a = np.asarray(a, dtype=np.float64)[..., None, :]
    b = np.asarray(b, dtype=np.float64)[..., None, :]
    n = np.asarray(normals, dtype=np.float64)
    h = np.asarray(offsets, dtype=np.float64) - tol
    # n·x(t) < h  <=>  f0 + t·df < 0 with f0 = n·a - h, df = n·(b - a).
    f0 = np.sum(n * a, axis=-1) - h
    df = np.sum(n * (b - a), axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_cross = -f0 / df
    # df > 0: holds for t < t_cross (upper bound); df < 0: holds for t > t_cross (lower bound);
    # df == 0: holds everywhere iff f0 < 0, else nowhere.
    upper = np.where(df > 0.0, t_cross, np.where((df == 0.0) & (f0 >= 0.0), -np.inf, np.inf))
    lower = np.where(df < 0.0, t_cross, -np.inf)
    t_hi = np.minimum(np.min(upper, axis=-1), 1.0)
    t_lo = np.maximum(np.max(lower, axis=-1), 0.0)
    return t_lo < t_hi


# ---------------------------------------------------------------------------------------------
# arcs
# ---------------------------------------------------------------------------------------------


def arc_sweep(theta_from: ArrayLike, theta_to: ArrayLike, direction: ArrayLike) -> FloatArray:
    """Unsigned sweep ``σ ∈ [0, 2π)`` from ``theta_from`` to ``theta_to`` in ``direction``.

    ``σ = (s (θ_to - θ_from)) mod 2π`` with ``s = ±1`` (+1 CCW). Values within
    :data:`ANGLE_TOL` of 2π are returned as 0 (the two angles coincide up to rounding).
    The signed sweep of the arc is ``s σ``.
    """
    s = np.asarray(direction, dtype=np.float64)
    sweep = np.mod(s * (np.asarray(theta_to) - np.asarray(theta_from)), TWO_PI)
    return np.where(sweep > TWO_PI - ANGLE_TOL, 0.0, sweep)


def arc_length(radius: ArrayLike, sweep: ArrayLike) -> FloatArray:
    """Arc length ``r |sweep|`` [m] for radius [m] and signed sweep [rad] (broadcast)."""
    return np.asarray(radius, dtype=np.float64) * np.abs(np.asarray(sweep, dtype=np.float64))


def arc_points(
    center: ArrayLike, radius: float, theta0: float, sweep: float, ds: float
) -> FloatArray:
    """Points along one arc with spacing at most ``ds`` [m], both ends included.

    Returns ``(n, 2)`` with ``n = max(1, ceil(r|sweep| / ds)) + 1`` points
    ``c + r u(θ0 + sweep · i / (n - 1))``.
    """
    if ds <= 0.0:
        raise ValueError(f"ds must be > 0, got {ds!r}")
    n = max(1, int(np.ceil(abs(radius * sweep) / ds))) + 1
    theta = theta0 + sweep * np.linspace(0.0, 1.0, n)
    return np.asarray(center, dtype=np.float64) + radius * unit(theta)


def circle_blocked_intervals(
    centers: ArrayLike, radii: ArrayLike, tol: float = GEOM_TOL
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Angular intervals of each circle that lie inside each other open disc.

    For circles ``i`` and ``j`` with ``d = |c_j - c_i|``:

    * ``|r_i - r_j| < d < r_i + r_j``: circle ``i`` is inside disc ``j`` on the open interval
      ``(φ_ij - α_ij, φ_ij + α_ij)``, ``φ_ij`` the angle of ``c_j - c_i`` and
      ``cos α_ij = (r_i² + d² - r_j²) / (2 r_i d)`` (law of cosines);
    * ``d <= r_j - r_i``: circle ``i`` lies entirely inside disc ``j`` (``α = π`` and
      ``inside[i, j]``);
    * otherwise (disjoint, touching, or disc ``j`` nested inside disc ``i``): no interval
      (``α = 0``).

    The diagonal (``i = j``) has no interval. ``tol`` [m] widens "touching" so that circles
    meeting at a single point up to rounding do not block each other.

    Args:
        centers: ``(K, 2)`` [m]; radii ``(K,)`` [m].

    Returns:
        ``phi`` ``(K, K)`` [rad], ``alpha`` ``(K, K)`` [rad] (0 where no interval),
        ``inside`` ``(K, K)`` bool.
    """
    c = np.asarray(centers, dtype=np.float64)
    r = np.asarray(radii, dtype=np.float64)
    dx = c[None, :, 0] - c[:, None, 0]
    dy = c[None, :, 1] - c[:, None, 1]
    d = np.hypot(dx, dy)
    phi = np.arctan2(dy, dx)
    ri = r[:, None]
    rj = r[None, :]
    partial = (d > np.abs(ri - rj) + tol) & (d < ri + rj - tol) & (ri > 0.0)
    # d = 0 only on the diagonal or for concentric circles, never ``partial``.
    den = 2.0 * ri * d
    den[~partial] = 1.0
    cos_alpha = (ri * ri + d * d - rj * rj) / den
    alpha = np.arccos(np.minimum(np.maximum(cos_alpha, -1.0), 1.0))
    alpha[~partial] = 0.0
    inside = (d <= rj - ri + tol) & (rj > tol)
    inside[np.diag_indices(c.shape[0])] = False
    alpha[inside] = np.pi
    return phi, alpha, inside


def arc_enters_disc(
    center: ArrayLike,
    radius: ArrayLike,
    theta0: ArrayLike,
    sweep: ArrayLike,
    disc_centers: ArrayLike,
    disc_radii: ArrayLike,
    tol: float = GEOM_TOL,
) -> BoolArray:
    """Whether arcs enter open discs.

    The circle of the arc meets the open disc ``j`` on the angular interval
    ``(φ - α, φ + α)`` of :func:`circle_blocked_intervals`. In arc coordinates (angle travelled
    from ``θ0`` in the arc's direction) the interval centre is at ``o = (s (φ - θ0)) mod 2π``
    and the arc covers ``[0, |sweep|]``; they overlap iff ``o - α < |sweep|`` or
    ``o + α > 2π`` (the interval wraps past the arc's start).

    Args:
        center ``(..., 2)``, radius ``(...)``, theta0 ``(...)``, sweep ``(...)`` (signed): arcs;
        disc_centers ``(..., 2)``, disc_radii ``(...)``: discs (broadcast against the arcs).
        tol: tolerance [m] on the distances, converted to an angle on the arc's circle.

    Returns:
        ``(...)`` bool.
    """
    c = np.asarray(center, dtype=np.float64)
    r = np.asarray(radius, dtype=np.float64)
    cj = np.asarray(disc_centers, dtype=np.float64)
    rj = np.asarray(disc_radii, dtype=np.float64)
    th0 = np.asarray(theta0, dtype=np.float64)
    sw = np.asarray(sweep, dtype=np.float64)
    delta = cj - c
    d = np.hypot(delta[..., 0], delta[..., 1])
    phi = np.arctan2(delta[..., 1], delta[..., 0])
    partial = (d > np.abs(r - rj) + tol) & (d < r + rj - tol) & (r > 0.0)
    inside = (d <= rj - r + tol) & (rj > tol)
    with np.errstate(divide="ignore", invalid="ignore"):
        cos_alpha = (r**2 + d**2 - rj**2) / (2.0 * r * d)
    alpha = np.arccos(np.clip(np.nan_to_num(cos_alpha), -1.0, 1.0))
    # Shrink the interval by the angular equivalent of tol so that touching is allowed.
    alpha = alpha - tol / np.where(r > 0.0, r, 1.0)
    s = np.where(sw >= 0.0, 1.0, -1.0)
    o = np.mod(s * (phi - th0), TWO_PI)
    overlap = (o - alpha < np.abs(sw)) | (o + alpha > TWO_PI)
    return inside | (partial & (alpha > 0.0) & overlap)


# ---------------------------------------------------------------------------------------------
# polygons
# ---------------------------------------------------------------------------------------------


def regular_polygon(
    centers: ArrayLike, apothems: ArrayLike, sides: int, phase: float | None = None
) -> FloatArray:
    """Vertices of regular polygons circumscribed about discs.

    The polygon circumscribed about the disc ``(c, r)`` has apothem ``r`` (its edges are
    tangent to the circle) and circumradius ``R = r / cos(π / n)``. Vertex ``k`` is at
    ``c + R u(phase + 2π k / n)``, ``k = 0..n-1`` (CCW order).

    Orientation convention: the default ``phase = π / n`` puts the midpoint of edge ``n-1``
    (between the last and first vertex) on the +x axis, i.e. one flat side faces +x and,
    for a hexagon, one faces ±y as well. The inscribed polygon of the same circle (``R = r``)
    is obtained with ``apothems = r cos(π / n)``.

    Args:
        centers: ``(..., 2)`` [m]; apothems ``(...)`` [m]; sides: ``n >= 3``;
        phase: angle of vertex 0 [rad], default ``π / n``.

    Returns:
        ``(..., n, 2)`` vertices [m], CCW.
    """
    if sides < 3:
        raise ValueError(f"sides must be an integer >= 3, got {sides!r}")
    if phase is None:
        phase = np.pi / sides
    c = np.asarray(centers, dtype=np.float64)
    circumradius = np.asarray(apothems, dtype=np.float64) / np.cos(np.pi / sides)
    angles = phase + TWO_PI * np.arange(sides) / sides
    return c[..., None, :] + circumradius[..., None, None] * unit(angles)


def segments_enter_any_disc(
    ax: ArrayLike,
    ay: ArrayLike,
    bx: ArrayLike,
    by: ArrayLike,
    centers: ArrayLike,
    radii: ArrayLike,
    tol: float = GEOM_TOL,
) -> BoolArray:
    """Whether each segment enters any of the open discs (coordinate-split fast path).

    Same test as :func:`segment_enters_disc` (``dist(c_k, [a, b]) < r_k - tol`` for some k),
    for ``L`` segments given as coordinate arrays against ``K`` discs at once.

    Args:
        ax, ay, bx, by: ``(L,)`` segment end-point coordinates [m].
        centers: ``(K, 2)`` [m]; radii: ``(K,)`` [m].

    Returns:
        ``(L,)`` bool.
    """
    c = np.asarray(centers, dtype=np.float64)
    ax = np.asarray(ax, dtype=np.float64)[:, None]
    ay = np.asarray(ay, dtype=np.float64)[:, None]
    abx = np.asarray(bx, dtype=np.float64)[:, None] - ax
    aby = np.asarray(by, dtype=np.float64)[:, None] - ay
    apx = c[:, 0] - ax
    apy = c[:, 1] - ay
    den = abx * abx + aby * aby
    den[den == 0.0] = 1.0
    t = (apx * abx + apy * aby) / den
    np.clip(t, 0.0, 1.0, out=t)
    apx -= t * abx
    apy -= t * aby
    rr = np.maximum(np.asarray(radii, dtype=np.float64) - tol, 0.0)
    return (apx * apx + apy * apy < rr * rr).any(axis=1)


def segments_enter_polygons_shared_normals(
    a: ArrayLike, b: ArrayLike, normals: ArrayLike, offsets: ArrayLike, tol: float = GEOM_TOL
) -> BoolArray:
    """:func:`segment_enters_polygon` for ``P`` segments against ``K`` convex polygons that
    share their edge normals (regular polygons of one orientation), all pairs at once.

    With ``N`` the ``(n, 2)`` shared unit normals, ``n_k·x(t) - h_k`` is affine in ``t``:
    ``f0 + t·df`` with ``f0 = (a N^T) - h`` ``(P, K, n)`` and ``df = (b - a) N^T`` ``(P, 1, n)``,
    so two small matrix products replace the per-polygon dot products.

    Args:
        a, b: ``(P, 2)`` [m]; normals ``(n, 2)``; offsets ``(K, n)`` [m].

    Returns:
        ``(P, K)`` bool.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    nt = np.asarray(normals, dtype=np.float64).T
    f0 = (a @ nt)[:, None, :] - (np.asarray(offsets, dtype=np.float64) - tol)[None]
    df = ((b - a) @ nt)[:, None, :]
    flat = df == 0.0
    t = -f0 / np.where(flat, 1.0, df)
    t_hi = np.where(df > 0.0, t, np.inf).min(axis=2)
    t_lo = np.where(df < 0.0, t, -np.inf).max(axis=2)
    never = (flat & (f0 >= 0.0)).any(axis=2)
    return (np.maximum(t_lo, 0.0) < np.minimum(t_hi, 1.0)) & ~never
