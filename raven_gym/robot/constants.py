"""Names and constants of the Booster T1 model, in one place.

Everything a backend needs to address the robot: the MJCF path, body / joint / site / sensor
names, the 23-DoF joint order (Menagerie = Playground = Booster Gym serial), joint ranges and
force limits, the home pose, and the names that ``scene.py`` adds to the world. What only the
free-floating ``legged`` backend needs (full-physics actuation, the joystick interface, the
walking policy) lives in :mod:`raven_gym.robot.legged`. Names are resolved to integer ids
once, at scene build time, never inside a tick.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROBOT_DIR: Path = Path(__file__).resolve().parent
T1_XML: Path = ROBOT_DIR / "t1.xml"

# ---------------------------------------------------------------------------------------------
# Robot (t1.xml)
# ---------------------------------------------------------------------------------------------

ROOT_BODY = "Trunk"
ROOT_JOINT = "root"  # the free joint of the standalone model (``"free"`` mount)
BODY_NAMES: tuple[str, ...] = (
    "Trunk",
    "H1",
    "H2",
    "AL1",
    "AL2",
    "AL3",
    "left_hand_link",
    "AR1",
    "AR2",
    "AR3",
    "right_hand_link",
    "Waist",
    "Hip_Pitch_Left",
    "Hip_Roll_Left",
    "Hip_Yaw_Left",
    "Shank_Left",
    "Ankle_Cross_Left",
    "left_foot_link",
    "Hip_Pitch_Right",
    "Hip_Roll_Right",
    "Hip_Yaw_Right",
    "Shank_Right",
    "Ankle_Cross_Right",
    "right_foot_link",
)
FEET_BODIES: tuple[str, str] = ("left_foot_link", "right_foot_link")

# 23 hinge joints; index i -> qpos 7+i, dof 6+i in the free-floating model.
JOINT_NAMES: tuple[str, ...] = (
    "AAHead_yaw",
    "Head_pitch",
    "Left_Shoulder_Pitch",
    "Left_Shoulder_Roll",
    "Left_Elbow_Pitch",
    "Left_Elbow_Yaw",
    "Right_Shoulder_Pitch",
    "Right_Shoulder_Roll",
    "Right_Elbow_Pitch",
    "Right_Elbow_Yaw",
    "Waist",
    "Left_Hip_Pitch",
    "Left_Hip_Roll",
    "Left_Hip_Yaw",
    "Left_Knee_Pitch",
    "Left_Ankle_Pitch",
    "Left_Ankle_Roll",
    "Right_Hip_Pitch",
    "Right_Hip_Roll",
    "Right_Hip_Yaw",
    "Right_Knee_Pitch",
    "Right_Ankle_Pitch",
    "Right_Ankle_Roll",
)
# Body that each joint moves (its child body), in JOINT_NAMES order.
JOINT_BODIES: tuple[str, ...] = (
    "H1", "H2",
    "AL1", "AL2", "AL3", "left_hand_link",
    "AR1", "AR2", "AR3", "right_hand_link",
    "Waist",
    "Hip_Pitch_Left", "Hip_Roll_Left", "Hip_Yaw_Left", "Shank_Left", "Ankle_Cross_Left",
    "left_foot_link",
    "Hip_Pitch_Right", "Hip_Roll_Right", "Hip_Yaw_Right", "Shank_Right", "Ankle_Cross_Right",
    "right_foot_link",
)  # fmt: skip
# Hinge axis of each joint in its body frame (x = 0, y = 1, z = 2), JOINT_NAMES order.
JOINT_AXES: tuple[int, ...] = (
    2, 1,
    1, 0, 1, 2,
    1, 0, 1, 2,
    2,
    1, 0, 2, 1, 1, 0,
    1, 0, 2, 1, 1, 0,
)  # fmt: skip
# Actuators of t1.xml carry the joint names, in the same order.
ACTUATOR_NAMES: tuple[str, ...] = JOINT_NAMES

# Joint ranges [rad] as written in t1.xml (Menagerie; hip-roll inner limit 0.2 rad).
JOINT_RANGES: tuple[tuple[float, float], ...] = (
    (-1.57, 1.57), (-0.35, 1.22),
    (-3.31, 1.22), (-1.74, 1.57), (-2.27, 2.27), (-2.44, 0.0),
    (-3.31, 1.22), (-1.57, 1.74), (-2.27, 2.27), (0.0, 2.44),
    (-1.57, 1.57),
    (-1.8, 1.57), (-0.2, 1.57), (-1.0, 1.0), (0.0, 2.34), (-0.87, 0.35), (-0.44, 0.44),
    (-1.8, 1.57), (-1.57, 0.2), (-1.0, 1.0), (0.0, 2.34), (-0.87, 0.35), (-0.44, 0.44),
)  # fmt: skip

# Joint force limits [N m] as written in t1.xml (Menagerie / T1_serial.urdf efforts).
JOINT_FORCE_LIMITS: tuple[float, ...] = (
    7.0, 7.0,
    18.0, 18.0, 18.0, 18.0,
    18.0, 18.0, 18.0, 18.0,
    30.0,
    45.0, 30.0, 30.0, 60.0, 20.0, 15.0,
    45.0, 30.0, 30.0, 60.0, 20.0, 15.0,
)  # fmt: skip

# Sites and sensors.
IMU_SITE = "imu"
FEET_SITES: tuple[str, str] = ("left_foot", "right_foot")
ORIENTATION_SENSOR = "orientation"  # framequat of the imu site (w, x, y, z)
GYRO_SENSOR = "angular-velocity"  # gyro at the imu site [rad/s], imu frame
ACCELEROMETER_SENSOR = "linear-acceleration"  # accelerometer at the imu site [m/s^2]

HOME_KEYFRAME = "home"

# ---------------------------------------------------------------------------------------------
# Default poses (23 joints in JOINT_NAMES order) [rad]
# ---------------------------------------------------------------------------------------------

# Menagerie / Playground ``home``: arms down, knees bent, feet flat (hip + knee + ankle = 0).
HOME_JOINT_POSE: tuple[float, ...] = (
    0.0, 0.0,
    0.0, -1.4, 0.0, -0.4,
    0.0, 1.4, 0.0, 0.4,
    0.0,
    -0.2, 0.0, 0.0, 0.4, -0.2, 0.0,
    -0.2, 0.0, 0.0, 0.4, -0.2, 0.0,
)  # fmt: skip

# ---------------------------------------------------------------------------------------------
# Scene additions (scene.py)
# ---------------------------------------------------------------------------------------------

FLOOR_GEOM = "floor"
OBSTACLE_BODY_PREFIX = "obstacle_"  # obstacle_0 .. obstacle_{K-1}, mocap bodies
OBSTACLE_GEOM_PREFIX = "obstacle_geom_"
GOAL_BODY = "goal"  # mocap body, visual only
# Planar mount of the ``base`` backend (replaces the free joint of Trunk).
BASE_JOINT_NAMES: tuple[str, str, str] = ("base_x", "base_y", "base_yaw")
# Body-frame velocity servos on the imu site (vx, vy, wz).
BASE_ACTUATOR_NAMES: tuple[str, str, str] = ("base_vx", "base_vy", "base_wz")

# Contact bits: robot collision geoms are contype=2/conaffinity=1 (t1.xml) so they never collide
# with one another; anything with contype=1/conaffinity=2 collides with the robot.
ROBOT_CONTYPE, ROBOT_CONAFFINITY = 2, 1
WORLD_CONTYPE, WORLD_CONAFFINITY = 1, 2


def obstacle_body_name(k: int) -> str:
    """Name of obstacle body ``k`` (0-based)."""
    return f"{OBSTACLE_BODY_PREFIX}{k}"


def obstacle_geom_name(k: int) -> str:
    """Name of obstacle cylinder geom ``k`` (0-based)."""
    return f"{OBSTACLE_GEOM_PREFIX}{k}"


def home_joint_pose() -> np.ndarray:
    """Fresh (23,) float64 copy of the home joint pose [rad]."""
    return np.array(HOME_JOINT_POSE, dtype=np.float64)


__all__ = [
    "ACCELEROMETER_SENSOR",
    "ACTUATOR_NAMES",
    "BASE_ACTUATOR_NAMES",
    "BASE_JOINT_NAMES",
    "BODY_NAMES",
    "FEET_BODIES",
    "FEET_SITES",
    "FLOOR_GEOM",
    "GOAL_BODY",
    "GYRO_SENSOR",
    "HOME_JOINT_POSE",
    "HOME_KEYFRAME",
    "IMU_SITE",
    "JOINT_AXES",
    "JOINT_BODIES",
    "JOINT_FORCE_LIMITS",
    "JOINT_NAMES",
    "JOINT_RANGES",
    "OBSTACLE_BODY_PREFIX",
    "OBSTACLE_GEOM_PREFIX",
    "ORIENTATION_SENSOR",
    "ROBOT_CONAFFINITY",
    "ROBOT_CONTYPE",
    "ROOT_BODY",
    "ROOT_JOINT",
    "T1_XML",
    "WORLD_CONAFFINITY",
    "WORLD_CONTYPE",
    "home_joint_pose",
    "obstacle_body_name",
    "obstacle_geom_name",
]
