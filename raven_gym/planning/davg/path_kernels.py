"""Compiled arc-length projection and sampling of a :class:`~raven_gym.planning.davg.Path`.

A path is a table of ``n`` segment rows ``(is_arc, x0, y0, dx, dy, L, r, theta0, sign, sweep,
heading)`` (a line from ``(x0, y0)`` along the unit direction ``(dx, dy)`` with heading
``heading``; an arc about the centre ``(x0, y0)`` of radius ``r`` from ``theta0``, turning by
``sign |sweep|``; ``L`` the length [m]) and the arc length ``s0`` at each segment start. These
run every control tick (numba, compiled once and cached on disk, IEEE semantics).
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["project_table", "sample_table"]

_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi


@njit(cache=True)
def project_table(table, s0, length, qx, qy):  # pragma: no cover - compiled
    """Arc length [m] of the path point closest to ``(qx, qy)``; ties towards the smaller ``s``.

    A line's closest point is at ``t* = clip((q - a) . d, 0, L)``; on an arc, with the angle
    of ``q`` about the centre in arc coordinates ``o = sign (phi - theta0) mod 2 pi``, it is
    radial inside ``[0, |sweep|]`` and otherwise the nearer end point.
    """
    best = math.inf
    best_s = 0.0
    for k in range(table.shape[0]):
        row = table[k]
        x0, y0, seg_len = row[1], row[2], row[5]
        rx, ry = qx - x0, qy - y0
        if row[0] > 0.0:
            r, th0, sign, sweep = row[6], row[7], row[8], row[9]
            o = (sign * (math.atan2(ry, rx) - th0)) % _TWO_PI
            if o <= sweep:
                dist = abs(math.hypot(rx, ry) - r)
                local = r * o
            else:
                th1 = th0 + sign * sweep
                d_start = math.hypot(rx - r * math.cos(th0), ry - r * math.sin(th0))
                d_end = math.hypot(rx - r * math.cos(th1), ry - r * math.sin(th1))
                if d_start <= d_end:
                    dist, local = d_start, 0.0
                else:
                    dist, local = d_end, seg_len
        else:
            dx, dy = row[3], row[4]
            local = min(max(rx * dx + ry * dy, 0.0), seg_len)
            dist = math.hypot(rx - local * dx, ry - local * dy)
        if dist < best:  # strict: the first (smallest s) of equal distances wins
            best = dist
            best_s = s0[k] + local
    return min(best_s, length)


@njit(cache=True)
def sample_table(table, s0, length, s, start_x, start_y, goal_heading, xy, heads
                 ):  # pragma: no cover - compiled
    """Write the points ``xy`` (n, 2) and tangent headings ``heads`` (n,) at arc lengths ``s``.

    ``s`` is clamped to ``[0, length]``; at a joint the later segment's point and heading (the
    segment is the last one with ``s0 <= s``). Sorted ``s`` only ever walks forward. A path
    without segments gives the start point and the goal heading.
    """
    n_seg = table.shape[0]
    if n_seg == 0:
        for i in range(s.shape[0]):
            xy[i, 0], xy[i, 1], heads[i] = start_x, start_y, goal_heading
        return
    last = n_seg - 1
    k = 0
    for i in range(s.shape[0]):
        v = s[i]
        v = 0.0 if v < 0.0 else (length if v > length else v)
        if v < s0[k]:
            k = 0
        while k < last and s0[k + 1] <= v:
            k += 1
        row = table[k]
        local = v - s0[k]
        if row[0] > 0.0:
            r, sign = row[6], row[8]
            theta = row[7] + sign * local / r
            xy[i, 0] = row[1] + r * math.cos(theta)
            xy[i, 1] = row[2] + r * math.sin(theta)
            heads[i] = (theta + sign * _HALF_PI + math.pi) % _TWO_PI - math.pi
        else:
            xy[i, 0] = row[1] + local * row[3]
            xy[i, 1] = row[2] + local * row[4]
            heads[i] = row[10]

