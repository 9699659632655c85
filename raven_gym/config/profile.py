"""The robust profile: ranges of the per-episode draws of delay, noise, locomotion response
and scenario kind (``profile=`` of the environments).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from raven_gym._validation import (
    require_bool,
    require_int,
    require_range,
)
from raven_gym.config._common import resolve_config
from raven_gym.config.task import MAX_POSE_HISTORY

#: Scenario kinds a profile's ``scenario_mix`` may draw: ``"random"``
#: (:func:`raven_gym.envs.scenarios.sample_scenario`), ``"gaps"`` (two obstacles forming a
#: narrow gap across the start-goal line, :func:`raven_gym.envs.scenarios.sample_gap_scenario`)
#: and the named fixed scenarios (checked by the environment).
RANDOM_SCENARIO_KINDS = ("random", "gaps")


#: Names of :func:`profile_from` shortcuts: ``"paper"`` (no profile: the paper's fixed delay
#: and noise, today's default) and ``"robust"`` (:class:`RobustProfile` at its defaults).
PROFILE_NAMES = ("paper", "robust", "robust_motion")

#: The scenario mix of the ``"robust_motion"`` profile (moving obstacles: the env needs an
#: ``obstacle_motion`` other than ``"static"``): the robust mix with the motion kinds of
#: :data:`raven_gym.envs.motion.MOTION_SCENARIO_KINDS` beside it.
MOTION_SCENARIO_MIX = (("random", 0.4), ("gaps", 0.2), ("crossing", 0.2), ("head_on", 0.1),
                       ("pursuer", 0.1))


@dataclass(frozen=True)
class RobustProfile:
    """Per-episode randomisation: delays, noise, locomotion response and scenario kind are
    unknown to the policy and drawn at every ``reset`` from the env's ``np_random``.

    Every range is ``(low, high)`` (a scalar means the fixed value); a draw is uniform over it.
    Which fields are used depends on the backend: ``base_*`` on ``base``, ``legged_*`` on
    ``legged`` (another registered backend gets the delay, noise and scenario draws only).

    Attributes:
        command_delay: command delay [s]; drawn uniformly over the whole control ticks in the
            range (``ceil(low / ctrl_dt) .. floor(high / ctrl_dt)``, 0..15 ticks by default).
        sigma_pos, sigma_psi, sigma_obs: std of the robot position [m], heading [rad] and
            obstacle position [m] noise, each drawn independently.
        base_lag_scale: ``base``: multiplier of ``LocomotionConfig.tau`` (all three axes
            together; 0.5..2 is a lag of 0.075..0.3 s at the default 0.15 s).
        base_tracking_gain: ``base``: per-axis ratio of the velocity reached to the velocity
            commanded (vx, vy, wz drawn independently): the slewed command is multiplied by it
            before the lag (a robot that under- or overshoots its commands).
        base_yaw_bias: ``base``: a constant yaw-rate drift [rad/s] added while walking.
        legged_friction: ``legged``: sliding friction of the floor (the scene's is 0.6).
        legged_kp_scale: ``legged``: multiplier of the 23 joint servos' stiffness kp.
        legged_trunk_mass: ``legged``: mass added to the Trunk [kg] (a payload; its inertia
            scales with its mass).
        legged_push_speed: ``legged``: size of the random pushes, a horizontal velocity change
            of the Trunk [m/s] in a uniformly random direction (0 disables).
        legged_push_interval: ``legged``: seconds between two pushes (drawn once per episode;
            the first push comes one interval after the start).
            The legged ranges are what the shipped walking policy survives at their corners:
            standing and walking at 0.6 m/s for 8 s with pushes every 2 s, no fall at kp ×0.9
            with +2 kg and 0.2 m/s pushes, while kp ×0.85 or 0.9 with +1 to +3 kg and
            0.3 m/s pushes sank it (``fall_reason`` "low") in 2-4 of 8 runs.
        scenario_mix: ``(kind, weight)`` pairs; each episode's scenario kind is drawn with
            these weights from ``"random"``, ``"gaps"`` or a named scenario (used only when the
            env's scenario is ``"random"`` and ``reset`` got no scenario option).
        pose_history, command_history: the observation history the profile's actor gets
            (:class:`ObservationConfig`), applied unless the env is given ``pose_history`` /
            ``command_history`` / ``observation_config`` itself (a trained model keeps its own
            layout). A policy that cannot see the delay infers it from these.
        critic_draw: append the episode's draw (:meth:`draw_names` order, the delay in seconds)
            to the critic half of the observation (the asymmetric critic may know what the
            actor has to infer).
    """

    command_delay: float | tuple[float, float] = (0.0, 0.3)
    sigma_pos: float | tuple[float, float] = (0.0, 0.05)
    sigma_psi: float | tuple[float, float] = (0.0, 0.05)
    sigma_obs: float | tuple[float, float] = (0.0, 0.05)
    base_lag_scale: float | tuple[float, float] = (0.5, 2.0)
    base_tracking_gain: float | tuple[float, float] = (0.8, 1.1)
    base_yaw_bias: float | tuple[float, float] = (-0.05, 0.05)
    legged_friction: float | tuple[float, float] = (0.4, 1.0)
    legged_kp_scale: float | tuple[float, float] = (0.9, 1.15)
    legged_trunk_mass: float | tuple[float, float] = (-1.0, 2.0)
    legged_push_speed: float | tuple[float, float] = (0.0, 0.2)
    legged_push_interval: float | tuple[float, float] = (2.0, 5.0)
    scenario_mix: tuple[tuple[str, float], ...] = (("random", 0.6), ("gaps", 0.4))
    pose_history: int = 10
    command_history: int = 10
    critic_draw: bool = True

    _SIGNED = ("base_yaw_bias", "legged_trunk_mass")
    _POSITIVE = ("base_lag_scale", "base_tracking_gain", "legged_friction", "legged_kp_scale",
                 "legged_push_interval")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name in ("scenario_mix", "pose_history", "command_history", "critic_draw"):
                continue
            value = require_range(f.name, getattr(self, f.name),
                                  non_negative=f.name not in self._SIGNED)
            if f.name in self._POSITIVE and value[0] <= 0.0:
                raise ValueError(f"{f.name} must be > 0, got {getattr(self, f.name)!r}")
            object.__setattr__(self, f.name, value)
        mix = self.scenario_mix
        if isinstance(mix, dict):
            mix = tuple(mix.items())
        try:
            pairs = tuple((str(k), float(w)) for k, w in mix)
        except (TypeError, ValueError):
            raise ValueError(
                f"scenario_mix must be (kind, weight) pairs, got {self.scenario_mix!r}") from None
        if not pairs or any(not k for k, _ in pairs):
            raise ValueError(f"scenario_mix must name at least one kind, got {self.scenario_mix!r}")
        if len({k for k, _ in pairs}) != len(pairs):
            raise ValueError(f"scenario_mix has a kind twice: {self.scenario_mix!r}")
        for k, w in pairs:
            if not math.isfinite(w) or w < 0.0:
                raise ValueError(f"scenario_mix weight of {k!r} must be >= 0, got {w!r}")
        if sum(w for _, w in pairs) <= 0.0:
            raise ValueError(f"scenario_mix weights must sum to > 0, got {self.scenario_mix!r}")
        object.__setattr__(self, "scenario_mix", pairs)
        for name in ("pose_history", "command_history"):
            require_int(name, getattr(self, name), minimum=0)
            if getattr(self, name) > MAX_POSE_HISTORY:
                raise ValueError(
                    f"{name} must be an int in [0, {MAX_POSE_HISTORY}], got {getattr(self, name)!r}"
                )
        require_bool("critic_draw", self.critic_draw)

    @staticmethod
    def draw_names(backend: str) -> tuple[str, ...]:
        """The keys of ``info["profile"]`` (and the critic's draw entries) on ``backend``."""
        common = ("command_delay", "sigma_pos", "sigma_psi", "sigma_obs", "scenario_gaps")
        return common + PROFILE_DYNAMICS.get(backend, ())


#: Locomotion parameters a profile draws per backend (the keys of ``Locomotion.set_dynamics``).
PROFILE_DYNAMICS: dict[str, tuple[str, ...]] = {
    "base": ("lag_scale", "gain_vx", "gain_vy", "gain_wz", "yaw_bias"),
    "legged": ("friction", "kp_scale", "trunk_mass", "push_speed", "push_interval"),
}


def profile_from(value: Any, arg_name: str = "profile") -> RobustProfile | None:
    """The profile of an env argument: ``None`` or ``"paper"`` (none: the paper's fixed delay
    and noise), ``"robust"`` (:class:`RobustProfile` defaults), ``"robust_motion"`` (the
    defaults with :data:`MOTION_SCENARIO_MIX`, for moving obstacles), a :class:`RobustProfile`, or a
    dict of some of its fields (the others at the robust defaults)."""
    if value is None or (isinstance(value, str) and value == "paper"):
        return None
    if isinstance(value, str):
        if value == "robust":
            return RobustProfile()
        if value == "robust_motion":
            return RobustProfile(scenario_mix=MOTION_SCENARIO_MIX)
        raise ValueError(f"{arg_name} must be one of {PROFILE_NAMES}, a RobustProfile or a dict "
                         f"of its fields, got {value!r}")
    return resolve_config(RobustProfile, value, arg_name)
