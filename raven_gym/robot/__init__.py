"""Booster T1 robot: MJCF from primitives, scene assembly, locomotion backends.

Public names:
    T1_XML            path of the standalone T1 MJCF (free joint on Trunk, no floor)
    constants         the robot's names and default poses (``raven_gym.robot.constants``)
    legged            the ``legged`` backend: free-floating T1 + walking policy
    build_scene       compiled (cached) scene with K obstacles for a mount
    Locomotion        the locomotion interface every backend implements
    make_locomotion   backend registry by ``LocomotionConfig.backend``
    register_locomotion, registered_backends   the one list of backends
    BaseLocomotion    the ``base`` backend (planar mount + body-velocity servos)
"""

from raven_gym.robot import constants, legged
from raven_gym.robot.constants import T1_XML
from raven_gym.robot.locomotion import (
    Locomotion,
    SceneLocomotion,
    make_locomotion,
    register_locomotion,
    registered_backends,
)
from raven_gym.robot.planar import BaseLocomotion
from raven_gym.robot.scene import Scene, SceneIds, build_scene

__all__ = [
    "T1_XML",
    "BaseLocomotion",
    "Locomotion",
    "Scene",
    "SceneIds",
    "SceneLocomotion",
    "build_scene",
    "constants",
    "legged",
    "make_locomotion",
    "register_locomotion",
    "registered_backends",
]
