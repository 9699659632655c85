"""The cf-MPC per-tick fill written with numpy (the formulation before it was compiled).

Only the tests use it: an independent oracle for the compiled kernels of
:mod:`raven_gym.planning.cfmpc.kernels` (same math, vectorised numpy instead of loops).
"""

from __future__ import annotations

import math

import numpy as np

from raven_gym.planning.cfmpc.problem import FLOOR_STEPS, NO_BOUND, QpBuilder, TickData

_NORMAL_EPS = 1.0e-9
_PRUNE_MARGIN = 1.0e-9
_TWO_PI = 2.0 * math.pi


def turn_envelope(b: QpBuilder, w0: float) -> tuple[np.ndarray, np.ndarray]:
    """(N,) least and greatest heading change reachable by ``t_k = k dt``."""
    cfg = b.config
    t = b.dt * np.arange(b.N)
    w_lo, w_hi, acc = cfg.u_min[2], cfg.u_max[2], cfg.du_max[2]
    out = []
    for w_b, sign in ((w_lo, -1.0), (w_hi, 1.0)):
        t_ramp = max(sign * (w_b - w0) / acc, 0.0)
        tm = np.minimum(t, t_ramp)
        out.append(w_b * t + tm * (w0 - w_b + sign * 0.5 * acc * tm))
    return out[0], out[1]


def slack_floor(b: QpBuilder, offsets, normals, rot, u_lo, u_hi) -> np.ndarray:
    """(K,) ``max_k (offset_kj - sum_i best end of n_kj . dt B_i I_i)^+`` over the first F."""
    n_f = min(b.N, FLOOR_STEPS)
    floor = np.zeros(normals.shape[1])
    for j in range(normals.shape[1]):
        for k in range(n_f):
            c = normals[k, j] * rot[: k + 1]
            gx, gy = c.real * b.dt, c.imag * b.dt
            best = (np.maximum(gx * u_lo[: k + 1, 0], gx * u_hi[: k + 1, 0]).sum()
                    + np.maximum(gy * u_lo[: k + 1, 1], gy * u_hi[: k + 1, 1]).sum())
            floor[j] = max(floor[j], offsets[k, j] - best)
    return floor


def numpy_fill(b: QpBuilder, x0, ref, centers, radii, u_prev, velocities=None,
               lin=None) -> TickData:
    """This tick's :class:`TickData` from numpy calls (checked float64 arrays); with
    ``velocities`` (K, 2) a moving obstacle's centre at step k is ``o + (k + 1) dt v`` and its
    normals point to ``lin`` (N+1, 3) (default ``ref``)."""
    psi0 = float(x0[2])
    rel = ref - x0
    rel[:, 2] += _TWO_PI * round((psi0 - ref[0, 2]) / _TWO_PI)
    u_prev = np.clip(u_prev, b.u_min, b.u_max)
    u_lo = np.maximum(u_prev - b.reach, b.u_min)
    u_hi = np.minimum(u_prev + b.reach, b.u_max)
    lo_turn, hi_turn = turn_envelope(b, float(u_prev[2]))
    psi_bar = psi0 + np.clip(rel[:-1, 2], lo_turn, hi_turn)
    rot = np.cos(psi_bar) - 1j * np.sin(psi_bar)
    n_k = centers.shape[0]
    cc = np.broadcast_to(centers[:, 0] + 1j * centers[:, 1], (b.N, n_k)).copy()
    target = np.broadcast_to((ref[1:, 0] + 1j * ref[1:, 1])[:, None], (b.N, n_k)).copy()
    if velocities is not None:
        t = b.dt * np.arange(1, b.N + 1)[:, None]
        moving = np.any(velocities != 0.0, axis=1)
        lin = ref if lin is None else lin
        cc[:, moving] += t * (velocities[moving, 0] + 1j * velocities[moving, 1])
        target[:, moving] = (lin[1:, 0] + 1j * lin[1:, 1])[:, None]
    diff = target - cc
    co = cc - (x0[0] + 1j * x0[1])
    dist = np.abs(diff)
    bad = dist < _NORMAL_EPS
    if bad.any():
        toward = np.where(np.abs(co) < _NORMAL_EPS, 1.0 + 0.0j, -co)
        diff = np.where(bad, np.broadcast_to(toward, diff.shape), diff)
        dist = np.abs(diff)
    normals = diff / dist
    offsets = normals.real * co.real + normals.imag * co.imag + radii
    offsets[:, radii <= 0.0] = -NO_BOUND
    floor = slack_floor(b, offsets, normals, rot, u_lo, u_hi) if n_k else np.zeros(0)
    step = ref[1:] - ref[:-1]
    body = (step[:, 0] + 1j * step[:, 1]) * rot
    step[:, 0], step[:, 1] = body.real, body.imag
    step = np.clip(step, b.u_min * b.dt, b.u_max * b.dt)
    q_u = -2.0 * b.r_u * step / b.dt
    q_u[0] -= 2.0 * b.r_du * u_prev
    q_x = -2.0 * b.stage_weights * rel[1:]
    return TickData(x0, u_prev, rot, normals, offsets, floor, q_x, q_u, u_lo, u_hi)


def numpy_reachable_rows(b: QpBuilder, tick: TickData) -> np.ndarray:
    """(N, K) bool: ``dt [Re(n_kj S_k) - sum_{i<=k} |h_i|] < offset_kj + margin``."""
    mid = 0.5 * (tick.u_lo + tick.u_hi)
    half = 0.5 * np.hypot(tick.u_hi[:, 0] - tick.u_lo[:, 0], tick.u_hi[:, 1] - tick.u_lo[:, 1])
    s = np.cumsum(tick.rot * (mid[:, 0] - 1j * mid[:, 1]))
    low = b.dt * ((tick.normals * s[:, None]).real - np.cumsum(half)[:, None])
    return low < tick.offsets + _PRUNE_MARGIN
