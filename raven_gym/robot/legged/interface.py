"""The T1 joystick interface: 85 observations -> 23 joint position targets at 50 Hz.

Observation o (85,), in this order, all in the ``imu`` frame (the Trunk frame):

    ===========  ====  ==================================================================
    slice        size  content
    ===========  ====  ==================================================================
    0:3          3     body linear velocity of the imu site, R^T v_world [m/s]
    3:6          3     gyro: body angular velocity [rad/s]
    6:9          3     gravity direction R^T (0, 0, -1)
    9:12         3     command (vx [m/s], vy [m/s], wz [rad/s])
    12:35        23    joint angles q - q_home [rad] (the two head entries set to 0)
    35:58        23    joint velocities qdot [rad/s] (the two head entries set to 0)
    58:81        23    previous action a_{k-1}
    81:85        4     phase features (cos phi_L, cos phi_R, sin phi_L, sin phi_R)
    ===========  ====  ==================================================================

R is the Trunk's rotation (world <- body); joints are in ``constants.JOINT_NAMES`` order.

Gait phase: phi = (phi_L, phi_R) starts at (0, pi) and advances by 2 pi f ctrl_dt per tick
(f = :data:`GAIT_FREQUENCY` = 1.5 Hz), wrapped to [-pi, pi). While ||command|| < 0.01 the
phase fed to the policy is (pi, pi) (standing: both feet in stance); the clock itself keeps
running, so the legs stay in anti-phase when walking resumes.

Action a (23,) in [-1, 1] (the policy's tanh): position targets ctrl = q_home + a
(:data:`ACTION_SCALE` = 1), held for the 10 physics substeps of a 20 ms tick.
"""

from __future__ import annotations

import math

import numpy as np

from raven_gym.robot import constants as c

OBS_DIM = 85
ACTION_DIM = 23
GAIT_FREQUENCY = 1.5  # Hz
ACTION_SCALE = 1.0
STANDING_COMMAND_NORM = 0.01  # ||command|| below this feeds the standing phase
PHASE_START: tuple[float, float] = (0.0, math.pi)
STANDING_PHASE: tuple[float, float] = (math.pi, math.pi)
HEAD_JOINTS = slice(0, 2)  # AAHead_yaw, Head_pitch: zeroed in the observation

# Observation slices.
OBS_LINVEL = slice(0, 3)
OBS_GYRO = slice(3, 6)
OBS_GRAVITY = slice(6, 9)
OBS_COMMAND = slice(9, 12)
OBS_JOINT_POS = slice(12, 35)
OBS_JOINT_VEL = slice(35, 58)
OBS_LAST_ACTION = slice(58, 81)
OBS_PHASE = slice(81, 85)

#: Home joint angles q_home [rad], ``constants.JOINT_NAMES`` order (the keyframe of t1.xml).
HOME_JOINT_POSE: tuple[float, ...] = c.HOME_JOINT_POSE


def wrap_phase(phi: float) -> float:
    """``phi`` wrapped to [-pi, pi)."""
    return (phi + math.pi) % (2.0 * math.pi) - math.pi


def phase_step(ctrl_dt: float, frequency: float = GAIT_FREQUENCY) -> float:
    """Phase increment per control tick [rad]: 2 pi f ctrl_dt."""
    return 2.0 * math.pi * frequency * ctrl_dt


def fed_phase(phase: tuple[float, float], command: np.ndarray) -> tuple[float, float]:
    """Phase given to the policy: ``phase``, or (pi, pi) while ||command|| < 0.01."""
    cx, cy, cw = (float(v) for v in command)
    if cx * cx + cy * cy + cw * cw < STANDING_COMMAND_NORM * STANDING_COMMAND_NORM:
        return STANDING_PHASE
    return phase


def phase_features(phase: tuple[float, float]) -> np.ndarray:
    """(4,) (cos phi_L, cos phi_R, sin phi_L, sin phi_R)."""
    pl, pr = phase
    return np.array([math.cos(pl), math.cos(pr), math.sin(pl), math.sin(pr)])


def quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix (world <- body) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = (float(v) for v in quat)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def build_observation(
    qpos: np.ndarray,
    qvel: np.ndarray,
    command: np.ndarray,
    last_action: np.ndarray,
    phase: tuple[float, float],
    home: np.ndarray | None = None,
) -> np.ndarray:
    """(85,) float64 joystick observation from the free-floating state (reference version).

    Args:
        qpos: (30,) free joint (x, y, z, qw, qx, qy, qz) then the 23 joint angles.
        qvel: (29,) world linear velocity of the Trunk origin, body angular velocity, then the
            23 joint velocities (MuJoCo's free-joint convention).
        command: (3,) vx, vy, wz.
        last_action: (23,) previous action.
        phase: the gait clock (phi_L, phi_R) [rad]; the standing rule of :func:`fed_phase`
            is applied here.
        home: (23,) home pose (default :data:`HOME_JOINT_POSE`).

    The backend fills the same vector in place without temporaries; this function is the
    readable definition the tests compare against.
    """
    q_home = np.asarray(HOME_JOINT_POSE if home is None else home, dtype=np.float64)
    rot = quat_to_matrix(qpos[3:7])
    obs = np.empty(OBS_DIM)
    obs[OBS_LINVEL] = rot.T @ qvel[0:3]
    obs[OBS_GYRO] = qvel[3:6]
    obs[OBS_GRAVITY] = rot.T @ np.array([0.0, 0.0, -1.0])
    obs[OBS_COMMAND] = command
    obs[OBS_JOINT_POS] = qpos[7:30] - q_home
    obs[OBS_JOINT_VEL] = qvel[6:29]
    obs[OBS_JOINT_POS][HEAD_JOINTS] = 0.0
    obs[OBS_JOINT_VEL][HEAD_JOINTS] = 0.0
    obs[OBS_LAST_ACTION] = last_action
    obs[OBS_PHASE] = phase_features(fed_phase(phase, command))
    return obs


__all__ = [
    "ACTION_DIM",
    "ACTION_SCALE",
    "GAIT_FREQUENCY",
    "HOME_JOINT_POSE",
    "OBS_COMMAND",
    "OBS_DIM",
    "OBS_GRAVITY",
    "OBS_GYRO",
    "OBS_JOINT_POS",
    "OBS_JOINT_VEL",
    "OBS_LAST_ACTION",
    "OBS_LINVEL",
    "OBS_PHASE",
    "PHASE_START",
    "STANDING_COMMAND_NORM",
    "STANDING_PHASE",
    "build_observation",
    "fed_phase",
    "phase_features",
    "phase_step",
    "quat_to_matrix",
    "wrap_phase",
]
