"""Reference sampling tests against brute-force oracles on real DAVG paths."""

from __future__ import annotations

import numpy as np
import pytest
from reference_numpy_oracle import numpy_reference

from raven_gym.config import ReferenceConfig
from raven_gym.planning.davg import VisibilityGraphPlanner
from raven_gym.planning.reference import Reference, build_reference

N = 20
DT = 0.1
CFG = ReferenceConfig()
PLANNER = VisibilityGraphPlanner()
CENTERS = np.array([[5.4, -1.4], [4.4, 1.0], [3.0, 1.5]])  # the paper scenario
START = np.array([3.0, -1.0, -1.57])
GOAL = np.array([6.0, 1.8, 0.0])


def wrap(a: np.ndarray | float) -> np.ndarray:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def dense(path, ds: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Oracle: dense points and their arc lengths (cumulative chord length)."""
    pts = path.points(ds)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    return pts, s


@pytest.mark.parametrize("seed", range(5))
def test_starts_at_the_closest_point_projection(seed: int) -> None:
    rng = np.random.default_rng(seed)
    path = PLANNER.plan(START, GOAL, CENTERS, np.ones(3))
    assert path.ok
    pts, s_dense = dense(path)
    for _ in range(10):
        # Robot somewhere near the path (off it, as after a disturbance or a delay).
        p = pts[rng.integers(len(pts))] + rng.normal(0.0, 0.15, 2)
        state = np.array([p[0], p[1], rng.uniform(-np.pi, np.pi)])
        ref = build_reference(path, state, GOAL, CFG, N, DT)
        i = int(np.argmin(np.linalg.norm(pts - p, axis=1)))
        assert abs(ref.s0 - s_dense[i]) < 5e-3
        np.testing.assert_allclose(ref.states[0, :2], pts[i], atol=5e-3)


def test_spacing_is_v_ref_dt_and_speed_law() -> None:
    straight = PLANNER.plan((0.0, 0.0, 0.0), (10.0, 0.0, 0.0), np.zeros((0, 2)), np.zeros(0))
    for x, expected_speed in ((0.0, CFG.v_max), (9.5, CFG.k_goal * 0.5), (9.9, CFG.k_goal * 0.1)):
        state = np.array([x, 0.3, 0.0])  # 0.3 m off the line: projection is (x, 0)
        ref = build_reference(straight, state, (10.0, 0.0, 0.0), CFG, N, DT)
        assert ref.speed == pytest.approx(min(CFG.v_max, expected_speed))
        spacing = np.linalg.norm(np.diff(ref.states[:, :2], axis=0), axis=1)
        expected = np.minimum(x + ref.speed * DT * np.arange(N + 1), 10.0)
        np.testing.assert_allclose(ref.states[:, 0], expected, atol=1e-12)
        np.testing.assert_allclose(ref.states[:, 1], 0.0, atol=1e-12)
        unclamped = expected[1:] < 10.0
        np.testing.assert_allclose(spacing[unclamped], ref.speed * DT, atol=1e-12)
        # Near the goal the samples pile up at the goal.
        at_goal = ref.states[expected >= 10.0, :2]
        assert (len(at_goal) > 0) == (x > 8.0)
        np.testing.assert_allclose(at_goal - [10.0, 0.0], 0.0, atol=1e-12)


def test_spacing_along_arcs_is_arc_length() -> None:
    path = PLANNER.plan(START, GOAL, CENTERS, np.ones(3))
    pts, s_dense = dense(path)
    state = np.array([*path.sample([1.0])[0][0], -1.0])
    ref = build_reference(path, state, GOAL, CFG, N, DT)
    np.testing.assert_allclose(np.diff(ref.s), ref.speed * DT, atol=1e-9)
    # Each sample lies on the path at its arc length (oracle: dense points).
    for s_k, p_k in zip(ref.s, ref.states[:, :2]):
        i = int(np.argmin(np.abs(s_dense - s_k)))
        np.testing.assert_allclose(p_k, pts[i], atol=5e-3)


def test_heading_follows_tangent_then_blends_to_goal() -> None:
    goal = np.array([10.0, 0.0, 1.2])
    straight = PLANNER.plan((0.0, 0.0, 0.0), goal, np.zeros((0, 2)), np.zeros(0))
    # Far from the goal: the tangent (0 rad), away from the blend zone.
    far = build_reference(straight, np.array([1.0, 0.0, 0.1]), goal, CFG, N, DT)
    np.testing.assert_allclose(far.states[:, 2], 0.0, atol=1e-12)
    # Half-way through the blend distance the smoothstep weight is exactly 1/2.
    half = 10.0 - CFG.heading_blend_distance / 2
    mid = build_reference(straight, np.array([half, 0.0, 0.0]), goal, CFG, N, DT)
    assert mid.states[0, 2] == pytest.approx(0.6, abs=1e-12)
    assert np.all(np.diff(mid.states[:, 2]) >= -1e-12)  # monotone towards the goal heading
    # At the goal every sample is the goal heading: the robot turns in place.
    at = build_reference(straight, np.array([10.0, 0.0, -2.0]), goal, CFG, N, DT)
    np.testing.assert_allclose(at.states[:, :2], [[10.0, 0.0]] * (N + 1), atol=1e-12)
    np.testing.assert_allclose(wrap(at.states[:, 2] - goal[2]), 0.0, atol=1e-12)
    assert at.speed == 0.0


def test_heading_is_unwrapped_near_the_robot_heading() -> None:
    goal = np.array([0.0, 5.0, np.pi - 0.05])
    path = PLANNER.plan((0.0, 0.0, np.pi / 2), goal, np.zeros((0, 2)), np.zeros(0))
    for robot_psi in (np.pi / 2 + 4 * np.pi, np.pi / 2 - 2 * np.pi):
        state = np.array([0.0, 4.5, robot_psi])  # inside the blend zone: heading sweeps
        ref = build_reference(path, state, goal, CFG, N, DT)
        assert abs(ref.states[0, 2] - robot_psi) <= np.pi
        assert np.max(np.abs(np.diff(ref.states[:, 2]))) < 0.5  # continuous
        np.testing.assert_allclose(wrap(ref.states[-1, 2] - goal[2]), 0.0, atol=1e-9)
    # Goal heading across the +-pi seam: the unwrapped sequence does not jump by 2 pi.
    goal = np.array([0.0, 5.0, -np.pi + 0.05])
    ref = build_reference(path, np.array([0.0, 4.5, np.pi / 2]), goal, CFG, N, DT)
    assert np.max(np.abs(np.diff(ref.states[:, 2]))) < 0.5


def test_reference_is_readonly_and_deterministic() -> None:
    path = PLANNER.plan(START, GOAL, CENTERS, np.ones(3))
    a = build_reference(path, START, GOAL, CFG, N, DT)
    b = build_reference(path, START, GOAL, CFG, N, DT)
    assert isinstance(a, Reference) and a.horizon == N
    assert a.states.tobytes() == b.states.tobytes()
    with pytest.raises(ValueError):
        a.states[0, 0] = 1.0


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(state=np.zeros(2)), "state"),
        (dict(goal=np.array([0.0, np.nan, 0.0])), "goal"),
        (dict(horizon=0), "horizon"),
        (dict(dt=-0.1), "dt"),
    ],
)
def test_bad_input_raises_naming_the_argument(kwargs: dict, name: str) -> None:
    path = PLANNER.plan(START, GOAL, CENTERS, np.ones(3))
    args = dict(path=path, state=START, goal=GOAL, config=CFG, horizon=N, dt=DT)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        build_reference(**args)


@pytest.mark.parametrize("blend", [0.0, 0.8, 3.0])
def test_compiled_reference_matches_the_numpy_oracle(blend: float) -> None:
    """The compiled reference equals the numpy formulation (``reference_numpy_oracle``: the
    projection and sampling of ``Path``, smoothstep blend, ``np.unwrap``): random scenes,
    robot poses near and far from the goal (inside the heading-blend zone), both blend modes,
    and a path without segments."""
    cfg = ReferenceConfig(heading_blend_distance=blend)
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(40):
        centers = rng.uniform([1.0, -2.0], [6.0, 2.0], (3, 2))
        goal = np.array([rng.uniform(6.0, 8.0), rng.uniform(-1.0, 1.0), rng.uniform(-3, 3)])
        start = np.array([0.0, rng.uniform(-1.0, 1.0), rng.uniform(-3, 3)])
        path = PLANNER.plan(start, goal, centers, rng.uniform(0.5, 1.2, 3))
        pts = path.points(0.05)
        for state in (start, np.r_[pts[rng.integers(len(pts))] + rng.normal(0, 0.1, 2),
                                   rng.uniform(-9, 9)], np.r_[pts[-3], 2.0]):
            got = build_reference(path, state, goal, cfg, N, DT)
            states, s, speed, s0 = numpy_reference(path, state, goal, cfg, N, DT)
            np.testing.assert_allclose(got.states, states, rtol=0, atol=1e-12)
            np.testing.assert_allclose(got.s, s, rtol=0, atol=1e-12)
            assert got.speed == pytest.approx(speed, abs=1e-12)
            assert got.s0 == pytest.approx(s0, abs=1e-12)
            assert not got.states.flags.writeable and not got.s.flags.writeable
            checked += 1
    assert checked == 120
    still = PLANNER.plan(GOAL, GOAL, CENTERS, np.full(3, 0.5))
    assert not still.segments
    got = build_reference(still, START, GOAL, cfg, N, DT)
    states, s, _, _ = numpy_reference(still, START, GOAL, cfg, N, DT)
    np.testing.assert_allclose(got.states, states, rtol=0, atol=1e-12)
