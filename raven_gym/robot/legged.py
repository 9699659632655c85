"""What the future ``legged`` locomotion backend builds on, in one place.

The ``legged`` backend will drive the free-floating 23-DoF T1 with a joint-level walking policy
in Booster Gym's interface: a TorchScript policy reads a 47-dim observation (gravity in the body
frame, angular velocity, command, gait phase, 12 leg joint positions and velocities, previous
action) and outputs 12 leg position targets, tracked by PD servos at 500 Hz. This module holds
the pieces that are fixed by the robot and by that interface:

* :func:`build_legged_scene` -- the scene with the ``"free"`` mount (the free joint of
  ``t1.xml`` kept, all 23 hinge joints and their servos, a floor that collides with the feet);
* the Booster Gym leg order (:data:`LEG_JOINT_NAMES`, :data:`LEG_JOINT_SLICE` into
  ``constants.JOINT_NAMES``), its default joint pose and PD gains, and the initial trunk height.

A backend registers itself with
``raven_gym.robot.locomotion.register_locomotion("legged", factory)``.
"""

from __future__ import annotations

from raven_gym.config import LocomotionConfig
from raven_gym.robot import constants as c
from raven_gym.robot.scene import Scene, build_scene

# Booster Gym 12-DoF policy order (= JOINT_NAMES[11:], deploy slices ``[11:]``).
LEG_JOINT_NAMES: tuple[str, ...] = c.JOINT_NAMES[11:]
LEG_JOINT_SLICE = slice(11, 23)

# Free-joint home state of ``t1.xml``: trunk position (x, y, z) [m] and quaternion (w, x, y, z).
HOME_QPOS_BASE: tuple[float, ...] = (0.0, 0.0, 0.665, 1.0, 0.0, 0.0, 0.0)

# Booster Gym deploy ``common.default_qpos``, 23 joints in JOINT_NAMES order [rad] (the RL-gait
# pose; ankle -0.25 lifts the toes).
BOOSTER_DEFAULT_JOINT_POSE: tuple[float, ...] = (
    0.0, 0.0,
    0.2, -1.35, 0.0, -0.5,
    0.2, 1.35, 0.0, 0.5,
    0.0,
    -0.2, 0.0, 0.0, 0.4, -0.25, 0.0,
    -0.2, 0.0, 0.0, 0.4, -0.25, 0.0,
)  # fmt: skip

# Booster Gym 12-DoF training default (``default_dof_pos``) and PD gains (``envs/T1.yaml``),
# in LEG_JOINT_NAMES order: hip pitch, hip roll, hip yaw, knee, ankle pitch, ankle roll (x2).
BOOSTER_LEG_DEFAULT_POSE: tuple[float, ...] = BOOSTER_DEFAULT_JOINT_POSE[11:]
BOOSTER_LEG_KP: tuple[float, ...] = (200.0, 200.0, 200.0, 200.0, 50.0, 50.0) * 2  # N m/rad
BOOSTER_LEG_KD: tuple[float, ...] = (5.0, 5.0, 5.0, 5.0, 1.0, 1.0) * 2  # N m s/rad
BOOSTER_INIT_HEIGHT = 0.72  # m, Booster Gym ``init_state.pos`` z


def build_legged_scene(config: LocomotionConfig, num_obstacles: int) -> Scene:
    """The free-floating T1 scene with K obstacles for ``config`` (``"free"`` mount)."""
    return build_scene(
        num_obstacles,
        "free",
        obstacle_radius=config.obstacle_radius,
        obstacle_height=config.obstacle_height,
        standing_height=config.standing_height,
    )


__all__ = [
    "BOOSTER_DEFAULT_JOINT_POSE",
    "BOOSTER_INIT_HEIGHT",
    "BOOSTER_LEG_DEFAULT_POSE",
    "BOOSTER_LEG_KD",
    "BOOSTER_LEG_KP",
    "HOME_QPOS_BASE",
    "LEG_JOINT_NAMES",
    "LEG_JOINT_SLICE",
    "build_legged_scene",
]
