"""Vectorised disc geometry: the reference the planner's circle mode is tested against.

The planner's circle mode (``raven_gym.planning.davg.circles``) computes tangents, bitangents
and blocking tests on Python floats, one at a time; these are the same primitives in numpy,
broadcast over arrays, each checked against brute-force sampling in ``test_geometry.py`` and
used by the exhaustive circle-mode oracle in ``davg_reference.py``.

Conventions (those of :mod:`raven_gym.planning.geometry`, plus):

* Direction of travel along a circle: ``s = +1`` is CCW (centre on the left of the direction
  of travel), ``s = -1`` is CW. Moving along the circle at angle θ in direction ``s`` the
  heading is ``θ + s π/2``.
* An arc is ``(centre, radius, θ0, sweep)`` with a *signed* sweep: it runs from angle θ0 to
  ``θ0 + sweep`` (CCW when ``sweep > 0``). Its length is ``r |sweep|`` and the heading of a
  point moving along it turns by exactly ``|sweep|``.
* "Enters the disc" always means enters the *open* disc ``|x - c| < r``: touching the boundary
  (tangent lines, arcs on the boundary) is allowed. Every test takes a tolerance ``tol`` [m]
  (or [rad] for angular tests) so that tangency computed in floating point counts as touching.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from raven_gym.planning.geometry import ANGLE_TOL, GEOM_TOL, TWO_PI, unit

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

# Direction-pair tables for bitangents, axes (s1, s2), index 0 = CCW (+1), 1 = CW (-1).
_S1 = np.array([[1.0, 1.0], [-1.0, -1.0]])
_S1S2 = np.array([[1.0, -1.0], [-1.0, 1.0]])
_INNER_PI = np.array([[0.0, np.pi], [np.pi, 0.0]])


def wrap_to_2pi(angle: ArrayLike) -> FloatArray:
    """Wrap angles to ``[0, 2π)``; shape is preserved."""
    return np.mod(np.asarray(angle, dtype=np.float64), TWO_PI)


def circle_point(centers: ArrayLike, radii: ArrayLike, theta: ArrayLike) -> FloatArray:
    """Points ``c + r u(θ)``: centers ``(..., 2)``, radii and theta ``(...)`` -> ``(..., 2)``."""
    r = np.asarray(radii, dtype=np.float64)
    return np.asarray(centers, dtype=np.float64) + r[..., None] * unit(theta)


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
