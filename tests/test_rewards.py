"""The reward term added beside the paper's (``geodesic_progress``) against a hand-computed
shortest path around one circle."""

from __future__ import annotations

import numpy as np
import pytest

import raven_gym  # noqa: F401  (registers the ids)


def _around_one_circle(p, g, c, r):
    """Shortest planar path from p to g outside the disc (c, r), by hand: the straight line if
    it misses the disc, else tangent, arc, tangent."""
    p, g, c = (np.asarray(v, dtype=float)[:2] for v in (p, g, c))
    d = g - p
    t = np.clip(np.dot(c - p, d) / np.dot(d, d), 0.0, 1.0)
    if np.linalg.norm(p + t * d - c) >= r:
        return float(np.linalg.norm(d))
    a, b = np.linalg.norm(p - c), np.linalg.norm(g - c)
    between = np.arccos(np.clip(np.dot(p - c, g - c) / (a * b), -1.0, 1.0))
    arc = between - np.arccos(r / a) - np.arccos(r / b)
    return float(np.sqrt(a * a - r * r) + np.sqrt(b * b - r * r) + r * arc)


def test_geodesic_progress_pays_the_decrease_of_the_distance_around_the_keep_out():
    """Not the paper's term (weight 0 by default, then absent): with one obstacle, each
    step's term is w (D_prev - D_now) with D the hand-computed shortest path around the
    keep-out circle; the paper's reward is unchanged beside it."""
    import gymnasium as gym

    w = 7.0
    kw = dict(num_obstacles=1, decimation=5, sigma_pos=0.0, sigma_psi=0.0, sigma_obs=0.0,
              delay=0.0, scenario_config={"num_obstacles": 1, "blocked_fraction": 1.0})
    env = gym.make("DirectNav-v0", reward_weights={"geodesic_progress": w}, **kw)
    plain = gym.make("DirectNav-v0", **kw)
    checked = 0
    for seed in range(3):
        env.reset(seed=seed)
        plain.reset(seed=seed)
        sc = env.unwrapped.scenario
        c, r = sc.centers[0], env.unwrapped.task.r_pen
        prev = sc.start
        for _ in range(25):
            act = np.array([0.8, 0.3, 0.1], dtype=np.float32)
            _, rew, term, trunc, info = env.step(act)
            _, rew_plain, *_, info_plain = plain.step(act)
            now = info["pose"]
            # inside the keep-out the circle is the one through the robot (radius = its
            # distance): the distance is continuous across the boundary
            want = w * (_around_one_circle(prev, sc.goal, c, min(r, _dist(prev, c) - 1e-6))
                        - _around_one_circle(now, sc.goal, c, min(r, _dist(now, c) - 1e-6)))
            assert info["reward_geodesic_progress"] == pytest.approx(want, abs=1e-5)
            checked += 1
            assert rew - info["reward_geodesic_progress"] == pytest.approx(rew_plain, abs=1e-9)
            assert "reward_geodesic_progress" not in info_plain
            prev = now
            if term or trunc:
                break
    assert checked >= 20


def _dist(q, c) -> float:
    return float(np.linalg.norm(np.asarray(q, dtype=float)[:2] - np.asarray(c)[:2]))


def test_geodesic_progress_pays_nothing_for_entering_the_keep_out():
    """Walking straight through the keep-out circle towards the goal: the sum of the term
    equals w (D(start) - D(end)) and never jumps at the boundary (the old fallback to the
    straight distance inside the circle paid ~w (detour - straight) for entering)."""
    import gymnasium as gym

    w = 10.0
    env = gym.make("DirectNav-v0", reward_weights={"geodesic_progress": w}, num_obstacles=1,
                   decimation=1, sigma_pos=0.0, sigma_psi=0.0, sigma_obs=0.0, delay=0.0,
                   scenario_config={"num_obstacles": 1, "blocked_fraction": 1.0})
    jumps = []
    for seed in range(4):
        env.reset(seed=seed)
        u = env.unwrapped
        sc, r = u.scenario, u.task.r_pen
        prev = np.asarray(sc.start, dtype=float)
        for _ in range(400):
            # drive at the obstacle centre: a straight line into the keep-out
            to_c = np.asarray(sc.centers[0]) - prev[:2]
            bearing = np.arctan2(to_c[1], to_c[0]) - prev[2]
            act = np.array([0.5, 0.0, np.clip(2.0 * np.sin(bearing), -1, 1)], dtype=np.float32)
            _, _, term, trunc, info = env.step(act)
            now = np.asarray(info["pose"], dtype=float)
            c = sc.centers[0]
            want = w * (_around_one_circle(prev, sc.goal, c, min(r, _dist(prev, c) - 1e-6))
                        - _around_one_circle(now, sc.goal, c, min(r, _dist(now, c) - 1e-6)))
            assert info["reward_geodesic_progress"] == pytest.approx(want, abs=1e-5)
            if (_dist(prev, c) - r) * (_dist(now, c) - r) <= 0:
                jumps.append(info["reward_geodesic_progress"])
            prev = now
            if term or trunc:
                break
    assert jumps, "no episode crossed the keep-out boundary"
    # one tick moves at most ~0.02 m: the term across the boundary is that small, times w
    assert max(abs(j) for j in jumps) < w * 0.03


def test_geodesic_margin_widens_the_circle_the_potential_goes_around():
    """With geodesic_margin m the term is w (D_prev - D_now) around the circle r_pen + m
    (hand-computed, shrunk to pass a robot inside it); bad margins name the field."""
    import gymnasium as gym

    w, m = 10.0, 0.3
    kw = dict(num_obstacles=1, decimation=5, sigma_pos=0.0, sigma_psi=0.0, sigma_obs=0.0,
              delay=0.0, scenario_config={"num_obstacles": 1, "blocked_fraction": 1.0})
    env = gym.make("DirectNav-v0", reward_weights={"geodesic_progress": w,
                                                   "geodesic_margin": m}, **kw)
    differs = 0
    for seed in range(3):
        env.reset(seed=seed)
        sc = env.unwrapped.scenario
        c, r = sc.centers[0], env.unwrapped.task.r_pen + m
        prev = sc.start
        for _ in range(25):
            _, _, term, trunc, info = env.step(np.array([0.8, 0.3, 0.1], dtype=np.float32))
            now = info["pose"]
            want = w * (_around_one_circle(prev, sc.goal, c, min(r, _dist(prev, c) - 1e-6))
                        - _around_one_circle(now, sc.goal, c, min(r, _dist(now, c) - 1e-6)))
            assert info["reward_geodesic_progress"] == pytest.approx(want, abs=1e-5)
            r0 = r - m
            plain = w * (_around_one_circle(prev, sc.goal, c, min(r0, _dist(prev, c) - 1e-6))
                         - _around_one_circle(now, sc.goal, c, min(r0, _dist(now, c) - 1e-6)))
            differs += abs(plain - want) > 1e-3
            prev = now
            if term or trunc:
                break
    assert differs >= 5  # the margin changes the term
    with pytest.raises(ValueError, match="geodesic_margin"):
        gym.make("DirectNav-v0", reward_weights={"geodesic_margin": -0.1})


def test_max_penetration_term_sums_to_the_episode_max_penetration():
    """Not the paper's (weight 0 by default, then absent): the steps' terms sum to w * P with
    P = max over the ticks of max(0, r_pen - distance to the nearest centre), recomputed here
    by brute force from the reported poses (one tick per step); the rest of the reward is the
    paper's, step by step."""
    import gymnasium as gym

    w = -1000.0
    kw = dict(decimation=1, r_min=0.6, r_max=0.7, delay=0.1, max_episode_seconds=8.0)
    env = gym.make("RavenMeta-v0", reward_weights={"max_penetration": w}, **kw)
    plain = gym.make("RavenMeta-v0", **kw)
    penetrating = 0
    for seed in range(4):
        env.reset(seed=seed)
        plain.reset(seed=seed)
        centers = np.asarray(env.unwrapped.scenario.centers)
        r_pen = env.unwrapped.task.r_pen
        total, brute = 0.0, 0.0
        act = -np.ones(env.action_space.shape, dtype=np.float32)  # the smallest radii
        while True:
            _, rew, term, trunc, info = env.step(act)
            _, rew_plain, *_, info_plain = plain.step(act)
            d = np.linalg.norm(centers - np.asarray(info["pose"])[:2], axis=1).min()
            brute = max(brute, r_pen - d)
            total += info["reward_max_penetration"]
            assert info["reward_max_penetration"] <= 0.0
            assert rew - info["reward_max_penetration"] == pytest.approx(rew_plain, abs=1e-9)
            assert "reward_max_penetration" not in info_plain
            if term or trunc:
                break
        assert total == pytest.approx(w * brute, abs=1e-9)
        penetrating += brute > 0.01
    assert penetrating >= 2  # the check saw real penetrations, not only zeros
