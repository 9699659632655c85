"""DAVG + cf-MPC controller in closed loop with a kinematic model of the T1's locomotion."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
import pytest

from raven_gym.config import MpcConfig
from raven_gym.planning.cfmpc import MPC_STATUSES, CfMpc
from raven_gym.planning.controller import DavgCfMpcController
from raven_gym.planning.davg import PATH_STATUSES

CTRL_DT = 0.02
TAU = 0.15  # first-order lag of the locomotion [s]
ACCEL = np.array([1.0, 1.0, 2.0])  # slew limit (m/s^2, m/s^2, rad/s^2)
R_PEN = 1.0
PAPER = dict(
    start=(3.0, -1.0, -1.57),
    goal=(6.0, 1.8, 0.0),
    centers=((5.4, -1.4), (4.4, 1.0), (3.0, 1.5)),
)


def wrap(a: float) -> float:
    return (a + np.pi) % (2 * np.pi) - np.pi


@dataclass
class Episode:
    success: bool
    time: float | None
    max_penetration: float
    mpc_statuses: dict[str, int]
    plan_statuses: dict[str, int]
    commands: np.ndarray


def simulate(controller: DavgCfMpcController, start, goal, centers, *, delay_ticks: int = 0,
             radii=None, t_max: float = 20.0) -> Episode:
    """Integrate the body-frame command: delay FIFO -> slew limit -> first-order lag -> pose."""
    controller.reset()
    x = np.array(start, dtype=float)
    g = np.array(goal, dtype=float)
    c = np.array(centers, dtype=float).reshape(-1, 2)
    slewed = np.zeros(3)
    vel = np.zeros(3)
    fifo = deque([np.zeros(3)] * delay_ticks)
    lag = 1.0 - np.exp(-CTRL_DT / TAU)
    pen = 0.0
    mpc_st: dict[str, int] = {}
    plan_st: dict[str, int] = {}
    commands = []
    for tick in range(int(round(t_max / CTRL_DT))):
        u, info = controller.command(x, g, c, radii)
        assert np.all(np.isfinite(u))
        commands.append(u)
        mpc_st[info["mpc_status"]] = mpc_st.get(info["mpc_status"], 0) + 1
        plan_st[info["plan_status"]] = plan_st.get(info["plan_status"], 0) + 1
        fifo.append(u)
        applied = fifo.popleft()
        slewed = slewed + np.clip(applied - slewed, -ACCEL * CTRL_DT, ACCEL * CTRL_DT)
        vel = vel + lag * (slewed - vel)
        cs, sn = np.cos(x[2]), np.sin(x[2])
        x = x + CTRL_DT * np.array([cs * vel[0] - sn * vel[1], sn * vel[0] + cs * vel[1], vel[2]])
        if len(c):
            pen = max(pen, float(np.max(R_PEN - np.linalg.norm(x[:2] - c, axis=1))))
        if np.linalg.norm(x[:2] - g[:2]) < 0.2 and abs(wrap(x[2] - g[2])) < 0.2:
            return Episode(True, (tick + 1) * CTRL_DT, pen, mpc_st, plan_st, np.array(commands))
    return Episode(False, None, pen, mpc_st, plan_st, np.array(commands))


def random_scene(rng: np.random.Generator):
    """Start/goal 5-8 m apart, three 1 m keep-out circles near the line, all clear."""
    while True:
        start = np.array([rng.uniform(0, 2), rng.uniform(-2.5, 2.5), rng.uniform(-np.pi, np.pi)])
        ang = rng.uniform(-0.6, 0.6)
        dist = rng.uniform(5.0, 8.0)
        goal = np.array([start[0] + dist * np.cos(ang), start[1] + dist * np.sin(ang),
                         rng.uniform(-np.pi, np.pi)])
        t = rng.uniform(0.25, 0.75, size=3)
        centers = start[:2] + t[:, None] * (goal[:2] - start[:2]) + rng.normal(0, 0.8, (3, 2))
        gaps = [np.linalg.norm(centers[i] - centers[j]) for i in range(3) for j in range(i)]
        clear = [np.min(np.linalg.norm(centers - p[:2], axis=1)) for p in (start, goal)]
        if min(gaps) > 1.6 and min(clear) > R_PEN + 0.3:
            return start, goal, centers


def test_paper_scenario_reaches_goal_without_penetration() -> None:
    ep = simulate(DavgCfMpcController.baseline(radius=1.0), **PAPER)
    assert ep.success, ep
    assert ep.time is not None and ep.time < 20.0
    assert ep.max_penetration < 0.05
    assert set(ep.mpc_statuses) <= {"solved", "solved_inaccurate"}
    print(f"paper scenario: t = {ep.time:.2f} s, max penetration = {ep.max_penetration:.4f} m")


def test_paper_scenario_with_explicit_radii_matches_baseline() -> None:
    a = simulate(DavgCfMpcController.baseline(radius=1.0), **PAPER, t_max=2.0)
    b = simulate(DavgCfMpcController(), **PAPER, radii=np.ones(3), t_max=2.0)
    assert a.commands.tobytes() == b.commands.tobytes()  # and bit-for-bit deterministic


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(4))
def test_random_scenes_reach_goal(seed: int) -> None:
    start, goal, centers = random_scene(np.random.default_rng(100 + seed))
    ep = simulate(DavgCfMpcController.baseline(radius=1.0), start, goal, centers)
    assert ep.success, (start, goal, centers, ep.mpc_statuses, ep.plan_statuses)
    assert ep.max_penetration < 0.05


@pytest.mark.slow
def test_paper_scenario_with_three_tick_delay_does_not_crash() -> None:
    ep = simulate(DavgCfMpcController.baseline(radius=1.0), **PAPER, delay_ticks=3)
    assert set(ep.mpc_statuses) <= set(MPC_STATUSES)
    assert set(ep.plan_statuses) <= set(PATH_STATUSES)
    print(f"3-tick delay: success={ep.success}, t={ep.time}, "
          f"max penetration={ep.max_penetration:.4f} m, mpc={ep.mpc_statuses}")


def test_command_info_and_u_prev() -> None:
    ctrl = DavgCfMpcController()
    u, info = ctrl.command(PAPER["start"], PAPER["goal"], PAPER["centers"], np.full(3, 1.2))
    assert set(info) >= {"plan_status", "mpc_status", "path", "reference", "mpc"}
    assert info["plan_status"] == "ok" and info["mpc_status"] == "solved"
    np.testing.assert_allclose(info["path"].radii, 1.2)
    np.testing.assert_array_equal(ctrl.u_prev, u)
    np.testing.assert_array_equal(info["mpc"].command, u)
    # The first command from rest moves by at most one tick of the rate bound.
    assert np.all(np.abs(u) <= np.array(MpcConfig().du_max) * CTRL_DT + 1e-9)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.u_prev, 0.0)


def test_zero_obstacles_and_validation() -> None:
    ctrl = DavgCfMpcController(num_obstacles=0)
    u, info = ctrl.command((0.0, 0.0, 0.0), (3.0, 0.0, 0.0), np.zeros((0, 2)), np.zeros(0))
    assert info["mpc_status"] == "solved" and u[0] > 0.0
    with pytest.raises(ValueError, match="radii"):
        DavgCfMpcController().command((0, 0, 0), (3, 0, 0), np.ones((3, 2)))
    with pytest.raises(ValueError, match="centers"):
        DavgCfMpcController().command((0, 0, 0), (3, 0, 0), np.ones((2, 2)), np.ones(2))
    with pytest.raises(ValueError, match="state"):
        DavgCfMpcController().command((0, np.nan, 0), (3, 0, 0), np.ones((3, 2)), np.ones(3))
    with pytest.raises(ValueError, match="num_obstacles"):
        DavgCfMpcController(mpc=CfMpc(num_obstacles=2), num_obstacles=3)
    with pytest.raises(ValueError, match="fixed_radius"):
        DavgCfMpcController.baseline(radius=-1.0)


def test_collision_radii_modes() -> None:
    goal = (5.0, 0.0, 0.0)
    centers = np.array([[5.3, 0.0], [2.5, 0.2], [9.0, 9.0]])  # the goal is inside circle 0
    radii = np.ones(3)
    for mode in ("requested", "planner"):
        ctrl = DavgCfMpcController(collision_radii=mode)
        u, info = ctrl.command((0.0, 0.0, 0.0), goal, centers, radii)
        assert info["plan_status"] == "goal_inside"
        assert info["path"].radii[0] < 0.31  # shrunk to just exclude the goal
        np.testing.assert_array_equal(info["mpc_radii"][0], info["path"].radii[0])
        expected = radii[1:] if mode == "requested" else info["path"].radii[1:]
        np.testing.assert_array_equal(info["mpc_radii"][1:], expected)
    with pytest.raises(ValueError, match="collision_radii"):
        DavgCfMpcController(collision_radii="other")


def test_command_checked_matches_command_and_leaves_inputs_alone() -> None:
    """The trusted entry point (what the env calls) gives ``command``'s result bit for bit on a
    run of ticks (the goal inside a circle included), and never writes into its inputs."""
    rng = np.random.default_rng(5)
    a = DavgCfMpcController(num_obstacles=3)
    b = DavgCfMpcController(num_obstacles=3)
    goal = np.array([6.0, 1.8, 0.0])
    centers = np.array([[5.4, -1.4], [4.4, 1.0], [6.3, 1.6]])  # the last contains the goal
    state = np.array([3.0, -1.0, -1.57])
    for _ in range(40):
        radii = rng.uniform(0.8, 1.5, 3)
        inputs = [state.copy(), goal.copy(), centers.copy(), radii.copy()]
        cmd_a, info_a = a.command(state, goal, centers, radii)
        cmd_b, info_b = b.command_checked(*inputs)
        for x, y in zip(inputs, (state, goal, centers, radii)):
            np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(cmd_a, cmd_b)
        np.testing.assert_array_equal(info_a["mpc_radii"], info_b["mpc_radii"])
        np.testing.assert_array_equal(info_a["mpc"].states, info_b["mpc"].states)
        assert cmd_b is not info_b["mpc"].command
        state = state + CTRL_DT * np.array([cmd_a[0], cmd_a[1], cmd_a[2]])
    assert info_a["mpc_radii"][2] < radii[2]  # goal inside: the planner's shrunk radius
