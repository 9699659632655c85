"""Compiled per-tick numerics of the cf-MPC (numba, compiled once and cached on disk).

Each kernel is plain loops over the horizon ``N`` and the obstacles ``K`` and does exactly what
the docstrings of :mod:`raven_gym.planning.cfmpc.problem` and
:class:`~raven_gym.planning.cfmpc.backends.CondensedDaqpBackend` describe; a tick of numpy
calls of 0.5-1 µs each becomes a few compiled calls. ``fastmath`` is off (IEEE semantics, so
results are reproducible bit for bit across processes). Planar vectors are complex numbers
``x + i y`` as in the numpy formulation.

Arguments are float64 arrays (C-contiguous) as the callers build them; nothing is checked.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["condensed_z", "fill_tick", "planar_qp", "project_steps", "reachable",
           "relative_states", "solved_plan"]

_NORMAL_EPS = 1.0e-9
_PRUNE_MARGIN = 1.0e-9
_NO_BOUND = 1.0e30
_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def fill_tick(x0, ref, centers, radii, u_prev_raw, box, reach, qx_mult, qu_mult, qu0_mult,
              params, floor_steps, velocities, lin):  # pragma: no cover - compiled
    """One tick's :class:`~raven_gym.planning.cfmpc.problem.TickData` arrays.

    Args:
        x0 (3,), ref (N+1, 3), centers (K, 2), radii (K,), u_prev_raw (3,): the tick's data.
        velocities (K, 2): the obstacles' predicted velocities (zeros: static); the
            half-planes of step k (time (k + 1) dt) are about ``o_j + (k + 1) dt v_j``.
        lin (N+1, 3): the points a moving obstacle's normals point to (the previous plan's
            states; ``ref`` when there is none); a static obstacle's point to ``ref``.
        box: (2, 3) ``u_min``, ``u_max``. reach: (N, 3) half-widths ``r_i``.
        qx_mult: (N, 3) ``-2 w_k (q_pos, q_pos, q_psi)``. qu_mult: (3,) ``-2 r_u / dt``.
        qu0_mult: (3,) ``2 r_du``. params: ``(dt, w_min, w_max, 1 / a_max, a_max)`` of the yaw
        channel. floor_steps: ``F``.

    Returns:
        ``(u_prev, rot, normals, offsets, floor, q_x, q_u, u_lo, u_hi)`` as in ``TickData``.
    """
    n_h = ref.shape[0] - 1
    dt = params[0]
    psi0 = x0[2]
    shift = _TWO_PI * np.rint((psi0 - ref[0, 2]) / _TWO_PI)  # same branch as the state
    u_prev, u_lo, u_hi = _input_bounds(u_prev_raw, box, reach, n_h)
    rot = _nominal_rotations(ref, psi0, shift, u_prev[2], params, n_h)
    normals, offsets = _half_planes(x0, ref, centers, radii, n_h, velocities, dt, lin)
    floor = _slack_floor(normals, offsets, rot, u_lo, u_hi, dt, min(n_h, floor_steps))
    q_x, q_u = _feed_forward(x0, ref, rot, box, shift, u_prev, qx_mult, qu_mult, qu0_mult, dt)
    return u_prev, rot, normals, offsets, floor, q_x, q_u, u_lo, u_hi


@njit(cache=True)
def _input_bounds(u_prev_raw, box, reach, n_h):  # pragma: no cover - compiled
    """The previous command clipped to the box, and the reachable input box of every step."""
    u_prev = np.empty(3)
    for c in range(3):
        u_prev[c] = min(max(u_prev_raw[c], box[0, c]), box[1, c])
    u_lo = np.empty((n_h, 3))
    u_hi = np.empty((n_h, 3))
    for k in range(n_h):
        for c in range(3):
            u_lo[k, c] = max(u_prev[c] - reach[k, c], box[0, c])
            u_hi[k, c] = min(u_prev[c] + reach[k, c], box[1, c])
    return u_prev, u_lo, u_hi


@njit(cache=True)
def _nominal_rotations(ref, psi0, shift, w0, params, n_h):  # pragma: no cover - compiled
    """Nominal headings: the reference heading clipped into the reachable turn envelope, as
    the rotations ``exp(-i psi_bar_k)``."""
    dt, w_lo, w_hi, inv_acc, acc = params[0], params[1], params[2], params[3], params[4]
    ramp_hi = max((w_hi - w0) * inv_acc, 0.0)
    ramp_lo = max((w0 - w_lo) * inv_acc, 0.0)
    rot = np.empty(n_h, dtype=np.complex128)
    for k in range(n_h):
        t = dt * k
        tm = min(t, ramp_hi)
        hi_turn = (tm * (0.5 * acc) + (w0 - w_hi)) * tm + w_hi * t
        tm = min(t, ramp_lo)
        lo_turn = (tm * (-0.5 * acc) + (w0 - w_lo)) * tm + w_lo * t
        rel = ref[k, 2] - psi0
        if shift != 0.0:
            rel += shift
        psi_bar = min(max(rel, lo_turn), hi_turn) + psi0
        rot[k] = complex(math.cos(psi_bar), -math.sin(psi_bar))
    return rot


@njit(cache=True)
def _half_planes(x0, ref, centers, radii, n_h, velocities, dt, lin):  # pragma: no cover
    """The linearised collision half-planes: unit normals (predicted centre -> reference
    point) and offsets relative to the robot, per step and obstacle (compiled)."""
    n_k = centers.shape[0]
    normals = np.empty((n_h, n_k), dtype=np.complex128)
    offsets = np.empty((n_h, n_k))
    p0 = complex(x0[0], x0[1])
    for j in range(n_k):
        vx, vy = velocities[j, 0], velocities[j, 1]
        moving = vx != 0.0 or vy != 0.0
        cc = complex(centers[j, 0], centers[j, 1])
        co = cc - p0  # centre relative to the robot
        for k in range(n_h):
            if moving:  # the centre predicted at step k's time, normal to the planned point
                t = (k + 1) * dt
                cc = complex(centers[j, 0] + t * vx, centers[j, 1] + t * vy)
                co = cc - p0
                diff = complex(lin[k + 1, 0], lin[k + 1, 1]) - cc
            else:
                diff = complex(ref[k + 1, 0], ref[k + 1, 1]) - cc  # centre -> reference point
            dist = abs(diff)
            if dist < _NORMAL_EPS:  # undefined direction: centre -> robot instead
                diff = complex(1.0, 0.0) if abs(co) < _NORMAL_EPS else -co
                dist = abs(diff)
            nrm = complex(diff.real / dist, diff.imag / dist)
            normals[k, j] = nrm
            if radii[j] <= 0.0:
                offsets[k, j] = -_NO_BOUND  # R_j = 0: obstacle j switched off
            else:
                offsets[k, j] = (nrm.real * co.real + nrm.imag * co.imag) + radii[j]
    return normals, offsets


@njit(cache=True)
def _slack_floor(normals, offsets, rot, u_lo, u_hi, dt, n_f):  # pragma: no cover - compiled
    """Slack floor: max over the first ``n_f`` steps of the violation no admissible input
    avoids."""
    n_k = normals.shape[1]
    floor = np.zeros(n_k)
    for j in range(n_k):
        best = 0.0
        for k in range(n_f):
            gain = 0.0
            for i in range(k + 1):
                g = normals[k, j] * rot[i]
                lo_x, hi_x, lo_y, hi_y = u_lo[i, 0], u_hi[i, 0], u_lo[i, 1], u_hi[i, 1]
                gain += (g.real * ((lo_x + hi_x) * (0.5 * dt))
                         + abs(g.real) * ((hi_x - lo_x) * (0.5 * dt))
                         + g.imag * ((lo_y + hi_y) * (0.5 * dt))
                         + abs(g.imag) * ((hi_y - lo_y) * (0.5 * dt)))
            best = max(best, offsets[k, j] - gain)
        floor[j] = best
    return floor


@njit(cache=True)
def _feed_forward(x0, ref, rot, box, shift, u_prev, qx_mult, qu_mult, qu0_mult,
                  dt):  # pragma: no cover - compiled
    """The linear cost terms: the reference step in the body frame, clipped to the box
    (displacement), and the state tracking term."""
    n_h = rot.shape[0]
    q_u = np.empty((n_h, 3))
    q_x = np.empty((n_h, 3))
    for k in range(n_h):
        d = complex(ref[k + 1, 0] - ref[k, 0], ref[k + 1, 1] - ref[k, 1]) * rot[k]
        step = (d.real, d.imag, ref[k + 1, 2] - ref[k, 2])
        for c in range(3):
            q_u[k, c] = min(max(step[c], box[0, c] * dt), box[1, c] * dt) * qu_mult[c]
            rel = ref[k + 1, c] - x0[c]
            if c == 2 and shift != 0.0:
                rel += shift
            q_x[k, c] = rel * qx_mult[k, c]
    for c in range(3):
        q_u[0, c] -= qu0_mult[c] * u_prev[c]
    return q_x, q_u


@njit(cache=True)
def reachable(rot, normals, offsets, u_lo, u_hi, dt):  # pragma: no cover - compiled
    """(N, K) bool: the half-planes some admissible trajectory could make active.

    ``dt [Re(n_kj S_k) - sum_{i<k} |h_i|] < offset_kj + margin`` with ``S_k`` and ``h_i`` as in
    :meth:`~raven_gym.planning.cfmpc.problem.QpBuilder.reachable_rows`.
    """
    n_h, n_k = normals.shape
    out = np.empty((n_h, n_k), dtype=np.bool_)
    s = complex(0.0, 0.0)
    spread = 0.0
    for k in range(n_h):
        mx = (u_lo[k, 0] + u_hi[k, 0]) * 0.5
        my = (u_lo[k, 1] + u_hi[k, 1]) * 0.5
        s += rot[k] * complex(mx, -my)
        spread += math.hypot(u_hi[k, 0] - u_lo[k, 0], u_hi[k, 1] - u_lo[k, 1])
        for j in range(n_k):
            low = ((normals[k, j] * s).real - 0.5 * spread) * dt
            out[k, j] = low < offsets[k, j] + _PRUNE_MARGIN
    return out


@njit(cache=True)
def planar_qp(q_x, q_u, rot, normals, offsets, floor, u_lo, u_hi, c_pos, h_xy0, dt, n_rate,
              h, f, a, bl, bu, f_psi):  # pragma: no cover - compiled
    """Write this tick's condensed planar QP and the heading part's ``f``; return its row count.

    ``f = S' q_x + q_u`` (suffix sums of ``q_x`` times ``dt``, planar part rotated into the body
    frame of step ``i``); ``H[(i, a), (j, b)] = c_pos[i, j] E_ij[a, b] + h_xy0[a, i, j]`` with
    ``E_ij = R(psi_bar_j - psi_bar_i)``; ``u_0``'s box and first-move bound and the slack
    floor in ``bl, bu``; after the ``n_rate`` constant rate rows of ``a``, one row ``dt (Re,
    Im)(n_kj e^{-i psi_bar_i})`` on ``v_i`` (``i <= k``) plus ``delta_j`` for each reachable
    half-plane, its lower bound ``offset_kj``.

    Args:
        h: (2N + K, 2N + K) Hessian buffer (the slack block is constant and left alone).
        f: (2N + K,) linear cost buffer (slack part constant). a: (n_rate + N K, 2N + K) rows.
        bl, bu: (2N + K + rows,) bounds in DAQP's order (simple bounds, then rows).
        f_psi: (N,) heading part's linear cost, written.
    """
    n_h, n_k = normals.shape
    n_p = 2 * n_h
    n_w = n_p + n_k
    acc = np.zeros(3)
    for k in range(n_h - 1, -1, -1):
        for c in range(3):
            acc[c] += q_x[k, c]
        sp = complex(acc[0] * dt, acc[1] * dt) * rot[k]
        f[2 * k] = sp.real + q_u[k, 0]
        f[2 * k + 1] = sp.imag + q_u[k, 1]
        f_psi[k] = acc[2] * dt + q_u[k, 2]
    for i in range(n_h):
        for j in range(n_h):
            e = rot[i] * rot[j].conjugate() * c_pos[i, j]
            h[2 * i, 2 * j] = e.real + h_xy0[0, i, j]
            h[2 * i + 1, 2 * j + 1] = e.real + h_xy0[1, i, j]
            h[2 * i + 1, 2 * j] = e.imag
            h[2 * i, 2 * j + 1] = -e.imag
    bl[0], bl[1] = u_lo[0, 0], u_lo[0, 1]
    bu[0], bu[1] = u_hi[0, 0], u_hi[0, 1]
    for j in range(n_k):
        bl[n_p + j] = floor[j]
    rows = n_rate
    if n_k:
        keep = reachable(rot, normals, offsets, u_lo, u_hi, dt)
        for k in range(n_h):
            for j in range(n_k):
                if not keep[k, j]:
                    continue
                row = a[rows]
                for i in range(n_h):
                    if i <= k:
                        g = normals[k, j] * rot[i] * dt
                        row[2 * i] = g.real
                        row[2 * i + 1] = g.imag
                    else:
                        row[2 * i] = 0.0
                        row[2 * i + 1] = 0.0
                for jj in range(n_k):
                    row[n_p + jj] = 1.0 if jj == j else 0.0
                bl[n_w + rows] = offsets[k, j]
                rows += 1
    return rows


@njit(cache=True)
def relative_states(rot, inputs, dt):  # pragma: no cover - compiled
    """(N, 3) model rollout ``x~_1..x~_N`` of ``inputs`` (N, 3): ``dt sum_{i<k} B_i u_i``."""
    n_h = inputs.shape[0]
    out = np.empty((n_h, 3))
    acc = np.zeros(3)
    for k in range(n_h):
        w = complex(inputs[k, 0], inputs[k, 1]) * rot[k].conjugate()  # world frame
        acc[0] += w.real
        acc[1] += w.imag
        acc[2] += inputs[k, 2]
        for c in range(3):
            out[k, c] = acc[c] * dt
    return out


@njit(cache=True)
def condensed_z(rot, w_p, w_psi, dt):  # pragma: no cover - compiled
    """``z = (x~, u, delta)`` of the sparse layout from the two condensed parts' solutions.

    ``w_p = (v_0, .., v_{N-1}, delta)`` (2N + K), ``w_psi = (w_z,0..w_z,N-1)`` (N); the states
    are the model rollout of the inputs.
    """
    n_h = w_psi.shape[0]
    n_k = w_p.shape[0] - 2 * n_h
    z = np.empty(6 * n_h + n_k)
    u = np.empty((n_h, 3))
    for k in range(n_h):
        u[k, 0], u[k, 1], u[k, 2] = w_p[2 * k], w_p[2 * k + 1], w_psi[k]
    x = relative_states(rot, u, dt)
    for k in range(n_h):
        for c in range(3):
            z[3 * k + c] = x[k, c]
            z[3 * n_h + 3 * k + c] = u[k, c]
    for j in range(n_k):
        z[6 * n_h + j] = w_p[2 * n_h + j]
    return z


@njit(cache=True)
def project_steps(inputs, u_prev, rate_lo, rate_hi, box):  # pragma: no cover - compiled
    """``clip_box(u_prev + sum_{i<=k} clip(u_i - u_{i-1}, rate_lo_i, rate_hi_i))`` (fresh)."""
    n_h = inputs.shape[0]
    out = np.empty((n_h, 3))
    for c in range(3):
        acc = 0.0
        prev = u_prev[c]
        for k in range(n_h):
            acc += min(max(inputs[k, c] - prev, rate_lo[k, c]), rate_hi[k, c])
            prev = inputs[k, c]
            out[k, c] = min(max(acc + u_prev[c], box[0, c]), box[1, c])
    return out


@njit(cache=True)
def solved_plan(z, x0, u_prev, rate_lo, rate_hi, box):  # pragma: no cover - compiled
    """``(inputs (N, 3), states (N+1, 3), slack (K,))`` of a solved ``z``: the inputs projected
    onto the bounds (:func:`project_steps`), the world states ``x0 + x~_k`` (row 0 the measured
    state) and ``max(delta, 0)``."""
    n_h = rate_lo.shape[0]
    n_k = z.shape[0] - 6 * n_h
    inputs = project_steps(z[3 * n_h : 6 * n_h].reshape(n_h, 3), u_prev, rate_lo, rate_hi, box)
    states = np.empty((n_h + 1, 3))
    for c in range(3):
        states[0, c] = x0[c]
    for k in range(n_h):
        for c in range(3):
            states[k + 1, c] = z[3 * k + c] + x0[c]
    slack = np.empty(n_k)
    for j in range(n_k):
        slack[j] = max(z[6 * n_h + j], 0.0)
    return inputs, states, slack
