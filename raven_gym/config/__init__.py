"""Frozen, validated configuration dataclasses for every layer of raven_gym.

Units are SI throughout (m, s, rad, m/s, rad/s). Each dataclass validates its fields in
``__post_init__`` and raises ``ValueError`` naming the field, the value and what is allowed.
The same types drive the environment keyword arguments and the command-line scripts.

Modules (one per layer, top to bottom; everything is importable from ``raven_gym.config``):
    planning   PlannerConfig, ReferenceConfig, MpcConfig
    robot      LocomotionConfig, DelayNoiseConfig (estimation: delay and noise)
    profile    RobustProfile (per-episode draws of delay, noise, locomotion and scenario)
    task       TaskConfig, ScenarioConfig, ObservationConfig, RavenActionConfig,
               DirectNavActionConfig, RavenRewardConfig, DirectNavRewardConfig
    _common    the resolution rule (resolve_config, replace) and field helpers

These dataclasses are the one home of every default. The environments' flat keyword arguments
(``mpc_solver``, ``obstacle_radius``, ``delay``, ...) are shortcuts for single fields; their
defaults are ``None`` ("take the config's value"). :func:`resolve_config` implements the rule:
a config given as an instance or a dict of its fields is used as given, a flat argument that
contradicts it raises ``ValueError`` naming both, and validation errors name the argument the
user passed (``mpc_config.horizon``, ``mpc_solver``).
"""

from raven_gym.config._common import (
    MAX_COORDINATE,
    RENDER_HEIGHT,
    RENDER_WIDTH,
    replace,
    resolve_config,
)
from raven_gym.config.planning import (
    MAX_POLYGON_SIDES,
    PLANNER_SHAPES,
    MpcConfig,
    PlannerConfig,
    ReferenceConfig,
)
from raven_gym.config.profile import (
    PROFILE_DYNAMICS,
    PROFILE_NAMES,
    RANDOM_SCENARIO_KINDS,
    RobustProfile,
    profile_from,
)
from raven_gym.config.robot import DelayNoiseConfig, LocomotionConfig
from raven_gym.config.task import (
    GAP_MARGIN,
    MAX_POSE_HISTORY,
    OBSTACLE_MOTIONS,
    DirectNavActionConfig,
    DirectNavRewardConfig,
    ObservationConfig,
    RavenActionConfig,
    RavenRewardConfig,
    ScenarioConfig,
    TaskConfig,
)

__all__ = [
    "GAP_MARGIN",
    "MAX_COORDINATE",
    "MAX_POLYGON_SIDES",
    "MAX_POSE_HISTORY",
    "OBSTACLE_MOTIONS",
    "PLANNER_SHAPES",
    "PROFILE_DYNAMICS",
    "PROFILE_NAMES",
    "RANDOM_SCENARIO_KINDS",
    "RENDER_HEIGHT",
    "RENDER_WIDTH",
    "DelayNoiseConfig",
    "DirectNavActionConfig",
    "DirectNavRewardConfig",
    "LocomotionConfig",
    "MpcConfig",
    "ObservationConfig",
    "PlannerConfig",
    "RavenActionConfig",
    "RavenRewardConfig",
    "ReferenceConfig",
    "RobustProfile",
    "ScenarioConfig",
    "TaskConfig",
    "profile_from",
    "replace",
    "resolve_config",
]
