"""Vectorised numpy arc-length sampling and projection of a path (an oracle for the tests).

The compiled kernels of :mod:`raven_gym.planning.davg.path_kernels` loop over the segments;
these functions compute the same quantities with whole-array numpy operations on the path's
``_arrays`` table.
"""

from __future__ import annotations

import numpy as np

from raven_gym.planning.geometry import TWO_PI, wrap_angle

_HALF_PI = 0.5 * np.pi


def sample_numpy(self, s_arr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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


def project_numpy(self, q: np.ndarray) -> float:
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
