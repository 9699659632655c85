"""Gap topology of inflated obstacles (numpy only).

Two obstacles with centres D apart leave a gap a planner with radius r_0 can pass when
D > 2 r_0. A per-obstacle radius that changes during an episode can close such a gap as the
robot approaches it and reopen it as it slows, so that the plan flips between going through and
going around. :func:`keep_gap_topology` moves radii so that the pairs open at
r_0 stay open and the others stay closed, with a margin either side of the threshold. It is the
gap-keeping rule of ``InflationHeuristic(keep_gaps=...)`` and of ``RavenMeta-v0``'s
``keep_gaps`` action projection.
"""

from __future__ import annotations

import numpy as np

from raven_gym.config import GAP_MARGIN

__all__ = ["GAP_MARGIN", "keep_gap_topology", "open_pairs", "pair_distances"]


def pair_distances(centres: np.ndarray) -> np.ndarray:
    """(K, K) distances between the rows of ``centres`` (K, 2)."""
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    return np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1])


def keep_gap_topology(radii: np.ndarray, dist: np.ndarray, is_open: np.ndarray,
                      margin: float, lo: float, hi: float, sweeps: int = 50) -> np.ndarray:
    """``radii`` (K,) moved so that every open pair keeps r_i + r_j ≤ D_ij − margin and every
    closed pair r_i + r_j ≥ D_ij + margin, within [lo, hi] (the module docstring says why).
    Each violated pair moves both radii by half
    the excess, the other one taking what a bound leaves, pair after pair, until a sweep over
    the pairs moves nothing (at most ``sweeps``; where no radii in bounds satisfy every pair,
    what the last sweep left)."""
    r = np.asarray(radii, dtype=np.float64).copy()
    k = r.shape[0]
    for _ in range(sweeps):
        before = r.copy()
        for i in range(k):
            for j in range(i + 1, k):
                if is_open[i, j]:  # too wide: shrink both towards lo
                    amount, sign = r[i] + r[j] - (dist[i, j] - margin), -1.0
                    room_i, room_j = r[i] - lo, r[j] - lo
                else:  # too narrow: grow both towards hi
                    amount, sign = (dist[i, j] + margin) - (r[i] + r[j]), 1.0
                    room_i, room_j = hi - r[i], hi - r[j]
                if amount <= 0.0:
                    continue
                di = min(0.5 * amount, room_i)
                dj = min(amount - di, room_j)
                di = min(amount - dj, room_i)
                r[i] += sign * di
                r[j] += sign * dj
        if np.array_equal(r, before):
            break
    return r



def open_pairs(dist: np.ndarray, r0: float) -> np.ndarray:
    """(K, K) bool: the pairs with centre distance ``dist`` that a radius ``r0`` leaves open
    (D_ij > 2 r0)."""
    return np.asarray(dist, dtype=np.float64) > 2.0 * r0
