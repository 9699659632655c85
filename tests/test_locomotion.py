"""Locomotion interface and the ``base`` backend: step responses, contacts, determinism, inputs.

The expected step responses are computed here from the documented chain only (slew limit at the
control rate -> exact first-order lag of the held input), without the velocity servo; the servo
adds a lag of about m / kv, which bounds the allowed deviation.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from raven_gym.config import LocomotionConfig
from raven_gym.robot import (
    BaseLocomotion,
    Locomotion,
    build_scene,
    make_locomotion,
)
from raven_gym.robot import constants as c
from raven_gym.robot.scene import scene_cache_info

CFG = LocomotionConfig()
H = CFG.ctrl_dt
MASS = 31.614357  # kg (fact sheet)
COM_OFFSET = 0.064467  # m, whole-body CoM ahead of the Trunk origin in the home pose


@pytest.fixture(scope="module")
def loco() -> BaseLocomotion:
    lo = make_locomotion(CFG, 0)
    assert isinstance(lo, BaseLocomotion)
    return lo


def expected_response(axis: int, step: float, n_ticks: int, cfg: LocomotionConfig = CFG):
    """Slew (per tick, A h) then the exact ZOH first-order lag over each tick; (n,) at tick ends."""
    a_max, tau = cfg.accel_max[axis], cfg.tau[axis]
    decay = math.exp(-cfg.ctrl_dt / tau)
    s = lag = 0.0
    out = np.empty(n_ticks)
    for k in range(n_ticks):
        s += min(a_max * cfg.ctrl_dt, max(-a_max * cfg.ctrl_dt, step - s))
        lag = s + (lag - s) * decay
        out[k] = lag
    return out


def run_step(lo: Locomotion, axis: int, step: float, seconds: float) -> np.ndarray:
    lo.reset(np.zeros(3), np.random.default_rng(0))
    u = np.zeros(3)
    u[axis] = step
    lo.set_command(u)
    out = []
    for _ in range(int(round(seconds / lo.ctrl_dt))):
        lo.step()
        out.append(lo.base_velocity())
    return np.array(out)


def servo_lag(lo: BaseLocomotion, axis: int) -> float:
    """m / kv of the axis (mass or yaw inertia of the home pose) [s]."""
    m = np.zeros((lo.model.nv, lo.model.nv))
    mujoco.mj_fullM(lo.model, lo.data, m)
    return m[axis, axis] / lo.config.kv[axis]


# ---------------------------------------------------------------------------------------------
# interface, registry, scene
# ---------------------------------------------------------------------------------------------


def test_make_locomotion_returns_the_base_backend(loco: BaseLocomotion) -> None:
    assert isinstance(loco, Locomotion)
    assert loco.ctrl_dt == 0.02 and loco.sim_dt == 0.002 and loco.n_substeps == 10
    assert loco.model.opt.timestep == 0.002
    assert loco.num_obstacles == 0


def test_base_scene_is_planar_at_standing_height(loco: BaseLocomotion) -> None:
    m = loco.model
    assert (m.nq, m.nv, m.nu, m.na) == (3, 3, 3, 3)
    assert tuple(m.joint(j).name for j in range(m.njnt)) == c.BASE_JOINT_NAMES
    assert tuple(m.actuator(i).name for i in range(m.nu)) == c.BASE_ACTUATOR_NAMES
    loco.reset(np.array([1.0, -2.0, 0.5]), np.random.default_rng(0))
    trunk = loco.data.xpos[loco.ids.trunk_body]
    np.testing.assert_allclose(trunk, [1.0, -2.0, 0.665], atol=1e-12)
    np.testing.assert_allclose(loco.base_pose(), [1.0, -2.0, 0.5], atol=1e-12)
    np.testing.assert_array_equal(loco.base_velocity(), 0.0)
    assert loco.time == 0.0 and not loco.fallen and loco.gait_phase == 0.0
    np.testing.assert_allclose(loco.joint_positions(), c.HOME_JOINT_POSE, atol=1e-15)
    assert m.body_mass.sum() == pytest.approx(MASS, abs=1e-9)  # markers/obstacles are massless
    assert m.body_subtreemass[loco.ids.trunk_body] == pytest.approx(MASS, abs=1e-9)


def test_base_scene_home_fk_matches_standalone_model(loco: BaseLocomotion) -> None:
    full = mujoco.MjModel.from_xml_path(str(c.T1_XML))
    fd = mujoco.MjData(full)
    mujoco.mj_resetDataKeyframe(full, fd, full.key("home").id)
    mujoco.mj_kinematics(full, fd)
    loco.reset(np.zeros(3), np.random.default_rng(0))
    for name in c.BODY_NAMES:
        np.testing.assert_allclose(
            loco.data.xpos[loco.model.body(name).id], fd.xpos[full.body(name).id], atol=1e-12
        )


def test_gait_animation_moves_limbs_like_the_standalone_joints(loco: BaseLocomotion) -> None:
    loco.reset(np.zeros(3), np.random.default_rng(0))
    loco.set_command(np.array([0.6, 0.0, 0.0]))
    for _ in range(40):
        loco.step()
    assert loco.walking
    assert loco.gait_phase == pytest.approx((40 * H * CFG.gait_frequency) % 1.0)
    q = loco.joint_positions()
    assert np.abs(q - c.HOME_JOINT_POSE).max() > 0.1
    lo, hi = np.array(c.JOINT_RANGES).T
    assert np.all(q >= lo) and np.all(q <= hi)
    full = mujoco.MjModel.from_xml_path(str(c.T1_XML))
    fd = mujoco.MjData(full)
    mujoco.mj_kinematics(loco.model, loco.data)  # mj_step leaves xpos one substep behind qpos
    fd.qpos[:3] = loco.data.xpos[loco.ids.trunk_body]
    fd.qpos[3:7] = loco.data.xquat[loco.ids.trunk_body]
    fd.qpos[7:] = q
    mujoco.mj_kinematics(full, fd)
    for name in c.BODY_NAMES:
        np.testing.assert_allclose(
            loco.data.xpos[loco.model.body(name).id], fd.xpos[full.body(name).id], atol=1e-9
        )


def test_only_robot_obstacle_contacts_exist() -> None:
    scene = build_scene(2, "planar")
    m = scene.model
    assert m.geom_contype[scene.ids.floor_geom] == 0 == m.geom_conaffinity[scene.ids.floor_geom]
    robot = set(scene.ids.robot_geoms.tolist())
    obstacles = set(scene.ids.obstacle_geoms.tolist())
    for g1 in range(m.ngeom):
        for g2 in range(g1 + 1, m.ngeom):
            can = (m.geom_contype[g1] & m.geom_conaffinity[g2]) or (
                m.geom_contype[g2] & m.geom_conaffinity[g1]
            )
            if can and m.geom_bodyid[g1] != m.geom_bodyid[g2]:
                assert {g1, g2} & robot and {g1, g2} & obstacles, (m.geom(g1).name, m.geom(g2))


def test_scene_is_compiled_once_and_copied() -> None:
    a = build_scene(3, "planar")
    misses = scene_cache_info().misses
    b = build_scene(3, "planar")
    assert scene_cache_info().misses == misses
    assert a.model is not b.model
    a.model.actuator_gainprm[0, 0] = 1.0
    assert b.model.actuator_gainprm[0, 0] != 1.0


def test_set_obstacles_moves_cylinders_without_recompiling() -> None:
    lo = make_locomotion(CFG, 2)
    misses = scene_cache_info().misses
    model = lo.model
    centers = np.array([[2.0, 1.0], [-3.0, 0.5]])
    lo.set_obstacles(centers)
    assert lo.model is model and scene_cache_info().misses == misses
    for k, g in enumerate(lo.ids.obstacle_geoms):
        np.testing.assert_allclose(lo.data.geom_xpos[g], [*centers[k], 0.5 * CFG.obstacle_height])
        assert lo.model.geom_size[g][0] == CFG.obstacle_radius
    np.testing.assert_array_equal(lo.obstacle_centers(), centers)
    # They survive reset, and the new position is the one that collides.
    lo.reset(np.array([0.0, 0.0, 0.0]), np.random.default_rng(0))
    np.testing.assert_allclose(lo.data.mocap_pos[lo.ids.obstacle_mocap, :2], centers)
    lo.set_obstacles(np.array([[0.6, 0.0], [10.0, 10.0]]))  # face at x = 0.1 m: inside trunk
    lo.step()
    assert lo.obstacle_contact and lo.fallen


def test_set_goal_moves_marker(loco: BaseLocomotion) -> None:
    loco.set_goal(np.array([3.0, -1.0, math.pi / 2]))
    goal = loco.data.mocap_pos[loco.ids.goal_mocap]
    np.testing.assert_allclose(goal, [3.0, -1.0, 0.0])
    half = math.pi / 4
    np.testing.assert_allclose(
        loco.data.mocap_quat[loco.ids.goal_mocap], [math.cos(half), 0, 0, math.sin(half)]
    )


# ---------------------------------------------------------------------------------------------
# step responses
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("axis", "step"), [(0, 0.8), (1, 0.4), (2, 1.0), (0, -0.5)])
def test_step_response_matches_slew_plus_lag(loco: BaseLocomotion, axis: int, step: float) -> None:
    seconds = 3.0
    v = run_step(loco, axis, step, seconds)
    expected = expected_response(axis, step, len(v))
    a_max, tau = CFG.accel_max[axis], CFG.tau[axis]
    a_peak = a_max * H / (tau * (1.0 - math.exp(-H / tau)))  # documented bound (1.068 A)
    # servo lag bounds the deviation from the lag output: |v - a| <= (m/kv + sim_dt) * a_peak
    tol = 1.5 * (servo_lag(loco, axis) + CFG.sim_dt) * a_peak
    assert np.abs(v[:, axis] - expected).max() <= tol
    # acceleration bound (tick-averaged), and it is nearly attained
    accel = np.abs(np.diff(np.r_[0.0, v[:, axis]])) / H
    assert accel.max() <= a_peak * 1.001
    assert accel.max() >= 0.9 * a_max
    # steady state: zero error
    assert abs(v[-1, axis] - step) < 1e-4
    # cross-talk: the CoM sits d = 0.064 m ahead of the Trunk origin (where the servos act), so
    # a lateral acceleration a needs a yaw torque m a d, held by the yaw servo with error
    # m a d / kv_wz (about 0.014 rad/s at 1 m/s^2); otherwise the axes are decoupled.
    others = [i for i in range(3) if i != axis]
    cross = 1.5 * MASS * a_peak * COM_OFFSET / CFG.kv[2] if axis == 1 else 1e-3
    assert np.abs(v[:, others]).max() < cross
    # turning at w holds the CoM on a circle: centripetal m w^2 d -> vx error m w^2 d / kv_x
    assert np.abs(v[-1, others]).max() < 1.5 * MASS * step**2 * COM_OFFSET / CFG.kv[0] + 1e-6


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_time_constant_from_small_step(loco: BaseLocomotion, axis: int) -> None:
    step = 0.5 * CFG.accel_max[axis] * H  # below one slew increment: a pure lag response
    v = run_step(loco, axis, step, 1.0)[:, axis]
    t = H * np.arange(1, len(v) + 1)
    window = (t > 0.05) & (t < 0.6)
    slope = np.polyfit(t[window], np.log(1.0 - v[window] / step), 1)[0]
    tau_measured = -1.0 / slope
    assert tau_measured == pytest.approx(CFG.tau[axis], abs=2e-3)
    # the 63 % rise time includes the servo lag m / kv on top of tau
    t63 = float(np.interp(1.0 - math.exp(-1.0), v / step, t))
    assert CFG.tau[axis] <= t63 <= CFG.tau[axis] + servo_lag(loco, axis) + 2 * CFG.sim_dt


def test_configured_parameters_change_the_response() -> None:
    cfg = dataclasses.replace(CFG, tau=(0.3, 0.15, 0.15), accel_max=(0.5, 1.0, 2.0))
    lo = make_locomotion(cfg, 0)
    v = run_step(lo, 0, 0.6, 3.0)[:, 0]
    expected = expected_response(0, 0.6, len(v), cfg)
    assert np.abs(v - expected).max() < 0.01
    assert np.abs(np.diff(np.r_[0.0, v])).max() / H <= 0.5 * 1.04


def test_body_frame_command_is_rotated_into_world(loco: BaseLocomotion) -> None:
    loco.reset(np.array([0.0, 0.0, math.pi / 2]), np.random.default_rng(0))
    loco.set_command(np.array([0.5, 0.0, 0.0]))
    for _ in range(150):
        loco.step()
    x, y, psi = loco.base_pose()
    assert abs(x) < 1e-3 and y > 1.0 and psi == pytest.approx(math.pi / 2, abs=1e-3)
    np.testing.assert_allclose(loco.base_velocity(), [0.5, 0.0, 0.0], atol=1e-3)


def test_turning_wraps_heading(loco: BaseLocomotion) -> None:
    loco.reset(np.array([0.0, 0.0, 3.0]), np.random.default_rng(0))
    loco.set_command(np.array([0.0, 0.0, 1.0]))
    for _ in range(50):
        loco.step()
    psi = loco.base_pose()[2]
    assert -math.pi <= psi < math.pi and psi < 0.0


def test_stop_command_stops_and_freezes_gait(loco: BaseLocomotion) -> None:
    loco.reset(np.zeros(3), np.random.default_rng(0))
    loco.set_command(np.array([0.5, 0.2, 0.3]))
    for _ in range(100):
        loco.step()
    loco.set_command(np.zeros(3))
    for _ in range(150):
        loco.step()
    assert not loco.walking
    np.testing.assert_allclose(loco.base_velocity(), 0.0, atol=1e-6)
    phase = loco.gait_phase
    loco.step()
    assert loco.gait_phase == phase


def test_sway_amplitude_is_lateral_displacement() -> None:
    cfg = dataclasses.replace(CFG, sway_amplitude=0.02)
    lo = make_locomotion(cfg, 0)
    lo.reset(np.zeros(3), np.random.default_rng(0))
    lo.set_command(np.array([0.5, 0.0, 0.0]))
    ys = []
    for k in range(400):
        lo.step()
        if k >= 200:  # steady state
            ys.append(lo.base_pose()[1])
    ys = np.array(ys)
    amplitude = 0.5 * (ys.max() - ys.min())
    assert amplitude == pytest.approx(0.02, rel=0.05)


# ---------------------------------------------------------------------------------------------
# contacts, determinism
# ---------------------------------------------------------------------------------------------


def test_driving_into_an_obstacle_raises_the_fall_flag() -> None:
    lo = make_locomotion(CFG, 1)
    lo.set_obstacles(np.array([[1.5, 0.0]]))
    lo.reset(np.zeros(3), np.random.default_rng(0))
    lo.set_command(np.array([0.5, 0.0, 0.0]))
    first = None
    for k in range(250):
        lo.step()
        if lo.fallen and first is None:
            first = k
            x_contact = lo.base_pose()[0]
    assert first is not None
    # Trunk box front at x + 0.135 m, thigh/foot further ahead: contact about 0.8-1.0 m in.
    assert 0.7 < x_contact < 1.0
    # the servo cannot push through the cylinder
    assert lo.base_pose()[0] < 1.05
    lo.set_command(np.array([-0.5, 0.0, 0.0]))
    for _ in range(100):
        lo.step()
    assert not lo.obstacle_contact and lo.fallen  # latched
    lo.reset(np.zeros(3), np.random.default_rng(0))
    assert not lo.fallen and not lo.obstacle_contact


def _walk_past_obstacles(gate: bool) -> tuple[np.ndarray, list[bool], int]:
    """Weave through three cylinders, touching them; contact detection gated or always on."""
    cfg = dataclasses.replace(CFG, velocity_noise=(0.05, 0.05, 0.1))
    lo = make_locomotion(cfg, 3)
    if not gate:
        lo._contact_possible = lambda: True  # MuJoCo's own detection on every tick
    lo.set_obstacles(np.array([[2.0, 0.9], [3.5, -0.8], [5.5, 0.3]]))
    lo.reset(np.array([0.0, 0.0, 0.0]), np.random.default_rng(3))
    poses, contacts, gated_off = [], [], 0
    for k in range(400):
        lo.set_command(np.array([0.7, 0.4 * math.sin(0.04 * k), 0.5 * math.cos(0.05 * k)]))
        gated_off += not lo._contact_possible()
        lo.step()
        poses.append(np.r_[lo.base_pose(), lo.base_velocity()])
        contacts.append(lo.obstacle_contact)
    return np.array(poses), contacts, gated_off


def test_contact_gating_changes_nothing() -> None:
    """Skipping contact detection far from the cylinders: the same motion and contacts, bit for
    bit, as MuJoCo's detection on every tick (the oracle); the walk does touch cylinders."""
    gated, gated_contacts, skipped = _walk_past_obstacles(True)
    full, full_contacts, _ = _walk_past_obstacles(False)
    assert any(full_contacts) and skipped > 50
    assert gated_contacts == full_contacts
    np.testing.assert_array_equal(gated, full)


def test_robot_reach_bounds_every_gait_pose() -> None:
    """The reach used for contact gating bounds the robot geoms' bounding spheres in random
    walking poses (forward kinematics of the animated model, an independent computation)."""
    lo = make_locomotion(CFG, 0)
    lo.reset(np.zeros(3), np.random.default_rng(0))
    rng = np.random.default_rng(1)
    geoms = np.asarray(lo.ids.robot_geoms)
    worst = 0.0
    for _ in range(300):
        lo.set_command(rng.uniform([-0.5, -0.5, -1.0], [1.0, 0.5, 1.0]))
        lo.step()
        mujoco.mj_kinematics(lo.model, lo.data)
        rel = lo.data.geom_xpos[geoms, :2] - lo.data.xpos[lo.ids.trunk_body, :2]
        worst = max(worst, float(np.max(np.hypot(rel[:, 0], rel[:, 1])
                                        + lo.model.geom_rbound[geoms])))
    assert 0.3 < worst <= lo.reach


def _trajectory(seed: int) -> np.ndarray:
    cfg = dataclasses.replace(CFG, velocity_noise=(0.05, 0.05, 0.1), sway_amplitude=0.02)
    lo = make_locomotion(cfg, 3)
    lo.set_obstacles(np.array([[3.0, 1.0], [4.0, -1.5], [6.0, 0.0]]))
    lo.reset(np.array([0.0, 0.0, 0.1]), np.random.default_rng(seed))
    out = []
    for k in range(150):
        lo.set_command(np.array([0.6, 0.2 * math.sin(0.05 * k), 0.3 * math.cos(0.03 * k)]))
        lo.step()
        out.append(np.r_[lo.base_pose(), lo.base_velocity(), lo.joint_positions()])
    return np.array(out)


def test_same_seed_same_trajectory_bit_for_bit() -> None:
    a, b = _trajectory(7), _trajectory(7)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, _trajectory(8))


def test_reset_reproduces_an_episode_on_the_same_instance() -> None:
    cfg = dataclasses.replace(CFG, velocity_noise=(0.05, 0.0, 0.05))
    lo = make_locomotion(cfg, 0)
    runs = []
    for _ in range(2):
        lo.reset(np.array([1.0, 2.0, -0.3]), np.random.default_rng(3))
        lo.set_command(np.array([0.5, -0.2, 0.4]))
        for _ in range(60):
            lo.step()
        runs.append(np.r_[lo.base_pose(), lo.base_velocity(), lo.time])
    assert np.array_equal(runs[0], runs[1])


def test_returned_arrays_are_fresh(loco: BaseLocomotion) -> None:
    loco.reset(np.zeros(3), np.random.default_rng(0))
    pose, vel = loco.base_pose(), loco.base_velocity()
    pose[:] = 9.0
    vel[:] = 9.0
    assert np.all(loco.base_pose() != 9.0) and np.all(loco.base_velocity() != 9.0)
    assert isinstance(loco.time, float) and isinstance(loco.fallen, bool)


# ---------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value", "allowed"),
    [
        ("tau", (0.0, 0.15, 0.15), "> 0"),
        ("tau", (0.15, -1.0, 0.15), "> 0"),
        ("accel_max", (1.0, 0.0, 2.0), "> 0"),
        ("kv", (1.0e4, 1.0e4, -5.0), "> 0"),
        ("force_max", (0.0, 600.0, 100.0), "> 0"),
        ("sim_dt", 0.0, "> 0"),
        ("ctrl_dt", 0.015, "integer"),
        ("velocity_noise", (0.0, -0.1, 0.0), ">= 0"),
        ("obstacle_radius", 0.0, "> 0"),
        ("backend", "", "non-empty"),
        ("tau", (0.15, float("nan"), 0.15), "finite"),
        ("tau", (0.15, "0.15", 0.15), "finite"),
        ("obstacle_radius", "0.5", "finite"),
    ],
)
def test_bad_config_raises(field: str, value: object, allowed: str) -> None:
    with pytest.raises(ValueError) as err:
        dataclasses.replace(CFG, **{field: value})
    msg = str(err.value)
    assert field in msg and allowed in msg
    shown = value if np.ndim(value) == 0 else [v for v in value if v not in (0.15, 1.0e4, 600.0)]
    assert any(repr(v) in msg or str(v) in msg for v in np.atleast_1d(shown))


def test_backend_is_checked_against_the_registry_only() -> None:
    # The config accepts any name (the registry may grow later); make_locomotion checks it.
    cfg = LocomotionConfig(backend="wheeled")
    with pytest.raises(ValueError, match=r"registered locomotion backends.*'wheeled'"):
        make_locomotion(cfg, 3)


def test_unknown_backend_raises_in_make_locomotion() -> None:
    cfg = LocomotionConfig()
    object.__setattr__(cfg, "backend", "hover")  # bypass the config check on purpose
    with pytest.raises(ValueError, match=r"backend.*'hover'"):
        make_locomotion(cfg, 3)
    with pytest.raises(ValueError, match="num_obstacles"):
        make_locomotion(CFG, -1)
    with pytest.raises(ValueError, match="LocomotionConfig"):
        make_locomotion({"backend": "base"}, 3)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("method", "arg", "name"),
    [
        ("set_command", np.zeros(2), "command"),
        ("set_command", np.array([0.1, np.nan, 0.0]), "command"),
        ("set_command", np.array([np.inf, 0.0, 0.0]), "command"),
        ("set_goal", np.zeros(2), "pose"),
        ("set_obstacles", np.zeros((3, 2)), "centers"),
        ("set_obstacles", np.zeros(2), "centers"),
    ],
)
def test_bad_arguments_raise(loco: BaseLocomotion, method: str, arg: np.ndarray, name: str) -> None:
    with pytest.raises(ValueError, match=name) as err:
        getattr(loco, method)(arg)
    assert "shape" in str(err.value) or "finite" in str(err.value)


def test_bad_reset_arguments_raise(loco: BaseLocomotion) -> None:
    with pytest.raises(ValueError, match="pose"):
        loco.reset(np.array([0.0, np.nan, 0.0]), np.random.default_rng(0))
    with pytest.raises(ValueError, match="rng"):
        loco.reset(np.zeros(3), 0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="num_obstacles"):
        build_scene(-1)
    with pytest.raises(ValueError, match="mount"):
        build_scene(1, "wheels")


def test_long_walk_tracks_commands_without_drift() -> None:
    lo = make_locomotion(CFG, 0)
    lo.reset(np.zeros(3), np.random.default_rng(0))
    lo.set_command(np.array([0.8, 0.0, 0.5]))
    for _ in range(2500):  # 50 s
        lo.step()
    # Turning while walking needs the centripetal force m v w at the CoM, d ahead of the servo
    # point: the proportional servos hold it with errors m v w / kv_y (vy) and m v w d / kv_wz.
    v = lo.base_velocity()
    centripetal = MASS * 0.8 * 0.5
    assert abs(v[0] - 0.8) < 1e-3
    assert abs(v[1]) < 1.5 * centripetal / CFG.kv[1]
    assert 0.0 < 0.5 - v[2] < 1.5 * centripetal * COM_OFFSET / CFG.kv[2]
    assert np.hypot(*lo.base_pose()[:2]) < 3.3  # circle of radius about 1.6 m
