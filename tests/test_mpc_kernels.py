"""The compiled cf-MPC tick against numpy oracles and the textbook QP.

Oracles: ``tests/cfmpc_numpy_oracle.py`` (the per-tick data written with vectorised numpy
calls), the textbook QP of ``build_qp`` with the states eliminated by dense linear algebra
(the condensed planar QP), and qpsolvers' DAQP on the textbook QP (the solution).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import qpsolvers
from cfmpc_numpy_oracle import numpy_fill, numpy_reachable_rows
from test_mpc import U_MAX, U_MIN, N, random_case

import raven_gym  # noqa: F401  (registers the envs)
from raven_gym.config import MpcConfig
from raven_gym.planning.cfmpc import CfMpc, kernels

TOL = 1e-12


def awkward_cases(rng: np.random.Generator, count: int) -> list[tuple]:
    """Random ticks plus the corner cases of the fill: heading wrap, a zero radius, an
    obstacle centre on a reference point and on the robot, ``u_prev`` outside the box."""
    cases = [random_case(rng) for _ in range(count)]
    for i, case in enumerate(cases[: count // 2]):
        state, ref, centers, radii, u_prev = (np.array(a, dtype=float) for a in case)
        if i % 4 == 0:
            ref[:, 2] += 2 * np.pi * rng.choice([-2, -1, 1, 3])
        if i % 4 == 1:
            radii[rng.integers(3)] = 0.0
        if i % 4 == 2:
            centers[0] = ref[rng.integers(1, N + 1), :2]
            centers[1] = ref[1, :2] if i % 8 == 2 else state[:2]
            ref[1, :2] = state[:2]
        if i % 4 == 3:
            u_prev = rng.uniform(U_MIN - 1.0, U_MAX + 1.0)
        cases[i] = (state, ref, centers, radii, u_prev)
    return cases


def recorded_ticks(steps: int = 150) -> list[tuple]:
    """``solve_trusted`` arguments of RavenMeta-v0 ticks (random meta actions)."""
    env = gym.make("RavenMeta-v0")
    env.action_space.seed(3)
    env.reset(seed=3)
    mpc = env.unwrapped.controller.mpc
    inner, ticks = mpc.solve_trusted, []

    def recording(*args):  # type: ignore[no-untyped-def]
        assert args[5:] == (None,)  # static obstacles: no velocities
        ticks.append(tuple(np.array(a, dtype=float) for a in args[:5]))
        return inner(*args)

    mpc.solve_trusted = recording
    for _ in range(steps):
        *_, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    env.close()
    return ticks


def assert_same_qp(a, b) -> None:
    for name in ("P", "G", "A"):
        np.testing.assert_allclose(getattr(a, name).toarray(), getattr(b, name).toarray(),
                                   rtol=0, atol=TOL, err_msg=name)
    for name in ("q", "h", "b", "lb", "ub"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=TOL, atol=TOL,
                                   err_msg=name)


@pytest.fixture(scope="module")
def ticks() -> list[tuple]:
    rng = np.random.default_rng(11)
    return awkward_cases(rng, 40) + recorded_ticks()[::3]


def test_compiled_fill_builds_the_numpy_oracles_qp(ticks: list[tuple]) -> None:
    mpc = CfMpc(num_obstacles=3)
    b = mpc.builder
    for case in ticks:
        x0, ref, centers, radii, u_prev = mpc.check_inputs(*case)
        got = b.fill(x0, ref, centers, radii, u_prev)
        want = numpy_fill(b, x0, ref, centers, radii, u_prev)
        for name, g, w in zip(got._fields, got, want):
            np.testing.assert_allclose(g, w, rtol=TOL, atol=TOL, err_msg=name)
        assert_same_qp(b.assemble(got), b.assemble(want))
        np.testing.assert_array_equal(b.reachable_rows(got), numpy_reachable_rows(b, want))
        assert_same_qp(mpc.build_qp(*case, prune=True), b.assemble(want, prune=True))


def test_condensed_planar_qp_is_the_textbook_qp_with_states_eliminated(ticks) -> None:
    mpc = CfMpc(num_obstacles=3)
    b, back, lay = mpc.builder, mpc.backend, mpc.builder.layout
    n_x, n_u = 3 * N, 3 * N
    for case in ticks[::2]:
        qp = mpc.build_qp(*case, prune=True)
        tick = b.fill(*mpc.check_inputs(*case))
        rows = kernels.planar_qp(tick.q_x, tick.q_u, tick.rot, tick.normals, tick.offsets,
                                 tick.floor, tick.u_lo, tick.u_hi, back._c_pos, back._h_xy0,
                                 b.dt, back._n_rate, back._h, back._f, back._a, back._bl,
                                 back._bu, back._psi_f)
        # z = T (u, delta): dynamics A_x x + A_u u = 0 solved densely for the states.
        a = qp.A.toarray()
        t = np.zeros((lay.n, lay.n - n_x))
        t[:n_x, :n_u] = -np.linalg.solve(a[:, :n_x], a[:, n_x : n_x + n_u])
        t[n_x:] = np.eye(lay.n - n_x)
        h_red = t.T @ qp.P.toarray() @ t
        f_red = t.T @ qp.q
        planar = np.r_[np.arange(N)[:, None] * 3 + np.array([0, 1])].ravel()
        planar = np.concatenate([planar, n_u + np.arange(b.K)])
        heading = 3 * np.arange(N) + 2
        np.testing.assert_allclose(back._h, h_red[np.ix_(planar, planar)], rtol=0, atol=1e-9)
        np.testing.assert_allclose(back._f, f_red[planar], rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(back._psi_f, f_red[heading], rtol=1e-10, atol=1e-10)
        # No coupling between the parts: the cross block vanishes.
        assert np.abs(h_red[np.ix_(planar, heading)]).max() < 1e-9
        # Collision rows: the textbook's pruned half-planes -G z <= -h, mapped by T.
        g_coll = -(qp.G.toarray()[6 * N :] @ t)[:, planar]
        n_w, n_rate = back._n_w, back._n_rate
        assert rows - n_rate == g_coll.shape[0]
        np.testing.assert_allclose(back._a[n_rate:rows], g_coll, rtol=0, atol=1e-12)
        np.testing.assert_allclose(back._bl[n_w + n_rate : n_w + rows], -qp.h[6 * N :],
                                   rtol=TOL, atol=TOL)


def test_solution_agrees_with_qpsolvers_daqp_on_the_textbook_qp(ticks) -> None:
    mpc = CfMpc(MpcConfig(solver="daqp-native"), num_obstacles=3)
    for case in ticks[::2]:
        qp = mpc.build_qp(*case)
        ref = qpsolvers.solve_problem(qp.to_qpsolvers(dense=True), solver="daqp")
        assert ref.found
        mpc.reset()
        res = mpc.solve(*case)
        assert res.ok
        u = ref.x[qp.inputs_index].reshape(N, 3)
        np.testing.assert_allclose(res.inputs, u, rtol=0, atol=1e-6)
        np.testing.assert_allclose(res.slack, np.maximum(ref.x[qp.slack_index], 0), atol=1e-6)
