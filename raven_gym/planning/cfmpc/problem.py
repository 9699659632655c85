"""The cf-MPC quadratic program: layout, per-tick data and the assembled (unsolved) QP.

Model (state ``x = (p_x, p_y, psi)`` world [m, m, rad], input ``u = (v_x, v_y, w_z)`` body frame
[m/s, m/s, rad/s], forward Euler with ``dt = dt_mpc``)::

    p_{k+1}   = p_k + dt R(psi_bar_k) (v_x, v_y)_k
    psi_{k+1} = psi_k + dt w_z,k                         k = 0..N-1

The rotation is evaluated at a fixed *nominal heading* ``psi_bar_k`` (zeroth-order
linearisation in psi: the first-order term ``dR/dpsi (psi - psi_bar) v_bar`` is dropped, which
keeps the QP free of a nominal input guess and is exact whenever the heading follows the
nominal one). ``psi_bar_0`` is the measured heading, so the first move, the one that is sent,
is rotated exactly. For ``k >= 1`` ``psi_bar_k`` is the reference heading rate-limited from the
measured heading, ``psi_bar_k = psi_0 + clip(psi_ref,k - psi_0, lo_k, hi_k)`` with ``[lo_k, hi_k]``
the heading change reachable by ``t = k dt`` under the yaw-rate box and yaw-acceleration bound.

QP over ``z = (x~_1..x~_N, u_0..u_{N-1}, delta_1..delta_K)`` (``n = 6N + K`` variables; states
relative to the measured state, ``x~_k = x_k - x_0``)::

    min  sum_{k=1}^{N} w_k [q_pos |p_k - p_ref,k|^2 + q_psi (psi_k - psi_ref,k)^2]
         + sum_k sum_i r_u,i (u_k,i - u_ff,k,i)^2 + sum_k sum_i r_du,i (u_k,i - u_{k-1},i)^2
         + sum_j (slack_linear delta_j + slack_quadratic delta_j^2)
    s.t. dynamics above                               (3N equalities)
         u_min <= u_k <= u_max                        (3N)
         |u_0 - u_prev| <= du_max ctrl_dt             (3;  the first move is one tick later)
         |u_k - u_{k-1}| <= du_max dt,  k >= 1        (3N - 3)
         n_kj . (p_k - o_j) >= R_j - delta_j          (N K; k = 1..N)
         delta_j >= delta_min_j >= 0                  (K)

with ``w_k = 1`` and ``w_N = q_terminal``, ``u_{-1} = u_prev`` (the previous command clipped
into the box), ``n_kj`` the unit vector from obstacle centre ``o_j`` to the reference point
``k`` and ``u_ff`` the feed-forward input that moves the model exactly along the reference
(body-frame finite differences, clipped to the input box). Weighting ``u - u_ff`` rather than
``u`` makes a feasible reference an exact zero-cost solution (no steady-state lag). One slack
per obstacle with a large exact penalty keeps the QP feasible; at the optimum ``delta_j`` is the
largest violation of obstacle ``j``'s half-planes. An obstacle with ``R_j = 0`` imposes nothing
(its half-planes are switched off).

Two facts about this QP are *implied* by its constraints and used by the solvers; neither
changes the solution:

* ``delta_min_j`` (:meth:`QpBuilder.fill`): input ``i`` lies in the interval
  ``I_i = [u_prev - r_i, u_prev + r_i] ∩ [u_min, u_max]``, ``r_i = du_max (ctrl_dt + i dt)``
  (rate bounds chained from ``u_prev``), so the half-plane violation no admissible input can
  avoid bounds ``delta_j`` from below. It is evaluated on the first ``FLOOR_STEPS`` steps
  (exact at ``k = 1``, a relaxation after).
* Reachability (:meth:`QpBuilder.reachable_rows`): with ``I_i = m_i ± h_i``,
  ``n_kj . p~_k >= dt [Re(n_kj S_k) - sum_{i<k} |h_i|]``, ``S_k = sum_{i<k} e^{-i psi_bar_i}
  (m_x,i - i m_y,i)``, for every admissible input sequence. A half-plane whose right-hand side
  lies below that bound holds for every admissible trajectory with ``delta_j = 0``: it is
  inactive and may be dropped.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import qpsolvers
import scipy.sparse as sp

from raven_gym.config import MpcConfig
from raven_gym.planning.cfmpc import kernels

__all__ = ["FLOOR_STEPS", "NO_BOUND", "OsqpForm", "QpBuilder", "QpLayout", "QpProblem",
           "TickData"]

#: Bounds at or beyond this magnitude are absent (OSQP's and DAQP's infinity).
NO_BOUND = 1.0e30
#: Steps ``k = 1..F`` whose unavoidable half-plane violation bounds each slack from below.
FLOOR_STEPS = 3


@dataclass(frozen=True)
class OsqpForm:
    """The QP in OSQP's form ``min 1/2 z'Pz + q'z  s.t.  l <= A z <= u``.

    Attributes:
        P: (n, n) upper triangle of the cost Hessian, CSC with the fixed pattern.
        q: (n,) linear cost.
        A: (m, n) constraint matrix, CSC with the fixed pattern (explicit zeros kept); rows as
            in :class:`QpLayout`.
        l: (m,) lower bounds (``-1e30`` where none).
        u: (m,) upper bounds (``+1e30`` where none).
    """

    P: sp.csc_matrix
    q: np.ndarray
    A: sp.csc_matrix
    l: np.ndarray
    u: np.ndarray


@dataclass(frozen=True)
class QpProblem:
    """One cf-MPC QP, built but not solved (see the module docstring for the math).

    Textbook form ``min 1/2 z'Pz + q'z  s.t.  G z <= h,  A z = b,  lb <= z <= ub`` with
    ``z = (x~_1..x~_N, u_0..u_{N-1}, delta)``; ``osqp`` holds the same problem in OSQP's form.

    Attributes:
        P: (n, n) symmetric cost Hessian, n = 6N + K.
        q: (n,) linear cost.
        G: (2 (3N) + N_c, n) inequalities: rate bounds (both sides) and the N_c collision
            half-planes (N_c = N K, or fewer when built with ``prune=True``).
        h: their right-hand sides.
        A: (3N, n) dynamics equalities.
        b: (3N,) their right-hand sides (zero: the states are relative to the measured one).
        lb, ub: (n,) variable bounds (input box, ``delta >= delta_min``; states unbounded).
        osqp: the same QP (all N K half-planes) as :class:`OsqpForm`.
        states_index, inputs_index, slack_index: slices of ``z`` holding ``x~_1..x~_N`` (3N),
            ``u_0..u_{N-1}`` (3N) and ``delta`` (K), each stored row-major (step, component).
    """

    P: sp.csc_matrix
    q: np.ndarray
    G: sp.csc_matrix
    h: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    osqp: OsqpForm
    states_index: slice
    inputs_index: slice
    slack_index: slice

    def to_qpsolvers(self, dense: bool = False) -> qpsolvers.Problem:
        """The textbook form as a :class:`qpsolvers.Problem` (dense arrays if ``dense``)."""
        if dense:
            return qpsolvers.Problem(
                self.P.toarray(), self.q, self.G.toarray(), self.h, self.A.toarray(), self.b,
                self.lb, self.ub,
            )
        return qpsolvers.Problem(self.P, self.q, self.G, self.h, self.A, self.b, self.lb, self.ub)


class TickData(NamedTuple):
    """The data of one tick's QP that vary (unscaled), computed by :meth:`QpBuilder.fill`.

    Attributes:
        x0: (3,) measured state.
        u_prev: (3,) previous command clipped into the input box.
        rot: (N,) complex ``exp(-i psi_bar_k)``.
        normals: (N, K) complex unit normals ``n_kj = n_x + i n_y``.
        offsets: (N, K) right-hand sides: ``n_kj . p~_k + delta_j >= offsets_kj``, i.e.
            ``R_j + n_kj . (o_j - p_0)``; ``-1e30`` for an obstacle with ``R_j = 0``.
        floor: (K,) implied slack lower bounds ``delta_min >= 0``.
        q_x: (N, 3) linear cost of the relative states ``x~_1..x~_N``.
        q_u: (N, 3) linear cost of the inputs.
        u_lo, u_hi: (N, 3) the interval of each input reachable from ``u_prev``
            (box and rate bounds chained from ``u_prev``); row 0 is ``u_0``'s box and
            first-move bound.
    """

    x0: np.ndarray
    u_prev: np.ndarray
    rot: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    floor: np.ndarray
    q_x: np.ndarray
    q_u: np.ndarray
    u_lo: np.ndarray
    u_hi: np.ndarray


def csc_with_zeros(rows: np.ndarray, cols: np.ndarray, vals: np.ndarray,
                   shape: tuple[int, int]) -> tuple[sp.csc_matrix, np.ndarray]:
    """CSC matrix from COO triplets *without* dropping zeros, and the COO -> CSC positions.

    Returns ``(M, pos)`` with ``M.data[pos[e]]`` the value of triplet ``e``; scipy's converters
    may drop explicit zeros, which would change a fixed sparsity pattern.
    """
    order = np.lexsort((rows, cols))  # column-major, rows sorted within a column
    r, c = rows[order], cols[order]
    if r.size and np.any((np.diff(c) == 0) & (np.diff(r) == 0)):
        raise AssertionError("duplicate entry in the QP sparsity pattern")
    indptr = np.zeros(shape[1] + 1, dtype=np.int64)
    np.cumsum(np.bincount(c, minlength=shape[1]), out=indptr[1:])
    mat = sp.csc_matrix((vals[order].astype(np.float64), r, indptr), shape=shape)
    pos = np.empty_like(order)
    pos[order] = np.arange(order.size)
    return mat, pos


class QpLayout:
    """Index bookkeeping of the sparse QP for horizon ``N`` and ``K`` obstacles (built once).

    Columns: states ``[0, 3N)``, inputs ``[3N, 6N)``, slacks ``[6N, 6N + K)``. Rows of the OSQP
    constraint matrix: dynamics ``[0, 3N)``, input box ``[3N, 6N)``, rate ``[6N, 9N)``,
    collision ``[9N, 9N + NK)`` (row ``9N + (k-1) K + j`` for step ``k``), slack
    ``[9N + NK, 9N + NK + K)``. ``A_pattern`` holds every entry that can ever be nonzero, with
    the per-tick ones at their largest magnitude (``dt`` for the rotation, 1 for a normal).
    """

    def __init__(self, horizon: int, num_obstacles: int, dt: float) -> None:
        n_h, n_k = horizon, num_obstacles
        self.N, self.K = n_h, n_k
        self.n = 6 * n_h + n_k
        self.m = 9 * n_h + n_h * n_k + n_k
        self.x = slice(0, 3 * n_h)
        self.uu = slice(3 * n_h, 6 * n_h)
        self.d = slice(6 * n_h, 6 * n_h + n_k)
        self.dyn = slice(0, 3 * n_h)
        self.box = slice(3 * n_h, 6 * n_h)
        self.rate = slice(6 * n_h, 9 * n_h)
        self.coll = slice(9 * n_h, 9 * n_h + n_h * n_k)
        self.slack = slice(9 * n_h + n_h * n_k, self.m)

        k = np.arange(n_h)
        ucol = 3 * n_h + 3 * k  # column of u_k,0
        blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        sizes: list[int] = []

        def add(rows: np.ndarray, cols: np.ndarray, vals: np.ndarray | float) -> int:
            """Append triplets; return the offset of the first one."""
            start = sum(sizes)
            rows, cols = np.asarray(rows, np.int64), np.asarray(cols, np.int64)
            blocks.append((rows, cols, np.broadcast_to(np.asarray(vals, np.float64), rows.shape)))
            sizes.append(rows.size)
            return start

        j3 = np.arange(3 * n_h)
        add(j3, j3, 1.0)  # +x_{k+1}
        add(j3[3:], j3[:-3], -1.0)  # -x_k for k >= 1 (x_0 is data)
        b00 = add(3 * k, ucol, dt)  # -dt R(psi_bar_k) on (v_x, v_y), placeholders dt
        b01 = add(3 * k, ucol + 1, dt)
        b10 = add(3 * k + 1, ucol, dt)
        b11 = add(3 * k + 1, ucol + 1, dt)
        add(3 * k + 2, ucol + 2, -dt)
        add(3 * n_h + j3, 3 * n_h + j3, 1.0)  # input box
        add(6 * n_h + j3, 3 * n_h + j3, 1.0)  # rate: +u_k
        add(6 * n_h + j3[3:], 3 * n_h + j3[:-3], -1.0)  # rate: -u_{k-1}
        kk, jj = np.meshgrid(k, np.arange(n_k), indexing="ij")  # (N, K)
        crow = (9 * n_h + kk * n_k + jj).ravel()
        nx = add(crow, 3 * kk.ravel(), 1.0)  # n_kj,x on p_x of x_{k+1} (placeholder |n| = 1)
        ny = add(crow, 3 * kk.ravel() + 1, 1.0)  # n_kj,y on p_y
        add(crow, 6 * n_h + jj.ravel(), 1.0)  # +delta_j
        add(9 * n_h + n_h * n_k + np.arange(n_k), 6 * n_h + np.arange(n_k), 1.0)  # delta >= floor

        rows = np.concatenate([b[0] for b in blocks])
        cols = np.concatenate([b[1] for b in blocks])
        vals = np.concatenate([b[2] for b in blocks])
        self.A_pattern, pos = csc_with_zeros(rows, cols, vals, (self.m, self.n))
        #: Magnitude bound of every entry of A (the per-tick ones at their largest).
        self.A_nominal = self.A_pattern.data.copy()
        #: Column index of every stored entry of A (CSC order); rows are A_pattern.indices.
        self.A_cols = np.repeat(np.arange(self.n), np.diff(self.A_pattern.indptr))
        #: (N, 4) CSC positions of the rotation entries (b00, b01, b10, b11) of step k.
        self.pos_rot = np.stack([pos[b : b + n_h] for b in (b00, b01, b10, b11)], axis=1)
        #: (N, 2K) CSC positions of (n_x, n_y) of obstacle j at step k, interleaved as the
        #: float64 view of the complex (N, K) normals.
        self.pos_n = np.stack([pos[nx : nx + n_h * n_k].reshape(n_h, n_k),
                               pos[ny : ny + n_h * n_k].reshape(n_h, n_k)],
                              axis=2).reshape(n_h, 2 * n_k)


class QpBuilder:
    """Everything about the QP that is fixed by the configuration, and the per-tick fill.

    Args:
        config: MPC parameters.
        num_obstacles: K.
        ctrl_dt: control tick [s] (the first move's rate bound is ``du_max * ctrl_dt``).

    Attributes (all constant): ``layout`` (:class:`QpLayout`), ``u_min``, ``u_max`` (3,),
    ``box`` (2, 3) both stacked, ``du_first`` (3,) first-move rate bound, ``du_step`` (3,)
    rate bound between MPC steps,
    ``rate_lo`` / ``rate_hi`` (N, 3) bounds of each step ``u_k - u_{k-1}`` (row 0: first move),
    ``stage_weights`` (N, 3) ``w_k (q_pos, q_pos, q_psi)``, ``r_u``, ``r_du`` (3,),
    ``P_upper`` / ``P_full`` the cost Hessian (CSC), ``reach`` (N, 3) half-widths ``r_i`` of the
    reachable input intervals around ``u_prev``.
    """

    def __init__(self, config: MpcConfig, num_obstacles: int, ctrl_dt: float) -> None:
        self.config = config
        n_h, n_k, dt = config.horizon, num_obstacles, config.dt
        self.N, self.K, self.dt = n_h, n_k, dt
        self.layout = QpLayout(n_h, n_k, dt)
        self.u_min = np.asarray(config.u_min, dtype=np.float64)
        self.u_max = np.asarray(config.u_max, dtype=np.float64)
        du = np.asarray(config.du_max, dtype=np.float64)
        self.du_first = du * ctrl_dt
        self.du_step = du * dt
        self.reach = self.du_first + self.du_step * np.arange(n_h)[:, None]  # (N, 3)
        #: (N, 3) bounds of each input step ``u_k - u_{k-1}`` (row 0: the first move).
        self.rate_hi = np.vstack([self.du_first, np.broadcast_to(self.du_step, (n_h - 1, 3))])
        self.rate_lo = -self.rate_hi
        stage = np.array([config.q_pos, config.q_pos, config.q_psi])
        self.stage_weights = np.tile(stage, (n_h, 1))
        self.stage_weights[-1] *= config.q_terminal
        self.r_u = np.asarray(config.r_u, dtype=np.float64)
        self.r_du = np.asarray(config.r_du, dtype=np.float64)
        self.P_upper, self.P_full = self._hessian()
        self.box = np.ascontiguousarray(np.stack([self.u_min, self.u_max]))
        self._params = np.array([dt, config.u_min[2], config.u_max[2], 1.0 / config.du_max[2],
                                 config.du_max[2]], dtype=np.float64)
        self._qx_mult = -2.0 * self.stage_weights  # times (x_ref,k - x_0)
        self._qu_mult = -2.0 * self.r_u / dt  # times the clipped reference step
        self._qu0_mult = 2.0 * self.r_du  # times u_prev (rate term of u_0)
        self._still = np.zeros((num_obstacles, 2))  # the velocities of static obstacles

    def _hessian(self) -> tuple[sp.csc_matrix, sp.csc_matrix]:
        """Constant cost Hessian: (upper triangle, full symmetric), ``1/2 z'Pz`` convention."""
        lay, n_h = self.layout, self.N
        n_terms = np.full((n_h, 1), 2.0)  # u_k sits in the rate terms k and k+1 ...
        n_terms[-1] = 1.0  # ... except u_{N-1}
        diag = np.concatenate([
            2.0 * self.stage_weights.ravel(),
            (2.0 * self.r_u + 2.0 * self.r_du * n_terms).ravel(),
            np.full(self.K, 2.0 * self.config.slack_quadratic),
        ])
        idx = np.arange(lay.n)
        off_r = 3 * n_h + np.arange(3 * n_h - 3)  # u_{k-1,i}
        off_c = off_r + 3  # u_{k,i}
        off_v = np.tile(-2.0 * self.r_du, n_h - 1)
        upper, _ = csc_with_zeros(np.concatenate([idx, off_r]), np.concatenate([idx, off_c]),
                                  np.concatenate([diag, off_v]), (lay.n, lay.n))
        full, _ = csc_with_zeros(np.concatenate([idx, off_r, off_c]),
                                 np.concatenate([idx, off_c, off_r]),
                                 np.concatenate([diag, off_v, off_v]), (lay.n, lay.n))
        return upper, full

    # ------------------------------------------------------------------------------ per tick

    def fill(self, x0: np.ndarray, ref: np.ndarray, centers: np.ndarray, radii: np.ndarray,
             u_prev: np.ndarray, velocities: np.ndarray | None = None,
             lin: np.ndarray | None = None) -> TickData:
        """This tick's data from checked float64 arrays (one compiled call).

        Args:
            x0: (3,) measured state. ref: (N+1, 3) reference states. centers: (K, 2) C-ordered.
            radii: (K,) >= 0. u_prev: (3,) previous command. velocities: (K, 2) C-ordered
            predicted obstacle velocities [m/s] (``None``: static). lin: (N+1, 3) the
            points a moving obstacle's half-plane normals point to (``None``: ``ref``). All
            finite.

        With velocities, the half-planes of a moving obstacle at step k (time ``(k + 1) dt``)
        are about its centre predicted at constant velocity, ``c_kj = o_j + (k + 1) dt v_j``,
        with the normal from ``c_kj`` to ``lin_{k+1}`` (the previous plan's state: a
        linearisation about the trajectory in progress, which lets the robot pass behind or
        in front of the obstacle as its plan does) and the offset
        ``n_kj . (c_kj - x_0) + R_j``.

        ``u_prev`` is clipped into the box first (a previous command outside it would make the
        box and the first-move bound infeasible). The heading envelope ``[lo_k, hi_k]``: the
        yaw rate starts at ``u_prev[2]`` and moves at most ``a = du_max[2]`` per second towards
        ``w_min`` or ``w_max`` (ramp, then cruise), ``w_b t + t_m (w0 - w_b +- a t_m / 2)``,
        ``t_m = min(t, t_ramp)``. The slack floor ``delta_min_j``: ``n_kj . p~_k = dt sum_{i<k}
        Re(n_kj e^{-i psi_bar_i}) v_x,i + Im(...) v_y,i`` is at most the sum of each input
        interval's best end (the rate coupling between steps dropped), so ``max_k (offset_kj -
        that)^+`` over the first ``FLOOR_STEPS`` steps bounds ``delta_j`` from below without
        changing the optimum (with the robot inside an inflated circle the exact penalty's
        large multiplier then sits on the slack's own bound).
        """
        (u_prev, rot, normals, offsets, floor, q_x, q_u, u_lo, u_hi) = kernels.fill_tick(
            x0, ref, centers, radii, u_prev, self.box, self.reach, self._qx_mult,
            self._qu_mult, self._qu0_mult, self._params, FLOOR_STEPS,
            self._still if velocities is None else velocities, ref if lin is None else lin)
        return TickData(x0, u_prev, rot, normals, offsets, floor, q_x, q_u, u_lo, u_hi)

    def reachable_rows(self, tick: TickData) -> np.ndarray:
        """(N, K) bool: the half-planes some admissible trajectory could make active.

        ``False`` marks a half-plane that holds for every input sequence within the box and the
        chained rate bounds (module docstring), so dropping it leaves the QP's solution
        unchanged. Conservative: ``True`` does not mean the row is active.
        """
        return kernels.reachable(tick.rot, tick.normals, tick.offsets, tick.u_lo, tick.u_hi,
                                 self.dt)

    # ------------------------------------------------------------------------------ assemble

    def constant_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(l, u)`` (m,) of the OSQP form with the rows that never change filled in: the
        input box ``u_min <= u_k <= u_max`` and the rate bounds ``|u_k - u_{k-1}| <= du_max dt``
        (the first-move, collision and slack rows are 0, for the caller to set)."""
        lay, n_h = self.layout, self.N
        lo = np.zeros(lay.m)
        hi = np.zeros(lay.m)
        lo[lay.box] = np.tile(self.u_min, n_h)
        hi[lay.box] = np.tile(self.u_max, n_h)
        lo[lay.rate] = np.tile(-self.du_step, n_h)
        hi[lay.rate] = np.tile(self.du_step, n_h)
        return lo, hi

    def assemble(self, tick: TickData, prune: bool = False) -> QpProblem:
        """Both forms of the QP from one tick's data (fresh arrays).

        ``prune=True`` leaves out of ``G, h`` the half-planes :meth:`reachable_rows` proves
        inactive (the OSQP form always holds all of them).
        """
        lay, n_h, n_k = self.layout, self.N, self.K
        q = np.empty(lay.n)
        q[lay.x] = tick.q_x.ravel()
        q[lay.uu] = tick.q_u.ravel()
        q[lay.d] = self.config.slack_linear
        ax = lay.A_nominal.copy()
        c, s = tick.rot.real, tick.rot.imag  # rot = cos - i sin
        ax[lay.pos_rot] = self.dt * np.stack([-c, -s, s, -c], axis=1)  # -dt R(psi_bar)
        ax[lay.pos_n] = tick.normals.view(np.float64)
        a_osqp = lay.A_pattern.copy()
        a_osqp.data = ax
        lo, hi = self.constant_bounds()
        r0 = lay.rate.start
        lo[r0 : r0 + 3] = tick.u_prev - self.du_first
        hi[r0 : r0 + 3] = tick.u_prev + self.du_first
        lo[lay.coll] = tick.offsets.ravel()
        hi[lay.coll] = NO_BOUND
        lo[lay.slack] = tick.floor
        hi[lay.slack] = NO_BOUND
        a_csr = a_osqp.tocsr()
        a_rate = a_csr[lay.rate]
        a_coll = a_csr[lay.coll]
        h_coll = -lo[lay.coll]
        if prune and n_k:
            keep = np.flatnonzero(self.reachable_rows(tick).ravel())
            a_coll = a_coll[keep]
            h_coll = h_coll[keep]
        g = sp.vstack([a_rate, -a_rate, -a_coll], format="csc")
        h = np.concatenate([hi[lay.rate], -lo[lay.rate], h_coll])
        lb = np.full(lay.n, -np.inf)
        ub = np.full(lay.n, np.inf)
        lb[lay.uu] = lo[lay.box]
        ub[lay.uu] = hi[lay.box]
        lb[lay.d] = lo[lay.slack]
        form = OsqpForm(P=self.P_upper.copy(), q=q.copy(), A=a_osqp, l=lo, u=hi)
        return QpProblem(
            P=self.P_full.copy(), q=q, G=g, h=h,
            A=sp.csc_matrix(a_csr[lay.dyn]), b=np.zeros(3 * n_h), lb=lb, ub=ub,
            osqp=form, states_index=lay.x, inputs_index=lay.uu, slack_index=lay.d,
        )
