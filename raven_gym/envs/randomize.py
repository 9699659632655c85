"""Per-episode draws of a :class:`~raven_gym.config.RobustProfile`.

At every ``reset`` of an env made with ``profile=...`` the env draws, from a child generator
of its ``np_random`` (one integer taken before the scenario, so an env without a profile
consumes exactly what it always did):

* the command delay: a whole number of control ticks, uniform over
  ``ceil(low / ctrl_dt) .. floor(high / ctrl_dt)``;
* σ_pos, σ_ψ, σ_obs, each uniform over its range;
* the scenario kind, from ``scenario_mix`` by weight;
* the backend's locomotion parameters (``config.PROFILE_DYNAMICS[backend]``, the keys of
  ``Locomotion.set_dynamics``): on ``base`` the lag scale, three tracking gains and the yaw
  bias; on ``legged`` floor friction, servo stiffness scale, trunk mass change and pushes.

The number of uniforms drawn is fixed per backend (every field is drawn even when its range is
a single value), so a draw depends on the seed alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from raven_gym.config import PROFILE_DYNAMICS, RobustProfile

#: Profile field of each locomotion parameter, per backend (a tracking gain per axis).
_DYNAMICS_FIELDS: dict[str, tuple[str, ...]] = {
    "base": ("base_lag_scale", "base_tracking_gain", "base_tracking_gain",
             "base_tracking_gain", "base_yaw_bias"),
    "legged": ("legged_friction", "legged_kp_scale", "legged_trunk_mass", "legged_push_speed",
               "legged_push_interval"),
}


@dataclass(frozen=True)
class ProfileDraw:
    """One episode's draw.

    Attributes:
        delay_ticks: command delay [control ticks].
        ctrl_dt: control tick [s].
        sigma_pos, sigma_psi, sigma_obs: noise std [m], [rad], [m].
        scenario_kind: ``"random"``, ``"gaps"`` or a named scenario.
        dynamics: the backend's locomotion parameters (``Locomotion.set_dynamics``).
    """

    delay_ticks: int
    ctrl_dt: float
    sigma_pos: float
    sigma_psi: float
    sigma_obs: float
    scenario_kind: str
    dynamics: dict[str, float] = field(default_factory=dict)

    @property
    def delay(self) -> float:
        """The command delay [s] (``delay_ticks * ctrl_dt``)."""
        return self.delay_ticks * self.ctrl_dt

    @cached_property
    def _info(self) -> dict[str, float]:
        out = {
            "command_delay": self.delay,
            "sigma_pos": self.sigma_pos,
            "sigma_psi": self.sigma_psi,
            "sigma_obs": self.sigma_obs,
            "scenario_gaps": 1.0 if self.scenario_kind == "gaps" else 0.0,
        }
        out.update(self.dynamics)
        return out

    def as_info(self) -> dict[str, float]:
        """``info["profile"]``: a flat dict of floats, :meth:`RobustProfile.draw_names` order
        (``scenario_gaps`` is 1.0 for a gaps scenario, else 0.0); a fresh copy per call, built
        once per draw."""
        return dict(self._info)

    @cached_property
    def vector(self) -> tuple[float, ...]:
        """The draw as the critic's extra entries (:meth:`as_info`'s values, in order), built
        once per draw (the observation appends it every step)."""
        return tuple(self._info.values())


def delay_tick_range(profile: RobustProfile, ctrl_dt: float) -> tuple[int, int]:
    """The whole control ticks a profile's command delay is drawn from (inclusive)."""
    lo, hi = profile.command_delay
    t_lo = math.ceil(lo / ctrl_dt - 1e-9)
    t_hi = math.floor(hi / ctrl_dt + 1e-9)
    if t_hi < t_lo:
        raise ValueError(
            f"profile.command_delay {profile.command_delay} s holds no whole control tick of "
            f"{ctrl_dt} s"
        )
    return t_lo, t_hi


def draw_profile(
    profile: RobustProfile, backend: str, ctrl_dt: float, rng: np.random.Generator
) -> ProfileDraw:
    """Draw one episode's conditions (module docstring) from ``rng``."""
    t_lo, t_hi = delay_tick_range(profile, ctrl_dt)
    ticks = int(rng.integers(t_lo, t_hi + 1))
    sigmas = [float(rng.uniform(*getattr(profile, n)))
              for n in ("sigma_pos", "sigma_psi", "sigma_obs")]
    kinds = [k for k, _ in profile.scenario_mix]
    weights = np.array([w for _, w in profile.scenario_mix], dtype=np.float64)
    u = float(rng.random())
    cdf = np.cumsum(weights / weights.sum())
    kind = kinds[min(int(np.searchsorted(cdf, u, side="right")), len(kinds) - 1)]
    dynamics = {
        name: float(rng.uniform(*getattr(profile, f)))
        for name, f in zip(PROFILE_DYNAMICS.get(backend, ()), _DYNAMICS_FIELDS.get(backend, ()))
    }
    return ProfileDraw(ticks, float(ctrl_dt), *sigmas, kind, dynamics)


__all__ = ["ProfileDraw", "delay_tick_range", "draw_profile"]
