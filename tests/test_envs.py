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

from raven_gym.planning.gaps import GAP_MARGIN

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


# ------------------------------------------------------------------------------------------
# configuration: one path, flat shortcuts, dicts, user-facing names
# ------------------------------------------------------------------------------------------

import dataclasses  # noqa: E402

from raven_gym.config import (  # noqa: E402
    DelayNoiseConfig,
    LocomotionConfig,
    MpcConfig,
    PlannerConfig,
    ScenarioConfig,
    TaskConfig,
)
from raven_gym.robot import BaseLocomotion  # noqa: E402


def test_mpc_config_dict_selects_its_solver() -> None:
    # The non-default solver given only inside the config object must win over the default.
    default = MpcConfig().solver
    other = "osqp" if default != "osqp" else "daqp-native"
    env = gym.make("RavenMeta-v0", mpc_config={"solver": other})
    assert env.unwrapped.controller.mpc.config.solver == other
    env.reset(seed=0)
    *_, info = env.step(np.zeros(3, dtype=np.float32))
    assert info["mpc_status"] != "none"
    flat = gym.make("RavenMeta-v0", mpc_solver=other)
    assert flat.unwrapped.controller.mpc.config.solver == other
    assert gym.make("RavenMeta-v0").unwrapped.controller.mpc.config.solver == default


@pytest.mark.parametrize(
    "env_id,kwargs,names",
    [
        ("RavenMeta-v0", {"mpc_solver": "osqp", "mpc_config": {"solver": "daqp-native"}},
         ("mpc_solver", "mpc_config.solver")),
        ("RavenMeta-v0", {"mpc_solver": "osqp", "mpc_config": MpcConfig(solver="daqp-native")},
         ("mpc_solver", "mpc_config.solver")),
        ("DirectNav-v0", {"obstacle_radius": 0.3, "locomotion_config": LocomotionConfig()},
         ("obstacle_radius", "locomotion_config.obstacle_radius")),
        ("DirectNav-v0", {"num_obstacles": 4, "scenario_config": ScenarioConfig()},
         ("num_obstacles", "scenario_config.num_obstacles")),
        ("DirectNav-v0", {"scenario": "paper", "scenario_config": {"name": "gap"}},
         ("scenario", "scenario_config.name")),
        ("DirectNav-v0", {"delay": 0.06, "delay_noise_config": DelayNoiseConfig.clean()},
         ("delay", "delay_noise_config.command_delay")),
        ("DirectNav-v0", {"r_pen": 1.2, "task_config": TaskConfig()},
         ("r_pen", "task_config.r_pen")),
        ("DirectNav-v0", {"decimation": 2, "task_config": {"decimation": 3}},
         ("decimation", "task_config.decimation")),
        ("DirectNav-v0", {"privileged_obs": False, "observation_config": {}},
         ("privileged_obs", "observation_config.privileged_obs")),
        ("DirectNav-v0", {"locomotion": "base", "locomotion_config": {"backend": "other"}},
         ("locomotion", "locomotion_config.backend")),
        ("DirectNav-v0", {"u_min": (-0.2, -0.2, -0.2), "action_config": {}},
         ("u_min", "action_config.u_min")),
        ("RavenMeta-v0", {"r_min": 0.5, "action_config": {"r_min": 0.6}},
         ("r_min", "action_config.r_min")),
        ("RavenMeta-v0", {"planner_sides": 8, "planner_config": PlannerConfig()},
         ("planner_sides", "planner_config.sides")),
    ],
)
def test_flat_argument_contradicting_a_config_raises(env_id: str, kwargs: dict, names) -> None:
    with pytest.raises(ValueError) as err:
        gym.make(env_id, **kwargs)
    msg = str(err.value)
    assert all(n in msg for n in names), msg


def test_flat_argument_agreeing_with_a_config_is_accepted() -> None:
    env = gym.make("RavenMeta-v0", mpc_solver="daqp-native", mpc_config={"solver": "daqp-native"},
                   delay=0.0, delay_noise_config=DelayNoiseConfig.clean(),
                   obstacle_radius=0.5, locomotion_config=LocomotionConfig())
    assert env.unwrapped.mpc_config.solver == "daqp-native"


def _cylinder_radii(env) -> np.ndarray:
    """Radii of the obstacle cylinders as MuJoCo holds them (independent of the config)."""
    import mujoco

    m = env.unwrapped.robot.model
    return np.array([
        m.geom_size[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"obstacle_geom_{i}"), 0]
        for i in range(env.unwrapped.num_obstacles)
    ])


def test_flat_argument_is_used_without_a_config() -> None:
    np.testing.assert_allclose(_cylinder_radii(gym.make("DirectNav-v0", obstacle_radius=0.3)), 0.3)
    cfg = gym.make("DirectNav-v0", locomotion_config={"obstacle_radius": 0.35})
    np.testing.assert_allclose(_cylinder_radii(cfg), 0.35)


def test_configs_as_dicts_everywhere() -> None:
    env = gym.make(
        "RavenMeta-v0",
        locomotion_config={"tau": [0.2, 0.2, 0.2]},
        scenario_config={"num_obstacles": 2, "clearance": 0.3},
        task_config={"eps_pos": 0.25},
        delay_noise_config={"command_delay": 0.04, "sigma_pos": 0.0},
        observation_config={"privileged_obs": False},
        mpc_config={"horizon": 15},
        planner_config={"shape": "polygon", "sides": 8},
        reference_config={"v_max": 0.7},
        reward_weights={"time": -4.0},
        action_config={"r_min": 0.9, "r_max": 1.4},
    )
    u = env.unwrapped
    assert u.locomotion_config.tau == (0.2, 0.2, 0.2)  # lists become tuples
    assert u.num_obstacles == 2 and u.action_space.shape == (2,)
    assert u.task.eps_pos == 0.25 and u.delay_noise.command_delay == 0.04
    assert isinstance(u.observation_space, gym.spaces.Box)
    assert u.mpc_config.horizon == 15 and u.planner_config.sides == 8
    assert u.reference_config.v_max == 0.7 and u.reward_weights.time == -4.0
    # Behaviour, not just storage: the action map uses the dict's radius range.
    env.reset(seed=0)
    *_, info = env.step(np.array([-1.0, 1.0], dtype=np.float32))
    np.testing.assert_allclose(info["radii"], [0.9, 1.4])
    assert info["command_delay_ticks"] == 2
    # The MuJoCo servo holds the dict's lag (filter time constant in dynprm[0]).
    np.testing.assert_allclose(u.robot.model.actuator_dynprm[:3, 0], 0.2)


@pytest.mark.parametrize(
    "env_id,kwargs,name",
    [
        ("DirectNav-v0", {"r_pen": "1.0"}, "r_pen"),
        ("DirectNav-v0", {"delay": "0.06"}, "delay"),
        ("DirectNav-v0", {"delay": ("0.0", "0.08")}, "delay"),
        ("DirectNav-v0", {"num_obstacles": "3"}, "num_obstacles"),
        ("DirectNav-v0", {"sigma_pos": "0.02"}, "sigma_pos"),
        ("DirectNav-v0", {"u_max": ("1", "0.5", "1")}, "u_max"),
        ("DirectNav-v0", {"locomotion_config": {"tau": ["0.1", "0.1", "0.1"]}},
         "locomotion_config.tau"),
        ("DirectNav-v0", {"privileged_obs": "yes"}, "privileged_obs"),
        ("RavenMeta-v0", {"mpc_config": {"dt": "0.1"}}, "mpc_config.dt"),
        ("RavenMeta-v0", {"reward_weights": {"time": "-5"}}, "reward_weights.time"),
        ("RavenMeta-v0", {"r_max": "1.5"}, "r_max"),
        ("RavenMeta-v0", {"turn_weight": "0.3"}, "turn_weight"),
    ],
)
def test_numeric_strings_are_rejected(env_id: str, kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError) as err:
        gym.make(env_id, **kwargs)
    assert str(err.value).startswith(name), str(err.value)


@pytest.mark.parametrize(
    "env_id,kwargs,prefix",
    [
        ("RavenMeta-v0", {"mpc_config": {"horizon": 0}}, "mpc_config.horizon"),
        ("RavenMeta-v0", {"mpc_config": MpcConfig(), "mpc_solver": "nope"}, "mpc_solver"),
        ("RavenMeta-v0", {"mpc_solver": "nope"}, "mpc_solver"),
        ("RavenMeta-v0", {"mpc_config": {"solver": "nope"}}, "mpc_config.solver"),
        ("RavenMeta-v0", {"reward_weights": {"time": float("nan")}}, "reward_weights.time"),
        ("RavenMeta-v0", {"planner_sides": 2}, "planner_sides"),
        ("RavenMeta-v0", {"planner_shape": "square"}, "planner_shape"),
        ("RavenMeta-v0", {"r_min": 1.5, "r_max": 0.8}, "r_min"),
        ("RavenMeta-v0", {"keep_gaps": 0.0}, "keep_gaps"),
        ("RavenMeta-v0", {"action_config": {"gap_margin": -0.1}}, "action_config.gap_margin"),
        ("DirectNav-v0", {"locomotion_config": {"tau": (0.0, 0.1, 0.1)}}, "locomotion_config.tau"),
        ("DirectNav-v0", {"locomotion_config": {"taus": 1}}, "locomotion_config"),
        ("DirectNav-v0", {"locomotion": "wheels"}, "locomotion"),
        ("DirectNav-v0", {"locomotion_config": {"backend": "wheels"}}, "locomotion_config.backend"),
        ("DirectNav-v0", {"task_config": {"r_pen": -1.0}}, "task_config.r_pen"),
        ("DirectNav-v0", {"decimation": 0}, "decimation"),
        ("DirectNav-v0", {"scenario_config": {"name": "nowhere"}}, "scenario_config.name"),
    ],
)
def test_errors_name_the_argument_passed(env_id: str, kwargs: dict, prefix: str) -> None:
    with pytest.raises(ValueError) as err:
        gym.make(env_id, **kwargs)
    assert str(err.value).startswith(prefix), str(err.value)


def _pair_sums_and_bounds(radii, centres):
    """Per pair (i < j): r_i + r_j and the centre distance (computed here, not by the env)."""
    out = []
    for i in range(len(centres)):
        for j in range(i + 1, len(centres)):
            d = math.hypot(centres[i][0] - centres[j][0], centres[i][1] - centres[j][1])
            out.append((radii[i] + radii[j], d))
    return out


def test_keep_gaps_projection_keeps_every_gap_open_or_closed() -> None:
    """``keep_gaps`` = 1 m on a noise-free scene with a pair 2.03 m apart (open at 1 m), one
    1.97 m apart (closed) and one far: whatever the action (random, all r_max, all r_min), a
    pair open at 1 m has r_i + r_j <= D - m and a closed one >= D + m (within [r_min, r_max]),
    the far pair is left alone, an action that violates nothing keeps the paper's radii exactly,
    and ``keep_gaps=None`` (default) is the plain action map."""
    # D01 = 2.03 m (open), D12 = 1.97 m (closed: 1.97 * (0.6, 0.8) from obstacle 1), D02 3.8 m
    obstacles = [[3.0, -1.015], [3.0, 1.015], [3.0 + 1.97 * 0.6, 1.015 + 1.97 * 0.8]]
    opts = {"start": [0.0, 0.0, 0.0], "goal": [8.0, 0.0, 0.0], "obstacles": obstacles}
    kw = {"r_min": 0.9, "r_max": 1.2, "sigma_pos": 0.0, "sigma_psi": 0.0, "sigma_obs": 0.0}
    env = gym.make("RavenMeta-v0", keep_gaps=1.0, **kw)
    plain = gym.make("RavenMeta-v0", **kw)
    env.reset(seed=0, options=opts)
    plain.reset(seed=0, options=opts)
    rng = np.random.default_rng(1)
    actions = [np.ones(3), -np.ones(3)] + [rng.uniform(-1, 1, 3) for _ in range(20)]
    for a in actions:
        a = a.astype(np.float32)
        *_, info = env.step(a)
        *_, info_plain = plain.step(a)
        np.testing.assert_allclose(info_plain["radii"], 0.9 + 0.15 * (a + 1.0), rtol=1e-6)
        r = info["radii"]
        assert np.all(r >= 0.9 - 1e-12) and np.all(r <= 1.2 + 1e-12)
        (s01, d01), (s02, d02), (s12, d12) = _pair_sums_and_bounds(r, obstacles)
        assert s01 <= d01 - 0.02 + 1e-9  # open pair stays open
        assert s12 >= d12 + 0.02 - 1e-9  # closed pair stays closed
        if (info_plain["radii"][0] + info_plain["radii"][1] <= d01 - 0.02
                and info_plain["radii"][1] + info_plain["radii"][2] >= d12 + 0.02):
            np.testing.assert_array_equal(r, info_plain["radii"])
        else:
            assert not np.array_equal(r, info_plain["radii"])
    assert env.unwrapped.keep_gaps == 1.0 and plain.unwrapped.keep_gaps is None
    # The env's default margin is the heuristic's (two places that must agree).
    assert env.unwrapped.action_config.gap_margin == GAP_MARGIN
    env.close()
    plain.close()


# ------------------------------------------------------------------------------------------
# horizon
# ------------------------------------------------------------------------------------------


def _run_to_end(env, seed: int = 0) -> tuple[int, dict, list[bool]]:
    env.reset(seed=seed, options={"start": [1.0, 0.0, 0.0], "goal": [8.0, 0.0, 0.0],
                                  "obstacles": [[4.0, 2.5], [5.0, -2.5], [7.0, 2.5]]})
    n, truncs = 0, []
    while True:
        *_, term, trunc, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        n += 1
        truncs.append(trunc)
        if term or trunc:
            return n, info, truncs


def test_max_episode_seconds_is_the_one_horizon() -> None:
    env = gym.make("DirectNav-v0", max_episode_seconds=40, **CLEAN)
    assert env.unwrapped.max_episode_steps == 2000
    n, info, truncs = _run_to_end(env)
    assert n == 2000 and truncs[-1] and not any(truncs[:-1])
    m = info["episode_metrics"]
    assert m.n_steps == 2000 and m.duration == pytest.approx(40.0)
    assert not m.success and not m.fell


def test_decimation_stops_at_the_horizon() -> None:
    env = gym.make("DirectNav-v0", max_episode_seconds=1.0, decimation=3, **CLEAN)
    assert env.unwrapped.max_episode_steps == 17  # ceil(50 / 3)
    n, info, _ = _run_to_end(env)
    assert n == 17
    assert info["time"] == pytest.approx(1.0)  # 16 * 3 + 2 ticks, not 51
    assert info["episode_metrics"].n_steps == 50
    assert info["reward_time"] == pytest.approx(-5.0 * 2)  # the last step had 2 ticks


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"max_episode_seconds": 20.01}, "max_episode_seconds.*whole number"),
        ({"decimation": 1001}, "decimation.*1000"),
        ({"max_episode_seconds": 1.0, "decimation": 51}, "decimation.*50"),
        ({"task_config": {"decimation": 2000}}, "task_config.decimation"),
    ],
)
def test_horizon_arguments_checked(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        gym.make("DirectNav-v0", **kwargs)


def test_no_time_limit_wrapper_by_default() -> None:
    env = gym.make("RavenMeta-v0", max_episode_seconds=40)
    w = env
    while isinstance(w, gym.Wrapper):
        assert not isinstance(w, gym.wrappers.TimeLimit)
        w = w.env
    assert env.unwrapped.max_episode_steps == 2000


# ------------------------------------------------------------------------------------------
# argument limits at construction and at reset
# ------------------------------------------------------------------------------------------


def test_obstacle_count_limit_says_how_many_fit_and_that_many_do() -> None:
    from raven_gym.envs.scenarios import sample_scenario

    with pytest.raises(ValueError, match=r"at most (\d+) obstacles fit") as err:
        gym.make("DirectNav-v0", num_obstacles=10)
    import re

    fit = int(re.search(r"at most (\d+) obstacles", str(err.value)).group(1))
    assert 3 <= fit < 10
    # Oracle: the sampler itself. The stated count samples at every one of many seeds...
    cfg, task = ScenarioConfig(num_obstacles=fit), TaskConfig()
    for s in range(300):
        sample_scenario(np.random.default_rng(s), cfg, task)
    # ... and one more is refused at construction (not at some later reset).
    with pytest.raises(ValueError, match="at most"):
        gym.make("DirectNav-v0", num_obstacles=fit + 1)
    gym.make("DirectNav-v0", num_obstacles=fit)


def test_large_r_pen_refused_unless_no_obstacles() -> None:
    with pytest.raises(ValueError, match="r_pen"):
        gym.make("DirectNav-v0", r_pen=4.0)
    env = gym.make("DirectNav-v0", r_pen=4.0, num_obstacles=0)
    env.reset(seed=0)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"delay": 25.0}, "delay must be <= max_episode_seconds"),
        ({"delay": (0.0, 1e9)}, "delay must be <= max_episode_seconds"),
        ({"state_delay": 21.0}, "state_delay must be <= max_episode_seconds"),
        ({"delay_noise_config": {"state_delay": 30.0}}, "delay_noise_config.state_delay"),
        ({"obstacle_radius": 1.0}, "obstacle_radius must be < r_pen"),
        ({"obstacle_radius": 0.9, "r_pen": 0.8}, "obstacle_radius must be < r_pen"),
        ({"locomotion_config": {"obstacle_radius": 1.2}}, "locomotion_config.obstacle_radius"),
    ],
)
def test_delay_and_radius_limits(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        gym.make("DirectNav-v0", **kwargs)


def test_delay_equal_to_the_horizon_is_allowed() -> None:
    env = gym.make("DirectNav-v0", delay=1.0, max_episode_seconds=1.0)
    env.reset(seed=0)
    assert env.unwrapped.actuation.delay_ticks == 50


def test_planner_sides_bounded() -> None:
    from raven_gym.config import MAX_POLYGON_SIDES

    with pytest.raises(ValueError, match=rf"planner_sides must be <= {MAX_POLYGON_SIDES}"):
        gym.make("RavenMeta-v0", planner_shape="polygon", planner_sides=10**6)
    with pytest.raises(ValueError, match=r"planner_config\.sides"):
        gym.make("RavenMeta-v0", planner_config={"sides": MAX_POLYGON_SIDES + 1})
    gym.make("RavenMeta-v0", planner_shape="polygon", planner_sides=MAX_POLYGON_SIDES)


@pytest.mark.parametrize(
    "obstacles",
    [
        [1.0, 1.0, 2.0, 2.0, 3.0, 3.0],  # flat (6,): was silently reshaped
        [[1.0, 1.0, 2.0], [2.0, 3.0, 3.0]],  # (2, 3)
        [[1.0, 1.0], [2.0, 2.0]],  # K = 2 rows for K = 3
        [[[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]],  # (1, 3, 2)
    ],
)
def test_reset_obstacles_of_the_wrong_shape_raise(obstacles) -> None:
    env = gym.make("DirectNav-v0")
    with pytest.raises(ValueError, match=r"obstacles must have shape \(3, 2\)"):
        env.reset(options={"start": [0, 0, 0], "goal": [5, 0, 0], "obstacles": obstacles})


def test_reset_start_goal_of_the_wrong_shape_raise() -> None:
    env = gym.make("DirectNav-v0")
    obs3 = [[1, 1], [2, 2], [3, 3]]
    with pytest.raises(ValueError, match=r"start must have shape \(3,\)"):
        env.reset(options={"start": [0, 0], "goal": [5, 0, 0], "obstacles": obs3})
    with pytest.raises(ValueError, match=r"goal must have shape \(3,\)"):
        env.reset(options={"start": [0, 0, 0], "goal": [[5, 0, 0]], "obstacles": obs3})
    k0 = gym.make("DirectNav-v0", num_obstacles=0)
    k0.reset(options={"start": [0, 0, 0], "goal": [5, 0, 0], "obstacles": []})


@pytest.mark.parametrize("where", ["start", "goal", "obstacles"])
def test_reset_huge_coordinates_raise(where: str) -> None:
    from raven_gym.config import MAX_COORDINATE

    opts = {"start": [0.0, 0.0, 0.0], "goal": [5.0, 0.0, 0.0],
            "obstacles": [[1.0, 3.0], [2.0, 3.0], [3.0, 3.0]]}
    if where == "obstacles":
        opts[where] = [[1.0, 3.0], [2.0, 3.0], [1e12, 3.0]]
    else:
        opts[where] = [0.0, -1e12, 0.0]
    env = gym.make("DirectNav-v0")
    with pytest.raises(ValueError, match=rf"{where} coordinates must satisfy.*{MAX_COORDINATE:g}"):
        env.reset(options=opts)
    opts[where] = ([[1.0, 3.0], [2.0, 3.0], [MAX_COORDINATE, 3.0]] if where == "obstacles"
                   else [0.0, -MAX_COORDINATE, 0.0])
    env.reset(options=opts)  # at the limit: accepted


def test_mujoco_instability_is_reported_in_info() -> None:
    env = gym.make("DirectNav-v0", **CLEAN)
    _, info = env.reset(seed=0)
    assert info["physics_warnings"] == ()
    *_, info = env.step(np.zeros(3, dtype=np.float32))
    assert info["physics_warnings"] == ()
    # Fault injection: a non-finite velocity makes MuJoCo reset its state with a warning.
    env.unwrapped.robot.data.qvel[0] = np.inf
    *_, info = env.step(np.zeros(3, dtype=np.float32))
    assert "BADQVEL" in info["physics_warnings"]
    _, info = env.reset(seed=0)
    assert info["physics_warnings"] == ()


# ------------------------------------------------------------------------------------------
# custom locomotion backends registered from outside the package
# ------------------------------------------------------------------------------------------


class _SluggishBase(BaseLocomotion):
    """A user's backend: the base servos with a 4x slower first-order lag."""

    def __init__(self, config, num_obstacles: int) -> None:
        slow = dataclasses.replace(config, tau=tuple(4.0 * t for t in config.tau))
        super().__init__(slow, num_obstacles)



@pytest.mark.parametrize("env_id", ENV_IDS)
def test_custom_backend_selectable_through_gym_make(env_id: str) -> None:
    from raven_gym.robot import register_locomotion, registered_backends

    register_locomotion("test-sluggish", _SluggishBase)
    assert "test-sluggish" in registered_backends()
    opts = {"start": [1.0, 0.0, 0.0], "goal": [8.0, 0.0, 0.0],
            "obstacles": [[4.0, 2.5], [5.0, -2.5], [7.0, 2.5]]}
    xs = {}
    for backend in ("base", "test-sluggish"):
        env = gym.make(env_id, locomotion=backend, **CLEAN)
        assert type(env.unwrapped.robot) is (_SluggishBase if backend != "base"
                                              else BaseLocomotion)
        env.reset(seed=0, options=opts)
        a = (np.array([1.0, 0.0, 0.0]) if env_id == "DirectNav-v0" else np.zeros(3))
        for _ in range(10):
            *_, info = env.step(a.astype(np.float32))
        xs[backend] = info["pose"][0] - 1.0
    # Oracle: a slower lag moves less in the same time (both move forward).
    assert 0.0 < xs["test-sluggish"] < 0.8 * xs["base"]
    env = gym.make(env_id, locomotion_config={"backend": "test-sluggish"})
    assert type(env.unwrapped.robot) is _SluggishBase
    with pytest.raises(ValueError, match="test-sluggish"):  # listed among the choices
        gym.make(env_id, locomotion="unregistered-name")


# ------------------------------------------------------------------------------------------
# copy / pickle: refused with a clear error
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_copy_and_pickle_are_refused_clearly(env_id: str) -> None:
    import copy
    import pickle

    env = gym.make(env_id)
    env.reset(seed=0)
    # (copy.copy of a wrapper shares the inner env, so it copies nothing that could break.)
    for target, fns in ((env, (copy.deepcopy, pickle.dumps)),
                        (env.unwrapped, (copy.copy, copy.deepcopy, pickle.dumps))):
        for fn in fns:
            with pytest.raises(TypeError, match=r"cannot be copied or pickled.*gymnasium\.make"):
                fn(target)
    with pytest.raises(TypeError, match="cannot be copied"):
        copy.deepcopy(env.unwrapped.robot)
    # The env is unharmed and the advertised recipe gives the same episode.
    again = gym.make(env.spec.id, **env.spec.kwargs)
    o1, _ = env.reset(seed=5)
    o2, _ = again.reset(seed=5)
    np.testing.assert_array_equal(o1["critic"], o2["critic"])


# ------------------------------------------------------------------------------------------
# headless rendering: MUJOCO_GL default and a clear error
# ------------------------------------------------------------------------------------------

_GL_SCRIPT = """
import os, sys
import raven_gym
print(os.environ.get("MUJOCO_GL", "<unset>"))
"""


def _headless_env(**extra: str) -> dict:
    import os

    env = {k: v for k, v in os.environ.items()
           if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY", "PYOPENGL_PLATFORM")}
    env.update(extra)
    return env


def test_mujoco_gl_default_on_headless_linux() -> None:
    import subprocess
    import sys

    def run(env: dict) -> str:
        return subprocess.run([sys.executable, "-c", _GL_SCRIPT], env=env, capture_output=True,
                              text=True, timeout=120, check=True).stdout.strip()

    if sys.platform.startswith("linux"):
        assert run(_headless_env()) == "egl"
    assert run(_headless_env(MUJOCO_GL="osmesa")) == "osmesa"  # the user's choice wins
    assert run(_headless_env(DISPLAY=":0")) == "<unset>"  # a display: MuJoCo's own default


_RENDER_FAIL_SCRIPT = """
import gymnasium as gym, raven_gym
env = gym.make("DirectNav-v0", render_mode="rgb_array", render_width=32, render_height=32)
env.reset(seed=0)
try:
    env.render()
    print("rendered")
except RuntimeError as exc:
    print("ERROR", exc)
"""


def test_render_without_gl_says_what_to_set() -> None:
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _RENDER_FAIL_SCRIPT],
                         env=_headless_env(MUJOCO_GL="glfw"), capture_output=True, text=True,
                         timeout=120, check=True).stdout
    if "rendered" in out:
        pytest.skip("glfw found a display here")
    assert "ERROR" in out and "MUJOCO_GL=egl" in out and "osmesa" in out


@pytest.mark.skipif(not _gl_available(), reason="no OpenGL context (set MUJOCO_GL=egl)")
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_check_env_with_render_check(env_id: str) -> None:
    env = gym.make(env_id, render_mode="rgb_array", render_width=64, render_height=48)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gym_check_env(env.unwrapped)
    env.close()


def test_fall_reason_reported_in_info() -> None:
    # Walk straight into a cylinder 1.6 m ahead: the physical contact is the fall, and info
    # says why; before it, no reason.
    env = gym.make("DirectNav-v0", num_obstacles=1, delay=0.0, sigma_pos=0.0, sigma_psi=0.0,
                   sigma_obs=0.0)
    _, info = env.reset(seed=0, options={"start": [0.0, 0.0, 0.0], "goal": [6.0, 0.0, 0.0],
                                         "obstacles": [[1.6, 0.0]]})
    assert info["fall_reason"] is None
    for _ in range(300):
        _, _, terminated, _, info = env.step(np.array([1.0, 0.0, 0.0], dtype=np.float32))
        if terminated:
            break
    assert info["fell"] and info["obstacle_contact"]
    assert info["fall_reason"] == "obstacle"
    # The robot's trunk centre stops short of the cylinder by at least part of its depth.
    assert 0.5 < info["pose"][0] < 1.6


@pytest.mark.parametrize("meta", [False, True])
def test_actor_fields_name_the_slices_the_observation_builder_fills(meta):
    """Oracle: nav_features with recognisable inputs; each named slice holds exactly its input
    (world-frame entries at the identity pose, where the body frame equals the world frame)."""
    from raven_gym.envs.observations import (
        actor_fields,
        field_indices,
        nav_features,
        nav_obs_dim,
    )

    k = 3
    centers = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    prev_cmd = np.array([0.7, -0.2, 0.3])
    prev_act = np.array([0.1, 0.2, 0.3]) if meta else None
    x = np.array(nav_features(np.zeros(3), np.array([8.0, 9.0, 0.0]), centers, prev_cmd,
                              prev_act))
    fields = actor_fields(k, meta)
    assert sum(s.stop - s.start for s in fields.values()) == nav_obs_dim(k, meta) == len(x)
    np.testing.assert_array_equal(x[fields["robot_pose_world"]], [0, 0, 0, 1])
    np.testing.assert_array_equal(x[fields["goal_pose_world"]], [8, 9, 0, 1])
    np.testing.assert_array_equal(x[fields["goal_pose_body"]], [8, 9, 0, 1])
    np.testing.assert_array_equal(x[fields["obstacles_world"]], centers.ravel())
    np.testing.assert_array_equal(x[fields["obstacles_body"]], centers.ravel())
    np.testing.assert_array_equal(x[fields["previous_command"]], prev_cmd)
    assert ("previous_action" in fields) == meta
    if meta:
        np.testing.assert_array_equal(x[fields["previous_action"]], prev_act)
    assert field_indices(["previous_command", 0], k, meta) == [0, 24, 25, 26]
    with pytest.raises(ValueError, match=r"unknown observation field 'velocity'.*previous_command"):
        field_indices(["velocity"], k, meta)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pose_history_holds_the_past_observed_poses_in_the_current_body_frame(env_id):
    """Oracle: the poses the env reported (``info["estimate"]`` for the actor, ``info["pose"]``
    for the clean half) at the previous steps, put into the body frame of the current pose by
    hand; before the first steps the reset pose stands in."""
    h = 3
    env = gym.make(env_id, pose_history=h, decimation=5, delay=0.04, sigma_pos=0.05,
                   sigma_psi=0.05, sigma_obs=0.05)
    base = gym.make(env_id, decimation=5, delay=0.04, sigma_pos=0.05, sigma_psi=0.05,
                    sigma_obs=0.05)
    d0 = base.observation_space["actor"].shape[0]
    assert env.observation_space["actor"].shape == (d0 + 3 * h,)
    assert env.observation_space["critic"].shape == (2 * (d0 + 3 * h),)
    obs, info = env.reset(seed=4)
    obs0, _ = base.reset(seed=4)
    estimates, poses = [info["estimate"]], [info["pose"]]
    rng = np.random.default_rng(0)
    for _ in range(7):
        d = d0 + 3 * h
        for half, seen in ((obs["critic"][:d], estimates), (obs["critic"][d:], poses)):
            x, y, psi = seen[-1]
            expect = []
            for j in range(1, h + 1):
                xj, yj, psij = seen[max(0, len(seen) - 1 - j)]
                expect += [*_rot_body(psi, np.array([xj - x, yj - y])),
                           math.remainder(psij - psi, 2 * math.pi)]
            np.testing.assert_allclose(half[d0:], expect, atol=2e-5)
        # The paper's entries are unchanged by the history (same seed, same episode).
        np.testing.assert_array_equal(obs["actor"][:d0], obs0["actor"])
        np.testing.assert_array_equal(obs["critic"][d:d + d0], obs0["critic"][d0:])
        a = rng.uniform(-1, 1, size=env.action_space.shape).astype(np.float32)
        obs, _, term, trunc, info = env.step(a)
        obs0, *_ = base.step(a)
        estimates.append(info["estimate"])
        poses.append(info["pose"])
        assert not (term or trunc)
    # The robot moved: the clean history is not a vector of zeros.
    assert np.abs(obs["critic"][-3 * h:]).max() > 0.02
    # Without the privileged critic the observation is the actor vector, history included.
    plain = gym.make(env_id, pose_history=h, decimation=5, delay=0.04, sigma_pos=0.05,
                     sigma_psi=0.05, sigma_obs=0.05, privileged_obs=False)
    assert plain.observation_space.shape == (d0 + 3 * h,)
    first, _ = plain.reset(seed=4)
    np.testing.assert_array_equal(first, env.reset(seed=4)[0]["actor"])


def test_pose_history_field_and_bad_values():
    from raven_gym.envs.observations import actor_fields, env_field_indices

    fields = actor_fields(3, False, pose_history=2)
    assert fields["pose_history"] == slice(27, 33)
    assert "pose_history" not in actor_fields(3, False)
    assert env_field_indices("RavenMeta-v0", {"pose_history": 1}, ["pose_history"]) == [30, 31,
                                                                                         32]
    for bad in (-1, 1.5, True, 51):
        with pytest.raises(ValueError, match=r"pose_history must be an int"):
            gym.make("DirectNav-v0", pose_history=bad)
    with pytest.raises(ValueError, match=r"pose_history"):
        gym.make("DirectNav-v0", pose_history=2, observation_config={"pose_history": 3})
