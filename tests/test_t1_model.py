"""The T1 MJCF against the fact sheet (shared/reference/t1_facts.md).

Expected numbers below are copied from the fact sheet tables (§2.1 home column, §2.2 masses,
§3.1 joints, §4 keyframe), independently of ``constants.py``.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

import raven_gym.robot as robot
from raven_gym.robot import T1_XML, legged
from raven_gym.robot import constants as c
from raven_gym.robot.scene import build_scene

# §2.2 masses [kg]
MASSES = {
    "Trunk": 11.7, "H1": 0.44391, "H2": 0.631019, "AL1": 0.53, "AL2": 0.16, "AL3": 1.02,
    "left_hand_link": 0.327214, "AR1": 0.53, "AR2": 0.16, "AR3": 1.02,
    "right_hand_link": 0.327214, "Waist": 2.581, "Hip_Pitch_Left": 1.021,
    "Hip_Roll_Left": 0.385, "Hip_Yaw_Left": 2.166, "Shank_Left": 1.73,
    "Ankle_Cross_Left": 0.073, "left_foot_link": 0.685, "Hip_Pitch_Right": 1.021,
    "Hip_Roll_Right": 0.385, "Hip_Yaw_Right": 2.17, "Shank_Right": 1.79,
    "Ankle_Cross_Right": 0.073, "right_foot_link": 0.685,
}  # fmt: skip

# §3.1: name, axis, range, force limit
JOINTS = [
    ("AAHead_yaw", (0, 0, 1), (-1.57, 1.57), 7),
    ("Head_pitch", (0, 1, 0), (-0.35, 1.22), 7),
    ("Left_Shoulder_Pitch", (0, 1, 0), (-3.31, 1.22), 18),
    ("Left_Shoulder_Roll", (1, 0, 0), (-1.74, 1.57), 18),
    ("Left_Elbow_Pitch", (0, 1, 0), (-2.27, 2.27), 18),
    ("Left_Elbow_Yaw", (0, 0, 1), (-2.44, 0), 18),
    ("Right_Shoulder_Pitch", (0, 1, 0), (-3.31, 1.22), 18),
    ("Right_Shoulder_Roll", (1, 0, 0), (-1.57, 1.74), 18),
    ("Right_Elbow_Pitch", (0, 1, 0), (-2.27, 2.27), 18),
    ("Right_Elbow_Yaw", (0, 0, 1), (0, 2.44), 18),
    ("Waist", (0, 0, 1), (-1.57, 1.57), 30),
    ("Left_Hip_Pitch", (0, 1, 0), (-1.8, 1.57), 45),
    ("Left_Hip_Roll", (1, 0, 0), (-0.2, 1.57), 30),
    ("Left_Hip_Yaw", (0, 0, 1), (-1, 1), 30),
    ("Left_Knee_Pitch", (0, 1, 0), (0, 2.34), 60),
    ("Left_Ankle_Pitch", (0, 1, 0), (-0.87, 0.35), 20),
    ("Left_Ankle_Roll", (1, 0, 0), (-0.44, 0.44), 15),
    ("Right_Hip_Pitch", (0, 1, 0), (-1.8, 1.57), 45),
    ("Right_Hip_Roll", (1, 0, 0), (-1.57, 0.2), 30),
    ("Right_Hip_Yaw", (0, 0, 1), (-1, 1), 30),
    ("Right_Knee_Pitch", (0, 1, 0), (0, 2.34), 60),
    ("Right_Ankle_Pitch", (0, 1, 0), (-0.87, 0.35), 20),
    ("Right_Ankle_Roll", (1, 0, 0), (-0.44, 0.44), 15),
]

# §2.1 home column: body origin relative to the Trunk origin [m]
HOME_FK = {
    "H1": (0.062500, 0.000000, 0.243000),
    "H2": (0.062500, 0.000000, 0.304850),
    "AL1": (0.057500, 0.106300, 0.219000),
    "AL2": (0.057500, 0.153300, 0.219000),
    "AL3": (0.057697, 0.163583, 0.159380),
    "left_hand_link": (0.057570, 0.188585, 0.014420),
    "AR1": (0.057500, -0.106300, 0.219000),
    "AR2": (0.057500, -0.153300, 0.219000),
    "AR3": (0.057697, -0.163583, 0.159380),
    "right_hand_link": (0.057570, -0.188585, 0.014420),
    "Waist": (0.062500, 0.000000, -0.115500),
    "Hip_Pitch_Left": (0.062500, 0.106000, -0.115500),
    "Hip_Roll_Left": (0.066473, 0.106000, -0.135101),
    "Hip_Yaw_Left": (0.082735, 0.106000, -0.215324),
    "Shank_Left": (0.095636, 0.106000, -0.349434),
    "Ankle_Cross_Left": (0.040009, 0.106000, -0.623853),
    "left_foot_link": (0.040009, 0.106250, -0.635853),
    "Hip_Pitch_Right": (0.062500, -0.106000, -0.115500),
    "Hip_Roll_Right": (0.066473, -0.106000, -0.135101),
    "Hip_Yaw_Right": (0.082735, -0.106000, -0.215324),
    "Shank_Right": (0.095636, -0.106000, -0.349434),
    "Ankle_Cross_Right": (0.040009, -0.106000, -0.623853),
    "right_foot_link": (0.040009, -0.106250, -0.635853),
}
# §2.1 "all joints = 0" column, a few bodies
ZERO_FK = {
    "left_hand_link": (0.057750, 0.360900, 0.219000),
    "left_foot_link": (0.048500, 0.106250, -0.643354),
    "right_foot_link": (0.048500, -0.106250, -0.643354),
}
# §4 home keyframe
HOME_QPOS = [0, 0, 0.665, 1, 0, 0, 0,
             0, 0, 0, -1.4, 0, -0.4, 0, 1.4, 0, 0.4, 0,
             -0.2, 0, 0, 0.4, -0.2, 0, -0.2, 0, 0, 0.4, -0.2, 0]  # fmt: skip


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(robot.T1_XML))


def _fk(model: mujoco.MjModel, qpos: np.ndarray) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    return data


def test_xml_ships_inside_the_installed_package() -> None:
    assert T1_XML == c.T1_XML
    assert Path(T1_XML).is_file()
    assert Path(T1_XML).parent == Path(robot.__file__).resolve().parent


def test_sizes_and_free_joint(model: mujoco.MjModel) -> None:
    assert (model.nbody, model.nq, model.nv, model.nu) == (25, 30, 29, 23)
    assert model.njnt == 24
    assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert model.body(model.jnt_bodyid[0]).name == "Trunk"
    assert tuple(model.body(i).name for i in range(1, model.nbody)) == c.BODY_NAMES


def test_masses(model: mujoco.MjModel) -> None:
    assert model.body_mass.sum() == pytest.approx(31.614357, abs=1e-9)
    for name, mass in MASSES.items():
        assert model.body(name).mass[0] == pytest.approx(mass, abs=1e-12), name


def test_inertials_are_the_published_principal_moments(model: mujoco.MjModel) -> None:
    trunk = model.body("Trunk")
    np.testing.assert_allclose(trunk.inertia, [0.0915404, 0.0767787, 0.0556055], rtol=1e-9)
    np.testing.assert_allclose(trunk.ipos, [0.0551365, -1.42058e-06, 0.105062], atol=1e-12)
    foot = model.body("left_foot_link")
    np.testing.assert_allclose(foot.inertia, [0.00269786, 0.002385, 0.00218714], rtol=1e-9)


def test_joint_names_order_axes_ranges_and_force_limits(model: mujoco.MjModel) -> None:
    names = tuple(model.joint(j).name for j in range(1, model.njnt))
    assert names == tuple(j[0] for j in JOINTS) == c.JOINT_NAMES
    assert legged.LEG_JOINT_NAMES == names[11:]
    assert legged.LEG_JOINT_NAMES == c.JOINT_NAMES[legged.LEG_JOINT_SLICE]
    for j, (name, axis, rng, force) in enumerate(JOINTS, start=1):
        jnt = model.joint(j)
        assert jnt.type[0] == mujoco.mjtJoint.mjJNT_HINGE, name
        np.testing.assert_array_equal(jnt.axis, axis, err_msg=name)
        np.testing.assert_array_equal(jnt.range, rng, err_msg=name)
        np.testing.assert_array_equal(model.jnt_actfrcrange[j], (-force, force), err_msg=name)
        assert model.jnt_qposadr[j] == 7 + j - 1 and model.jnt_dofadr[j] == 6 + j - 1
        assert model.body(jnt.bodyid[0]).name == c.JOINT_BODIES[j - 1]
        assert "xyz"[c.JOINT_AXES[j - 1]] == "xyz"[int(np.argmax(axis))]
    np.testing.assert_array_equal(c.JOINT_RANGES, [j[2] for j in JOINTS])
    np.testing.assert_array_equal(c.JOINT_FORCE_LIMITS, [j[3] for j in JOINTS])


def test_passive_properties_and_actuators(model: mujoco.MjModel) -> None:
    np.testing.assert_allclose(model.dof_armature[6:], 0.005)
    np.testing.assert_allclose(model.dof_frictionloss[6:], 0.1)
    np.testing.assert_allclose(model.dof_damping[6:], 0.0)
    assert tuple(model.actuator(i).name for i in range(model.nu)) == c.ACTUATOR_NAMES
    for i, (_, _, rng, _) in enumerate(JOINTS):
        act = model.actuator(i)
        assert act.trnid[0] == i + 1
        np.testing.assert_array_equal(act.ctrlrange, rng)
        assert act.gainprm[0] == 75.0 and tuple(act.biasprm[:3]) == (0.0, -75.0, -5.0)


def test_home_keyframe_exact(model: mujoco.MjModel) -> None:
    key = model.key("home")
    np.testing.assert_array_equal(key.qpos, HOME_QPOS)
    np.testing.assert_array_equal(key.ctrl, HOME_QPOS[7:])
    np.testing.assert_array_equal(c.HOME_JOINT_POSE, HOME_QPOS[7:])


def test_home_forward_kinematics_matches_fact_sheet(model: mujoco.MjModel) -> None:
    data = _fk(model, np.array(HOME_QPOS, dtype=float))
    trunk = data.xpos[model.body("Trunk").id]
    for name, expected in HOME_FK.items():
        rel = data.xpos[model.body(name).id] - trunk
        np.testing.assert_allclose(rel, expected, atol=1e-3, err_msg=name)
        # the numbers match far better than the 1 mm tolerance (6-digit fact sheet)
        np.testing.assert_allclose(rel, expected, atol=2e-6, err_msg=name)
    zero = np.zeros(model.nq)
    zero[3] = 1.0
    data = _fk(model, zero)
    for name, expected in ZERO_FK.items():
        np.testing.assert_allclose(data.xpos[model.body(name).id], expected, atol=2e-6)


def test_sites_and_sensors(model: mujoco.MjModel) -> None:
    imu = model.site(c.IMU_SITE)
    assert model.body(imu.bodyid[0]).name == "Trunk"
    np.testing.assert_array_equal(imu.pos, 0.0)
    for site, body in zip(c.FEET_SITES, c.FEET_BODIES):
        assert model.body(model.site(site).bodyid[0]).name == body
    sensors = {
        c.ORIENTATION_SENSOR: mujoco.mjtSensor.mjSENS_FRAMEQUAT,
        c.GYRO_SENSOR: mujoco.mjtSensor.mjSENS_GYRO,
        c.ACCELEROMETER_SENSOR: mujoco.mjtSensor.mjSENS_ACCELEROMETER,
    }
    for name, kind in sensors.items():
        sensor = model.sensor(name)
        assert sensor.type[0] == kind
        assert sensor.objid[0] == imu.id


def test_collision_primitives_never_self_collide_and_feet_touch_floor(
    model: mujoco.MjModel,
) -> None:
    robot_geoms = [g for g in range(model.ngeom) if model.geom_contype[g]]
    assert len(robot_geoms) == 12  # Menagerie's set: trunk, head, 2x forearm, hand, thigh, ...
    for g in robot_geoms:
        assert (model.geom_contype[g], model.geom_conaffinity[g]) == (2, 1)
    visual = [g for g in range(model.ngeom) if not model.geom_contype[g]]
    assert all(model.geom_conaffinity[g] == 0 for g in visual)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    assert data.ncon == 0  # no self-collision, no floor in the standalone model
    # The legged scene adds a floor that touches the four foot spheres per foot: in the home
    # key they are 0.85 mm into it.
    scene = build_scene(0, "free")
    m = scene.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_forward(m, d)
    touching = {m.geom(g).name for g in d.contact.geom.ravel() if g != scene.ids.floor_geom}
    assert touching == {f"{s}_foot_sphere_{i}" for s in ("left", "right") for i in range(4)}
    assert d.contact.dist.min() == pytest.approx(-0.000853, abs=2e-5)


def test_total_height_and_sole(model: mujoco.MjModel) -> None:
    data = _fk(model, np.array(HOME_QPOS, dtype=float))
    head = model.geom("head")
    top = data.geom_xpos[head.id][2] + head.size[0]
    assert top == pytest.approx(0.665 + 0.49485, abs=1e-3)
    foot = model.geom("left_foot")
    sole = data.geom_xpos[foot.id][2] - foot.size[2]
    assert sole == pytest.approx(0.665 - 0.665853, abs=2e-5)
