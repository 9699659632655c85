"""The robustness profile: per-episode draws of delay, noise, locomotion and scenario."""

from __future__ import annotations

import hashlib
import math

import gymnasium as gym
import numpy as np
import pytest

import raven_gym  # noqa: F401  (registers the ids)
from raven_gym.config import (
    LocomotionConfig,
    RobustProfile,
    ScenarioConfig,
    TaskConfig,
    profile_from,
)
from raven_gym.envs.observations import actor_fields, nav_obs_dim
from raven_gym.envs.scenarios import GAP_WIDTH, sample_gap_scenario
from raven_gym.robot.planar import BaseLocomotion

IDS = ("RavenMeta-v0", "DirectNav-v0")


def _digest(env_id: str, seeds, steps: int, **kwargs) -> str:
    """SHA-256 (16 hex) of the observations, rewards, poses and commands of seeded episodes
    under seeded uniform actions."""
    h = hashlib.sha256()
    env = gym.make(env_id, **kwargs)
    for s in seeds:
        obs, info = env.reset(seed=s)
        rng = np.random.default_rng(s)
        for _ in range(steps):
            for k in ("actor", "critic"):
                h.update(np.ascontiguousarray(obs[k]).tobytes())
            a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
            obs, r, term, trunc, info = env.step(a)
            h.update(np.float64(r).tobytes())
            h.update(info["pose"].tobytes())
            h.update(info["command"].tobytes())
            if term or trunc:
                break
    env.close()
    return h.hexdigest()[:16]


# Recorded with the code before the profile existed (commit cb2746a): the default episodes
# must replay bit for bit.
GOLDEN = [
    ("RavenMeta-v0", {}, 150, "a29b72b8eb3519e9"),
    ("DirectNav-v0", {}, 150, "f0a7482e0fd8c889"),
    ("RavenMeta-v0", {"pose_history": 5, "decimation": 2, "delay": 0.1}, 100, "493b65cf507a7689"),
]


@pytest.mark.parametrize("env_id, kwargs, steps, digest", GOLDEN)
def test_default_episodes_replay_bit_for_bit(env_id, kwargs, steps, digest):
    assert _digest(env_id, [0, 7, 123], steps, **kwargs) == digest
    assert _digest(env_id, [0, 7, 123], steps, profile="paper", **kwargs) == digest


def test_profile_argument_forms_and_errors():
    assert profile_from(None) is None and profile_from("paper") is None
    assert profile_from("robust") == RobustProfile()
    p = profile_from({"command_delay": [0.1, 0.2]})
    assert p.command_delay == (0.1, 0.2) and p.sigma_pos == RobustProfile().sigma_pos
    with pytest.raises(ValueError, match="profile must be one of"):
        profile_from("hard")
    with pytest.raises(ValueError, match=r"profile.sigma_pos must be >= 0"):
        profile_from({"sigma_pos": (-0.1, 0.1)})
    with pytest.raises(ValueError, match=r"profile has no field\(s\) \['delay'\]"):
        profile_from({"delay": 0.1})
    with pytest.raises(ValueError, match="base_lag_scale must be > 0"):
        RobustProfile(base_lag_scale=(0.0, 1.0))
    with pytest.raises(ValueError, match="scenario_mix weight of 'gaps' must be >= 0"):
        RobustProfile(scenario_mix=(("random", 1.0), ("gaps", -1.0)))
    with pytest.raises(ValueError, match=r"delay=0.06 contradicts the profile"):
        gym.make("DirectNav-v0", profile="robust", delay=0.06)
    with pytest.raises(ValueError, match=r"delay_noise_config.sigma_obs=0.01 contradicts"):
        gym.make("DirectNav-v0", profile="robust", delay_noise_config={"sigma_obs": 0.01})
    with pytest.raises(ValueError, match=r"profile.scenario_mix kinds must be among"):
        gym.make("DirectNav-v0", profile={"scenario_mix": (("maze", 1.0),)})
    with pytest.raises(ValueError, match=r"kind 'gaps': a gaps scenario needs num_obstacles"):
        gym.make("DirectNav-v0", profile="robust", num_obstacles=1)
    with pytest.raises(ValueError, match=r"holds no whole control tick"):
        gym.make("DirectNav-v0", profile={"command_delay": (0.011, 0.019)})
    with pytest.raises(ValueError, match=r"profile.command_delay must be <= max_episode_sec"):
        gym.make("DirectNav-v0", profile={"command_delay": (0.0, 3.0)}, max_episode_seconds=2.0)


def test_draws_within_ranges_and_cover_them():
    env = gym.make("DirectNav-v0", profile="robust")
    prof = RobustProfile()
    n = 400
    ticks, gaps = [], 0
    seen = {k: [] for k in RobustProfile.draw_names("base")}
    for seed in range(n):
        _, info = env.reset(seed=seed)
        d = info["profile"]
        assert list(d) == list(RobustProfile.draw_names("base"))
        assert all(type(v) is float for v in d.values())
        for k, v in d.items():
            seen[k].append(v)
        t = d["command_delay"] / 0.02
        assert abs(t - round(t)) < 1e-9 and info["command_delay_ticks"] == round(t)
        assert env.unwrapped.actuation.delay_ticks == round(t)
        ticks.append(round(t))
        gaps += info["scenario"] == "gaps"
        assert d["scenario_gaps"] == float(info["scenario"] == "gaps")
    # Every whole tick of [0, 0.3] s, each about n / 16 times (binomial 4-sigma band).
    counts = np.bincount(ticks, minlength=16)
    assert counts.shape == (16,)
    p = 1 / 16
    assert np.all(np.abs(counts - n * p) < 4 * math.sqrt(n * p * (1 - p)))
    assert abs(gaps / n - 0.4) < 4 * math.sqrt(0.24 / n)
    ranges = {"sigma_pos": prof.sigma_pos, "sigma_psi": prof.sigma_psi,
              "sigma_obs": prof.sigma_obs, "lag_scale": prof.base_lag_scale,
              "gain_vx": prof.base_tracking_gain, "gain_vy": prof.base_tracking_gain,
              "gain_wz": prof.base_tracking_gain, "yaw_bias": prof.base_yaw_bias}
    for k, (lo, hi) in ranges.items():
        v = np.array(seen[k])
        assert v.min() >= lo and v.max() <= hi, k
        # Uniform: the draws fill the range (min/max within 3 % of its ends at n = 400).
        assert v.min() < lo + 0.03 * (hi - lo) and v.max() > hi - 0.03 * (hi - lo), k


def test_legged_draws_reach_the_model():
    env = gym.make("RavenMeta-v0", profile="robust", locomotion="legged")
    robot = env.unwrapped.robot
    prof = RobustProfile()
    floor, trunk = robot.ids.floor_geom, robot.ids.trunk_body
    mass0 = robot._mass0
    for seed in range(5):
        _, info = env.reset(seed=seed)
        d = info["profile"]
        assert list(d) == list(RobustProfile.draw_names("legged"))
        for k, (lo, hi) in (("friction", prof.legged_friction),
                            ("kp_scale", prof.legged_kp_scale),
                            ("trunk_mass", prof.legged_trunk_mass),
                            ("push_speed", prof.legged_push_speed),
                            ("push_interval", prof.legged_push_interval)):
            assert lo <= d[k] <= hi, k
        m = robot.model
        assert m.geom_friction[floor, 0] == d["friction"]
        assert m.body_mass[trunk] == pytest.approx(mass0 + d["trunk_mass"], abs=1e-12)
        np.testing.assert_allclose(m.actuator_gainprm[robot._act, 0], robot._kp0 * d["kp_scale"])
        np.testing.assert_allclose(m.actuator_biasprm[robot._act, 1],
                                   -robot._kp0 * d["kp_scale"])


def test_legged_pushes_kick_the_trunk():
    """With pushes every 0.1 s (5 ticks), the episode equals the push-free one until the 5th
    tick, which starts with a 0.3 m/s horizontal velocity change of the Trunk."""
    from raven_gym.robot.legged.backend import LeggedLocomotion

    loco = LeggedLocomotion(LocomotionConfig(backend="legged"), 0)

    def run(push_speed):
        loco.set_dynamics({"friction": 0.6, "kp_scale": 1.0, "trunk_mass": 0.0,
                           "push_speed": push_speed, "push_interval": 0.1})
        loco.reset(np.zeros(3), np.random.default_rng(3))
        out = []
        for _ in range(5):  # standing
            loco.step()
            out.append(loco.base_velocity()[:2])
        return np.array(out)

    pushed, still = run(0.3), run(0.0)
    assert np.array_equal(pushed[:4], still[:4])
    kick = float(np.linalg.norm(pushed[4] - still[4]))
    assert 0.15 < kick < 0.31


def test_base_dynamics_against_the_first_order_response():
    """Tracking gain g, lag scale s and yaw bias b: a command step U below the slew limit
    gives v(t) = g U (1 - exp(-t / (s tau))) and, while walking, a yaw rate b."""
    loco = BaseLocomotion(LocomotionConfig(), 0)
    g, s, b = 0.8, 2.0, 0.05
    loco.set_dynamics({"lag_scale": s, "gain_vx": g, "gain_vy": 1.1, "gain_wz": 1.0,
                       "yaw_bias": b})
    loco.reset(np.zeros(3), np.random.default_rng(0))
    u = 0.015  # < accel_max * ctrl_dt = 0.02: no slew
    loco.set_command(np.array([u, 0.0, 0.0]))
    tau = 0.15 * s
    for k in range(1, 101):
        loco.step()
        if k in (15, 30, 100):
            t = k * 0.02
            expected = g * u * (1 - math.exp(-t / tau))
            assert loco.base_velocity()[0] == pytest.approx(expected, rel=0.03, abs=2e-4), t
    wz = loco.base_velocity()[2]
    assert wz == pytest.approx(b, rel=0.03)  # 2 s = 6.7 tau: at its steady state
    loco.set_command(np.zeros(3))  # standing: no drift
    for _ in range(200):
        loco.step()
    assert abs(loco.base_velocity()[2]) < 1e-3
    with pytest.raises(ValueError, match=r"set_dynamics takes exactly"):
        loco.set_dynamics({"lag_scale": 1.0})


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_episode_and_the_draw_changes_with_it(env_id):
    def run(seed):
        env = gym.make(env_id, profile="robust")
        obs, info = env.reset(seed=seed)
        out = [obs["critic"].copy()]
        rng = np.random.default_rng(seed)
        for _ in range(40):
            obs, r, te, tr, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
            out.append(obs["critic"].copy())
            if te or tr:
                break
        return np.array(out), info["profile"]

    a, pa = run(11)
    b, pb = run(11)
    assert np.array_equal(a, b) and pa == pb
    c, pc = run(12)
    assert pc != pa


def test_the_actor_does_not_see_the_draw_the_critic_does():
    """Two profiles that differ only in the lag: the same first actor observation, critics
    that differ only in the draw's lag entry, and later actors that differ (the lag acts)."""
    kw = {"command_delay": 0.1, "sigma_pos": 0.0, "sigma_psi": 0.0, "sigma_obs": 0.0}
    slow = gym.make("DirectNav-v0", profile={**kw, "base_lag_scale": 2.0})
    fast = gym.make("DirectNav-v0", profile={**kw, "base_lag_scale": 0.5})
    u = slow.unwrapped
    d = nav_obs_dim(3, False, 10, 10)
    assert slow.observation_space["actor"].shape == (d,)
    names = RobustProfile.draw_names("base")
    assert slow.observation_space["critic"].shape == (2 * d + len(names),)
    o1, i1 = slow.reset(seed=5)
    o2, i2 = fast.reset(seed=5)
    assert np.array_equal(o1["actor"], o2["actor"])
    diff = np.flatnonzero(o1["critic"] != o2["critic"])
    assert diff.tolist() == [2 * d + names.index("lag_scale")]
    assert o1["critic"][2 * d:].tolist() == pytest.approx(list(i1["profile"].values()))
    assert u.observation_config.pose_history == 10 and u.command_history == 10
    a = np.array([1.0, 0.0, 0.0])
    for _ in range(15):
        o1, *_ = slow.step(a)
        o2, *_ = fast.step(a)
    assert not np.array_equal(o1["actor"], o2["actor"])
    # The user's own layout wins over the profile's (a trained model keeps its own).
    mine = gym.make("DirectNav-v0", profile="robust", pose_history=0, command_history=0)
    assert mine.observation_space["actor"].shape == (nav_obs_dim(3, False),)
    plain = gym.make("DirectNav-v0", profile={"critic_draw": False}, privileged_obs=False)
    assert plain.observation_space.shape == (d,)


def test_profile_noise_and_delay_act():
    env = gym.make("DirectNav-v0", profile={"command_delay": 0.1, "sigma_pos": 0.05,
                                            "sigma_psi": 0.0, "sigma_obs": 0.0})
    _, info = env.reset(seed=0)
    assert info["command_delay_ticks"] == 5
    err = []
    first_move = None
    for k in range(1, 201):
        _, _, te, tr, info = env.step(np.array([1.0, 0.0, 0.0]))
        err.append(info["estimate"][:2] - info["pose"][:2])
        assert info["estimate"][2] == info["pose"][2]
        if first_move is None and np.hypot(*(info["pose"][:2] - env.unwrapped.scenario.start[:2])
                                           ) > 1e-6:
            first_move = k
        if te or tr:
            break
    e = np.array(err).ravel()
    assert e.std() == pytest.approx(0.05, rel=0.15)
    assert first_move == 6  # 5 ticks in the FIFO, moving in the 6th


@pytest.mark.parametrize("env_id", IDS)
def test_command_history_holds_the_previous_commands(env_id):
    c = 4
    env = gym.make(env_id, command_history=c, delay=0.0)
    u = env.unwrapped
    f = actor_fields(3, env_id.startswith("Raven"), 0, c)
    obs, _ = env.reset(seed=1)
    shown = [obs["actor"][f["previous_command"]].copy()]
    assert np.array_equal(obs["actor"][f["command_history"]], np.zeros(3 * c))
    rng = np.random.default_rng(0)
    for t in range(1, 10):
        obs, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape))
        hist = obs["actor"][f["command_history"]].reshape(c, 3)
        for j in range(c):  # entry j = previous_command of the observation j + 1 steps ago
            want = shown[t - 1 - j] if t - 1 - j >= 0 else np.zeros(3)
            np.testing.assert_array_equal(hist[j], want)
        shown.append(obs["actor"][f["previous_command"]].copy())
        clean = obs["critic"][u.obs_dim:]
        np.testing.assert_array_equal(clean[f["command_history"]],
                                      obs["actor"][f["command_history"]])


def test_gap_scenarios():
    sc, task = ScenarioConfig(), TaskConfig()
    rng = np.random.default_rng(0)
    widths = []
    for _ in range(300):
        s = sample_gap_scenario(rng, sc, task)
        a, b = s.start[:2], s.goal[:2]
        o0, o1 = s.centers[0], s.centers[1]
        w = float(np.linalg.norm(o0 - o1)) - 2 * task.r_pen
        widths.append(w)
        assert GAP_WIDTH[0] - 1e-9 <= w <= GAP_WIDTH[1] + 1e-9
        # The start-goal segment crosses the segment between the pair's centres.
        def side(p, q, r):
            return np.sign((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))
        assert side(a, b, o0) != side(a, b, o1) and side(o0, o1, a) != side(o0, o1, b)
        for cen in s.centers:
            assert np.linalg.norm(cen - a) >= task.r_pen + sc.clearance
            assert np.linalg.norm(cen - b) >= task.r_pen + sc.clearance
            assert 0.0 <= cen[0] <= 9.0 and -3.0 <= cen[1] <= 3.0
    widths = np.array(widths)
    assert (widths < 0).mean() > 0.1 and (widths > 0.3).mean() > 0.3  # closed and open gaps


@pytest.mark.parametrize("env_id", IDS)
def test_both_checkers_pass_with_the_profile(env_id):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id, profile="robust")
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(gym.make(env_id, profile="robust").unwrapped)


def test_a_learned_model_keeps_its_observation_layout_under_a_profile(tmp_path):
    """A model trained without histories keeps none when evaluated under the profile; one
    trained under the profile keeps the profile's (or its own) histories elsewhere."""
    import json

    from raven_gym.evaluation.methods import LearnedPolicy

    class Stand:
        def predict(self, obs, deterministic=True):
            return np.zeros(3, dtype=np.float32), None

    cases = [({}, (0, 0)), ({"profile": "robust"}, (10, 10)),
             ({"profile": "robust", "pose_history": 3}, (3, 10))]
    for kwargs, (h, c) in cases:
        (tmp_path / "config.json").write_text(json.dumps({"env_id": "DirectNav-v0",
                                                          "env_kwargs": kwargs}))
        m = LearnedPolicy(tmp_path, "DirectNav-v0", policy=Stand())
        assert (m.env_kwargs()["pose_history"], m.env_kwargs()["command_history"]) == (h, c)
        env = gym.make("DirectNav-v0", profile="robust", **m.env_kwargs())
        assert env.observation_space["actor"].shape == (nav_obs_dim(3, False, h, c),)
