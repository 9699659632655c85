"""The ``legged`` backend: full-physics model facts, joystick observation, phase, walking,
falls, bad policies, determinism, and the envs on top.

Oracles: the fact-sheet numbers written out here (not read from the package), MuJoCo's own
sensors and contact filter rule, rigid-body kinematics, and closed-loop behaviour bands.
"""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import raven_gym  # noqa: F401  (registers the envs)
from raven_gym.config import LocomotionConfig
from raven_gym.robot import T1_XML, make_locomotion, registered_backends
from raven_gym.robot import constants as c
from raven_gym.robot.legged import LeggedLocomotion, load_policy
from raven_gym.robot.legged import interface as jf
from raven_gym.robot.legged.policy import DEFAULT_POLICY, DEFAULT_POLICY_TORCHSCRIPT
from raven_gym.robot.scene import build_scene

# The reference policy (MuJoCo Playground's T1 joystick policy): $RAVEN_REFERENCE_POLICY or
# ../shared/reference beside the checkout; the test using it is skipped without it.
REFERENCE_ONNX = Path(
    os.environ.get(
        "RAVEN_REFERENCE_POLICY",
        Path(__file__).resolve().parents[2] / "shared" / "reference" / "t1_joystick_policy.onnx",
    )
)
CFG = LocomotionConfig(backend="legged")

# Fact sheet: kp [N m/rad], force range [N m], damping [N m s/rad] per joint group.
GROUPS = {
    "AAHead_yaw": (20, 7, 2), "Head_pitch": (20, 7, 2),
    "Shoulder_Pitch": (20, 18, 2), "Shoulder_Roll": (20, 18, 2),
    "Elbow_Pitch": (20, 18, 2), "Elbow_Yaw": (20, 18, 2),
    "Waist": (50, 30, 3), "Hip_Pitch": (30, 45, 3), "Hip_Roll": (30, 30, 3),
    "Hip_Yaw": (30, 30, 3), "Knee_Pitch": (30, 60, 3), "Ankle_Pitch": (10, 20, 3),
    "Ankle_Roll": (10, 15, 3),
}  # fmt: skip
HOME = (0, 0, 0, -1.4, 0, -0.4, 0, 1.4, 0, 0.4, 0, -0.2, 0, 0, 0.4, -0.2, 0,
        -0.2, 0, 0, 0.4, -0.2, 0)  # fmt: skip


def _group(name: str) -> tuple[int, int, int]:
    for key, value in GROUPS.items():
        if name.endswith(key):
            return value
    raise KeyError(name)


def _collides(m: mujoco.MjModel, g1: int, g2: int) -> bool:
    """MuJoCo's contype/conaffinity filter rule (written out)."""
    return bool(
        (m.geom_contype[g1] & m.geom_conaffinity[g2])
        or (m.geom_contype[g2] & m.geom_conaffinity[g1])
    )


@pytest.fixture(scope="module")
def loco() -> LeggedLocomotion:
    return LeggedLocomotion(CFG, 3)


# ------------------------------------------------------------------------------------ model


def test_registered_and_made_through_the_registry() -> None:
    assert "legged" in registered_backends()
    assert isinstance(make_locomotion(CFG, 1), LeggedLocomotion)


def test_masses_and_inertias_unchanged_by_the_full_physics() -> None:
    standalone = mujoco.MjModel.from_xml_path(str(T1_XML))
    m = build_scene(2, "free").model
    for name in c.BODY_NAMES:
        assert m.body(name).mass[0] == standalone.body(name).mass[0], name
        np.testing.assert_array_equal(m.body(name).inertia, standalone.body(name).inertia)
    trunk = m.body("Trunk").id
    assert m.body_subtreemass[trunk] == pytest.approx(31.614357, abs=1e-6)


def test_options_actuators_and_joint_dynamics_are_the_fact_sheet() -> None:
    m = build_scene(0, "free").model
    assert m.opt.timestep == 0.002
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    assert m.opt.iterations >= 3 and m.opt.ls_iterations >= 5
    assert (m.nq, m.nv, m.nu) == (30, 29, 23)
    for i, name in enumerate(c.JOINT_NAMES):
        kp, force, damping = _group(name)
        j = m.joint(name)
        a = m.actuator(name)
        assert a.trnid[0] == j.id
        # position servo: force = kp * ctrl - kp * q, no velocity term
        assert a.gainprm[0] == kp and tuple(a.biasprm[:3]) == (0.0, -kp, 0.0), name
        np.testing.assert_array_equal(a.ctrlrange, j.range)
        np.testing.assert_array_equal(m.jnt_actfrcrange[j.id], (-force, force))
        assert m.dof_damping[j.dofadr[0]] == damping, name
        assert m.dof_armature[j.dofadr[0]] == 0.005 and m.dof_frictionloss[j.dofadr[0]] == 0.1
        assert m.key("home").qpos[7 + i] == HOME[i] and m.key("home").ctrl[i] == HOME[i]
    np.testing.assert_array_equal(m.key("home").qpos[:7], (0, 0, 0.665, 1, 0, 0, 0))


def test_collision_primitives_and_filtering() -> None:
    scene = build_scene(2, "free")
    m, ids = scene.model, scene.ids
    floor = ids.floor_geom
    assert m.geom_friction[floor][0] == 0.6 and m.geom_condim[floor] == 3
    names = {m.geom(g).name for g in ids.robot_geoms}
    spheres = {f"{s}_foot_sphere_{i}" for s in ("left", "right") for i in range(4)}
    assert names == spheres | {
        "trunk", "head", "left_forearm", "left_hand", "right_forearm", "right_hand",
        "left_thigh", "left_shank", "left_foot", "right_thigh", "right_shank", "right_foot",
    }  # fmt: skip
    for side in ("left", "right"):
        centres = sorted(tuple(m.geom(f"{side}_foot_sphere_{i}").pos) for i in range(4))
        assert centres == sorted(
            (sx * 0.1015, sy * 0.04, -0.02) for sx in (1, -1) for sy in (1, -1)
        )
        for i in range(4):
            assert m.geom(f"{side}_foot_sphere_{i}").size[0] == 0.01
    for g in ids.robot_geoms:
        for o in ids.obstacle_geoms:
            assert _collides(m, g, o), m.geom(g).name  # every robot geom: obstacle contact
        for h in ids.robot_geoms:
            assert not _collides(m, g, h)  # no self-collision
        assert _collides(m, g, floor) == (m.geom(g).name in spheres)  # only spheres on floor
    # Home keyframe: exactly the eight spheres touch the floor, 0.85 mm deep.
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_forward(m, d)
    touching = {m.geom(g).name for g in d.contact.geom.ravel() if g != floor}
    assert touching == spheres
    assert d.contact.dist.min() == pytest.approx(-0.000853, abs=2e-5)


def test_obstacle_contact_is_a_fall_for_any_body_part(loco: LeggedLocomotion) -> None:
    for geom in ("head", "left_hand", "right_shank"):
        loco.reset(np.zeros(3), np.random.default_rng(0))
        gid = loco.model.geom(geom).id
        xy = loco.data.geom_xpos[gid][:2]
        # put obstacle 0 so that it overlaps the geom by 1 cm, the others far away
        away = np.array([[20.0, 20.0], [30.0, 30.0]])
        radius = CFG.obstacle_radius
        direction = np.array([1.0, 0.0]) if geom != "left_hand" else np.array([0.0, 1.0])
        centre = xy + direction * (radius + m_size(loco.model, gid) - 0.01)
        loco.set_obstacles(np.vstack([centre, away]))
        loco.step()
        assert loco.obstacle_contact and loco.fallen and loco.fall_reason == "obstacle", geom
    loco.set_obstacles(np.array([[20.0, 20.0], [30.0, 30.0], [40.0, 40.0]]))


def m_size(m: mujoco.MjModel, gid: int) -> float:
    """Radius of a sphere / cylinder geom [m]."""
    return float(m.geom_size[gid][0])


# ------------------------------------------------------------------------------ observation


def test_observation_matches_mujoco_sensors_in_a_random_state(loco: LeggedLocomotion) -> None:
    rng = np.random.default_rng(3)
    m, d = loco.model, loco.data
    loco.reset(np.array([1.0, -2.0, 0.7]), np.random.default_rng(0))
    for _ in range(3):
        quat = rng.normal(size=4)
        d.qpos[3:7] = quat / np.linalg.norm(quat)
        d.qpos[7:] = np.array(HOME) + rng.uniform(-0.2, 0.2, 23)
        d.qvel[:] = rng.normal(size=29)
        mujoco.mj_forward(m, d)
        obs = loco.observation()
        vel = d.sensordata[m.sensor_adr[m.sensor("local-linvel").id] :][:3]
        gyro = d.sensordata[m.sensor_adr[m.sensor(c.GYRO_SENSOR).id] :][:3]
        imu = m.site(c.IMU_SITE).id
        rot = d.site_xmat[imu].reshape(3, 3)
        np.testing.assert_allclose(obs[0:3], vel, atol=1e-12)
        np.testing.assert_allclose(obs[3:6], gyro, atol=1e-12)
        np.testing.assert_allclose(obs[6:9], rot.T @ np.array([0.0, 0.0, -1.0]), atol=1e-12)
        np.testing.assert_array_equal(obs[9:12], 0.0)
        angles = d.qpos[7:] - np.array(HOME)
        np.testing.assert_allclose(obs[12:35], np.r_[0.0, 0.0, angles[2:]], atol=1e-15)
        np.testing.assert_array_equal(obs[35:58], np.r_[0.0, 0.0, d.qvel[8:]])
        np.testing.assert_array_equal(obs[58:81], 0.0)
        np.testing.assert_allclose(obs[81:85], [-1.0, -1.0, 0.0, 0.0], atol=1e-15)  # standing
        ref = jf.build_observation(d.qpos, d.qvel, np.zeros(3), np.zeros(23), (0.0, math.pi))
        np.testing.assert_allclose(obs, ref, atol=1e-12)


def test_phase_clock_and_standing_rule() -> None:
    seen: list[np.ndarray] = []

    def record(obs: np.ndarray) -> np.ndarray:
        seen.append(obs.copy())
        return np.zeros(23)

    loco = LeggedLocomotion(LocomotionConfig(accel_max=(1e3, 1e3, 1e3)), 0, policy=record)
    loco.reset(np.zeros(3), np.random.default_rng(0))
    seen.clear()
    commands = [np.array([0.3, 0.0, 0.0])] * 5 + [np.zeros(3)] * 3 + [np.array([0, 0, 0.02])] * 4
    for u in commands:
        loco.set_command(u)
        loco.step()
    step = 2.0 * math.pi * 1.5 * 0.02
    for k, (u, obs) in enumerate(zip(commands, seen)):
        if np.linalg.norm(u) < 0.01:
            expect = [math.pi, math.pi]
        else:  # the clock runs at 1.5 Hz from (0, pi) whatever the command did before
            expect = [k * step, math.pi + k * step]
        np.testing.assert_allclose(
            obs[81:85],
            [math.cos(expect[0]), math.cos(expect[1]), math.sin(expect[0]), math.sin(expect[1])],
            atol=1e-12,
        )
        np.testing.assert_array_equal(obs[9:12], u)
    pl, pr = loco.gait_phase
    n = len(commands)
    assert pl == pytest.approx(((n * step + math.pi) % (2 * math.pi)) - math.pi, abs=1e-12)
    assert -math.pi <= pl < math.pi and -math.pi <= pr < math.pi
    assert jf.wrap_phase(math.pi) == -math.pi and jf.wrap_phase(3 * math.pi + 0.1) == pytest.approx(
        -math.pi + 0.1
    )


def test_previous_action_and_targets() -> None:
    actions = [np.full(23, 0.01 * (k + 1)) for k in range(3)]
    seen: list[np.ndarray] = []

    def policy(obs: np.ndarray) -> np.ndarray:
        seen.append(obs[58:81].copy())
        return actions[(len(seen) - 1) % 3]

    backend = LeggedLocomotion(CFG, 0, policy=policy)
    backend.reset(np.zeros(3), np.random.default_rng(0))
    seen.clear()
    for k in range(3):
        backend.step()
        np.testing.assert_allclose(backend.data.ctrl, np.array(HOME) + actions[k], atol=1e-15)
    np.testing.assert_array_equal(seen[0], 0.0)  # reset clears the previous action
    np.testing.assert_array_equal(seen[1], actions[0])
    np.testing.assert_array_equal(seen[2], actions[1])


# ------------------------------------------------------------------------------------ falls


def test_tipped_trunk_is_a_fall() -> None:
    backend = LeggedLocomotion(CFG, 0, policy=lambda o: np.zeros(23))
    for angle, fallen in ((55.0, False), (65.0, True)):
        backend.reset(np.zeros(3), np.random.default_rng(0))
        half = math.radians(angle) / 2
        backend.data.qpos[3:7] = (math.cos(half), math.sin(half), 0.0, 0.0)
        backend.data.qpos[2] = 1.0  # in the air: height is not the reason
        backend.step()
        assert backend.upright() == pytest.approx(math.cos(math.radians(angle)), abs=0.05)
        assert backend.fallen is fallen
        if fallen:
            assert backend.fall_reason == "tipped"
    backend.reset(np.zeros(3), np.random.default_rng(0))
    backend.data.qpos[2] = 0.40  # upright but low: legs raised forward, clear of the floor
    hips = [7 + c.JOINT_NAMES.index(f"{s}_Hip_Pitch") for s in ("Left", "Right")]
    backend.data.qpos[hips] = -1.57
    backend.step()
    assert backend.upright() > 0.99 and backend.fall_reason == "low"
    backend.reset(np.zeros(3), np.random.default_rng(0))
    assert not backend.fallen and backend.fall_reason is None


def test_non_finite_policy_output_is_a_fall_not_a_crash() -> None:
    calls = []

    def bad(obs):
        calls.append(1)
        return np.full(23, np.nan) if len(calls) > 3 else np.zeros(23)

    backend = LeggedLocomotion(CFG, 0, policy=bad)
    calls.clear()
    for _ in range(3):
        backend.step()
    assert not backend.fallen
    ctrl = backend.data.ctrl.copy()
    for _ in range(5):
        backend.step()
    assert backend.fallen and backend.fall_reason == "policy"
    np.testing.assert_array_equal(backend.data.ctrl, ctrl)  # previous targets held
    assert np.all(np.isfinite(backend.data.qpos))


def _torchscript(tmp_path: Path, name: str, out_dim: int = 23, nan_above: float | None = None):
    torch = pytest.importorskip("torch")

    class M(torch.nn.Module):
        def __init__(self, n: int, thr: float):
            super().__init__()
            self.n = n
            self.thr = thr

        def forward(self, obs: torch.Tensor) -> torch.Tensor:
            out = torch.zeros(obs.shape[0], self.n)
            bad = obs[:, 9:10] > self.thr
            return torch.where(bad, torch.full_like(out, float("nan")), out)

    path = tmp_path / name
    torch.jit.script(M(out_dim, 1e9 if nan_above is None else nan_above)).save(str(path))
    return path


def test_non_finite_user_policy_file_reports_a_fall_in_info(tmp_path: Path) -> None:
    path = _torchscript(tmp_path, "nan_when_moving.pt", nan_above=0.05)
    env = gym.make(
        "DirectNav-v0", num_obstacles=1,
        locomotion_config={"backend": "legged", "policy_path": str(path)},
    )
    env.reset(seed=0)
    fell = False
    for _ in range(50):
        _, _, term, trunc, info = env.step(np.ones(env.action_space.shape, dtype=np.float32))
        if term:
            fell = info["fell"]
            break
    assert fell and info["physics_warnings"] == ()
    env.close()


def test_bad_policy_files_raise_value_error(tmp_path: Path) -> None:
    def make(path) -> None:
        LeggedLocomotion(LocomotionConfig(backend="legged", policy_path=str(path)), 0)

    with pytest.raises(ValueError, match=r"policy_path=.*does not exist"):
        make(tmp_path / "missing.pt")
    (tmp_path / "w.txt").write_text("x")
    with pytest.raises(ValueError, match=r"policy_path=.*must end in one of"):
        make(tmp_path / "w.txt")
    (tmp_path / "junk.pt").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=r"policy_path=.*not a loadable TorchScript"):
        make(tmp_path / "junk.pt")
    with pytest.raises(ValueError, match=r"returns 12 values.*23 joint targets"):
        make(_torchscript(tmp_path, "twelve.pt", out_dim=12))
    with pytest.raises(ValueError, match=r"non-finite"):
        make(_torchscript(tmp_path, "nan.pt", nan_above=-1.0))
    w = dict(np.load(DEFAULT_POLICY))
    np.savez(tmp_path / "tag.npz", **{**w, "interface": np.array("booster-47-12")})
    with pytest.raises(ValueError, match=r"interface 'booster-47-12'"):
        make(tmp_path / "tag.npz")
    np.savez(tmp_path / "shape.npz", **{**w, "w0": w["w0"][:, :47]})
    with pytest.raises(ValueError, match=r"must map 85 inputs to 23 outputs"):
        make(tmp_path / "shape.npz")
    (tmp_path / "junk.onnx").write_bytes(b"nope")
    with pytest.raises(ValueError, match=r"policy_path=.*(ONNX|onnxruntime)"):
        make(tmp_path / "junk.onnx")
    with pytest.raises(ValueError, match=r"policy_path must be None or a non-empty file path"):
        LocomotionConfig(policy_path=3)


def test_shipped_torchscript_and_numpy_weights_agree() -> None:
    a = load_policy(DEFAULT_POLICY)
    b = load_policy(DEFAULT_POLICY_TORCHSCRIPT)
    torch = pytest.importorskip("torch")
    module = torch.jit.load(str(DEFAULT_POLICY_TORCHSCRIPT))
    rng = np.random.default_rng(0)
    for _ in range(5):
        o = rng.normal(size=85)
        ref = module(torch.tensor(o, dtype=torch.float32)[None]).detach().numpy()[0]
        np.testing.assert_allclose(a(o), ref, atol=2e-5)
        np.testing.assert_allclose(b(o), ref, atol=2e-5)
    assert DEFAULT_POLICY.stat().st_size < 2_000_000


# ---------------------------------------------------------------------------------- walking


def _run(backend: LeggedLocomotion, command, seconds: float) -> np.ndarray:
    backend.reset(np.zeros(3), np.random.default_rng(0))
    backend.set_command(np.asarray(command, dtype=float))
    for _ in range(round(seconds / backend.ctrl_dt)):
        backend.step()
        assert not backend.fallen, backend.fall_reason
    return backend.base_pose()


def test_shipped_policy_walks_forward_and_stands_still() -> None:
    backend = LeggedLocomotion(CFG, 0)
    pose = _run(backend, (0.5, 0.0, 0.0), 3.0)
    # ramp 0.5 s at 1 m/s^2 then 0.5 m/s: ~1.4 m ideal; the walker tracks within ~10 %
    assert 1.05 < pose[0] < 1.6 and abs(pose[1]) < 0.2 and abs(pose[2]) < 0.25
    pose = _run(backend, (0.0, 0.0, 0.0), 5.0)
    assert np.hypot(pose[0], pose[1]) < 0.1 and abs(pose[2]) < 0.1
    assert backend.trunk_height() > 0.6 and backend.upright() > 0.95


@pytest.mark.slow
def test_reference_policy_walks_on_the_model() -> None:
    pytest.importorskip("onnxruntime")
    if not REFERENCE_ONNX.is_file():
        pytest.skip("reference policy not available")
    backend = LeggedLocomotion(LocomotionConfig(accel_max=(100.0, 100.0, 100.0)), 0,
                               policy=load_policy(REFERENCE_ONNX))
    for vx, low, high in ((0.5, 0.40, 0.52), (1.0, 0.80, 0.93)):
        backend.reset(np.zeros(3), np.random.default_rng(0))
        backend.set_command(np.array([vx, 0.0, 0.0]))
        v = []
        for k in range(500):
            backend.step()
            assert not backend.fallen
            if k >= 100:
                v.append(backend.base_velocity()[0])
        assert low < np.mean(v) < high


def test_same_seed_same_trajectory_bit_for_bit() -> None:
    runs = []
    for _ in range(2):
        backend = LeggedLocomotion(CFG, 1)
        backend.set_obstacles(np.array([[3.0, 0.5]]))
        backend.reset(np.array([0.2, -0.1, 0.3]), np.random.default_rng(7))
        traj = []
        for k in range(100):
            backend.set_command(np.array([0.6, 0.1 * math.sin(k / 10), 0.3]))
            backend.step()
            traj.append(backend.data.qpos.copy())
        runs.append(np.array(traj))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_pose_and_velocity_are_the_trunk_heading_frame(loco: LeggedLocomotion) -> None:
    loco.reset(np.array([1.5, -0.5, 2.0]), np.random.default_rng(0))
    np.testing.assert_allclose(loco.base_pose(), [1.5, -0.5, 2.0], atol=1e-12)
    d = loco.data
    d.qvel[:6] = (0.3, -0.4, 0.0, 0.0, 0.0, 0.7)
    v = loco.base_velocity()
    psi = 2.0
    np.testing.assert_allclose(
        v, [math.cos(psi) * 0.3 - math.sin(psi) * 0.4, -math.sin(psi) * 0.3 - math.cos(psi) * 0.4,
            0.7], atol=1e-12)
    np.testing.assert_array_equal(loco.joint_positions(), d.qpos[7:])


# ------------------------------------------------------------------------------------- envs


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ["RavenMeta-v0", "DirectNav-v0"])
@pytest.mark.parametrize("k", [1, 3, 5])
def test_env_checkers_with_legged(env_id: str, k: int) -> None:
    from gymnasium.utils.env_checker import check_env as gym_check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id, num_obstacles=k, locomotion="legged")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=False)
    env.close()


@pytest.mark.slow
def test_env_same_seed_same_episode_with_legged() -> None:
    outs = []
    for _ in range(2):
        env = gym.make("RavenMeta-v0", locomotion="legged")
        obs, _ = env.reset(seed=5)
        seq = [obs["actor"].copy()]
        for _ in range(40):
            obs, r, term, trunc, info = env.step(np.full(env.action_space.shape, 0.2,
                                                         dtype=np.float32))
            seq.append(obs["actor"].copy())
            seq.append(np.array([r]))
            if term or trunc:
                break
        outs.append(np.concatenate(seq))
        env.close()
    np.testing.assert_array_equal(outs[0], outs[1])


def test_scene_compiles_once_per_obstacle_count() -> None:
    from raven_gym.robot.scene import clear_scene_cache, scene_cache_info

    clear_scene_cache()
    a = LeggedLocomotion(CFG, 2, policy=lambda o: np.zeros(23))
    b = LeggedLocomotion(CFG, 2, policy=lambda o: np.zeros(23))
    assert scene_cache_info().misses == 1 and a.model is not b.model
    LeggedLocomotion(CFG, 4, policy=lambda o: np.zeros(23))
    assert scene_cache_info().misses == 2
