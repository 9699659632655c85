"""Moving obstacles: the motion against its analytic model, the observation field, the info,
the metrics, determinism, the predicted MPC half-planes and the env checkers."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from cfmpc_numpy_oracle import numpy_fill
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import raven_gym  # noqa: F401  (registers the ids)
from raven_gym.envs.motion import MotionDraw, ObstacleMotion, draw_motion
from raven_gym.envs.observations import env_actor_fields
from raven_gym.metrics import episode_metrics
from raven_gym.planning.cfmpc import CfMpc

MOVING = ("constant_velocity", "pursuit")
CLEAN = {"command_delay": 0.0, "state_delay": 0.0, "sigma_pos": 0.0, "sigma_psi": 0.0,
         "sigma_obs": 0.0, "sigma_obs_vel": 0.0}


def triangle(x0: float, v: float, t: float, lo: float, hi: float) -> float:
    """Closed form of a point bouncing between lo and hi: lo + L - |L - (x0 - lo + v t) mod 2L|."""
    length = hi - lo
    s = (x0 - lo + v * t) % (2.0 * length)
    return lo + length - abs(length - s)


def test_constant_velocity_reflects_like_the_closed_form_triangle_wave() -> None:
    lo, hi, dt = np.array([0.0, -3.0]), np.array([9.0, 3.0]), 0.02
    rng = np.random.default_rng(4)
    centers = rng.uniform(lo, hi, size=(5, 2))
    velocities = rng.uniform(-2.0, 2.0, size=(5, 2))
    motion = ObstacleMotion(lo, hi, turn_rate=1.0, dt=dt)
    motion.reset(MotionDraw(centers, velocities, np.zeros(5, dtype=bool)))
    for n in range(1, 2001):  # 40 s: several bounces on both axes
        motion.step(0.0, 0.0)
        if n % 97 == 0:
            want = [[triangle(centers[j, a], velocities[j, a], n * dt, lo[a], hi[a])
                     for a in range(2)] for j in range(5)]
            np.testing.assert_allclose(motion.centers, want, atol=1e-9)
            assert np.all(np.abs(np.abs(motion.velocities) - np.abs(velocities)) < 1e-12)


def test_pursuit_keeps_speed_turn_rate_and_arena_and_closes_in() -> None:
    lo, hi, dt, rate = np.array([0.0, -3.0]), np.array([9.0, 3.0]), 0.02, 1.0
    centers = np.array([[1.0, -2.0], [8.0, 2.5]])
    velocities = np.array([[0.0, 0.4], [-0.3, 0.0]])  # both heading away from the target
    motion = ObstacleMotion(lo, hi, turn_rate=rate, dt=dt)
    motion.reset(MotionDraw(centers, velocities, np.array([True, True])))
    target = (4.5, 0.0)
    heading = np.arctan2(velocities[:, 1], velocities[:, 0])
    start = np.hypot(*(centers - target).T)
    for _ in range(1500):
        motion.step(*target)
        v = motion.velocities
        np.testing.assert_allclose(np.hypot(*v.T), [0.4, 0.3], rtol=1e-12)
        new = np.arctan2(v[:, 1], v[:, 0])
        turn = np.abs((new - heading + np.pi) % (2 * np.pi) - np.pi)
        assert np.all(turn <= rate * dt + 1e-12)
        heading = new
        assert np.all(motion.centers >= lo) and np.all(motion.centers <= hi)
    assert np.all(np.hypot(*(motion.centers - target).T) < 0.5 * start)


@pytest.mark.parametrize("kind", ["random", "crossing", "head_on", "pursuer"])
def test_draws_respect_the_speed_limit_and_the_kinds_pattern(kind: str) -> None:
    start, goal = np.array([1.0, 0.0, 0.0]), np.array([8.0, 0.0, 0.0])
    centers = np.array([[3.0, 0.3], [5.0, -0.2], [6.5, 0.1]])
    lo, hi = np.array([0.0, -3.0]), np.array([9.0, 3.0])
    for seed in range(20):
        d = draw_motion(kind, "constant_velocity", start, goal, centers, lo, hi, 0.5, 1.2,
                        np.random.default_rng(seed))
        speed = np.hypot(*d.velocities.T)
        assert np.all(speed <= 0.5 + 1e-12)
        if kind == "crossing":  # across the line (x axis), towards it, fast
            assert np.allclose(d.velocities[:, 0], 0.0) and np.all(speed >= 0.25)
            moved = d.centers[:, 1] != centers[:, 1]
            assert np.all(d.centers[moved, 1] * d.velocities[moved, 1] < 0)
        if kind == "head_on":  # the one nearest the goal starts on the line, comes at the start
            np.testing.assert_allclose(d.centers[2], [1.0 + 0.7 * 7.0, 0.0])
            assert d.velocities[2, 0] < 0 and d.velocities[2, 1] == 0.0
        if kind == "pursuer":
            assert d.pursuers.tolist() == [False, False, True]
        if kind != "crossing":
            assert not d.pursuers[:2].any()


def make(env_id: str, motion: str, **kw):
    return gym.make(env_id, obstacle_motion=motion, **kw)


@pytest.mark.parametrize("env_id", ["RavenMeta-v0", "DirectNav-v0"])
@pytest.mark.parametrize("motion", MOVING)
def test_both_env_checkers_pass_on_every_motion_mode(env_id: str, motion: str) -> None:
    for privileged in (True, False):
        env = make(env_id, motion, privileged_obs=privileged)
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=False)
        env.close()


@pytest.mark.parametrize("env_id", ["RavenMeta-v0", "DirectNav-v0"])
def test_same_seed_same_episode_and_the_obstacles_move_as_reported(env_id: str) -> None:
    runs = []
    for _ in range(2):
        env = make(env_id, "constant_velocity", scenario="crossing")
        env.action_space.seed(1)
        obs, info = env.reset(seed=21)
        seq = [obs["critic"], info["obstacle_positions"]]
        for _ in range(60):
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            seq += [obs["critic"], info["obstacle_positions"], info["obstacle_velocities"]]
            if term or trunc:
                break
        runs.append(np.concatenate([np.ravel(s) for s in seq]))
        env.close()
    np.testing.assert_array_equal(runs[0], runs[1])
    other = make(env_id, "constant_velocity", scenario="crossing")
    _, info = other.reset(seed=22)
    assert not np.array_equal(info["obstacle_positions"], runs[0][-6:])


def test_zero_velocities_give_the_static_episode_bit_for_bit() -> None:
    """The motion path with every velocity 0 and no velocity noise drives the robot exactly as
    the static env (same scenario, delay and noise streams): the moving code changes nothing
    else."""
    for env_id in ("RavenMeta-v0", "DirectNav-v0"):
        poses = []
        for motion in ("static", "constant_velocity"):
            env = make(env_id, motion, delay_noise_config={"sigma_obs_vel": 0.0})
            env.action_space.seed(2)
            opts = None if motion == "static" else {"obstacle_velocities": np.zeros((3, 2))}
            obs, info = env.reset(seed=5, options=opts)
            seq = [info["pose"], obs["actor"][:27]]
            for _ in range(120):
                obs, r, term, trunc, info = env.step(env.action_space.sample())
                seq += [info["pose"], obs["actor"][: env.unwrapped.obs_dim - (
                    6 if motion != "static" else 0)], np.array([r])]
                if term or trunc:
                    break
            poses.append(np.concatenate([np.ravel(s) for s in seq]))
        np.testing.assert_array_equal(poses[0], poses[1])


@pytest.mark.parametrize("env_id", ["RavenMeta-v0", "DirectNav-v0"])
def test_velocity_field_is_the_body_frame_velocity_and_paper_indices_are_unchanged(
        env_id: str) -> None:
    env = make(env_id, "pursuit", delay_noise_config=CLEAN)
    u = env.unwrapped
    fields = env_actor_fields(env_id, {"obstacle_motion": "pursuit"})
    static_fields = env_actor_fields(env_id, {})
    for name, sl in static_fields.items():
        assert fields[name] == sl  # the paper's entries keep their indices
    sl = fields["obstacle_velocities"]
    assert sl.stop == u.obs_dim
    obs, info = env.reset(seed=3)
    for _ in range(40):
        obs, *_, info = env.step(env.action_space.sample())
        x, y, psi = info["pose"]
        v = info["obstacle_velocities"]
        want = np.stack([math.cos(psi) * v[:, 0] + math.sin(psi) * v[:, 1],
                         -math.sin(psi) * v[:, 0] + math.cos(psi) * v[:, 1]], axis=1).ravel()
        d = u.obs_dim
        np.testing.assert_allclose(obs["critic"][d + sl.start: d + sl.stop], want, atol=1e-6)
        # no noise, no delay: the actor's estimate is the truth too
        np.testing.assert_allclose(obs["actor"][sl], want, atol=1e-6)
        assert info["obstacle_positions"].shape == (3, 2)
    noisy = make(env_id, "constant_velocity", delay_noise_config={"sigma_obs_vel": 0.1})
    obs, info = noisy.reset(seed=3)
    obs, *_, info = noisy.step(noisy.action_space.sample())
    err = obs["actor"][sl] - obs["critic"][noisy.unwrapped.obs_dim + sl.start:
                                          noisy.unwrapped.obs_dim + sl.stop]
    assert 0.0 < np.abs(err).max() < 0.6


def test_metrics_are_measured_against_the_moving_obstacles() -> None:
    env = make("RavenMeta-v0", "pursuit", scenario="pursuer")
    obs, info = env.reset(seed=8)
    poses, centers, times = [info["pose"]], [info["obstacle_positions"]], [0.0]
    while True:
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        poses.append(info["pose"])
        centers.append(info["obstacle_positions"])
        times.append(info["time"])
        if term or trunc:
            break
    want = episode_metrics(np.array(poses), np.array(centers), np.array(times),
                           success=info["is_success"], fell=info["fell"])
    got = info["episode_metrics"]
    assert got.max_penetration == pytest.approx(want.max_penetration, abs=1e-9)
    assert got.min_clearance == pytest.approx(want.min_clearance, abs=1e-9)
    assert got.max_penetration != pytest.approx(  # the static centres would say otherwise
        episode_metrics(np.array(poses), centers[0], np.array(times),
                        success=info["is_success"], fell=info["fell"]).max_penetration,
        abs=1e-6)


def test_moving_kinds_and_options_are_checked_by_name() -> None:
    with pytest.raises(ValueError, match=r"scenario='crossing' moves its obstacles.*"
                                         r"obstacle_motion"):
        gym.make("RavenMeta-v0", scenario="crossing")
    with pytest.raises(ValueError, match="obstacle_motion must be one of"):
        gym.make("RavenMeta-v0", obstacle_motion="brownian")
    with pytest.raises(ValueError, match="max_obstacle_speed must be > 0"):
        gym.make("DirectNav-v0", obstacle_motion="pursuit", max_obstacle_speed=0.0)
    with pytest.raises(ValueError, match=r"profile\.scenario_mix kind 'head_on'"):
        gym.make("RavenMeta-v0", profile={"scenario_mix": [["head_on", 1.0]]})
    env = gym.make("RavenMeta-v0", obstacle_motion="constant_velocity")
    with pytest.raises(ValueError, match="obstacle_velocities"):
        env.reset(seed=0, options={"obstacle_velocities": np.zeros((2, 2))})
    static = gym.make("RavenMeta-v0")
    with pytest.raises(ValueError, match="'obstacle_velocities' needs moving obstacles"):
        static.reset(seed=0, options={"obstacle_velocities": np.zeros((3, 2))})
    _, info = static.reset(seed=0)
    assert "obstacle_positions" not in info and static.observation_space["actor"].shape == (30,)


def test_mpc_half_planes_follow_the_prediction_hand_computed() -> None:
    """One obstacle at (3, 0) moving +y at 1 m/s, the robot at the origin, the reference
    along +x at 1 m/s and no previous plan: step k's half-plane is about
    c_k = (3, 0.1 (k + 1)) with the normal from c_k to the reference point (0.1 (k + 1), 0)
    and the offset n_k . c_k + R."""
    mpc = CfMpc(num_obstacles=1)
    n_h, dt = mpc.horizon, mpc.dt
    ref = np.zeros((n_h + 1, 3))
    ref[:, 0] = dt * np.arange(n_h + 1)
    x0, centers, radii = np.zeros(3), np.array([[3.0, 0.0]]), np.array([1.0])
    tick = mpc.builder.fill(x0, ref, centers, radii, np.zeros(3), np.array([[0.0, 1.0]]))
    for k in range(n_h):
        t = dt * (k + 1)
        c = np.array([3.0, t])
        diff = np.array([t, 0.0]) - c
        n = diff / np.hypot(*diff)
        assert tick.normals[k, 0] == pytest.approx(complex(*n), abs=1e-12)
        assert tick.offsets[k, 0] == pytest.approx(n @ c + 1.0, abs=1e-12)
    static = mpc.builder.fill(x0, ref, centers, radii, np.zeros(3))
    assert static.offsets[5, 0] != pytest.approx(tick.offsets[5, 0])
    # the solved plan keeps the predicted half-planes (slack 0: the obstacle is far)
    res = mpc.solve(x0, ref, centers, radii, np.zeros(3), velocities=np.array([[0.0, 1.0]]))
    p = res.states[1:, :2]
    c = centers[0] + np.outer(dt * np.arange(1, n_h + 1), [0.0, 1.0])
    lhs = np.sum(np.stack([tick.normals[:, 0].real, tick.normals[:, 0].imag], 1) * (p - c), 1)
    assert np.all(lhs >= 1.0 - res.slack[0] - 1e-3)


def test_compiled_moving_fill_matches_the_numpy_oracle() -> None:
    mpc = CfMpc(num_obstacles=3)
    b = mpc.builder
    rng = np.random.default_rng(9)
    for _ in range(30):
        x0 = np.array([*rng.uniform(-1, 1, 2), rng.uniform(-3, 3)])
        ref = np.cumsum(rng.uniform(-0.1, 0.15, size=(mpc.horizon + 1, 3)), axis=0) + x0
        ref[0] = x0
        centers = rng.uniform(-3, 3, size=(3, 2))
        radii = rng.uniform(0.5, 1.5, size=3)
        vel = rng.uniform(-0.6, 0.6, size=(3, 2))
        vel[rng.integers(3)] = 0.0  # a static one among the moving
        lin = ref + rng.normal(0, 0.2, size=ref.shape)
        u_prev = rng.uniform(-0.3, 0.3, size=3)
        got = b.fill(x0, ref, centers, radii, u_prev, vel, lin)
        want = numpy_fill(b, x0, ref, centers, radii, np.clip(u_prev, b.u_min, b.u_max), vel,
                          lin)
        for name, g, w in zip(got._fields, got, want):
            np.testing.assert_allclose(g, w, rtol=1e-9, atol=1e-9, err_msg=name)


def test_prediction_switch_reaches_the_mpc() -> None:
    """``mpc_config.predict_obstacles=False`` plans as if the obstacles stood still: the
    commands differ from the predicting MPC's on the same seed once an obstacle is near."""
    cmds = {}
    for predict in (True, False):
        env = gym.make("RavenMeta-v0", obstacle_motion="constant_velocity", scenario="head_on",
                       mpc_config={"predict_obstacles": predict})
        env.reset(seed=4)
        seq = []
        for _ in range(150):
            *_, term, trunc, info = env.step(np.zeros(3, dtype=np.float32))
            seq.append(info["command"])
            if term or trunc:
                break
        cmds[predict] = np.array(seq)
    n = min(len(cmds[True]), len(cmds[False]))
    assert not np.array_equal(cmds[True][:n], cmds[False][:n])


def test_mpc_command_on_directnav_reproduces_the_predicting_mpc_on_ravenmeta() -> None:
    """``MpcCommand`` reads the velocity field of DirectNav's observation (body frame) and
    hands it to its MPC in the world frame: its closed loop equals RavenMeta's MPC 1.0 m on
    the same seed up to the float32 rounding of the observation."""
    from raven_gym.baselines import MpcCommand
    from raven_gym.envs.raven_meta import action_from_radius

    dn = gym.make("DirectNav-v0", obstacle_motion="constant_velocity", delay=0.06,
                  scenario="head_on")
    rm = gym.make("RavenMeta-v0", obstacle_motion="constant_velocity", delay=0.06,
                  scenario="head_on")
    method = MpcCommand(1.0)
    obs, info = dn.reset(seed=3)
    method.reset(dn, info)
    rm.reset(seed=3)
    u = rm.unwrapped
    a = np.full(3, action_from_radius(1.0, u.r_min, u.r_max), dtype=np.float32)
    for _ in range(200):
        obs, *_, info = dn.step(method.act(obs, dn))
        *_, other = rm.step(a)
    assert np.abs(info["pose"] - other["pose"]).max() < 1e-5
    blind = gym.make("RavenMeta-v0", obstacle_motion="constant_velocity", delay=0.06,
                     scenario="head_on", mpc_config={"predict_obstacles": False})
    blind.reset(seed=3)
    for _ in range(200):
        *_, far = blind.step(a)
    assert np.abs(far["pose"] - other["pose"]).max() > 1e-3  # the prediction mattered


def test_planner_plans_around_the_centres_predicted_planner_lead_ahead() -> None:
    """With velocities the controller's DAVG path is the planner's path around
    ``o + planner_lead * v`` (checked against the planner called directly); without them,
    around ``o``; and the MPC's collision radii keep a moving obstacle's circle over the
    goal (the robot waits for it to leave) where a static one is shrunk."""
    from raven_gym.config import MpcConfig
    from raven_gym.planning.controller import DavgCfMpcController
    from raven_gym.planning.davg import VisibilityGraphPlanner

    state, goal = np.array([0.0, 0.0, 0.0]), np.array([6.0, 0.0, 0.0])
    centers = np.array([[3.0, 0.4], [5.8, 0.3], [9.0, 4.0]])
    vel = np.array([[0.0, -0.5], [0.4, 0.0], [0.0, 0.0]])
    radii = np.ones(3)
    for lead in (1.0, 0.3):
        ctrl = DavgCfMpcController.baseline(1.0, mpc=CfMpc(MpcConfig(planner_lead=lead), 3))
        _, info = ctrl.command(state, goal, centers, velocities=vel)
        want = VisibilityGraphPlanner().plan(state, goal, centers + lead * vel, radii)
        np.testing.assert_allclose(info["path"].points(0.05), want.points(0.05), atol=1e-12)
        assert info["mpc_radii"][1] == 1.0  # moving, over the goal: kept
        ctrl.reset()
        _, still = ctrl.command(state, goal, centers)
        assert still["mpc_radii"][1] < 1.0  # static, over the goal: shrunk
        want = VisibilityGraphPlanner().plan(state, goal, centers, radii)
        np.testing.assert_allclose(still["path"].points(0.05), want.points(0.05), atol=1e-12)


def test_a_static_trained_policy_reads_the_papers_entries_of_a_moving_env() -> None:
    from raven_gym.evaluation.methods import LearnedPolicy

    class Recorder:
        observation_space = gym.spaces.Box(-np.inf, np.inf, (30,), np.float32)

        def __init__(self) -> None:
            self.seen: list[np.ndarray] = []

        def predict(self, obs, deterministic=True):
            self.seen.append(np.array(obs))
            return np.zeros(3, dtype=np.float32), None

    rec = Recorder()
    method = LearnedPolicy(None, "RavenMeta-v0", policy=rec)
    env = gym.make("RavenMeta-v0", obstacle_motion="constant_velocity")
    obs, info = env.reset(seed=1)
    method.reset(env, info)
    method.act(obs, env)
    np.testing.assert_array_equal(rec.seen[0], obs["actor"][:30])
    with pytest.raises(ValueError, match="obstacle_motion='static'"):
        LearnedPolicy(None, "RavenMeta-v0", policy=type("P", (Recorder,), {
            "observation_space": gym.spaces.Box(-1, 1, (36,), np.float32)})()).reset(
                gym.make("RavenMeta-v0"), {})
