"""Plane geometry of the DAVG planner's polygon mode, and the shared tolerances (numpy only).

Conventions:

* Points are ``(..., 2)`` float arrays in metres; angles are radians, measured
  counter-clockwise (CCW) from the +x axis.
* ``u(θ) = (cos θ, sin θ)`` is the unit vector at angle θ; a point on the circle of centre
  ``c`` and radius ``r`` is ``c + r u(θ)``.
* Polygons are convex with CCW vertices ``(..., n, 2)``. "Enters the polygon" always means
  passes through its *open* interior: running along an edge or touching a vertex is allowed.
  Every test takes a tolerance ``tol`` [m] so that contact computed in floating point counts
  as touching.

The tolerances :data:`GEOM_TOL` and :data:`ANGLE_TOL` are the ones the whole planner uses
(the circle mode applies them to the open discs in the same way). All functions broadcast over
leading dimensions as documented in each docstring.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from raven_gym._angles import wrap_angle

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

TWO_PI = 2.0 * np.pi

#: Default geometric tolerance [m]: anything closer than this to a boundary counts as on it.
GEOM_TOL = 1e-9
#: Default angular tolerance [rad].
ANGLE_TOL = 1e-9

__all__ = [
    "ANGLE_TOL",
    "GEOM_TOL",
    "TWO_PI",
    "polygon_halfplanes",
    "regular_polygon",
    "segment_enters_polygon",
    "segments_enter_polygons_shared_normals",
    "unit",
    "wrap_angle",
]


def unit(angle: ArrayLike) -> FloatArray:
    """Unit vectors ``u(θ) = (cos θ, sin θ)``: shape ``(...,)`` -> ``(..., 2)``."""
    a = np.asarray(angle, dtype=np.float64)
    out = np.empty((*a.shape, 2))
    np.cos(a, out=out[..., 0])
    np.sin(a, out=out[..., 1])
    return out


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
