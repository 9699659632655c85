"""QP backends of the cf-MPC behind one small interface.

A backend is built once from a :class:`~raven_gym.planning.cfmpc.problem.QpBuilder` and then,
each tick, solves the QP of a :class:`~raven_gym.planning.cfmpc.problem.TickData`, returning a
:class:`BackendSolution` in the sparse QP's ``z`` layout. Backends never raise for a runtime
failure (``z is None`` instead); all solve exactly the QP of the problem module.

* :class:`CondensedDaqpBackend` (``"daqp-native"``, the default): the condensed QP (states
  eliminated), split into its two independent parts and solved by DAQP's dual active-set
  method, with the provably inactive half-planes left out.
* :class:`OsqpBackend` (``"osqp"``): OSQP's own API on the sparse QP, set up once, updated and
  warm-started each tick.
* :class:`QpsolversBackend` (``"daqp"``, ``"qpsolvers:osqp"``, ...): the textbook QP through
  any solver of ``qpsolvers``.
"""

from __future__ import annotations

import math
import warnings
from typing import NamedTuple, Protocol

import daqp
import numpy as np
import osqp
import qpsolvers
import scipy.sparse as sp

from raven_gym.planning.cfmpc import kernels
from raven_gym.planning.cfmpc.problem import NO_BOUND, QpBuilder, TickData

__all__ = [
    "DAQP_NATIVE",
    "OSQP_NATIVE",
    "QPSOLVERS_PREFIX",
    "BackendSolution",
    "CondensedDaqpBackend",
    "OsqpBackend",
    "QpBackend",
    "QpsolversBackend",
    "make_backend",
]

OSQP_NATIVE = "osqp"
DAQP_NATIVE = "daqp-native"
QPSOLVERS_PREFIX = "qpsolvers:"
_DAQP_OPTIMAL = 1  # daqp exitflag of an optimal solution
# OSQP: fixed rho-adaptation interval (iterations; OSQP's default picks it from the measured
# setup time, which would make results depend on the machine's load) and a convergence check
# every 5 iterations (a warm-started tick typically converges in 10-20).
_ADAPTIVE_RHO_INTERVAL = 15
_CHECK_TERMINATION = 5
# Ruiz passes of the once-only equilibration of the native OSQP problem, and OSQP's bounds on
# a single scaling factor.
_EQUILIBRATION_PASSES = 3
_MIN_SCALING = 1.0e-4
_MAX_SCALING = 1.0e4
_QPSOLVERS_SCALING = 3  # OSQP's own Ruiz passes on the qpsolvers route (set up every tick)
_OSQP_SOLVED = osqp.SolverStatus.OSQP_SOLVED
_OSQP_SOLVED_INACCURATE = osqp.SolverStatus.OSQP_SOLVED_INACCURATE


class BackendSolution(NamedTuple):
    """One backend solve.

    Attributes:
        z: (6N + K,) solution ``(x~, u, delta)`` (states relative to the measured state), or
            ``None`` when the solver gave no usable solution.
        status: ``"solved"``, ``"solved_inaccurate"`` or ``""`` (failure).
        raw: the solver's own status text.
        iterations: solver iterations (0 when not reported).
    """

    z: np.ndarray | None
    status: str
    raw: str
    iterations: int


class QpBackend(Protocol):
    """What :class:`~raven_gym.planning.cfmpc.CfMpc` needs from a backend."""

    name: str

    def reset(self) -> None:
        """Forget every warm start (a reset backend behaves bit for bit like a new one)."""

    def solve(self, tick: TickData) -> BackendSolution:
        """Solve this tick's QP; never raises for a solver failure."""


def parse_solver(name: str) -> str:
    """The canonical backend name of ``MpcConfig.solver``; ``ValueError`` if unknown."""
    available = list(qpsolvers.available_solvers)
    if name in (OSQP_NATIVE, DAQP_NATIVE):
        return name
    inner = name[len(QPSOLVERS_PREFIX):] if name.startswith(QPSOLVERS_PREFIX) else name
    if inner in available:
        return QPSOLVERS_PREFIX + inner
    allowed = [OSQP_NATIVE, DAQP_NATIVE, *[s for s in available if s != OSQP_NATIVE],
               *[QPSOLVERS_PREFIX + s for s in available]]
    raise ValueError(
        f"config.solver (MpcConfig.solver) must be one of {allowed} ('osqp' = OSQP's own API; "
        f"'daqp-native' = the condensed QP through DAQP's own API; other names from "
        f"qpsolvers.available_solvers), got {name!r}"
    )


def make_backend(name: str, builder: QpBuilder) -> QpBackend:
    """The backend for a canonical name from :func:`parse_solver`."""
    if name == DAQP_NATIVE:
        return CondensedDaqpBackend(builder)
    if name == OSQP_NATIVE:
        return OsqpBackend(builder)
    return QpsolversBackend(builder, name[len(QPSOLVERS_PREFIX):])


# ---------------------------------------------------------------------------------- DAQP


class CondensedDaqpBackend:
    """The condensed cf-MPC QP through DAQP (``"daqp-native"``).

    The states are linear in the inputs, ``x~_k = sum_{i<k} B_i u_i`` with ``B_i = dt
    diag(R(psi_bar_i), 1)``. Neither the cost nor any constraint couples the heading channel
    ``(psi, w_z)`` with the planar one ``(p, v_x, v_y, delta)``, so the QP splits into two
    independent QPs whose solutions together are the solution of the full QP:

    * heading, over ``w = (w_z,0..w_z,N-1)``: ``H = 2 dt^2 q_psi C + R_z`` with ``C_ij =
      c_{max(i,j)}``, ``c_m = sum_{k >= m} w_k`` (suffix sums of the stage multipliers), ``R_z``
      the input and rate weights; box (with the first-move rate bound folded into ``w_z,0``'s
      box) and ``N - 1`` rate rows. ``H`` and the rows are constant, so a
      :class:`daqp.Model` is set up once and only ``f`` and the bounds change; DAQP starts each
      tick from the previous working set.
    * planar, over ``w = (v_0, .., v_{N-1}, delta)`` (``2N + K``): ``H = [[2 dt^2 q_pos C o E +
      R_xy, 0], [0, 2 slack_quadratic I]]`` with ``E_ij = R(psi_bar_j - psi_bar_i)`` (one outer
      product of the complex rotations), ``f = [S' q_x + q_u; slack_linear]``, box and
      ``delta >= delta_min`` as simple bounds, ``2 (N - 1)`` rate rows and the collision rows
      ``dt (Re, Im)(n_kj e^{-i psi_bar_i})`` on ``v_i``, ``i < k``, plus ``delta_j``. Only the
      half-planes :meth:`QpBuilder.reachable_rows` cannot rule out are passed (typically a
      quarter of the ``N K``), so DAQP's dense setup, which costs ``O(m n^2)``, shrinks with
      them. This part changes every tick and is solved from scratch (``daqp.solve``).

    DAQP's own tolerances apply; ``max_iter`` caps its iterations. After a failure the heading
    model restarts from the empty working set.
    """

    name = DAQP_NATIVE

    def __init__(self, builder: QpBuilder) -> None:
        cfg, n_h, n_k, dt = builder.config, builder.N, builder.K, builder.dt
        self.builder = builder
        self._iter_limit = cfg.max_iter
        n_p = 2 * n_h
        self._n_p = n_p
        mult = np.ones(n_h)
        mult[-1] = cfg.q_terminal  # stage multipliers w_k
        suffix = np.add.accumulate(mult[::-1])[::-1]
        idx = np.arange(n_h)
        c_max = suffix[np.maximum(idx[:, None], idx[None, :])]  # (N, N) c_{max(i,j)}
        n_terms = np.full(n_h, 2.0)
        n_terms[-1] = 1.0

        def input_weights(axis: int) -> np.ndarray:
            """(N, N) input and rate weights of one input axis (1/2 w'Hw convention)."""
            r_u, r_du = builder.r_u[axis], builder.r_du[axis]
            w = np.diag(2.0 * r_u + 2.0 * r_du * n_terms)
            w[idx[1:], idx[:-1]] -= 2.0 * r_du
            w[idx[:-1], idx[1:]] -= 2.0 * r_du
            return w

        # Heading part: constant H, rate rows, and the box (u_0's row updated per tick).
        h_psi = 2.0 * dt * dt * cfg.q_psi * c_max + input_weights(2)
        rate = np.zeros((max(n_h - 1, 0), n_h))
        rate[idx[:-1], idx[1:]] = 1.0
        rate[idx[:-1], idx[:-1]] = -1.0
        self._psi_a = rate
        self._psi_bu = np.concatenate([np.full(n_h, builder.u_max[2]),
                                       np.full(n_h - 1, builder.du_step[2])])
        self._psi_bl = np.concatenate([np.full(n_h, builder.u_min[2]),
                                       np.full(n_h - 1, -builder.du_step[2])])
        self._psi_h = h_psi
        self._psi_f = np.zeros(n_h)
        self._psi_model: daqp.Model | None = None
        self._psi_fresh = True

        # Planar part: H buffer with its constant slack block (the rest is written per tick),
        # the constant input weights of (v_x, v_y) and the position weights c_pos.
        n_w = n_p + n_k
        self._n_w = n_w
        h = np.zeros((n_w, n_w))
        h[n_p + np.arange(n_k), n_p + np.arange(n_k)] = 2.0 * cfg.slack_quadratic
        self._h = h
        self._h_xy0 = np.ascontiguousarray(np.stack([input_weights(0), input_weights(1)]))
        self._c_pos = 2.0 * dt * dt * cfg.q_pos * c_max
        self._f = np.zeros(n_w)
        self._f[n_p:] = cfg.slack_linear
        # Rows: 2 (N - 1) rate rows (constant) then up to N K collision rows.
        n_rate = 2 * (n_h - 1)
        self._n_rate = n_rate
        a = np.zeros((n_rate + n_h * n_k, n_w))
        r = np.arange(n_rate)
        a[r, r + 2] = 1.0
        a[r, r] = -1.0
        self._a = a
        self._bu = np.full(n_w + a.shape[0], NO_BOUND)
        self._bl = np.full(n_w + a.shape[0], -NO_BOUND)
        self._bu[:n_p] = np.tile(builder.u_max[:2], n_h)
        self._bl[:n_p] = np.tile(builder.u_min[:2], n_h)
        self._bu[n_w : n_w + n_rate] = np.tile(builder.du_step[:2], n_h - 1)
        self._bl[n_w : n_w + n_rate] = -np.tile(builder.du_step[:2], n_h - 1)
        self._sense = np.zeros(n_w + a.shape[0], dtype=np.int32)

    def reset(self) -> None:
        """Forget the heading model's working set."""
        self._psi_model = None
        self._psi_fresh = True

    def solve(self, tick: TickData) -> BackendSolution:
        """Both parts, and ``z`` rebuilt in the sparse layout (states = model rollout)."""
        b = self.builder
        # One compiled call writes f of both parts (f = S' q_x + q_u), the planar H, the
        # reachable collision rows and the per-tick bounds.
        rows = kernels.planar_qp(tick.q_x, tick.q_u, tick.rot, tick.normals, tick.offsets,
                                 tick.floor, tick.u_lo, tick.u_hi, self._c_pos, self._h_xy0,
                                 b.dt, self._n_rate, self._h, self._f, self._a, self._bl,
                                 self._bu, self._psi_f)
        try:
            w_psi, flag_psi, it_psi = self._solve_heading(tick.u_lo.item(0, 2),
                                                          tick.u_hi.item(0, 2))
            if flag_psi <= 0:
                return BackendSolution(None, "", f"daqp exitflag {flag_psi}", it_psi)
            m = self._n_w + rows
            w_p, _, flag_p, info = daqp.solve(self._h, self._f, self._a[:rows], self._bu[:m],
                                              self._bl[:m], self._sense[:m],
                                              iter_limit=self._iter_limit)
            flag_p, it_p = int(flag_p), int(info.get("iterations", 0))
        except Exception as exc:  # any backend error is a runtime failure here
            self.reset()
            return BackendSolution(None, "", f"{type(exc).__name__}: {exc}", 0)
        iters = it_psi + it_p
        flag = min(flag_psi, flag_p)
        raw = f"daqp exitflag {flag_p if flag_p != _DAQP_OPTIMAL else flag_psi}"
        if flag_p <= 0 or not math.isfinite(np.add.reduce(w_p) + np.add.reduce(w_psi)):
            return BackendSolution(None, "", raw, iters)
        z = kernels.condensed_z(tick.rot, w_p, w_psi, b.dt)
        status = "solved" if flag == _DAQP_OPTIMAL else "solved_inaccurate"
        return BackendSolution(z, status, raw, iters)

    def _solve_heading(self, lo0: float, hi0: float) -> tuple[np.ndarray, int, int]:
        self._psi_bl[0], self._psi_bu[0] = lo0, hi0
        model = self._psi_model
        if model is None:
            model = daqp.Model()
            sense = np.zeros(self._psi_bu.size, dtype=np.int32)
            flag = model.setup(self._psi_h, self._psi_f, self._psi_a, self._psi_bu,
                               self._psi_bl, sense)[0]
            model.settings = dict(iter_limit=self._iter_limit)
            self._psi_model = model
        elif self._psi_fresh:
            flag = model.update(f=self._psi_f, bupper=self._psi_bu, blower=self._psi_bl,
                                sense=np.zeros(self._psi_bu.size, dtype=np.int32))
        else:
            flag = model.update(f=self._psi_f, bupper=self._psi_bu, blower=self._psi_bl)
        if flag < 0:
            raise RuntimeError(f"daqp setup/update exitflag {flag}")
        w, _, exitflag, info = model.solve()
        self._psi_fresh = exitflag <= 0  # restart the next solve from the empty working set
        return np.asarray(w, dtype=np.float64), int(exitflag), int(info.get("iterations", 0))


# ---------------------------------------------------------------------------------- OSQP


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


class OsqpBackend:
    """The sparse QP through OSQP's own API (``"osqp"``).

    ``setup`` runs once on a fixed sparsity pattern that holds every entry that can ever be
    nonzero; each tick updates ``q, l, u`` and the values of ``A`` (``P`` is constant) and
    warm-starts from the previous solution. OSQP's own Ruiz scaling is off: the QP is
    equilibrated once, here, as ``z = D z'`` with rows scaled by ``E`` and the cost by ``c``
    (OSQP's recipe on magnitude bounds of the per-tick entries), and each tick writes the scaled
    values straight into fixed buffers. That keeps the warm start, which OSQP holds in scaled
    coordinates, consistent from tick to tick; ``eps_abs``/``eps_rel`` therefore apply to the
    equilibrated problem. ``adaptive_rho_interval`` is a fixed iteration count (never OSQP's
    time-based choice), so results are reproducible bit for bit. After a failure the next
    solve warm-starts from the last good solution.
    """

    name = OSQP_NATIVE

    def __init__(self, builder: QpBuilder) -> None:
        self.builder = builder
        lay, cfg, n_h, n_k = builder.layout, builder.config, builder.N, builder.K
        q_base = np.zeros(lay.n)
        q_base[lay.d] = cfg.slack_linear
        l_base, u_base = builder.constant_bounds()
        l_base[lay.coll] = -NO_BOUND
        u_base[lay.coll] = NO_BOUND
        u_base[lay.slack] = NO_BOUND
        a_nom = lay.A_pattern.copy()
        a_nom.data = np.abs(lay.A_nominal)
        d_col, e_row, c_cost = _equilibrate(builder.P_full, a_nom, q_base, _EQUILIBRATION_PASSES)
        self._D = d_col
        q_scale = c_cost * d_col
        self._qx_scale = q_scale[lay.x].reshape(n_h, 3)
        self._qu_scale = q_scale[lay.uu].reshape(n_h, 3)
        self._a_scale = e_row[lay.A_pattern.indices] * d_col[lay.A_cols]
        p_cols = np.repeat(np.arange(lay.n), np.diff(builder.P_upper.indptr))
        self._P = builder.P_upper.copy()
        self._P.data = c_cost * self._P.data * d_col[self._P.indices] * d_col[p_cols]
        self._q = q_scale * q_base
        self._l = self._scale_bound(l_base, e_row)
        self._u = self._scale_bound(u_base, e_row)
        self._q0, self._l0, self._u0 = self._q.copy(), self._l.copy(), self._u.copy()
        self._ax = self._a_scale * lay.A_nominal
        self._ax0 = self._ax.copy()
        self._q_x = self._q[lay.x].reshape(n_h, 3)
        self._q_u = self._q[lay.uu].reshape(n_h, 3)
        r0 = lay.rate.start
        self._l_r0 = self._l[r0 : r0 + 3]
        self._u_r0 = self._u[r0 : r0 + 3]
        self._e_r0 = e_row[r0 : r0 + 3].copy()
        self._l_coll = self._l[lay.coll].reshape(n_h, n_k)
        self._e_coll = e_row[lay.coll].reshape(n_h, n_k).copy()
        self._l_slack = self._l[lay.slack]
        self._e_slack = e_row[lay.slack].copy()
        # rot.view(float) holds (cos, -sin) per step; A holds -dt R = (-dt cos, dt sin, -dt sin,
        # -dt cos) at (b00, b01, b10, b11).
        self._rot_take = 2 * np.arange(n_h)[:, None] + np.array([0, 1, 1, 0])
        self._rot_mult = np.array([-1.0, -1.0, 1.0, -1.0]) * builder.dt * self._a_scale[
            lay.pos_rot]
        self._n_mult = self._a_scale[lay.pos_n]
        self._pos_rot, self._pos_n = lay.pos_rot, lay.pos_n
        self.reset()

    @staticmethod
    def _scale_bound(bound: np.ndarray, scale: np.ndarray) -> np.ndarray:
        """``scale * bound`` with the infinities (``|b| >= 1e30``) kept exactly at +-1e30."""
        out = bound * scale
        out[bound >= NO_BOUND] = NO_BOUND
        out[bound <= -NO_BOUND] = -NO_BOUND
        return out

    def reset(self) -> None:
        """Set OSQP up afresh (its adapted ``rho`` and warm start are forgotten too)."""
        cfg, lay = self.builder.config, self.builder.layout
        solver = osqp.OSQP()
        a0 = lay.A_pattern.copy()
        a0.data = self._ax0
        solver.setup(
            P=self._P, q=self._q0, A=a0, l=self._l0, u=self._u0, verbose=False,
            eps_abs=cfg.eps_abs, eps_rel=cfg.eps_rel, max_iter=cfg.max_iter,
            polishing=cfg.polishing, warm_starting=True, adaptive_rho=True,
            adaptive_rho_interval=_ADAPTIVE_RHO_INTERVAL, check_termination=_CHECK_TERMINATION,
            scaling=0,  # equilibrated once, in the constructor
        )
        self._osqp = solver
        self._last_xs: np.ndarray | None = None
        self._last_y: np.ndarray | None = None

    def solve(self, tick: TickData) -> BackendSolution:
        """Write the scaled data, update OSQP, solve warm-started."""
        np.multiply(tick.q_x, self._qx_scale, out=self._q_x)
        np.multiply(tick.q_u, self._qu_scale, out=self._q_u)
        t = tick.u_prev * self._e_r0
        du = self._e_r0 * self.builder.du_first
        np.subtract(t, du, out=self._l_r0)
        np.add(t, du, out=self._u_r0)
        if self.builder.K:
            np.multiply(tick.offsets, self._e_coll, out=self._l_coll)
            self._l_coll[tick.offsets <= -NO_BOUND] = -NO_BOUND
            np.multiply(tick.floor, self._e_slack, out=self._l_slack)
        ax = self._ax
        ax[self._pos_rot] = tick.rot.view(np.float64)[self._rot_take] * self._rot_mult
        ax[self._pos_n] = tick.normals.view(np.float64) * self._n_mult
        solver = self._osqp
        solver.update(q=self._q, l=self._l, u=self._u, Ax=ax)
        sol = solver.solve(raise_error=False)
        info = sol.info
        if info.status_val == _OSQP_SOLVED:
            status = "solved"
        elif info.status_val == _OSQP_SOLVED_INACCURATE:
            status = "solved_inaccurate"
        else:
            status = ""
        z = None
        if status:
            xs = np.asarray(sol.x, dtype=np.float64)
            if math.isfinite(np.add.reduce(xs)):
                z = xs * self._D
        if z is None:  # the failed iterate is a poor warm start: back to the last good one
            lay = self.builder.layout
            if self._last_xs is not None and self._last_y is not None:
                solver.warm_start(x=self._last_xs, y=self._last_y)
            else:
                solver.warm_start(x=np.zeros(lay.n), y=np.zeros(lay.m))
        else:
            self._last_xs = xs
            self._last_y = np.asarray(sol.y, dtype=np.float64)
        return BackendSolution(z, status, str(info.status), int(info.iter))


# ---------------------------------------------------------------------------------- qpsolvers


class QpsolversBackend:
    """The textbook QP (:meth:`QpBuilder.assemble`) through ``qpsolvers.solve_problem``.

    Re-solved from scratch each tick with the previous solution as ``initvals``; dense
    matrices for solvers that are not in ``qpsolvers.sparse_solvers``.
    """

    def __init__(self, builder: QpBuilder, solver: str) -> None:
        self.builder = builder
        self.solver = solver
        self.name = QPSOLVERS_PREFIX + solver
        self._dense = solver not in qpsolvers.sparse_solvers
        cfg = builder.config
        self._kwargs: dict[str, object] = {}
        if solver == "osqp":
            self._kwargs = dict(eps_abs=cfg.eps_abs, eps_rel=cfg.eps_rel, max_iter=cfg.max_iter,
                                polishing=cfg.polishing,
                                adaptive_rho_interval=_ADAPTIVE_RHO_INTERVAL,
                                check_termination=_CHECK_TERMINATION, scaling=_QPSOLVERS_SCALING)
        self.reset()

    def reset(self) -> None:
        """Forget the previous solution."""
        self._last_z: np.ndarray | None = None

    def solve(self, tick: TickData) -> BackendSolution:
        """Assemble and solve; any solver exception is a failure."""
        problem = self.builder.assemble(tick).to_qpsolvers(dense=self._dense)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # failures are reported through the status
                sol = qpsolvers.solve_problem(problem, solver=self.solver,
                                              initvals=self._last_z, **self._kwargs)
        except Exception as exc:  # any backend error is a runtime failure here
            return BackendSolution(None, "", f"{type(exc).__name__}: {exc}", 0)
        iters = _iterations(sol.extras)
        if not (bool(sol.found) and sol.x is not None and np.all(np.isfinite(sol.x))):
            return BackendSolution(None, "", "not found", iters)
        self._last_z = np.array(sol.x, dtype=np.float64)
        return BackendSolution(self._last_z.copy(), "solved", "found", iters)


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
