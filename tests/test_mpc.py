"""cf-MPC tests against independent oracles (bounds, half-planes, another QP solver, analytics)."""

from __future__ import annotations

import daqp
import numpy as np
import pytest
import qpsolvers

from raven_gym.config import MpcConfig
from raven_gym.planning.cfmpc import MPC_STATUSES, BackendSolution, CfMpc

N = 20
DT = 0.1
CTRL_DT = 0.02
CFG = MpcConfig()
U_MIN = np.array(CFG.u_min)
U_MAX = np.array(CFG.u_max)
DU = np.array(CFG.du_max)
BOUND_TOL = 1e-9  # the returned plan is projected onto the bounds: exact up to round-off


def line_reference(state: np.ndarray, heading: float, speed: float, n: int = N,
                   dt: float = DT) -> np.ndarray:
    """(n+1, 3) reference from the robot's position along ``heading`` at ``speed``."""
    k = np.arange(n + 1)[:, None]
    ref = np.empty((n + 1, 3))
    ref[:, :2] = state[:2] + k * speed * dt * np.array([np.cos(heading), np.sin(heading)])
    ref[:, 2] = heading
    return ref


def random_case(rng: np.random.Generator, num_obstacles: int = 3):
    state = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi)])
    heading = state[2] + rng.uniform(-1.5, 1.5)
    ref = line_reference(state, heading, rng.uniform(0.0, 0.8))
    # Obstacles near the reference so that half-planes are often active (or violated).
    mid = ref[rng.integers(1, N + 1, size=num_obstacles), :2]
    centers = mid + rng.normal(0.0, 0.9, size=(num_obstacles, 2))
    radii = rng.uniform(0.5, 1.2, size=num_obstacles)
    u_prev = rng.uniform(U_MIN, U_MAX)
    return state, ref, centers, radii, u_prev


def halfplane_violation(states: np.ndarray, ref: np.ndarray, centers: np.ndarray,
                        radii: np.ndarray) -> np.ndarray:
    """Oracle: (K,) max_k (R_j - n_kj . (p_k - o_j)), n_kj = unit(ref_k - o_j), k = 1..N."""
    out = np.full(len(radii), -np.inf)
    for j, (o, r) in enumerate(zip(centers, radii)):
        for k in range(1, ref.shape[0]):
            n = (ref[k, :2] - o) / np.linalg.norm(ref[k, :2] - o)
            out[j] = max(out[j], r - n @ (states[k, :2] - o))
    return out


def assert_bounds(result, u_prev: np.ndarray) -> None:
    u = result.inputs
    assert np.all(u >= U_MIN - BOUND_TOL) and np.all(u <= U_MAX + BOUND_TOL)
    u_prev = np.clip(u_prev, U_MIN, U_MAX)
    assert np.all(np.abs(u[0] - u_prev) <= DU * CTRL_DT + BOUND_TOL)
    assert np.all(np.abs(np.diff(u, axis=0)) <= DU * DT + BOUND_TOL)
    np.testing.assert_array_equal(result.command, u[0])


@pytest.mark.parametrize("solver", ["osqp", "daqp", "daqp-native"])
def test_bounds_hold_on_random_states(solver: str) -> None:
    rng = np.random.default_rng(0)
    mpc = CfMpc(MpcConfig(solver=solver), num_obstacles=3, ctrl_dt=CTRL_DT)
    solved = 0
    for _ in range(60):
        state, ref, centers, radii, u_prev = random_case(rng)
        res = mpc.solve(state, ref, centers, radii, u_prev)
        assert res.status in MPC_STATUSES
        solved += res.ok
        assert res.states.shape == (N + 1, 3) and res.inputs.shape == (N, 3)
        np.testing.assert_allclose(res.states[0], state)
        assert_bounds(res, u_prev)  # whatever the status, fallbacks included
    # Unrelated random problems in a row are OSQP's worst case (a poor warm start and
    # violated half-planes, which ADMM converges on slowly); a rare max_iter is a fallback.
    assert solved >= (57 if solver == "osqp" else 60)


@pytest.mark.parametrize(("solver", "tol"), [("daqp", 1e-6), ("osqp", 5e-3), ("daqp-native", 1e-6)])
def test_collision_halfplanes_hold_or_slack_equals_violation(solver: str, tol: float) -> None:
    rng = np.random.default_rng(1)
    mpc = CfMpc(MpcConfig(solver=solver), num_obstacles=3, ctrl_dt=CTRL_DT)
    violated = 0
    for _ in range(40):
        state, ref, centers, radii, u_prev = random_case(rng)
        res = mpc.solve(state, ref, centers, radii, u_prev)
        viol = halfplane_violation(res.states, ref, centers, radii)
        assert np.all(res.slack >= 0.0)
        # Exact penalty: at the optimum delta_j is the largest violation of obstacle j.
        np.testing.assert_allclose(res.slack, np.maximum(viol, 0.0), atol=tol)
        violated += int(np.any(res.slack > 1e-3))
    assert violated > 0  # the cases do exercise the slack


def test_native_osqp_agrees_with_daqp_on_the_built_qp() -> None:
    rng = np.random.default_rng(2)
    tight = MpcConfig(solver="osqp", eps_abs=1e-7, eps_rel=1e-7, max_iter=50000)
    for cfg, tol in ((tight, 1e-3), (MpcConfig(solver="osqp"), 2e-2)):
        mpc = CfMpc(cfg, num_obstacles=3, ctrl_dt=CTRL_DT)
        for _ in range(15):
            state, ref, centers, radii, u_prev = random_case(rng)
            qp = mpc.build_qp(state, ref, centers, radii, u_prev)
            z = qpsolvers.solve_qp(qp.P.toarray(), qp.q, qp.G.toarray(), qp.h, qp.A.toarray(),
                                   qp.b, qp.lb, qp.ub, solver="daqp")
            assert z is not None
            res = mpc.solve(state, ref, centers, radii, u_prev)
            assert res.ok
            np.testing.assert_allclose(res.command, z[qp.inputs_index][:3], atol=tol)
            # The states slice is relative to the measured state.
            x_qp = z[qp.states_index].reshape(N, 3) + state
            np.testing.assert_allclose(res.states[1:], x_qp, atol=50 * tol)


def test_qpsolvers_backend_matches_native() -> None:
    rng = np.random.default_rng(3)
    native = CfMpc(MpcConfig(solver="osqp", eps_abs=1e-7, eps_rel=1e-7, max_iter=50000))
    daqp = CfMpc(MpcConfig(solver="daqp"))
    via_qpsolvers = CfMpc(MpcConfig(solver="qpsolvers:osqp", eps_abs=1e-7, eps_rel=1e-7,
                                    max_iter=50000))
    assert native.solver == "osqp" and daqp.solver == "qpsolvers:daqp"
    assert via_qpsolvers.solver == "qpsolvers:osqp"
    for _ in range(10):
        case = random_case(rng)
        a, b, c = (m.solve(*case) for m in (native, daqp, via_qpsolvers))
        assert b.status == "solved" and c.ok
        np.testing.assert_allclose(a.command, b.command, atol=1e-3)
        np.testing.assert_allclose(c.command, b.command, atol=1e-3)


@pytest.mark.parametrize("num_obstacles", [0, 3])
def test_straight_line_steady_state_is_exact(num_obstacles: int) -> None:
    """At v_ref on a straight reference the optimum is u = (v_ref, 0, 0), states = reference."""
    v = 0.6
    heading = 0.7
    state = np.array([1.0, -2.0, heading])
    ref = line_reference(state, heading, v)
    direction = np.array([np.cos(heading), np.sin(heading)])
    normal = np.array([-direction[1], direction[0]])
    # Obstacles well clear of the line (their half-planes are inactive).
    centers = (state[:2] + np.outer([0.5, 1.0, 1.5], direction) * 2
               + np.outer([3.0, -3.0, 4.0], normal))[:num_obstacles]
    radii = np.ones(num_obstacles)
    # OSQP at the default tolerances (cold start here) is accurate to a few mm/s.
    for solver, tol in (("osqp", 3e-3), ("daqp", 1e-9), ("daqp-native", 1e-9)):
        mpc = CfMpc(MpcConfig(solver=solver), num_obstacles=num_obstacles)
        res = mpc.solve(state, ref, centers, radii, np.array([v, 0.0, 0.0]))
        assert res.ok
        np.testing.assert_allclose(res.inputs, np.tile([v, 0.0, 0.0], (N, 1)), atol=tol)
        np.testing.assert_allclose(res.states, ref, atol=tol)
        np.testing.assert_allclose(res.states[:, 2], heading, atol=tol)  # no heading error
        assert res.slack.shape == (num_obstacles,)
        np.testing.assert_allclose(res.slack, 0.0, atol=tol)


def test_from_rest_accelerates_at_the_rate_limit_along_heading() -> None:
    """Far behind a fast reference the first move is the full first-tick acceleration."""
    state = np.zeros(3)
    ref = line_reference(state, 0.0, 0.8)
    ref[:, 0] += 0.5  # reference runs ahead: the robot must speed up as fast as allowed
    res = CfMpc(MpcConfig(solver="daqp"), num_obstacles=0).solve(
        state, ref, np.zeros((0, 2)), np.zeros(0), np.zeros(3))
    np.testing.assert_allclose(res.command, [DU[0] * CTRL_DT, 0.0, 0.0], atol=1e-9)
    # then + du dt per step until v_max of the box
    expected = np.minimum(DU[0] * CTRL_DT + DU[0] * DT * np.arange(N), U_MAX[0])
    assert np.all(res.inputs[:, 0] <= expected + 1e-9)
    np.testing.assert_allclose(res.inputs[:5, 0], expected[:5], atol=1e-6)


def test_solver_failure_brakes_within_rate_bounds() -> None:
    mpc = CfMpc(MpcConfig(solver="osqp", max_iter=1), num_obstacles=3)
    rng = np.random.default_rng(4)
    state, ref, centers, radii, _ = random_case(rng)
    u_prev = np.array([0.8, -0.3, 0.6])
    res = mpc.solve(state, ref, centers, radii, u_prev)
    assert res.status == "fallback_brake" and not res.ok
    assert_bounds(res, u_prev)
    # Braking: each axis moves towards zero by the full rate bound, never past zero.
    np.testing.assert_allclose(res.command, u_prev - np.sign(u_prev) * DU * CTRL_DT)
    assert np.all(np.abs(res.inputs[1:]) <= np.abs(res.inputs[:-1]) + 1e-12)
    np.testing.assert_array_equal(res.inputs[-1], 0.0)
    assert np.all(np.isfinite(res.states)) and res.slack.shape == (3,)


def test_solver_failure_reuses_shifted_plan_until_stale(monkeypatch: pytest.MonkeyPatch) -> None:
    mpc = CfMpc(MpcConfig(max_plan_age=0.2), num_obstacles=3)
    rng = np.random.default_rng(5)
    state, ref, centers, radii, u_prev = random_case(rng)
    good = mpc.solve(state, ref, centers, radii, u_prev)
    assert good.ok
    # Simulate the solver failing from now on (the backend returns no solution).
    monkeypatch.setattr(mpc.backend, "solve",
                        lambda tick: BackendSolution(None, "", "simulated", 0))
    u = good.command
    statuses = []
    for tick in range(1, 15):
        res = mpc.solve(state, ref, centers, radii, u)
        statuses.append(res.status)
        assert_bounds(res, u)
        if res.status == "fallback_shifted":
            shift = int(np.floor(tick * CTRL_DT / DT + 1e-9))
            target = good.inputs[min(shift, N - 1)]
            # the shifted plan, clipped to the rate bound around the last command
            np.testing.assert_allclose(
                res.command, np.clip(target, u - DU * CTRL_DT, u + DU * CTRL_DT), atol=1e-12)
        u = res.command
    # 0.2 s = 10 ticks of plan reuse, then the plan is stale and the MPC brakes.
    assert statuses[:10] == ["fallback_shifted"] * 10
    assert set(statuses[10:]) == {"fallback_brake"}


@pytest.mark.parametrize("solver", ["daqp-native", "osqp"])
def test_failure_then_recovery_and_reset_are_deterministic(solver: str) -> None:
    rng = np.random.default_rng(6)
    cases = [random_case(rng) for _ in range(8)]
    a, b = CfMpc(MpcConfig(solver=solver)), CfMpc(MpcConfig(solver=solver))
    run_a = [a.solve(*c) for c in cases]
    run_b = [b.solve(*c) for c in cases]
    a.reset()
    run_c = [a.solve(*c) for c in cases]
    for x, y, z in zip(run_a, run_b, run_c):
        assert x.command.tobytes() == y.command.tobytes() == z.command.tobytes()
        assert x.states.tobytes() == y.states.tobytes() == z.states.tobytes()
        assert x.iterations == y.iterations == z.iterations


def test_fixed_sparsity_pattern() -> None:
    """A normal that is exactly axis-aligned (a 0.0 entry) keeps its slot in A."""
    mpc = CfMpc()
    state = np.zeros(3)
    ref = line_reference(state, 0.0, 0.5)
    # Centres straight below reference points (x = 0.05 k): those normals have n_x == 0.0.
    below = np.array([[1.0, -3.0], [0.5, -3.0], [0.25, -3.0]])
    qp1 = mpc.build_qp(state, ref, below, np.ones(3), np.zeros(3))
    qp2 = mpc.build_qp(state, ref, np.array([[1.0, 2.0], [3.0, 1.0], [-1.0, -1.0]]),
                       np.ones(3), np.zeros(3))
    for m1, m2 in ((qp1.osqp.A, qp2.osqp.A), (qp1.osqp.P, qp2.osqp.P)):
        np.testing.assert_array_equal(m1.indices, m2.indices)
        np.testing.assert_array_equal(m1.indptr, m2.indptr)
    assert np.any(qp1.osqp.A.data == 0.0)  # explicit zeros are stored
    n = 6 * N + 3
    assert qp1.P.shape == (n, n) and qp1.q.shape == (n,)
    assert qp1.A.shape == (3 * N, n) and qp1.G.shape == (6 * N + 3 * N, n)
    np.testing.assert_array_equal(qp1.P.toarray(), qp1.P.toarray().T)
    np.testing.assert_allclose(np.triu(qp1.P.toarray()), qp1.osqp.P.toarray())


def test_zero_obstacles_and_zero_radius() -> None:
    state = np.zeros(3)
    ref = line_reference(state, 0.0, 0.5)
    res = CfMpc(num_obstacles=0).solve(state, ref, np.zeros((0, 2)), np.zeros(0), np.zeros(3))
    assert res.ok and res.slack.shape == (0,)
    # A dropped obstacle (R = 0) sitting on the reference imposes nothing.
    on_line = np.array([[1.0, 0.0]])
    free = CfMpc(num_obstacles=1).solve(state, ref, on_line, np.zeros(1), np.zeros(3))
    np.testing.assert_allclose(free.command, res.command, atol=1e-4)
    np.testing.assert_allclose(free.slack, 0.0)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(state=np.zeros(2)), "state"),
        (dict(state=np.array([0.0, np.nan, 0.0])), "state"),
        (dict(reference=np.zeros((N, 3))), "reference"),
        (dict(centers=np.zeros((2, 2))), "centers"),
        (dict(radii=np.ones(2)), "radii"),
        (dict(radii=-np.ones(3)), "radii"),
        (dict(u_prev=np.array([0.0, np.inf, 0.0])), "u_prev"),
    ],
)
def test_bad_input_raises_naming_the_argument(kwargs: dict, name: str) -> None:
    args = dict(state=np.zeros(3), reference=line_reference(np.zeros(3), 0.0, 0.5),
                centers=np.ones((3, 2)) * 5, radii=np.ones(3), u_prev=np.zeros(3))
    args.update(kwargs)
    mpc = CfMpc()
    with pytest.raises(ValueError, match=name):
        mpc.solve(**args)
    with pytest.raises(ValueError, match=name):
        mpc.build_qp(**args)


def test_unknown_solver_names_argument_and_allowed_list() -> None:
    with pytest.raises(ValueError, match=r"solver.*'osqp', 'daqp-native'.*daqp.*got 'nosuch'"):
        CfMpc(MpcConfig(solver="nosuch"))
    with pytest.raises(ValueError, match="solver"):
        CfMpc(MpcConfig(solver="qpsolvers:nosuch"))
    with pytest.raises(ValueError, match="num_obstacles"):
        CfMpc(num_obstacles=-1)
    with pytest.raises(ValueError, match="ctrl_dt"):
        CfMpc(ctrl_dt=0.0)
    assert "daqp" in qpsolvers.available_solvers


def test_slack_floor_is_implied_and_leaves_the_solution_unchanged() -> None:
    # The slack's lower bound is the violation no feasible input can avoid: dropping it back to
    # 0 gives the same QP optimum (daqp, tight), and it is attained (> 0) on some cases.
    rng = np.random.default_rng(7)
    mpc = CfMpc(MpcConfig(solver="daqp"), num_obstacles=3, ctrl_dt=CTRL_DT)
    active = 0
    for _ in range(40):
        state, ref, centers, radii, u_prev = random_case(rng)
        qp = mpc.build_qp(state, ref, centers, radii, u_prev)
        floor = qp.lb[qp.slack_index]
        assert np.all(floor >= 0.0)
        lb0 = qp.lb.copy()
        lb0[qp.slack_index] = 0.0
        args = (qp.P.toarray(), qp.q, qp.G.toarray(), qp.h, qp.A.toarray(), qp.b)
        z = qpsolvers.solve_qp(*args, qp.lb, qp.ub, solver="daqp")
        z0 = qpsolvers.solve_qp(*args, lb0, qp.ub, solver="daqp")
        assert z is not None and z0 is not None
        np.testing.assert_allclose(z, z0, atol=1e-6)
        assert np.all(z0[qp.slack_index] >= floor - 1e-9)
        active += int(np.any(floor > 1e-3))
    assert active >= 5


# --------------------------------------------------------------------------- daqp-native


def closed_loop_cases(rng: np.random.Generator, steps: int = 40):
    """Consecutive ticks of a kinematic closed loop with radii that jump every tick."""
    state, ref, centers, radii, _ = random_case(rng)
    mpc = CfMpc(MpcConfig(solver="daqp"), num_obstacles=3, ctrl_dt=CTRL_DT)
    u = np.zeros(3)
    for _ in range(steps):
        radii = np.clip(radii + rng.normal(0.0, 0.15, size=3), 0.3, 1.5)
        yield state.copy(), ref.copy(), centers, radii.copy(), u.copy()
        u = mpc.solve(state, ref, centers, radii, u).command
        c, s_ = np.cos(state[2]), np.sin(state[2])
        state = state + CTRL_DT * np.array([c * u[0] - s_ * u[1], s_ * u[0] + c * u[1], u[2]])
        ref = ref + (ref[1] - ref[0])  # the reference moves on with the robot


def test_daqp_native_agrees_with_qpsolvers_daqp_and_osqp() -> None:
    """Condensed QP (daqp.Model, warm-started) == sparse QP (qpsolvers daqp) == native OSQP."""
    rng = np.random.default_rng(8)
    native = CfMpc(MpcConfig(solver="daqp-native"), num_obstacles=3, ctrl_dt=CTRL_DT)
    dense = CfMpc(MpcConfig(solver="daqp"), num_obstacles=3, ctrl_dt=CTRL_DT)
    tight = MpcConfig(solver="osqp", eps_abs=1e-7, eps_rel=1e-7, max_iter=50000)
    osqp_tight = CfMpc(tight, num_obstacles=3, ctrl_dt=CTRL_DT)
    assert native.solver == "daqp-native"
    cases = [random_case(rng) for _ in range(30)] + list(closed_loop_cases(rng))
    for case in cases:
        a, b, c = (m.solve(*case) for m in (native, dense, osqp_tight))
        assert a.status == "solved" and a.ok and a.solver_status == "daqp exitflag 1"
        assert a.iterations > 0
        np.testing.assert_allclose(a.inputs, b.inputs, atol=1e-6)
        np.testing.assert_allclose(a.states, b.states, atol=1e-6)
        np.testing.assert_allclose(a.slack, b.slack, atol=1e-6)
        np.testing.assert_allclose(a.command, c.command, atol=1e-3)
        assert_bounds(a, case[4])


def test_daqp_native_states_are_the_model_rollout() -> None:
    rng = np.random.default_rng(9)
    mpc = CfMpc(MpcConfig(solver="daqp-native"), num_obstacles=3, ctrl_dt=CTRL_DT)
    for _ in range(10):
        state, ref, centers, radii, u_prev = random_case(rng)
        res = mpc.solve(state, ref, centers, radii, u_prev)
        np.testing.assert_allclose(
            res.states, mpc.rollout(state, ref, centers, radii, u_prev, res.inputs), atol=1e-9)
        np.testing.assert_allclose(res.states[0], state)


def test_daqp_native_failure_falls_back_and_recovers(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(10)
    state, ref, centers, radii, _ = random_case(rng)
    u_prev = np.array([0.8, -0.3, 0.6])
    # Iteration cap hit: DAQP reports failure, the MPC brakes within the rate bounds.
    capped = CfMpc(MpcConfig(solver="daqp-native", max_iter=1), num_obstacles=3)
    res = capped.solve(state, ref, centers, radii, u_prev)
    assert res.status == "fallback_brake" and not res.ok
    assert res.solver_status.startswith("daqp exitflag -")
    assert_bounds(res, u_prev)
    np.testing.assert_allclose(res.command, u_prev - np.sign(u_prev) * DU * CTRL_DT)
    # A backend exception is a failure too; the next tick solves again from scratch.
    mpc = CfMpc(MpcConfig(solver="daqp-native"), num_obstacles=3)
    good = mpc.solve(state, ref, centers, radii, u_prev)
    assert good.ok

    def broken(*_: object, **__: object) -> None:
        raise RuntimeError("simulated")

    with monkeypatch.context() as patch:
        patch.setattr(daqp, "solve", broken)
        bad = mpc.solve(state, ref, centers, radii, good.command)
    assert bad.status == "fallback_shifted" and "simulated" in bad.solver_status
    assert_bounds(bad, good.command)
    again = mpc.solve(state, ref, centers, radii, good.command)
    assert again.ok
    fresh = CfMpc(MpcConfig(solver="daqp-native"), num_obstacles=3).solve(
        state, ref, centers, radii, good.command)
    np.testing.assert_allclose(again.inputs, fresh.inputs, atol=1e-9)


def test_daqp_native_deterministic_and_reset() -> None:
    rng = np.random.default_rng(11)
    cases = list(closed_loop_cases(rng, steps=15))
    a = CfMpc(MpcConfig(solver="daqp-native"))
    b = CfMpc(MpcConfig(solver="daqp-native"))
    run_a = [a.solve(*c) for c in cases]
    run_b = [b.solve(*c) for c in cases]
    a.reset()
    run_c = [a.solve(*c) for c in cases]
    for x, y, z in zip(run_a, run_b, run_c):
        assert x.command.tobytes() == y.command.tobytes() == z.command.tobytes()
        assert x.iterations == y.iterations == z.iterations


def test_daqp_native_zero_obstacles_and_dropped_obstacle() -> None:
    state = np.zeros(3)
    ref = line_reference(state, 0.0, 0.5)
    cfg = MpcConfig(solver="daqp-native")
    res = CfMpc(cfg, num_obstacles=0).solve(state, ref, np.zeros((0, 2)), np.zeros(0),
                                            np.zeros(3))
    assert res.ok and res.slack.shape == (0,)
    free = CfMpc(cfg, num_obstacles=1).solve(state, ref, np.array([[1.0, 0.0]]), np.zeros(1),
                                             np.zeros(3))
    assert free.ok
    np.testing.assert_allclose(free.command, res.command, atol=1e-9)
    np.testing.assert_allclose(free.slack, 0.0)
    one_step = CfMpc(MpcConfig(solver="daqp-native", horizon=1), num_obstacles=2).solve(
        state, ref[:2], np.array([[1.0, 0.0], [0.0, 2.0]]), np.ones(2), np.zeros(3))
    assert one_step.ok and one_step.inputs.shape == (1, 3)


# --------------------------------------------------------------------------- pruning


def admissible_inputs(rng: np.random.Generator, u_prev: np.ndarray, n: int = N) -> np.ndarray:
    """(n, 3) random inputs within the box and the rate bounds chained from ``u_prev``."""
    u = np.empty((n, 3))
    prev = np.clip(u_prev, U_MIN, U_MAX)
    for k in range(n):
        step = DU * (CTRL_DT if k == 0 else DT)
        # bang-bang-ish draws reach the corners of the reachable set
        d = rng.choice([-1.0, 1.0, rng.uniform(-1, 1)], size=3) * step
        prev = np.clip(prev + d, U_MIN, U_MAX)
        u[k] = prev
    return u


def test_pruned_halfplanes_hold_for_every_admissible_trajectory() -> None:
    """Oracle: the model rollout of random admissible inputs never violates a dropped row."""
    rng = np.random.default_rng(12)
    mpc = CfMpc(num_obstacles=3, ctrl_dt=CTRL_DT)
    dropped_total = 0
    for _ in range(30):
        state, ref, centers, radii, u_prev = random_case(rng)
        full = mpc.build_qp(state, ref, centers, radii, u_prev)
        pruned = mpc.build_qp(state, ref, centers, radii, u_prev, prune=True)
        n_rate = 6 * N
        g_full = full.G.toarray()[n_rate:]
        h_full = full.h[n_rate:]
        # which rows were kept: match them in the full block
        kept_rows = {tuple(np.round(np.r_[row, h], 12)) for row, h in
                     zip(pruned.G.toarray()[n_rate:], pruned.h[n_rate:])}
        dropped = [i for i, (row, h) in enumerate(zip(g_full, h_full))
                   if tuple(np.round(np.r_[row, h], 12)) not in kept_rows]
        dropped_total += len(dropped)
        for _ in range(40):
            u = admissible_inputs(rng, u_prev)
            states = mpc.rollout(state, ref, centers, radii, u_prev, u)
            z = np.zeros(full.P.shape[0])
            z[full.states_index] = (states[1:] - state).ravel()
            z[full.inputs_index] = u.ravel()  # delta = 0
            assert np.all(g_full[dropped] @ z <= h_full[dropped] + 1e-9)
    assert dropped_total > 0  # the cases do drop rows


def test_pruning_leaves_the_qp_solution_unchanged() -> None:
    """Full QP vs pruned QP through qpsolvers daqp, on random and closed-loop ticks."""
    rng = np.random.default_rng(13)
    mpc = CfMpc(num_obstacles=3, ctrl_dt=CTRL_DT)
    cases = [random_case(rng) for _ in range(25)] + list(closed_loop_cases(rng, steps=25))
    for case in cases:
        zs = []
        for prune in (False, True):
            qp = mpc.build_qp(*case, prune=prune)
            zs.append(qpsolvers.solve_qp(qp.P.toarray(), qp.q, qp.G.toarray(), qp.h,
                                         qp.A.toarray(), qp.b, qp.lb, qp.ub, solver="daqp"))
        assert zs[0] is not None and zs[1] is not None
        np.testing.assert_allclose(zs[1], zs[0], atol=1e-7)


def test_default_backend_is_condensed_daqp_and_agrees_with_qpsolvers_daqp() -> None:
    assert MpcConfig().solver == "daqp-native"
    mpc = CfMpc(num_obstacles=3, ctrl_dt=CTRL_DT)
    assert mpc.solver == "daqp-native"
    rng = np.random.default_rng(14)
    for case in list(closed_loop_cases(rng, steps=30)):
        qp = mpc.build_qp(*case)
        z = qpsolvers.solve_qp(qp.P.toarray(), qp.q, qp.G.toarray(), qp.h, qp.A.toarray(),
                               qp.b, qp.lb, qp.ub, solver="daqp")
        res = mpc.solve(*case)
        assert res.status == "solved"
        np.testing.assert_allclose(res.inputs, z[qp.inputs_index].reshape(N, 3), atol=1e-6)
        np.testing.assert_allclose(res.slack, z[qp.slack_index], atol=1e-6)
