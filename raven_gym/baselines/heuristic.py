"""The hand-made delay-aware alternative to learning: the radius of an obstacle ahead grows
with the distance the robot travels "blind" during the command delay and the locomotion lag
(also the RAVEN models' imitation teacher)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from raven_gym._validation import (
    require_finite_scalar,
    require_non_negative,
    require_positive,
)
from raven_gym.baselines.method import R_MAX, R_MIN, actor_observation, radius_range
from raven_gym.planning.gaps import GAP_MARGIN, keep_gap_topology, open_pairs, pair_distances


@dataclass
class InflationHeuristic:
    """Delay-aware inflation: obstacles ahead get a radius that grows with speed × dead time.

    While a command waits in the delay queue and the locomotion lag catches up, the robot keeps
    moving at about its current speed without reacting; the heuristic adds that distance to the
    planning radius of every obstacle the robot is moving towards:

        r_i = clip(r_base + k · (|v| + c · |ω|) · (delay + lag), r_base, r_cap)   if  v · o_i > 0
        r_i = r_base                                                               otherwise

    (with ``reach`` set, "v · o_i > 0 and ‖o_i‖ ≤ reach")

    with v = (v_x, v_y) the previous velocity command in the body frame (part of the actor
    observation; the MPC's own output, so it carries no estimation noise), |v| its norm [m/s],
    ω its yaw rate [rad/s], o_i the estimated body-frame position of obstacle i [m] (so
    v · o_i > 0 means "ahead in the direction of travel"), and ``delay`` the env's command delay
    in seconds (read from ``info["command_delay_ticks"]`` at every reset, so a sampled delay is
    known exactly). The turn term c · |ω| (c = ``turn_lever``) adds the sideways blind distance
    of a robot that turns while the command waits: a hard turn at speed is where a delayed
    heading swings the body into an obstacle it is rounding (on ``base``, 200 episodes with
    noise, k = 0.25 and an assumed delay of 0.08 s: c = 0.5 m halved the mean max penetration,
    16 → 8 % of MPC 1.0 m's at 0.06 s and 34 → 16 % at 0.12 s, for 0.3 % more path).

    Args:
        r_base: radius with no motion [m] (the paper's 1.0 m keep-out radius).
        gain: k, dimensionless; 1 adds exactly the blind distance |v| (delay + lag).
        lag: locomotion lag [s] added to the delay (the ``base`` backend's first-order
            velocity lag is 0.15 s).
        r_cap: largest radius [m] (>= r_base); the env's r_max is widened to it if needed.
        delay: command delay [s] to assume; ``None`` (default) uses the env's actual delay.
        turn_lever: c [m], the weight of the yaw rate |ω| beside the speed |v| (0 disables).
        reach: only obstacles whose centre is within this distance [m] of the robot (and
            ahead) are inflated; ``None`` (default): every obstacle ahead.
        reach_ramp: width w [m] of a linear fade of the growth around ``reach``: full within
            reach − w/2, none beyond reach + w/2 (0, the default: a step at ``reach``; a
            smooth teacher is easier to imitate).
        keep_gaps: r_0 [m]: keep the gap topology of a fixed radius r_0 (e.g. the MPC
            baseline's 1.0 m). A pair of obstacles with centres D_ij > 2 r_0 apart has a gap
            a planner at r_0 can pass; inflation must not close it (r_i + r_j ≤ D_ij − m), and
            a pair that r_0 closes must stay closed (r_i + r_j ≥ D_ij + m, which also stops
            an r_base below r_0 from opening it). Without this, a radius that grows with the
            speed closes a gap as the robot approaches it and reopens it as it slows, and the
            plan detours or flips between the two sides: on the Table I seeds a handful of
            such episodes carried over half of RAVEN's extra path. Which pairs are open is
            decided once per episode, at the first step's (estimated) centres, so estimation
            noise cannot flip it. A violated pair moves both radii by half the excess (the
            other one takes what a bound leaves), pair after pair, until nothing moves
            (:func:`keep_gap_topology`).
            ``None`` (default): off.
        gap_margin: m [m], the clearance kept on either side of the threshold (0.02).
    """

    r_base: float = 1.0
    gain: float = 1.0
    lag: float = 0.15
    r_cap: float = 1.5
    delay: float | None = None
    turn_lever: float = 0.0
    reach: float | None = None
    reach_ramp: float = 0.0
    keep_gaps: float | None = None
    gap_margin: float = GAP_MARGIN
    name: str = "Heuristic"
    key: str = "heuristic"
    env_id: str = "RavenMeta-v0"

    def __post_init__(self) -> None:
        self.r_base = require_positive("r_base", self.r_base)
        self.gain = require_non_negative("gain", self.gain)
        self.lag = require_non_negative("lag", self.lag)
        self.turn_lever = require_non_negative("turn_lever", self.turn_lever)
        self.r_cap = require_finite_scalar("r_cap", self.r_cap)
        if self.r_cap < self.r_base:
            raise ValueError(f"r_cap must be >= r_base = {self.r_base}, got {self.r_cap}")
        if self.delay is not None:
            self.delay = require_non_negative("delay", self.delay)
        if self.reach is not None:
            self.reach = require_positive("reach", self.reach)
        self.reach_ramp = require_non_negative("reach_ramp", self.reach_ramp)
        if self.keep_gaps is not None:
            self.keep_gaps = require_positive("keep_gaps", self.keep_gaps)
        self.gap_margin = require_non_negative("gap_margin", self.gap_margin)
        self._open: np.ndarray | None = None  # (K, K) gap open at r_0, latched per episode
        self._delay_s = 0.0
        self._k = 0
        self._r_min, self._r_max = R_MIN, R_MAX

    def env_kwargs(self) -> dict[str, Any]:
        return radius_range(self.r_base, self.r_cap)

    def params(self) -> dict[str, Any]:
        return {
            "method": "heuristic",
            "r_base": self.r_base,
            "gain": self.gain,
            "lag": self.lag,
            "r_cap": self.r_cap,
            "delay": self.delay,
            "turn_lever": self.turn_lever,
            "reach": self.reach,
            "reach_ramp": self.reach_ramp,
            "keep_gaps": self.keep_gaps,
            "gap_margin": self.gap_margin,
        }

    def reset(self, env: Any, info: Mapping[str, Any]) -> None:
        u = env.unwrapped
        self._k = int(u.num_obstacles)
        self._r_min, self._r_max = float(u.r_min), float(u.r_max)
        self._open = None
        if self.delay is None:
            self._delay_s = int(info["command_delay_ticks"]) * float(u.ctrl_dt)
        else:
            self._delay_s = self.delay

    def radii(self, command: np.ndarray, obstacles_body: np.ndarray) -> np.ndarray:
        """Radii (K,) [m] for a body-frame command ``command`` ((2,) (v_x, v_y) [m/s], or (3,)
        with the yaw rate ω [rad/s]) and body-frame obstacle positions ``obstacles_body``
        (K, 2) [m] (the formula of the class docstring; ω = 0 for a (2,) command)."""
        v = np.asarray(command, dtype=np.float64).ravel()
        if v.shape not in ((2,), (3,)):
            raise ValueError(f"command must have 2 or 3 entries (vx, vy[, wz]), got {v.shape}")
        o = np.asarray(obstacles_body, dtype=np.float64).reshape(-1, 2)
        vxy = v[:2]
        speed = math.hypot(float(vxy[0]), float(vxy[1]))
        if v.shape[0] == 3:
            speed += self.turn_lever * abs(float(v[2]))
        grow = self.gain * speed * (self._delay_s + self.lag)
        r = np.full(o.shape[0], self.r_base)
        ahead = o @ vxy > 0.0
        fade = np.ones(o.shape[0])  # share of the growth each obstacle gets (the reach)
        if self.reach is not None:
            dist = np.hypot(o[:, 0], o[:, 1])
            if self.reach_ramp > 0.0:
                fade = np.clip((self.reach + 0.5 * self.reach_ramp - dist) / self.reach_ramp,
                               0.0, 1.0)
            else:
                fade = (dist <= self.reach).astype(np.float64)
        r[ahead] = np.minimum(self.r_base + grow * fade[ahead], self.r_cap)
        if self.keep_gaps is not None:
            dist = pair_distances(o)
            if self._open is None or self._open.shape[0] != o.shape[0]:
                self._open = open_pairs(dist, self.keep_gaps)
            r = keep_gap_topology(r, dist, self._open, self.gap_margin, self._r_min,
                                  self._r_max)
        return r

    def act(self, obs: Any, env: Any) -> np.ndarray:
        x = np.asarray(actor_observation(obs), dtype=np.float64)
        k = self._k
        # Actor layout: 12 pose/goal features, K world centres, K body-frame centres, command.
        body = x[12 + 2 * k : 12 + 4 * k].reshape(k, 2)
        cmd = x[12 + 4 * k : 12 + 4 * k + 3]
        r = self.radii(cmd, body)
        a = 2.0 * (r - self._r_min) / (self._r_max - self._r_min) - 1.0
        return np.clip(a, -1.0, 1.0).astype(np.float32)


__all__ = ["InflationHeuristic"]
