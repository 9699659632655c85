"""Environment tests for every registered id: checkers, spaces, observations, rewards,
determinism, bad input, robustness."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import raven_gym  # noqa: F401

ENV_IDS = ("RavenMeta-v0", "DirectNav-v0")
CLEAN = {"delay": 0.0, "sigma_pos": 0.0, "sigma_psi": 0.0, "sigma_obs": 0.0}


def _rot_body(psi: float, v: np.ndarray) -> np.ndarray:
    """World vector -> body frame, written out independently of the package."""
    return np.array(
        [
            math.cos(psi) * v[0] + math.sin(psi) * v[1],
            -math.sin(psi) * v[0] + math.cos(psi) * v[1],
        ]
    )


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("k", [1, 3, 5])
def test_checkers(env_id: str, k: int) -> None:
    env = gym.make(env_id, num_obstacles=k)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=False)
    env.close()


@pytest.mark.parametrize("env_id,d", [("RavenMeta-v0", 30), ("DirectNav-v0", 27)])
def test_spaces(env_id: str, d: int) -> None:
    env = gym.make(env_id)
    assert env.observation_space["actor"].shape == (d,)
    assert env.observation_space["critic"].shape == (2 * d,)
    assert env.observation_space["actor"].dtype == np.float32
    assert env.action_space.shape == (3,)
    assert env.spec.max_episode_steps is None  # the env owns its horizon
    assert env.unwrapped.max_episode_steps == 1000
    plain = gym.make(env_id, privileged_obs=False)
    assert isinstance(plain.observation_space, gym.spaces.Box)
    assert plain.observation_space.shape == (d,)
    obs, _ = plain.reset(seed=0)
    assert obs.shape == (d,) and obs.dtype == np.float32
    k5 = gym.make(env_id, num_obstacles=5)
    dk = 15 + (5 if env_id == "RavenMeta-v0" else 4) * 5
    assert k5.observation_space["actor"].shape == (dk,)
    assert k5.action_space.shape == ((3,) if env_id == "DirectNav-v0" else (5,))


def test_string_entry_point_form() -> None:
    env = gym.make("raven_gym:DirectNav-v0")
    assert env.unwrapped.__class__.__name__ == "DirectNavEnv"


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_observation_matches_hand_computation(env_id: str) -> None:
    start = np.array([1.0, -0.5, 0.7])
    goal = np.array([6.0, 1.5, -2.0])
    centers = np.array([[3.0, 0.5], [4.0, -2.0], [2.0, 2.5]])
    env = gym.make(env_id, **CLEAN)
    obs, _ = env.reset(seed=3, options={"start": start, "goal": goal, "obstacles": centers})
    a = obs["actor"].astype(np.float64)
    x, y, psi = env.unwrapped.pose
    np.testing.assert_allclose([x, y, psi], start, atol=1e-6)
    expect = [x, y, math.sin(psi), math.cos(psi), *goal[:2], math.sin(goal[2]), math.cos(goal[2])]
    gb = _rot_body(psi, goal[:2] - [x, y])
    expect += [*gb, math.sin(goal[2] - psi), math.cos(goal[2] - psi)]
    expect += list(centers.reshape(-1))
    for c in centers:
        expect += list(_rot_body(psi, c - [x, y]))
    expect += [0.0, 0.0, 0.0]  # previous command at reset
    if env_id == "RavenMeta-v0":
        expect += [0.0, 0.0, 0.0]  # previous meta action at reset
    np.testing.assert_allclose(a, expect, atol=1e-5)
    # Clean estimate: the two critic halves coincide, and the actor is the first half.
    d = a.size
    np.testing.assert_array_equal(obs["critic"][:d], obs["actor"])
    np.testing.assert_allclose(obs["critic"][d:], obs["actor"], atol=1e-6)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_actor_is_noisy_half_of_critic(env_id: str) -> None:
    env = gym.make(env_id, delay=0.04, sigma_pos=0.05, sigma_psi=0.05, sigma_obs=0.05)
    obs, _ = env.reset(seed=1)
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
        d = obs["actor"].size
        np.testing.assert_array_equal(obs["critic"][:d], obs["actor"])
        # The clean half uses the true pose; the noisy half differs from it.
        x, y, psi = env.unwrapped.pose
        np.testing.assert_allclose(
            obs["critic"][d : d + 4], [x, y, math.sin(psi), math.cos(psi)], atol=1e-5
        )
        assert not np.allclose(obs["critic"][:4], obs["critic"][d : d + 4], atol=1e-4)


def test_raven_reward_terms_hand_computed() -> None:
    # Start 0.8 m from the first obstacle centre: inside its 1.0 m keep-out circle by 0.2 m.
    start = np.array([2.2, 0.0, 0.0])
    goal = np.array([8.0, 0.0, 0.0])
    centers = np.array([[3.0, 0.0], [5.0, 3.0], [5.0, -3.0]])
    env = gym.make("RavenMeta-v0", **CLEAN)
    env.reset(seed=0, options={"start": start, "goal": goal, "obstacles": centers})
    a = np.array([0.5, -1.0, 1.0], dtype=np.float32)
    p0 = env.unwrapped.pose
    _, reward, term, trunc, info = env.step(a)
    p1 = info["pose"]
    r = 0.5 * (a.astype(np.float64) + 1.0) * (1.5 - 0.8) + 0.8
    r_prev = np.full(3, 0.5 * (0.0 + 1.0) * 0.7 + 0.8)  # a = 0 at reset
    d = np.linalg.norm(centers - p1[:2], axis=1)
    expect = {
        "reward_time": -5.0,
        "reward_path": -20.0 * np.linalg.norm(p1[:2] - p0[:2]),
        "reward_collision": -8.0 * np.sum(d < 1.0),
        "reward_penetration": -80.0 * np.sum(np.maximum(0.0, 1.0 - d)),
        "reward_action_rate": -0.5 * np.sum((r - r_prev) ** 2),
        "reward_success": 0.0,
        "reward_fall": 0.0,
    }
    for k, v in expect.items():
        assert info[k] == pytest.approx(v, abs=1e-9), k
    assert reward == pytest.approx(sum(expect.values()), abs=1e-9)
    assert info["reward_collision"] == -8.0
    np.testing.assert_allclose(info["radii"], r)
    assert info["penetration_depth"] == pytest.approx(1.0 - d[0], abs=1e-12)


def test_direct_reward_terms_hand_computed() -> None:
    start = np.array([1.0, 0.0, 0.3])
    goal = np.array([7.0, 2.0, 1.0])
    centers = np.array([[4.0, 4.0], [4.0, -3.0], [8.0, -3.0]])
    env = gym.make("DirectNav-v0", **CLEAN)
    env.reset(seed=0, options={"start": start, "goal": goal, "obstacles": centers})
    prev_cmd = np.zeros(3)
    p_prev = env.unwrapped.pose
    for a in ([1.0, 0.0, 0.0], [0.5, -1.0, 0.4], [-0.2, 0.3, -1.0]):
        a = np.array(a, dtype=np.float32)
        _, reward, *_, info = env.step(a)
        a = a.astype(np.float64)  # the env sees the float32 value
        cmd = np.where(a >= 0, a * [1.0, 0.5, 1.0], -a * [-0.5, -0.5, -1.0])
        np.testing.assert_allclose(info["command"], cmd, atol=1e-7)
        p = info["pose"]
        dist = np.linalg.norm(goal[:2] - p[:2])
        yaw = abs((p[2] - goal[2] + math.pi) % (2 * math.pi) - math.pi)
        d_obs = np.linalg.norm(centers - p[:2], axis=1)
        fwd = (p[:2] - p_prev[:2]) @ (goal[:2] - p[:2]) / dist
        expect = {
            "reward_position": -2.0 * dist,
            "reward_yaw": -0.5 * yaw,
            "reward_collision": -5.0 * np.sum(d_obs < 1.0),
            "reward_penetration": -5.0 * np.sum(np.maximum(0, 1.0 - d_obs)),
            "reward_progress": 0.5 * (np.linalg.norm(goal[:2] - p_prev[:2]) - dist),
            "reward_smoothness": -0.1 * np.sum((cmd - prev_cmd) ** 2),
            "reward_forward": 0.5 * fwd,
            "reward_time": -5.0,
            "reward_success": 0.0,
            "reward_fall": 0.0,
        }
        for k, v in expect.items():
            assert info[k] == pytest.approx(v, abs=1e-9), k
        assert reward == pytest.approx(sum(expect.values()), abs=1e-9)
        prev_cmd, p_prev = cmd, p


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_determinism(env_id: str) -> None:
    def rollout(seed: int) -> list:
        env = gym.make(env_id)
        env.action_space.seed(seed)
        out = []
        obs, _ = env.reset(seed=seed)
        out.append(obs["critic"].copy())
        for _ in range(60):
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            out.append(np.concatenate([obs["critic"], [r], info["pose"]]))
            if term or trunc:
                obs, _ = env.reset()
        return out

    a, b, c = rollout(7), rollout(7), rollout(8)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))


def test_same_seed_same_scenario_and_noise_for_both_methods() -> None:
    e1 = gym.make("RavenMeta-v0")
    e2 = gym.make("DirectNav-v0")
    o1, i1 = e1.reset(seed=11)
    o2, i2 = e2.reset(seed=11)
    np.testing.assert_array_equal(e1.unwrapped.obstacle_centers, e2.unwrapped.obstacle_centers)
    np.testing.assert_array_equal(e1.unwrapped.goal, e2.unwrapped.goal)
    np.testing.assert_array_equal(i1["estimate"], i2["estimate"])  # same noise draw
    assert i1["command_delay_ticks"] == i2["command_delay_ticks"]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_bad_action_raises(env_id: str) -> None:
    env = gym.make(env_id)
    env.reset(seed=0)
    n = env.action_space.shape[0]
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(n, np.nan, dtype=np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(n + 1, dtype=np.float32))
    # Out-of-range values are clipped, not rejected.
    env.step(np.full(n, 5.0, dtype=np.float32))


@pytest.mark.parametrize(
    "env_id,kwargs,match",
    [
        ("RavenMeta-v0", {"num_obstacles": -1}, "num_obstacles"),
        ("RavenMeta-v0", {"r_min": 1.5, "r_max": 0.8}, "r_min"),
        ("RavenMeta-v0", {"planner_shape": "square"}, "planner_shape"),
        ("RavenMeta-v0", {"mpc_solver": "not_a_solver"}, "solver"),
        ("RavenMeta-v0", {"scenario": "paper", "num_obstacles": 2}, "paper"),
        ("DirectNav-v0", {"delay": -0.1}, "delay"),
        ("DirectNav-v0", {"delay": (0.08, 0.02)}, "delay"),
        ("DirectNav-v0", {"sigma_pos": -1.0}, "sigma_pos"),
        ("DirectNav-v0", {"locomotion": "wheels"}, "locomotion"),
        ("DirectNav-v0", {"scenario": "nowhere"}, "scenario"),
        ("DirectNav-v0", {"decimation": 0}, "decimation"),
        ("DirectNav-v0", {"max_episode_seconds": 0.0}, "max_episode_seconds"),
        ("DirectNav-v0", {"reward_weights": {"nope": 1.0}}, "reward_weights"),
    ],
)
def test_bad_kwargs_raise(env_id: str, kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, **kwargs)


def test_bad_reset_options_raise() -> None:
    env = gym.make("DirectNav-v0")
    with pytest.raises(ValueError, match="unknown"):
        env.reset(options={"scenaro": "paper"})
    with pytest.raises(ValueError, match="together"):
        env.reset(options={"start": [0, 0, 0]})
    with pytest.raises(ValueError, match="obstacles"):
        env.reset(options={"start": [0, 0, 0], "goal": [5, 0, 0], "obstacles": [[1, 1]]})
    with pytest.raises(ValueError, match="start"):
        env.reset(
            options={
                "start": [0, np.nan, 0],
                "goal": [5, 0, 0],
                "obstacles": [[1, 1], [2, 2], [3, 3]],
            }
        )


def test_paper_scenario_selectable() -> None:
    env = gym.make("RavenMeta-v0")
    env.reset(seed=0, options={"scenario": "paper"})
    np.testing.assert_allclose(
        env.unwrapped.obstacle_centers, [[5.4, -1.4], [4.4, 1.0], [3.0, 1.5]]
    )
    np.testing.assert_allclose(env.unwrapped.goal, [6.0, 1.8, 0.0])
    np.testing.assert_allclose(env.unwrapped.pose, [3.0, -1.0, -1.57], atol=1e-6)


def test_random_scenarios_valid() -> None:
    env = gym.make("DirectNav-v0")
    blocked = 0
    n = 200
    for s in range(n):
        env.reset(seed=s)
        u = env.unwrapped
        sc = u.scenario
        d0 = np.linalg.norm(sc.centers - sc.start[:2], axis=1)
        d1 = np.linalg.norm(sc.centers - sc.goal[:2], axis=1)
        assert np.all(d0 > 1.0) and np.all(d1 > 1.0)
        dist = np.linalg.norm(sc.goal[:2] - sc.start[:2])
        assert 5.0 <= dist <= 8.0
        assert np.all(np.abs(sc.centers[:, 0] - 4.5) <= 4.5)
        assert np.all(np.abs(sc.centers[:, 1]) <= 3.0)
        # Independent segment-circle test by dense sampling.
        t = np.linspace(0, 1, 400)[:, None]
        pts = sc.start[:2] + t * (sc.goal[:2] - sc.start[:2])
        dmin = np.min(np.linalg.norm(pts[:, None, :] - sc.centers[None], axis=2))
        blocked += dmin < 1.0
    assert blocked / n > 0.7  # "usually blocked"


@pytest.mark.parametrize("env_id,steps", [("DirectNav-v0", 3000), ("RavenMeta-v0", 1500)])
def test_random_action_soak(env_id: str, steps: int) -> None:
    env = gym.make(env_id, num_obstacles=3)
    env.action_space.seed(0)
    obs, _ = env.reset(seed=0)
    episodes = 0
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs["critic"])) and math.isfinite(r)
        assert isinstance(term, bool) and isinstance(trunc, bool)
        assert isinstance(r, float)
        if term or trunc:
            episodes += 1
            obs, _ = env.reset()
    assert episodes >= 1


def test_command_delay_seen_through_direct_nav() -> None:
    """A command delayed by 0.06 s moves the robot exactly 3 ticks later."""
    opts = {
        "start": [1.0, 0.0, 0.0],
        "goal": [8.0, 0.0, 0.0],
        "obstacles": [[4.0, 3.0], [5.0, -3.0], [7.0, 3.0]],
    }
    for delay, ticks in ((0.0, 0), (0.06, 3), (0.08, 4)):
        env = gym.make("DirectNav-v0", **{**CLEAN, "delay": delay})
        env.reset(seed=0, options=opts)
        x0 = env.unwrapped.pose[0]
        xs = []
        for _ in range(ticks + 2):
            *_, info = env.step(np.array([1.0, 0.0, 0.0], dtype=np.float32))
            xs.append(info["pose"][0] - x0)
        assert info["command_delay_ticks"] == ticks
        assert all(abs(v) < 1e-9 for v in xs[:ticks]), xs
        assert xs[ticks] > 1e-6, xs


def test_locomotion_step_response_through_direct_nav() -> None:
    """vx step of 1 m/s: slew-limited (1 m/s^2) then first-order lag; the speed after 3 s is
    within 2 % of the command and never exceeds the slew-limited ramp."""
    opts = {
        "start": [0.0, 0.0, 0.0],
        "goal": [8.0, 2.0, 0.0],
        "obstacles": [[4.0, 3.0], [5.0, -3.0], [7.0, 3.0]],
    }
    env = gym.make("DirectNav-v0", **CLEAN)
    env.reset(seed=0, options=opts)
    xs = [env.unwrapped.pose[0]]
    for _ in range(150):
        *_, info = env.step(np.array([1.0, 0.0, 0.0], dtype=np.float32))
        xs.append(info["pose"][0])
    v = np.diff(xs) / 0.02
    t = np.arange(1, 151) * 0.02
    assert np.all(v <= t * 1.0 + 0.02)  # acceleration bound (ramp), small tolerance
    assert abs(v[-1] - 1.0) < 0.02


@pytest.mark.slow
def test_mpc_baseline_reaches_goal_in_paper_scenario() -> None:
    env = gym.make("RavenMeta-v0", scenario="paper", **CLEAN)
    obs, info = env.reset(seed=0)
    a = np.full(3, 2.0 * (1.0 - 0.8) / 0.7 - 1.0, dtype=np.float32)  # radius 1.0 m
    done = False
    max_pen = 0.0
    while not done:
        obs, r, term, trunc, info = env.step(a)
        np.testing.assert_allclose(info["radii"], 1.0, atol=1e-6)
        max_pen = max(max_pen, info["penetration_depth"])
        done = term or trunc
    assert info["is_success"] and not info["fell"]
    assert max_pen < 0.1
    m = info["episode_metrics"]
    assert m.success and m.time_to_completion < 20.0


def _gl_available() -> bool:
    import mujoco

    try:
        r = mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 16, 16)
        r.close()
        return True
    except Exception:  # any GL start-up failure means "no renderer here"
        return False


@pytest.mark.skipif(not _gl_available(), reason="no OpenGL context (set MUJOCO_GL=egl)")
def test_rgb_array_render_follows_the_robot() -> None:
    env = gym.make("DirectNav-v0", render_mode="rgb_array", render_width=160,
                   render_height=120, **CLEAN)
    env.reset(seed=0, options={"scenario": "slalom"})
    first = env.render()
    assert first.shape == (120, 160, 3) and first.dtype == np.uint8
    assert first.std() > 5.0  # an actual picture, not a blank frame
    for _ in range(50):
        env.step(np.array([1.0, 0.0, 0.0], dtype=np.float32))
    later = env.render()
    assert np.mean(np.abs(later.astype(float) - first.astype(float))) > 1.0
    env.close()
    plain = gym.make("DirectNav-v0")
    plain.reset(seed=0)
    assert plain.render() is None
    from raven_gym.envs.direct_nav import DirectNavEnv

    with pytest.raises(ValueError, match="render_mode"):
        DirectNavEnv(render_mode="depth")


_HASH_SCRIPT = """
import hashlib, gymnasium as gym, numpy as np, raven_gym
h = hashlib.sha256()
for env_id in ("RavenMeta-v0", "DirectNav-v0"):
    env = gym.make(env_id)
    env.action_space.seed(3)
    obs, _ = env.reset(seed=3)
    for _ in range(200):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        h.update(obs["critic"].tobytes()); h.update(np.float64(r).tobytes())
        if term or trunc:
            obs, _ = env.reset()
print(h.hexdigest())
"""


@pytest.mark.slow
def test_determinism_across_processes() -> None:
    import subprocess
    import sys

    out = [
        subprocess.run([sys.executable, "-c", _HASH_SCRIPT], capture_output=True, text=True,
                       timeout=300, check=True).stdout.strip()
        for _ in range(2)
    ]
    assert len(out[0]) == 64 and out[0] == out[1]
