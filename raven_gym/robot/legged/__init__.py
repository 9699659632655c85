"""The ``legged`` locomotion backend: the free-floating 23-DoF T1 walking on its own legs.

* :mod:`.interface` -- the T1 joystick interface (85 observations -> 23 joint position targets
  at 50 Hz, gait phase logic, home pose);
* :mod:`.policy` -- policy runtimes (the shipped numpy MLP, TorchScript, ONNX) and their checks;
* :mod:`.backend` -- :class:`LeggedLocomotion`, registered as ``"legged"``;
* :func:`build_legged_scene` -- the ``"free"``-mount scene (full physics, ``scene.py``).

Joint order, leg slice and home pose come from :mod:`raven_gym.robot.constants`.
"""

from __future__ import annotations

from raven_gym.config import LocomotionConfig
from raven_gym.robot import constants as c
from raven_gym.robot.legged import interface
from raven_gym.robot.legged.backend import (
    FALL_REASONS,
    MIN_TRUNK_HEIGHT,
    MIN_UPRIGHT,
    LeggedLocomotion,
)
from raven_gym.robot.legged.policy import DEFAULT_POLICY, DEFAULT_POLICY_TORCHSCRIPT, load_policy
from raven_gym.robot.scene import Scene, build_scene

# The 12 leg joints (= JOINT_NAMES[11:]: hip pitch, roll, yaw, knee, ankle pitch, roll; L then R).
LEG_JOINT_NAMES: tuple[str, ...] = c.JOINT_NAMES[11:]
LEG_JOINT_SLICE = slice(11, 23)

# Free-joint home state: trunk position (x, y, z) [m] and quaternion (w, x, y, z).
HOME_QPOS_BASE: tuple[float, ...] = (0.0, 0.0, 0.665, 1.0, 0.0, 0.0, 0.0)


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
    "DEFAULT_POLICY",
    "DEFAULT_POLICY_TORCHSCRIPT",
    "FALL_REASONS",
    "HOME_QPOS_BASE",
    "LEG_JOINT_NAMES",
    "LEG_JOINT_SLICE",
    "MIN_TRUNK_HEIGHT",
    "MIN_UPRIGHT",
    "LeggedLocomotion",
    "build_legged_scene",
    "interface",
    "load_policy",
]
