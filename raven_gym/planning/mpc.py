"""Collision-free MPC (cf-MPC): an LTV quadratic program that tracks the DAVG reference.

Model (state ``x = (p_x, p_y, psi)`` world [m, m, rad], input ``u = (v_x, v_y, w_z)`` body frame
[m/s, m/s, rad/s], forward Euler with ``dt = dt_mpc``)::

    p_{k+1}   = p_k + dt R(psi_bar_k) (v_x, v_y)_k
    psi_{k+1} = psi_k + dt w_z,k                         k = 0..N-1

The rotation is evaluated at a fixed *nominal heading* ``psi_bar_k`` (zeroth-order
linearisation in psi; the first-order term ``dR/dpsi (psi - psi_bar) v_bar`` is dropped, which
keeps the QP free of a nominal input guess and is exact whenever the heading follows the
nominal one). ``psi_bar_0`` is the measured heading, so the first move, the one that is sent,
is rotated exactly. For ``k >= 1`` ``psi_bar_k`` is the reference heading rate-limited from the
measured heading, ``psi_bar_k = psi_0 + clip(psi_ref,k - psi_0, k dt w_min, k dt w_max)``: equal
to the reference heading once the robot tracks it (DESIGN §3 "linearised about the reference
headings") but not a heading the robot cannot reach while it is still turning onto the path.

QP over ``z = (x_1..x_N, u_0..u_{N-1}, delta_1..delta_K)`` (``n = 6N + K`` variables)::

    min  sum_{k=1}^{N} w_k [q_pos |p_k - p_ref,k|^2 + q_psi (psi_k - psi_ref,k)^2]
         + sum_k sum_i r_u,i (u_k,i - u_ff,k,i)^2 + sum_k sum_i r_du,i (u_k,i - u_{k-1},i)^2
         + sum_j (slack_linear delta_j + slack_quadratic delta_j^2)
    s.t. dynamics above                               (3N equalities, x_0 = measured state)
         u_min <= u_k <= u_max                        (3N)
         |u_0 - u_prev| <= du_max ctrl_dt             (3;  the first move is one tick later)
         |u_k - u_{k-1}| <= du_max dt,  k >= 1        (3N - 3)
         n_kj . (p_k - o_j) >= R_j - delta_j          (N K; k = 1..N)
         delta_j >= delta_min_j >= 0                  (K)

with ``w_k = 1`` and ``w_N = q_terminal``, ``u_{-1} = u_prev``, ``n_kj`` the unit vector from
obstacle centre ``o_j`` to the reference point ``k`` (the paper's linearised collision constraint
with ``V_kj`` taken along the reference) and ``u_ff`` the feed-forward input that moves the model
exactly along the reference (body-frame finite differences, clipped to the input box). Weighting
``u - u_ff`` rather than ``u`` makes a feasible reference an exact zero-cost solution, so there is
no steady-state lag. One slack per obstacle with a large exact penalty keeps the QP feasible;
at the optimum ``delta_j`` is the largest violation of obstacle ``j``'s half-planes.
``delta_min_j`` is an *implied* bound (:meth:`CfMpc._slack_floor`): the violation of the first
``_FLOOR_STEPS`` half-planes that no input within the box and the rate bounds chained from
``u_prev`` can avoid (exact at ``k = 1``, a relaxation after), so it never changes the QP's
solution, only how ADMM gets there. Without it, a robot already inside an inflated circle
(measurement noise, a radius that just grew, the locomotion lag cutting an arc) makes the exact
penalty's multiplier, ~10^3, travel from the k = 1 half-plane through the dynamics into the
active first-move rate bound, and OSQP crawls (hundreds to thousands of iterations); with the
floor that multiplier sits on the slack's own bound row. On ticks recorded inside RavenMeta-v0
this halves the mean iteration count (81 -> 37 with constant radii, 181 -> 73 with random
radii every step) at the same solution.

Three backends share one data fill (:meth:`CfMpc._fill`, numpy only, no Python loop over the
horizon; planar vectors as complex numbers so that a rotation or all N K normals are one call):

* ``solver="osqp"``: OSQP's own API. ``setup`` runs once in the constructor on a fixed sparsity
  pattern that holds every entry that can ever be nonzero (so an entry that happens to be 0.0
  keeps its slot); each tick updates ``q, l, u`` and the values of ``A`` (``P`` is constant;
  an ``A`` update costs one KKT refactorisation) and warm-starts from the previous solution.
  OSQP's own Ruiz scaling is off: the QP is equilibrated once, in the constructor, as
  ``z = D z'``, rows scaled by ``E`` and the cost by ``c`` (OSQP's recipe, 3 passes, computed
  on the magnitude bounds of the per-tick entries: ``dt`` for the rotation, 1 for the unit
  normals), and the fill writes the scaled values straight into fixed buffers. That saves the
  per-tick re-equilibration and keeps the warm start, which OSQP holds in scaled coordinates,
  consistent from tick to tick; on closed-loop ticks OSQP converges in 15 iterations median
  instead of 25, and ~5x closer to daqp at the same tolerances. ``eps_abs``/``eps_rel`` therefore
  apply to the equilibrated problem. Other settings are explicit: ``max_iter`` and ``polishing``
  (default off) from the config; ``adaptive_rho_interval = 15`` (a fixed iteration count, never
  OSQP's time-based choice, so results are bit-for-bit reproducible); ``check_termination = 5``.
* ``solver="daqp-native"``: the *condensed* QP (states eliminated, ``x~ = S u``; ``3N + K``
  variables, 63 at N = 20, K = 3) through DAQP's own API (:class:`daqp.Model`, set up once,
  updated each tick and warm-started from the previous working set); see :class:`_Condensed`
  for the closed forms of ``H = S' P_x S + P_u``, ``f = S' q_x + q_u`` and the dense collision
  rows. Same data fill, same result contract; the predicted states are the model rollout of
  the solved inputs. DAQP's own tolerances (primal 1e-6) apply, ``max_iter`` caps its
  iterations; ``eps_abs``/``eps_rel``/``polishing`` are OSQP's and unused here.
* any ``qpsolvers`` solver (``"daqp"``, ``"qpsolvers:osqp"``, ...): :meth:`CfMpc.build_qp` in
  textbook form ``min 1/2 z'Pz + q'z  s.t.  Gz <= h, Az = b, lb <= z <= ub``, re-solved each
  tick with the previous solution as ``initvals``.

:meth:`CfMpc.solve` never raises for a runtime failure: when the solver does not return a usable
solution it reuses the shifted previous plan (``"fallback_shifted"``, if one is younger than
``max_plan_age``) or brakes towards zero within the rate bounds (``"fallback_brake"``). Every
returned plan is projected onto the input box and rate bounds (the projection moves a converged
solution by at most the solver tolerance). Predicted states are the QP's own (the model holds
to the solver tolerance); a fallback plan's states are the model rollout of its inputs.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import NamedTuple

import daqp
import numpy as np
import osqp
import qpsolvers
import scipy.sparse as sp

from raven_gym._validation import require_array, require_int, require_positive
from raven_gym.config import MpcConfig
from raven_gym.planning.reference import Reference

__all__ = [
    "MPC_STATUSES",
    "CfMpc",
    "MpcResult",
    "OsqpForm",
    "QpProblem",
]

#: Every value of :attr:`MpcResult.status`.
MPC_STATUSES = ("solved", "solved_inaccurate", "fallback_shifted", "fallback_brake")

_NATIVE = "osqp"
_DAQP_NATIVE = "daqp-native"  # condensed QP through DAQP's own API (_Condensed)
_DAQP_OPTIMAL = 1  # daqp exitflag of an optimal solution
_QPSOLVERS_PREFIX = "qpsolvers:"
# Fixed rho-adaptation interval (iterations). OSQP can also pick it from the measured setup
# time (interval 0), which would make results depend on the machine's load. 15 on the
# equilibrated QP: closed-loop ticks converge in 15 iterations median (25 gave a second mode at
# 25-30, ticks that converge right after the first rho update), and no max_iter on 60
# unrelated random QPs in a row (25 gave 2).
_ADAPTIVE_RHO_INTERVAL = 15
# Convergence check every 5 iterations (OSQP's default is 25): a warm-started tick typically
# converges in 10-20 iterations, and a check costs far less than the iterations it saves.
_CHECK_TERMINATION = 5
# Native path: OSQP's own Ruiz scaling is off (it would re-run on every matrix update, ~20 us a
# tick, and re-scaling each tick also skews the warm start, which OSQP keeps in scaled
# coordinates). The QP is instead equilibrated once in the constructor, on magnitude bounds of
# the per-tick entries (|cos|, |sin|, |n| <= 1), with this many passes (3 converge as well as 15
# on the closed-loop ticks and a little better on unrelated random QPs):
_EQUILIBRATION_PASSES = 3
_MIN_SCALING = 1.0e-4  # OSQP's bounds on a single scaling factor
_MAX_SCALING = 1.0e4
# Ruiz passes of the qpsolvers "osqp" route (OSQP set up from scratch every tick).
_QPSOLVERS_SCALING = 3
_OSQP_SOLVED = osqp.SolverStatus.OSQP_SOLVED
_OSQP_SOLVED_INACCURATE = osqp.SolverStatus.OSQP_SOLVED_INACCURATE
# Below this distance [m] the direction from an obstacle centre to a reference point is
# undefined; the constraint normal then points from the centre to the robot instead.
_NORMAL_EPS = 1.0e-9
_TWO_PI = 2.0 * math.pi
_OSQP_INF = 1.0e30  # OSQP_INFTY: bounds at or beyond it are treated as absent
# Steps k = 1..F whose unavoidable half-plane violation bounds the slack from below (see
# CfMpc._slack_floor); the relaxation is exact at k = 1 and loosens with k.
_FLOOR_STEPS = 3
_OK_STATUSES = ("solved", "solved_inaccurate")
_NO_CENTERS = np.zeros((0, 2))


@dataclass(frozen=True)
class MpcResult:
    """Outcome of one :meth:`CfMpc.solve`.

    Attributes:
        command: (3,) body-frame command ``(v_x [m/s], v_y [m/s], w_z [rad/s])`` to send now
            (``inputs[0]``).
        states: (N+1, 3) predicted world ``(x, y, psi)``; row 0 is the measured state.
        inputs: (N, 3) planned inputs, within the input box and the rate bounds.
        slack: (K,) obstacle slacks ``delta_j >= 0`` [m] (solved), or the largest half-plane
            violation of the fallback plan (fallback).
        status: one of :data:`MPC_STATUSES`.
        ok: the QP was solved (``"solved"`` or ``"solved_inaccurate"``).
        iterations: solver iterations (0 when the backend does not report them).
        solver_status: the backend's own status text (for diagnostics).
    """

    command: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    slack: np.ndarray
    status: str
    ok: bool
    iterations: int
    solver_status: str


@dataclass(frozen=True)
class OsqpForm:
    """The QP in OSQP's form ``min 1/2 z'Pz + q'z  s.t.  l <= A z <= u``.

    Attributes:
        P: (n, n) upper triangle of the cost Hessian, CSC with the fixed pattern.
        q: (n,) linear cost.
        A: (m, n) constraint matrix, CSC with the fixed pattern (explicit zeros kept).
        l: (m,) lower bounds (``-inf`` where none).
        u: (m,) upper bounds (``+inf`` where none).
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
    ``z = (x_1..x_N, u_0..u_{N-1}, delta)``; ``osqp`` holds the same problem in OSQP's form.

    Attributes:
        P: (n, n) symmetric cost Hessian, n = 6N + K.
        q: (n,) linear cost.
        G: (2 (3N) + N K, n) inequalities: rate bounds (both sides) and collision half-planes.
        h: (2 (3N) + N K,) their right-hand sides.
        A: (3N, n) dynamics equalities.
        b: (3N,) their right-hand sides (the measured state enters the first three rows).
        lb, ub: (n,) variable bounds (input box, ``delta >= delta_min`` (implied, >= 0);
            states unbounded).
        osqp: the same QP as :class:`OsqpForm`.
        states_index, inputs_index, slack_index: slices of ``z`` holding ``x_1..x_N`` (3N),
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


class _Tick(NamedTuple):
    """Per-tick QP data (OSQP side equilibrated, see :class:`_Scaling`) plus what decoding needs.

    ``q, l, u, Ax`` are the MPC's own buffers, overwritten by the next fill; whoever keeps them
    copies them (:meth:`CfMpc._assemble` does).
    """

    x0: np.ndarray  # (3,) measured state, heading as given
    u_prev: np.ndarray  # (3,) previous command clipped into the input box
    rot: np.ndarray  # (N,) complex exp(-i psi_bar_k) = cos(psi_bar_k) - i sin(psi_bar_k)
    normals: np.ndarray  # (N, K) complex n_kj = n_x + i n_y
    offsets: np.ndarray  # (N, K) R_j + n_kj . (o_j - p_0): n_kj . (p_k - p_0) + delta_j >= it
    q: np.ndarray  # (n,) c D q
    l: np.ndarray  # (m,) E l (exactly -1e30 where unbounded)
    u: np.ndarray  # (m,) E u (exactly +1e30 where unbounded)
    Ax: np.ndarray  # (nnz(A),) values of E A D in its CSC order


def _csc(rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, shape: tuple[int, int]
         ) -> tuple[sp.csc_matrix, np.ndarray]:
    """CSC matrix from COO triplets *without* dropping zeros, and the COO -> CSC positions.

    Returns ``(M, pos)`` with ``M.data[pos[e]]`` the value of triplet ``e``; scipy's converters
    may drop explicit zeros, which would change the fixed sparsity pattern OSQP was set up with.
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


class _Layout:
    """Index bookkeeping of the QP for horizon ``N`` and ``K`` obstacles (built once).

    Rows of the OSQP constraint matrix: dynamics ``[0, 3N)``, input box ``[3N, 6N)``, rate
    ``[6N, 9N)``, collision ``[9N, 9N + NK)`` (row ``9N + (k-1) K + j`` for step ``k``), slack
    ``[9N + NK, 9N + NK + K)``.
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
        # -dt R(psi_bar_k) on (v_x, v_y): placeholders dt (the largest magnitude, which the
        # equilibration is computed from), so no slot is mistaken for a zero.
        b00 = add(3 * k, ucol, dt)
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
        self.A_pattern, pos = _csc(rows, cols, vals, (self.m, self.n))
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


def _equilibrate(p_full: sp.spmatrix, a_nominal: sp.spmatrix, q_nominal: np.ndarray, passes: int
                 ) -> tuple[np.ndarray, np.ndarray, float]:
    """Ruiz equilibration ``(D, E, c)`` of the KKT matrix ``[[P, A'], [A, 0]]`` (OSQP's recipe).

    Each pass divides every column (variable) by the square root of its largest magnitude in
    ``P`` and ``A`` and every row of ``A`` by the root of its largest magnitude, then the cost by
    the mean column norm of ``P``. Computed once, on magnitude bounds of the entries of ``A``,
    so the scaled problem is well conditioned on every tick.
    """
    p = np.abs(p_full.toarray())
    a = np.abs(a_nominal.toarray())
    n, m = p.shape[0], a.shape[0]
    d, e, c = np.ones(n), np.ones(m), 1.0
    for _ in range(passes):
        ps = c * (d[:, None] * p * d[None, :])
        as_ = e[:, None] * a * d[None, :]
        col = np.maximum(ps.max(axis=0, initial=0.0), as_.max(axis=0, initial=0.0))
        row = as_.max(axis=1, initial=0.0)
        col[col < _MIN_SCALING] = 1.0
        row[row < _MIN_SCALING] = 1.0
        d *= np.clip(1.0 / np.sqrt(col), _MIN_SCALING, _MAX_SCALING)
        e *= np.clip(1.0 / np.sqrt(row), _MIN_SCALING, _MAX_SCALING)
        ps = c * (d[:, None] * p * d[None, :])
        mean_col = float(ps.max(axis=0, initial=0.0).mean()) if n else 1.0
        q_inf = float(np.abs(c * d * q_nominal).max(initial=0.0))
        c *= min(max(1.0 / max(mean_col, q_inf, _MIN_SCALING), _MIN_SCALING), _MAX_SCALING)
    return d, e, c


class CfMpc:
    """cf-MPC tracking a :class:`~raven_gym.planning.reference.Reference` (module docstring).

    Args:
        config: MPC parameters (horizon N, dt_mpc, bounds, weights, solver, tolerances).
        num_obstacles: K, fixed for the life of the object (the QP structure depends on it).
        ctrl_dt: control tick [s]; the first move may differ from the previous command by at
            most ``du_max * ctrl_dt``.

    Raises:
        ValueError: ``config.solver`` is not ``"osqp"``, ``"daqp-native"``, a name in
            ``qpsolvers.available_solvers`` or ``"qpsolvers:<available name>"``; or a bad
            ``num_obstacles`` / ``ctrl_dt``.
    """

    def __init__(
        self, config: MpcConfig | None = None, num_obstacles: int = 3, ctrl_dt: float = 0.02
    ) -> None:
        config = MpcConfig() if config is None else config
        if not isinstance(config, MpcConfig):
            raise ValueError(f"config must be an MpcConfig, got {type(config).__name__}")
        self.config = config
        self.num_obstacles = require_int("num_obstacles", num_obstacles, minimum=0)
        self.ctrl_dt = require_positive("ctrl_dt", ctrl_dt)
        self.horizon = config.horizon
        self.dt = config.dt
        self._native, self._qp_solver = _parse_solver(config.solver)
        self._condensed_qp = self._qp_solver == _DAQP_NATIVE

        n_h, n_k, dt = self.horizon, self.num_obstacles, self.dt
        lay = self._layout = _Layout(n_h, n_k, dt)
        self._ref_shape = (n_h + 1, 3)
        self._centers_shape = (n_k, 2)
        self._u_min = np.asarray(config.u_min, dtype=np.float64)
        self._u_max = np.asarray(config.u_max, dtype=np.float64)
        du = np.asarray(config.du_max, dtype=np.float64)
        self._du_first = du * self.ctrl_dt  # (3,) first-move rate bound
        self._du_step = du * dt  # (3,) rate bound between MPC steps
        self._rate_lim = np.vstack([self._du_first, np.tile(self._du_step, (n_h - 1, 1))])
        self._neg_rate_lim = -self._rate_lim
        # Yaw envelope of the nominal heading (see _turn_envelope), rows (upper, lower).
        t = dt * np.arange(n_h)  # (N,) times of the steps whose rotation is linearised
        w_lo, w_hi, acc = config.u_min[2], config.u_max[2], config.du_max[2]
        self._t2 = np.vstack([t, t])
        self._wt2 = np.vstack([w_hi * t, w_lo * t])
        self._half_acc2 = np.array([[0.5 * acc], [-0.5 * acc]])
        self._w_lo, self._w_hi, self._inv_acc = float(w_lo), float(w_hi), 1.0 / acc
        self._env_coef = np.zeros((2, 2))
        self._env_ramp = self._env_coef[:, :1]  # views into the scratch
        self._env_offset = self._env_coef[:, 1:]

        # Cost weights (OSQP's 1/2 z'Pz convention: P = 2 * weight).
        stage = np.array([config.q_pos, config.q_pos, config.q_psi])
        w_x = np.tile(stage, (n_h, 1))
        w_x[-1] *= config.q_terminal
        r_u = np.asarray(config.r_u, dtype=np.float64)
        r_du = np.asarray(config.r_du, dtype=np.float64)
        self._P_upper, self._P_full = self._build_hessian(w_x, r_u, r_du)

        # Constant parts of q, l, u (unscaled; the per-tick fill overwrites the rest).
        q_base = np.zeros(lay.n)
        q_base[lay.d] = config.slack_linear
        l_base = np.zeros(lay.m)
        u_base = np.zeros(lay.m)
        l_base[lay.box] = np.tile(self._u_min, n_h)
        u_base[lay.box] = np.tile(self._u_max, n_h)
        l_base[lay.rate] = np.tile(-self._du_step, n_h)
        u_base[lay.rate] = np.tile(self._du_step, n_h)
        u_base[lay.coll] = _OSQP_INF
        u_base[lay.slack] = _OSQP_INF

        # Equilibration z = D z', rows E, cost c (module docstring), computed once.
        a_nom = lay.A_pattern.copy()
        a_nom.data = np.abs(lay.A_nominal)
        d_col, e_row, c_cost = _equilibrate(self._P_full, a_nom, q_base, _EQUILIBRATION_PASSES)
        self._D, self._E = d_col, e_row
        self._q_scale = c_cost * d_col  # q' = q_scale * q
        self._a_scale = e_row[lay.A_pattern.indices] * d_col[lay.A_cols]  # A'x = a_scale * Ax
        self._P_osqp = self._P_upper.copy()
        p_cols = np.repeat(np.arange(lay.n), np.diff(self._P_upper.indptr))
        self._P_osqp.data = c_cost * self._P_upper.data * d_col[self._P_upper.indices] * d_col[
            p_cols]

        # Scaled per-tick buffers with their constant parts in place; the fill writes the
        # varying parts through the views below (no per-tick copies).
        self._q = self._q_scale * q_base
        self._l = _scale_bound(l_base, e_row)
        self._u = _scale_bound(u_base, e_row)
        # Setup data (constant, so a reset solver is bit for bit a new one).
        self._q0 = self._q.copy()
        self._u0 = self._u.copy()
        self._l0 = self._l.copy()
        self._l0[lay.coll] = -_OSQP_INF
        self._ax = self._a_scale * lay.A_nominal
        self._q_x = self._q[lay.x].reshape(n_h, 3)
        self._q_u = self._q[lay.uu].reshape(n_h, 3)
        r0 = lay.rate.start
        self._l_r0 = self._l[r0 : r0 + 3]
        self._u_r0 = self._u[r0 : r0 + 3]
        self._l_coll = self._l[lay.coll].reshape(n_h, n_k)
        self._l_slack = self._l[lay.slack]
        self._e_slack = e_row[lay.slack].copy()
        # Implied slack bound (see _slack_floor): reachable input interval of each step as
        # ``u_prev +- reach_k`` and the lower-triangular mask of the steps that move p_k.
        n_f = self._floor_steps = min(n_h, _FLOOR_STEPS)
        self._reach = (self._du_first + self._du_step * np.arange(n_f)[:, None])[:, :2]
        self._tri_half = (0.5 * dt * np.tril(np.ones((n_f, n_f))))[:, :, None, None]
        # Per-tick multipliers with the scaling folded in.
        d_x = d_col[lay.x].reshape(n_h, 3)
        d_u = d_col[lay.uu].reshape(n_h, 3)
        self._qx_mult = c_cost * d_x * (-2.0 * w_x)  # times (x_ref,k - x_0)
        self._qu_mult = c_cost * d_u * (-2.0 * r_u / dt)  # times the clipped reference step
        self._qu0_mult = c_cost * d_u[0] * (2.0 * r_du)  # times u_prev (rate term of u_0)
        self._e_r0 = e_row[r0 : r0 + 3].copy()
        self._du_first_s = self._e_r0 * self._du_first
        self._e_coll = e_row[lay.coll].reshape(n_h, n_k).copy()
        # rot.view(float) holds (cos, -sin) per step; b = (-dt cos, dt sin, -dt sin, -dt cos).
        self._rot_take = 2 * np.arange(n_h)[:, None] + np.array([0, 1, 1, 0])
        self._rot_mult = np.array([-dt, -dt, dt, -dt]) * self._a_scale[lay.pos_rot]
        self._n_mult = self._a_scale[lay.pos_n]
        self._step_min = self._u_min * dt  # input box on a reference step (displacement)
        self._step_max = self._u_max * dt
        self._osqp: osqp.OSQP | None = None
        self._daqp = _Condensed(self, w_x, r_u, r_du) if self._condensed_qp else None
        self.reset()

    # ------------------------------------------------------------------------------ public

    @property
    def solver(self) -> str:
        """The backend in use: ``"osqp"``, ``"daqp-native"`` or ``"qpsolvers:<name>"``."""
        if self._native or self._condensed_qp:
            return self._qp_solver
        return _QPSOLVERS_PREFIX + self._qp_solver

    def reset(self) -> None:
        """Forget the warm start and the previous plan (start of an episode).

        The native OSQP solver is set up afresh, so its adapted ``rho`` is forgotten too and a
        reset object behaves bit for bit like a new one.
        """
        self._last_z: np.ndarray | None = None  # last solved z (warm start of qpsolvers)
        self._last_xs: np.ndarray | None = None  # its OSQP-side (scaled) primal, native only
        self._last_y: np.ndarray | None = None  # its OSQP-side duals, native only
        self._last_plan: np.ndarray | None = None  # (N, 3) inputs of the last solved QP
        self._plan_age = 0  # control ticks since _last_plan was computed
        if self._native:
            self._setup_osqp()
        if self._daqp is not None:
            self._daqp.reset()

    def build_qp(
        self,
        state: np.ndarray,
        reference: Reference | np.ndarray,
        centers: np.ndarray,
        radii: np.ndarray,
        u_prev: np.ndarray,
    ) -> QpProblem:
        """Build this tick's QP without solving it.

        Args:
            state: (3,) measured ``(x, y, psi)`` [m, m, rad].
            reference: :class:`Reference` or its (N+1, 3) states.
            centers: (K, 2) obstacle centres [m].
            radii: (K,) radii R_j the planner used [m].
            u_prev: (3,) previous command (body frame).

        Returns:
            The :class:`QpProblem` (textbook and OSQP forms, unscaled, fresh arrays).
        """
        tick = self._fill(*self._validate(state, reference, centers, radii, u_prev))
        return self._assemble(tick)

    def solve(
        self,
        state: np.ndarray,
        reference: Reference | np.ndarray,
        centers: np.ndarray,
        radii: np.ndarray,
        u_prev: np.ndarray,
    ) -> MpcResult:
        """Solve this tick's QP (arguments as :meth:`build_qp`) and return the plan.

        Raises ``ValueError`` only for invalid input (shape, finiteness, negative radius).
        Solver failures become ``status`` ``"fallback_shifted"`` or ``"fallback_brake"``.
        """
        return self._solve_checked(*self._validate(state, reference, centers, radii, u_prev))

    def _solve_trusted(
        self,
        state: np.ndarray,
        reference: Reference,
        centers: np.ndarray,
        radii: np.ndarray,
        u_prev: np.ndarray,
    ) -> MpcResult:
        """:meth:`solve` for a caller that has already checked its inputs (the controller).

        ``state`` (3,), ``centers`` (K, 2), ``radii`` (K,) and ``u_prev`` (3,) must be finite
        float64 arrays of these shapes; only the reference's values and the sign of the radii
        are checked here (anything unusual goes through :meth:`_validate`, which raises as
        :meth:`solve` does). Same result as :meth:`solve`, bit for bit.
        """
        ref = reference.states
        if (ref.shape == self._ref_shape and ref.dtype == np.float64
                and ref.flags.c_contiguous
                and math.isfinite(np.add.reduce(ref, axis=None) + np.add.reduce(u_prev))):
            r_min = min(radii.tolist()) if self.num_obstacles else 0.0
            if r_min < 0.0:
                raise ValueError(f"radii must be >= 0, got {radii.tolist()}")
            return self._solve_checked(state, ref, centers, radii, u_prev, r_min)
        return self.solve(state, reference, centers, radii, u_prev)

    def _solve_checked(
        self,
        x0: np.ndarray,
        ref: np.ndarray,
        centers: np.ndarray,
        radii: np.ndarray,
        u_prev: np.ndarray,
        r_min: float,
    ) -> MpcResult:
        """:meth:`solve` on the checked arrays of :meth:`_validate`."""
        tick = self._fill(x0, ref, centers, radii, u_prev, r_min)
        self._plan_age += 1
        if self._native:
            z, status, raw, iters = self._solve_native(tick)
        elif self._daqp is not None:
            z, status, raw, iters = self._daqp.solve(self, tick)
        else:
            z, status, raw, iters = self._solve_qpsolvers(tick)

        lay = self._layout
        if z is not None:
            inputs = self._project(z[lay.uu].reshape(lay.N, 3), tick.u_prev)
            states = np.empty((lay.N + 1, 3))
            states[0] = tick.x0
            np.add(z[lay.x].reshape(lay.N, 3), tick.x0, out=states[1:])
            slack = np.maximum(z[lay.d], 0.0)
            self._last_z = z
            self._last_plan = inputs
            self._plan_age = 0
        else:
            inputs, status = self._fallback(tick)
            states = self._rollout(tick, inputs)
            slack = self._violation(tick, states)
        inputs.flags.writeable = False
        states.flags.writeable = False
        slack.flags.writeable = False
        return MpcResult(
            command=inputs[0].copy(),
            states=states,
            inputs=inputs,
            slack=slack,
            status=status,
            ok=status in _OK_STATUSES,
            iterations=int(iters),
            solver_status=raw,
        )

    # ------------------------------------------------------------------------------ build

    def _build_hessian(self, w_x: np.ndarray, r_u: np.ndarray, r_du: np.ndarray
                       ) -> tuple[sp.csc_matrix, sp.csc_matrix]:
        """Constant cost Hessian: (upper triangle for OSQP, full symmetric for qpsolvers)."""
        lay, n_h = self._layout, self.horizon
        # Each u_k sits in the rate terms k and k+1, except u_{N-1} (one term).
        n_terms = np.full((n_h, 1), 2.0)
        n_terms[-1] = 1.0
        diag = np.concatenate([
            2.0 * w_x.ravel(),
            (2.0 * r_u + 2.0 * r_du * n_terms).ravel(),
            np.full(self.num_obstacles, 2.0 * self.config.slack_quadratic),
        ])
        idx = np.arange(lay.n)
        off_r = 3 * n_h + np.arange(3 * n_h - 3)  # u_{k-1,i}
        off_c = off_r + 3  # u_{k,i}
        off_v = np.tile(-2.0 * r_du, n_h - 1)
        upper, _ = _csc(np.concatenate([idx, off_r]), np.concatenate([idx, off_c]),
                        np.concatenate([diag, off_v]), (lay.n, lay.n))
        full, _ = _csc(np.concatenate([idx, off_r, off_c]), np.concatenate([idx, off_c, off_r]),
                       np.concatenate([diag, off_v, off_v]), (lay.n, lay.n))
        return upper, full

    def _setup_osqp(self) -> None:
        lay, cfg = self._layout, self.config
        solver = osqp.OSQP()
        a0 = lay.A_pattern.copy()
        a0.data = self._a_scale * lay.A_nominal
        solver.setup(
            P=self._P_osqp, q=self._q0, A=a0, l=self._l0, u=self._u0,
            verbose=False,
            eps_abs=cfg.eps_abs,
            eps_rel=cfg.eps_rel,
            max_iter=cfg.max_iter,
            polishing=cfg.polishing,
            warm_starting=True,
            adaptive_rho=True,
            adaptive_rho_interval=_ADAPTIVE_RHO_INTERVAL,
            check_termination=_CHECK_TERMINATION,
            scaling=0,  # the data are equilibrated once, here (module docstring)
        )
        self._osqp = solver
        ext = getattr(solver, "_solver", None)
        needed = ("update_data_vec", "update_data_mat", "solve", "info", "solution")
        self._osqp_ext = ext if ext is not None and all(hasattr(ext, a) for a in needed) else None

    def _validate(
        self,
        state: np.ndarray,
        reference: Reference | np.ndarray,
        centers: np.ndarray,
        radii: np.ndarray,
        u_prev: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
        """Checked float64 arrays ``(x0, ref, centers, radii, u_prev)`` and ``min(radii)``.

        Fast path: the five shapes and one finiteness test on all values together; anything
        unusual goes through the per-argument checks, which raise naming the argument.
        """
        n_k = self.num_obstacles
        ref_states = reference.states if isinstance(reference, Reference) else reference
        if n_k == 0 and np.size(centers) == 0:
            centers = _NO_CENTERS
        try:
            x0 = np.asarray(state, dtype=np.float64)
            ref = np.ascontiguousarray(ref_states, dtype=np.float64)
            c = np.ascontiguousarray(centers, dtype=np.float64)
            r = np.asarray(radii, dtype=np.float64)
            up = np.asarray(u_prev, dtype=np.float64)
            ok = (x0.shape == (3,) and ref.shape == self._ref_shape
                  and c.shape == self._centers_shape and r.shape == (n_k,) and up.shape == (3,)
                  and math.isfinite(
                      np.add.reduce(np.concatenate((x0, ref.ravel(), c.ravel(), r, up)))))
        except (TypeError, ValueError):
            ok = False
        if not ok:  # raises with the standard message (a huge-but-finite sum lands here too)
            x0 = _checked("state", state, (3,))
            ref = np.ascontiguousarray(_checked("reference", ref_states, self._ref_shape))
            c = np.ascontiguousarray(_checked("centers", centers, self._centers_shape))
            r = _checked("radii", radii, (n_k,))
            up = _checked("u_prev", u_prev, (3,))
        r_min = float(r.min()) if n_k else 0.0
        if r_min < 0.0:
            raise ValueError(f"radii must be >= 0, got {r.tolist()}")
        return x0, ref, c, r, up, r_min

    def _fill(
        self,
        x0: np.ndarray,
        ref: np.ndarray,
        centers: np.ndarray,
        radii: np.ndarray,
        u_prev: np.ndarray,
        r_min: float,
    ) -> _Tick:
        """All per-tick QP data, vectorised over the horizon (no Python loop).

        The QP is posed in coordinates relative to the measured state, ``x~_k = x_k - x_0``:
        the dynamics right-hand side is then identically zero and the data are independent of
        where the robot is in the world, which keeps OSQP's relative tolerances meaningful.
        Planar vectors are complex numbers (``x + i y``), so a rotation or a batch of unit
        normals is one numpy call; the results are written, already scaled, into the fixed
        buffers.
        """
        n_k = self.num_obstacles
        psi0 = float(x0[2])
        # Same branch of the angle as the state, whatever the caller's reference used.
        rel = ref - x0  # (N+1, 3) reference relative to the measured state
        turns = round((psi0 - float(ref[0, 2])) / _TWO_PI)
        if turns:
            rel[:, 2] += _TWO_PI * turns
        # A previous command outside the box would make box and first-move bound infeasible.
        u_prev = np.minimum(np.maximum(u_prev, self._u_min), self._u_max)

        lo_turn, hi_turn = self._turn_envelope(float(u_prev[2]))
        psi_bar = np.maximum(rel[:-1, 2], lo_turn)
        np.minimum(psi_bar, hi_turn, out=psi_bar)
        psi_bar += psi0
        rot = np.exp(psi_bar * -1j)  # (N,) cos - i sin

        # Collision half-planes at steps 1..N, normals from o_j to the reference point;
        # relative to the robot they read n . p~ + delta >= R + n . (o - p_0).
        cc = centers.view(np.complex128)[:, 0]  # (K,) centres
        diff = ref[1:, :2].view(np.complex128) - cc  # (N, K) centre -> reference point
        dist = np.abs(diff)
        co = cc - complex(x0[0], x0[1])  # (K,) centres relative to the robot
        if n_k and np.minimum.reduce(dist, axis=None) < _NORMAL_EPS:
            diff, dist = _repair_normals(diff, dist, co)
        normals = diff / dist
        offsets = np.add((normals * co.conjugate()).real, radii)

        ax = self._ax
        ax[self._layout.pos_rot] = rot.view(np.float64)[self._rot_take] * self._rot_mult
        ax[self._layout.pos_n] = normals.view(np.float64) * self._n_mult

        t = u_prev * self._e_r0
        np.subtract(t, self._du_first_s, out=self._l_r0)
        np.add(t, self._du_first_s, out=self._u_r0)
        if n_k and r_min <= 0.0:
            # R_j = 0: the planner dropped obstacle j, so its half-planes are switched off.
            offsets[:, radii <= 0.0] = -_OSQP_INF
            np.multiply(offsets, self._e_coll, out=self._l_coll)
            self._l_coll[:, radii <= 0.0] = -_OSQP_INF
        else:
            np.multiply(offsets, self._e_coll, out=self._l_coll)
        if n_k:
            np.multiply(self._slack_floor(offsets, normals, rot, u_prev), self._e_slack,
                        out=self._l_slack)

        # Feed-forward input that moves the model exactly along the reference: the reference
        # step rotated into the body frame, clipped to the input box (as a displacement).
        step = ref[1:] - ref[:-1]  # (N, 3)
        step[:, :2].view(np.complex128)[:, 0] *= rot
        np.maximum(step, self._step_min, out=step)
        np.minimum(step, self._step_max, out=step)
        np.multiply(step, self._qu_mult, out=self._q_u)
        self._q_u[0] -= self._qu0_mult * u_prev
        np.multiply(rel[1:], self._qx_mult, out=self._q_x)
        return _Tick(x0, u_prev, rot, normals, offsets, self._q, self._l, self._u, ax)

    def _slack_floor(self, offsets: np.ndarray, normals: np.ndarray, rot: np.ndarray,
                     u_prev: np.ndarray) -> np.ndarray:
        """(K,) implied lower bound on ``delta``: the violation no feasible input can avoid.

        Input ``i`` lies in ``[u_prev - reach_i, u_prev + reach_i]`` (rate bounds chained from
        the previous command) intersected with the box, so ``n_kj . p~_k = dt sum_{i<k}
        Re(n_kj e^{-i psi_bar_i}) v_x,i + Im(...) v_y,i`` is at most the sum of each interval's
        best end (a relaxation: the rate coupling between steps is dropped). The bound
        ``max_k (offset_kj - that)^+`` is exact for ``k = 1`` and valid for every ``k``, so it
        leaves the QP's solution unchanged. It matters to ADMM: when the robot is already
        inside an inflated circle, the exact penalty's large multiplier then sits on the slack's
        own bound row instead of travelling through the collision, dynamics and rate rows.
        """
        n_f = self._floor_steps
        up = u_prev[:2]
        lo = np.maximum(up - self._reach, self._u_min[:2])  # (F, 2) planar inputs only
        hi = np.minimum(up + self._reach, self._u_max[:2])
        mid = (lo + hi)[:, None, :] * self._tri_half  # (F_k, F_i, 1, 2): 0 where i > k
        half = (hi - lo)[:, None, :] * self._tri_half
        # (F_k, F_i, K, 2): (Re, Im) of n_kj e^{-i psi_bar_i}
        c = (normals[:n_f, None, :] * rot[None, :n_f, None]).view(np.float64).reshape(
            n_f, n_f, -1, 2)
        gain = c * mid
        np.abs(c, out=c)
        c *= half
        gain += c
        # (K,), -inf if dropped; ufunc reductions as gain.sum(axis=(1, 3)) and .max(axis=0)
        floor = np.maximum.reduce(offsets[:n_f] - np.add.reduce(gain, axis=(1, 3)), axis=0)
        return np.maximum(floor, 0.0, out=floor)

    def _assemble(self, tick: _Tick) -> QpProblem:
        """Matrices of both forms from one tick's data, unscaled (fresh copies)."""
        lay = self._layout
        q = tick.q / self._q_scale
        lo = np.where(tick.l <= -_OSQP_INF, -_OSQP_INF, tick.l / self._E)
        hi = np.where(tick.u >= _OSQP_INF, _OSQP_INF, tick.u / self._E)
        a_osqp = lay.A_pattern.copy()
        a_osqp.data = tick.Ax / self._a_scale
        a_csr = a_osqp.tocsr()
        a_rate = a_csr[lay.rate]
        a_coll = a_csr[lay.coll]
        g = sp.vstack([a_rate, -a_rate, -a_coll], format="csc")
        h = np.concatenate([hi[lay.rate], -lo[lay.rate], -lo[lay.coll]])
        lb = np.full(lay.n, -np.inf)
        ub = np.full(lay.n, np.inf)
        lb[lay.uu] = lo[lay.box]
        ub[lay.uu] = hi[lay.box]
        lb[lay.d] = lo[lay.slack]
        form = OsqpForm(P=self._P_upper.copy(), q=q.copy(), A=a_osqp, l=lo, u=hi)
        return QpProblem(
            P=self._P_full.copy(), q=q, G=g, h=h,
            A=sp.csc_matrix(a_csr[lay.dyn]), b=lo[lay.dyn].copy(), lb=lb, ub=ub,
            osqp=form, states_index=lay.x, inputs_index=lay.uu, slack_index=lay.d,
        )

    # ------------------------------------------------------------------------------ solve

    def _solve_native(self, tick: _Tick) -> tuple[np.ndarray | None, str, str, int]:
        ext = self._osqp_ext
        if ext is not None:
            # The extension object behind osqp.OSQP: the same update/solve calls without the
            # wrapper's per-call bound clamping and info-namespace copy. Bounds are already
            # within OSQP_INFTY and the structure is fixed. q, l, u go first: updating A
            # refactorises the KKT matrix.
            ext.update_data_vec(q=tick.q, l=tick.l, u=tick.u)
            ext.update_data_mat(P_x=None, P_i=None, A_x=tick.Ax, A_i=None)
            ext.solve()
            info, sol = ext.info, ext.solution
        else:
            solver = self._osqp
            assert solver is not None
            solver.update(q=tick.q, l=tick.l, u=tick.u, Ax=tick.Ax)
            sol = solver.solve(raise_error=False)
            info = sol.info
        status_val = info.status_val
        raw = str(info.status)
        iters = int(info.iter)
        if status_val == _OSQP_SOLVED:
            status = "solved"
        elif status_val == _OSQP_SOLVED_INACCURATE:
            status = "solved_inaccurate"
        else:
            status = ""
        z = None
        if status:
            xs = np.asarray(sol.x, dtype=np.float64)  # a fresh array from the extension
            if math.isfinite(np.add.reduce(xs)):
                z = xs * self._D
        if z is None:
            # The failed iterate is a poor warm start; restart from the last good solution.
            assert self._osqp is not None
            if self._last_xs is not None and self._last_y is not None:
                self._osqp.warm_start(x=self._last_xs, y=self._last_y)
            else:
                self._osqp.warm_start(x=np.zeros(self._layout.n), y=np.zeros(self._layout.m))
        else:
            self._last_xs = xs
            self._last_y = np.asarray(sol.y, dtype=np.float64)
        return z, status, raw, iters

    def _solve_qpsolvers(self, tick: _Tick) -> tuple[np.ndarray | None, str, str, int]:
        qp = self._assemble(tick)
        name = self._qp_solver
        problem = qp.to_qpsolvers(dense=name not in qpsolvers.sparse_solvers)
        kwargs: dict[str, object] = {}
        if name == "osqp":
            cfg = self.config
            kwargs = dict(eps_abs=cfg.eps_abs, eps_rel=cfg.eps_rel, max_iter=cfg.max_iter,
                          polishing=cfg.polishing, adaptive_rho_interval=_ADAPTIVE_RHO_INTERVAL,
                          check_termination=_CHECK_TERMINATION,
                          scaling=_QPSOLVERS_SCALING)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # failures are reported through the status
                sol = qpsolvers.solve_problem(problem, solver=name, initvals=self._last_z,
                                              **kwargs)
        except Exception as exc:  # any backend error is a runtime failure here
            return None, "", f"{type(exc).__name__}: {exc}", 0
        iters = _iterations(sol.extras)
        found = bool(sol.found) and sol.x is not None and np.all(np.isfinite(sol.x))
        if not found:
            return None, "", "not found", iters
        return np.array(sol.x, dtype=np.float64), "solved", "found", iters

    # ------------------------------------------------------------------------------ plans

    def _turn_envelope(self, w0: float) -> tuple[np.ndarray, np.ndarray]:
        """(N,) least and greatest heading change [rad] reachable by ``t_k = k dt``.

        The yaw rate starts at the previous command ``w0`` and moves at most ``a = du_max[2]``
        per second towards ``w_min`` or ``w_max`` (ramp, then cruise), so the nominal heading
        respects both the rate bound and the yaw-acceleration bound of the QP. Both bounds in
        one (2, N) computation: ``w_b t + t_m (w0 - w_b +- a t_m / 2)``, ``t_m = min(t, t_ramp)``.
        """
        coef = self._env_coef  # (2, 2) scratch: ramp time and w0 - w_b of each bound
        coef[0, 0] = max((self._w_hi - w0) * self._inv_acc, 0.0)
        coef[1, 0] = max((w0 - self._w_lo) * self._inv_acc, 0.0)
        coef[0, 1] = w0 - self._w_hi
        coef[1, 1] = w0 - self._w_lo
        tm = np.minimum(self._t2, self._env_ramp)  # ramp for tm, then cruise at the bound
        env = tm * self._half_acc2
        env += self._env_offset
        env *= tm
        env += self._wt2
        return env[1], env[0]

    def _project(self, inputs: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        """Make ``inputs`` (N, 3) satisfy the input box and the rate bounds exactly.

        ``u'_k = clip_box(u_prev + sum_{i<=k} clip(u_i - u_{i-1}, +-du_i))``: clipping the steps
        bounds every step of the unclipped chain, and the box clip is 1-Lipschitz and leaves
        ``u_prev`` (in the box) fixed, so each step of the result is still within its bound.
        On a converged solution this moves the inputs by at most the solver's tolerance.
        """
        steps = np.empty_like(inputs)
        np.subtract(inputs[0], u_prev, out=steps[0])
        np.subtract(inputs[1:], inputs[:-1], out=steps[1:])
        np.maximum(steps, self._neg_rate_lim, out=steps)
        np.minimum(steps, self._rate_lim, out=steps)
        np.add.accumulate(steps, axis=0, out=steps)
        steps += u_prev
        np.maximum(steps, self._u_min, out=steps)
        return np.minimum(steps, self._u_max, out=steps)

    def _rollout(self, tick: _Tick, inputs: np.ndarray) -> np.ndarray:
        """(N+1, 3) states of the QP's model driven by ``inputs`` (N, 3) from ``tick.x0``."""
        steps = np.array(inputs, dtype=np.float64)
        # world = exp(i psi_bar) * body, and tick.rot = exp(-i psi_bar)
        steps[:, :2].view(np.complex128)[:, 0] *= tick.rot.conjugate()
        states = np.empty((self.horizon + 1, 3))
        states[0] = 0.0
        np.cumsum(steps, axis=0, out=states[1:])
        states *= self.dt
        states += tick.x0
        return states

    def _violation(self, tick: _Tick, states: np.ndarray) -> np.ndarray:
        """(K,) largest violation ``max_k (R_j - n_kj . (p_k - o_j))^+`` of ``states``."""
        if self.num_obstacles == 0:
            return np.zeros(0)
        nx, ny = tick.normals.real, tick.normals.imag
        lhs = nx * (states[1:, 0:1] - tick.x0[0]) + ny * (states[1:, 1:2] - tick.x0[1])
        return np.maximum((tick.offsets - lhs).max(axis=0), 0.0)

    def _fallback(self, tick: _Tick) -> tuple[np.ndarray, str]:
        """Inputs after a solver failure: shifted previous plan if fresh, else braking."""
        n_h = self.horizon
        if self._last_plan is not None and self._plan_age * self.ctrl_dt <= (
            self.config.max_plan_age + 1e-12
        ):
            shift = math.floor(self._plan_age * self.ctrl_dt / self.dt + 1e-9)
            if shift < n_h:
                plan = self._last_plan
                shifted = np.concatenate([plan[shift:], np.repeat(plan[-1:], shift, axis=0)])
                return self._project(shifted, tick.u_prev), "fallback_shifted"
        # Brake: every step moves each axis towards zero as fast as the rate bound allows.
        reach = self._du_first + self._du_step * np.arange(n_h)[:, None]  # (N, 3)
        mag = np.maximum(np.abs(tick.u_prev) - reach, 0.0)
        return np.sign(tick.u_prev) * mag, "fallback_brake"


class _Condensed:
    """The cf-MPC QP with the states eliminated, solved by DAQP's own API (``"daqp-native"``).

    The states are linear in the inputs, ``x~_k = sum_{i<k} B_i u_i`` with ``B_i = dt
    diag(R(psi_bar_i), 1)``, i.e. ``x~ = S u`` (``S`` block lower triangular), so the QP over
    ``w = (u_0..u_{N-1}, delta)`` (``n_w = 3N + K``) reads::

        min  1/2 w'Hw + f'w
        H  = [[S' P_x S + P_u, 0], [0, P_d]],   f = [S' q_x + q_u; q_d]
        s.t. lo_w <= w <= hi_w                      (simple bounds: the input box, with the
                                                     first-move rate bound folded into u_0's
                                                     box, and delta >= delta_min)
             -du dt <= u_k - u_{k-1} <= du dt        (3 (N-1) rows, k >= 1; constant)
             n_kj . p~_k + delta_j >= offset_kj      (N K rows, dense in u_0..u_{k-1})

    with ``P_x, q_x, P_u, q_u, P_d, q_d`` the blocks of the sparse QP (``q_x`` already holds
    ``-2 w_k x~_ref,k``). ``S' P_x S`` has the closed form ``(S' P_x S)_{ij} = dt^2 c_{max(i,j)}
    diag(2 q_pos R(psi_bar_j - psi_bar_i), 2 q_psi)`` with ``c_m = sum_{k >= m} w_k`` (suffix sums
    of the stage multipliers, ``w_{N-1} = q_terminal``), so only the planar 2N x 2N block changes
    from tick to tick: ``2 dt^2 q_pos C o E``, ``E_ij = e^{i (psi_bar_j - psi_bar_i)}`` (one outer
    product of the complex rotations). Likewise ``S' q_x`` is a suffix sum rotated by
    ``e^{-i psi_bar_i}`` and the collision row ``(k, j)`` holds ``dt (Re, Im)(n_kj e^{-i
    psi_bar_i})`` on ``(v_x, v_y)_i`` for ``i < k``. Everything is written into fixed buffers
    by a handful of numpy calls; the index structures are built here, once.

    A :class:`daqp.Model` is set up once and updated each tick: DAQP then starts from the
    previous tick's working set (its warm start), refactorising the new ``H`` (63 x 63 at
    N = 20, K = 3) itself. After a failure the next solve starts from the empty working set.
    """

    def __init__(self, mpc: CfMpc, w_x: np.ndarray, r_u: np.ndarray, r_du: np.ndarray) -> None:
        cfg, n_h, n_k, dt = mpc.config, mpc.horizon, mpc.num_obstacles, mpc.dt
        nu = 3 * n_h
        self.nu, self.nw = nu, nu + n_k
        n_rate = 3 * (n_h - 1)
        self.m_a = n_rate + n_h * n_k
        self.dt = dt
        # Suffix sums of the stage multipliers: input i moves the states i+1..N.
        mult = w_x[:, 0] / cfg.q_pos  # (N,) 1, ..., 1, q_terminal
        suffix = np.cumsum(mult[::-1])[::-1]
        idx = np.arange(n_h)
        c_max = suffix[np.maximum(idx[:, None], idx[None, :])]  # (N, N) c_{max(i,j)}
        self.c_pos = 2.0 * dt * dt * cfg.q_pos * c_max
        h0 = np.zeros((self.nw, self.nw))
        h4 = h0[:nu, :nu].reshape(n_h, 3, n_h, 3)
        h4[:, 2, :, 2] = 2.0 * dt * dt * cfg.q_psi * c_max
        n_terms = np.full((n_h, 1), 2.0)
        n_terms[-1] = 1.0
        d_u = (2.0 * r_u + 2.0 * r_du * n_terms).ravel()
        h0[np.arange(nu), np.arange(nu)] += d_u
        off = np.arange(nu - 3)
        h0[off, off + 3] -= np.tile(2.0 * r_du, n_h - 1)
        h0[off + 3, off] -= np.tile(2.0 * r_du, n_h - 1)
        h0[nu + np.arange(n_k), nu + np.arange(n_k)] = 2.0 * cfg.slack_quadratic
        self.h = h0
        self.h_pp = h4[:, :2, :, :2]  # (N, 2, N, 2) view: the per-tick planar block
        # Its constant part (input and rate weights on v_x with v_x, v_y with v_y).
        self.h_xx0 = h4[:, 0, :, 0].copy()
        self.h_yy0 = h4[:, 1, :, 1].copy()
        if self.h_pp.size and not np.shares_memory(self.h_pp, self.h):
            raise AssertionError("planar Hessian block is not a view")
        self.f = np.zeros(self.nw)
        self.f[nu:] = cfg.slack_linear
        self.f_u = self.f[:nu].reshape(n_h, 3)
        # Constraint matrix: rate rows (constant), then collision rows (step k, obstacle j).
        a = np.zeros((self.m_a, self.nw))
        r = np.arange(n_rate)
        a[r, r + 3] = 1.0
        a[r, r] = -1.0
        self.a = a
        coll = a[n_rate:]
        self.a_coll = coll[:, :nu].reshape(n_h, n_k, n_h, 3)[..., :2]  # (N, K, N, 2) view
        if self.a_coll.size and not np.shares_memory(self.a_coll, a):
            raise AssertionError("collision block is not a view")
        coll[np.arange(n_h * n_k), nu + np.tile(np.arange(n_k), n_h)] = 1.0
        #: (N, 1, N, 1) mask i < k of the inputs that move p_k (row k = step k + 1).
        self.causal = (idx[None, :] <= idx[:, None])[:, None, :, None] * dt
        # Bounds: simple (u, delta) then general rows.
        m = self.nw + self.m_a
        self.bu = np.full(m, _OSQP_INF)
        self.bl = np.full(m, -_OSQP_INF)
        self.bu[:nu] = np.tile(mpc._u_max, n_h)
        self.bl[:nu] = np.tile(mpc._u_min, n_h)
        self.bu[self.nw : self.nw + n_rate] = np.tile(mpc._du_step, n_h - 1)
        self.bl[self.nw : self.nw + n_rate] = -np.tile(mpc._du_step, n_h - 1)
        self.bl_coll = self.bl[self.nw + n_rate :].reshape(n_h, n_k)
        self.bl_d = self.bl[nu : self.nw]
        self.u_min0, self.u_max0 = mpc._u_min, mpc._u_max
        self.du_first = mpc._du_first
        self.cold = np.zeros(m, dtype=np.int32)
        self.settings = dict(iter_limit=cfg.max_iter)
        self.model: daqp.Model | None = None
        self.fresh = True

    def reset(self) -> None:
        """Forget the working set (the next solve sets the model up from scratch)."""
        self.model = None
        self.fresh = True

    def fill(self, mpc: CfMpc, tick: _Tick) -> None:
        """Write this tick's ``H``, ``f``, ``A`` and bounds into the buffers (unscaled)."""
        lay, rot = mpc._layout, tick.rot
        # Planar Hessian block: 2 dt^2 q_pos c_max(i,j) R(psi_bar_j - psi_bar_i).
        e = np.multiply.outer(rot, rot.conjugate())  # (N, N) e^{i (psi_bar_j - psi_bar_i)}
        e *= self.c_pos
        hp = self.h_pp
        np.add(e.real, self.h_xx0, out=hp[:, 0, :, 0])
        np.add(e.real, self.h_yy0, out=hp[:, 1, :, 1])
        hp[:, 1, :, 0] = e.imag
        np.negative(e.imag, out=hp[:, 0, :, 1])
        # f: S' q_x + q_u, q_x and q_u recovered from the (scaled) OSQP-side buffer.
        q_x = (tick.q[lay.x] / mpc._q_scale[lay.x]).reshape(-1, 3)
        s = np.add.accumulate(q_x[::-1], axis=0)[::-1]  # (N, 3) sum_{k >= i} q_x,k
        s *= self.dt
        s[:, :2].view(np.complex128)[:, 0] *= rot  # body frame of step i
        np.add(s, (tick.q[lay.uu] / mpc._q_scale[lay.uu]).reshape(-1, 3), out=self.f_u)
        # Collision rows: dt (Re, Im)(n_kj e^{-i psi_bar_i}) for i < k.
        g = tick.normals[:, :, None] * rot[None, None, :]  # (N, K, N)
        np.multiply(g.view(np.float64).reshape(self.a_coll.shape), self.causal, out=self.a_coll)
        np.maximum(tick.offsets, -_OSQP_INF, out=self.bl_coll)
        # u_0: the box intersected with the first-move rate bound.
        np.maximum(self.u_min0, tick.u_prev - self.du_first, out=self.bl[:3])
        np.minimum(self.u_max0, tick.u_prev + self.du_first, out=self.bu[:3])
        if self.bl_d.size:
            self.bl_d[:] = tick.l[lay.slack] / mpc._e_slack

    def solve(self, mpc: CfMpc, tick: _Tick) -> tuple[np.ndarray | None, str, str, int]:
        """``(z, status, raw, iterations)`` in the sparse QP's ``z`` layout (relative states)."""
        self.fill(mpc, tick)
        try:
            if self.model is None:
                model = daqp.Model()
                flag = model.setup(self.h, self.f, self.a, self.bu, self.bl, self.cold)[0]
                model.settings = self.settings
                self.model = model
            elif self.fresh:
                flag = self.model.update(H=self.h, f=self.f, A=self.a, bupper=self.bu,
                                         blower=self.bl, sense=self.cold)
            else:
                flag = self.model.update(H=self.h, f=self.f, A=self.a, bupper=self.bu,
                                         blower=self.bl)
            if flag < 0:
                raise RuntimeError(f"daqp setup/update exitflag {flag}")
            w, _, exitflag, info = self.model.solve()
        except Exception as exc:  # any backend error is a runtime failure here
            self.reset()
            return None, "", f"{type(exc).__name__}: {exc}", 0
        iters = int(info.get("iterations", 0))
        raw = f"daqp exitflag {exitflag}"
        w = np.asarray(w, dtype=np.float64)
        if exitflag <= 0 or not math.isfinite(np.add.reduce(w)):
            self.fresh = True  # restart the next solve from the empty working set
            return None, "", raw, iters
        self.fresh = False
        status = "solved" if exitflag == _DAQP_OPTIMAL else "solved_inaccurate"
        # z = (x~, u, delta) with x~ = S u (the model rollout, relative to the measured state).
        lay = mpc._layout
        z = np.empty(lay.n)
        u = w[: self.nu]
        z[lay.uu] = u
        z[lay.d] = w[self.nu :]
        steps = z[lay.x].reshape(-1, 3)
        steps[:] = u.reshape(-1, 3)
        steps[:, :2].view(np.complex128)[:, 0] *= tick.rot.conjugate()  # world frame
        np.add.accumulate(steps, axis=0, out=steps)
        steps *= self.dt
        return z, status, raw, iters



def _checked(name: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a float64 array of ``shape`` with finite entries, else ValueError.

    Fast path for the per-tick call; the error message comes from ``require_array``.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != shape or not math.isfinite(arr.sum()):
        # Raises with the standard message; a huge-but-finite sum falls through to here too.
        arr = require_array(name, value, shape)
    return arr


def _repair_normals(diff: np.ndarray, dist: np.ndarray, co: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Replace undefined directions (reference point on a centre) by centre -> robot, or +x.

    ``diff`` (N, K) complex: centre -> reference point; ``co`` (K,) complex: the centres
    relative to the robot, so centre -> robot is ``-co``.
    """
    bad = dist < _NORMAL_EPS
    toward = np.where(np.abs(co) < _NORMAL_EPS, 1.0 + 0.0j, -co)  # (K,)
    diff = np.where(bad, toward, diff)
    return diff, np.abs(diff)


def _scale_bound(bound: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """``scale * bound`` with OSQP's infinities (``|b| >= 1e30``) kept exactly at +-1e30."""
    out = bound * scale
    out[bound >= _OSQP_INF] = _OSQP_INF
    out[bound <= -_OSQP_INF] = -_OSQP_INF
    return out


def _parse_solver(name: str) -> tuple[bool, str]:
    """``(native, qpsolvers_name)`` for ``MpcConfig.solver``; ValueError if unknown."""
    available = list(qpsolvers.available_solvers)
    if name == _NATIVE:
        return True, _NATIVE
    if name == _DAQP_NATIVE:
        return False, _DAQP_NATIVE
    inner = name[len(_QPSOLVERS_PREFIX):] if name.startswith(_QPSOLVERS_PREFIX) else name
    if inner in available:
        return False, inner
    allowed = [_NATIVE, _DAQP_NATIVE, *[s for s in available if s != _NATIVE],
               *[_QPSOLVERS_PREFIX + s for s in available]]
    raise ValueError(
        f"config.solver (MpcConfig.solver) must be one of {allowed} ('osqp' = OSQP's own API; "
        f"'daqp-native' = the condensed QP through DAQP's own API; other names from "
        f"qpsolvers.available_solvers), got {name!r}"
    )


def _iterations(extras: dict) -> int:
    """Best-effort iteration count from a qpsolvers ``Solution.extras``."""
    info = extras.get("info") if isinstance(extras, dict) else None
    for source in (info, extras):
        if source is None:
            continue
        for key in ("iter", "iterations", "iter_count"):
            val = source.get(key) if isinstance(source, dict) else getattr(source, key, None)
            if isinstance(val, (int, np.integer, float)) and not isinstance(val, bool):
                return int(val)
    return 0
