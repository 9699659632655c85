"""The MPC baselines: the paper's fixed-radius MPC on ``RavenMeta-v0`` (optionally with a
command lead) and the same MPC acting through ``DirectNav-v0``'s velocity commands (the
end-to-end students' imitation teacher)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from raven_gym._validation import require_int, require_positive
from raven_gym.baselines.method import actor_observation, format_radius, radius_range
from raven_gym.config import MpcConfig
from raven_gym.envs.raven_meta import action_from_radius
from raven_gym.planning.cfmpc import CfMpc
from raven_gym.planning.controller import DavgCfMpcController


@dataclass
class FixedRadiusMpc:
    """The paper's MPC baseline: ``RavenMeta-v0``'s DAVG + cf-MPC inner loop with every planning
    radius fixed at ``radius`` [m] (the paper uses 1.0 m). ``lookahead`` j > 0 runs it with
    ``MpcConfig.command_lookahead = j`` (the command sent is the plan's input j MPC steps
    ahead: the lead-compensated MPC). ``predict=False`` switches the constant-velocity
    prediction of moving obstacles off (``MpcConfig.predict_obstacles``; the ablation).

    The constant meta action is the inverse of the env's radius map,
    a = 2 (radius − r_min) / (r_max − r_min) − 1; :meth:`env_kwargs` widens [r_min, r_max] from
    the default [0.8, 1.5] m when ``radius`` lies outside it.
    """

    radius: float = 1.0
    lookahead: int = 0
    name: str = ""
    env_id: str = "RavenMeta-v0"
    predict: bool = True

    def __post_init__(self) -> None:
        self.radius = require_positive("radius", self.radius)
        self.lookahead = require_int("lookahead", self.lookahead, minimum=0)
        lead_config(self.lookahead)  # the horizon check
        if not isinstance(self.predict, bool):
            raise ValueError(f"predict must be True or False, got {self.predict!r}")
        if not self.name:
            self.name = f"MPC {format_radius(self.radius)} m"
            if self.lookahead:
                self.name += f", lead {self.lookahead}"
            if not self.predict:
                self.name += ", no prediction"
        self._action: np.ndarray | None = None

    @property
    def key(self) -> str:
        suffix = f"_lead{self.lookahead}" if self.lookahead else ""
        suffix += "" if self.predict else "_nopred"
        return f"mpc_{format_radius(self.radius)}{suffix}"

    def env_kwargs(self) -> dict[str, Any]:
        """The radius range, with a lookahead ``mpc_config.command_lookahead`` and without
        prediction ``mpc_config.predict_obstacles`` False."""
        kwargs: dict[str, Any] = radius_range(self.radius)
        mpc: dict[str, Any] = {}
        if self.lookahead:
            mpc["command_lookahead"] = self.lookahead
        if not self.predict:
            mpc["predict_obstacles"] = False
        if mpc:
            kwargs["mpc_config"] = mpc
        return kwargs

    def params(self) -> dict[str, Any]:
        out: dict[str, Any] = {"method": "mpc", "radius": self.radius}
        if self.lookahead:
            out["lookahead"] = self.lookahead
        if not self.predict:
            out["predict"] = False
        return out

    def reset(self, env: Any, info: Mapping[str, Any]) -> None:
        u = env.unwrapped
        a = action_from_radius(self.radius, u.r_min, u.r_max)
        self._action = np.full(u.num_obstacles, a, dtype=np.float32)

    def act(self, obs: Any, env: Any) -> np.ndarray:
        return self._action


def lead_config(lookahead: int) -> MpcConfig:
    """The MPC configuration of a method with ``lookahead`` (``MpcConfig.command_lookahead``);
    ``ValueError`` naming ``lookahead`` when it is not below the horizon."""
    try:
        return MpcConfig(command_lookahead=lookahead)
    except ValueError as exc:
        raise ValueError(f"lookahead: {exc}") from None


#: ``MpcCommand(anchored=False)``: the controller's "control tick" for the first move's rate
#: bound du_max * dt [s]; at 100 s the bound (>= 100 m/s) is far wider than the input box, so
#: the first move is limited by the box alone.
FREE_FIRST_MOVE_S = 100.0
_REST = np.zeros(3)


@dataclass
class MpcCommand:
    """The MPC baseline acting through ``DirectNav-v0``'s velocity-command interface.

    Every step it reads the estimated robot pose ``(x, y, atan2(sin ψ, cos ψ))``, the goal pose
    and the K obstacle centres from the actor observation (the same noisy, delayed estimate the
    RavenMeta controller gets), runs its own DAVG planner + cf-MPC (default configurations)
    with every planning radius ``radius`` [m], and returns the command as the DirectNav action
    (the inverse of ``command_from_action``: a_i = u_i / u_max_i for u_i >= 0,
    a_i = −u_i / u_min_i otherwise). The MPC's rate bounds start from the observation's previous
    command (the command actually sent), so it can label states a learned policy visits. It is
    the teacher of the end-to-end policy's imitation warm start. With ``decimation=1`` it
    reproduces ``MPC <radius> m`` on ``RavenMeta-v0`` up to the float32 rounding of the
    observation. With ``decimation`` d > 1 every command is held for d control ticks; the
    MPC then plans for that hold: its first move may differ from the previous command by
    ``du_max * d * ctrl_dt`` (the change the robot's slew limiter makes during the hold)
    instead of one tick's ``du_max * ctrl_dt``, so the command is the velocity the plan wants
    at the end of the hold. (Planning per tick but holding for d ticks would turn the
    rate-bounded first move into a d-times slower controller.)

    ``lookahead`` j > 0 returns the plan's input j MPC steps ahead (``inputs[j]``, the velocity
    the plan wants j · dt_mpc seconds from now; the controller's ``MpcConfig.command_lookahead``)
    instead of the rate-bounded first move: the
    robot's own slew limiter then ramps towards it at its acceleration limits. As a label it
    depends on where the plan goes rather than on how hard the MPC may accelerate this tick,
    which is what a learned policy can imitate (measured in
    docs/experiments/trained_models.md, "DirectNav by imitation of the MPC"); its closed loop
    is another controller than ``MPC <radius> m``.

    ``anchored=False`` plans as if from rest: the previous command given to the MPC is zero
    (its input-rate cost on the first move then pulls towards 0 instead of towards the command
    sent) and the first move's rate bound is dropped (the input box limits it; the later moves
    keep theirs). The label is then a function of the pose, the goal and the obstacles alone,
    not of the previous command in the observation. A student regressing on anchored labels
    can copy its own previous command instead of reading the scene (the two are strongly
    correlated along a trajectory, and on a student's states the anchored teacher follows the
    student's command): the copycat failure of behaviour cloning. Labels that do not depend on
    that input remove the shortcut.
    """

    radius: float = 1.0
    lookahead: int = 0
    decimation: int | None = None
    anchored: bool = True
    name: str = ""
    env_id: str = "DirectNav-v0"

    def __post_init__(self) -> None:
        self.radius = require_positive("radius", self.radius)
        self.lookahead = require_int("lookahead", self.lookahead, minimum=0)
        self._mpc_config = lead_config(self.lookahead)
        if self.decimation is not None:
            self.decimation = require_int("decimation", self.decimation, minimum=1)
        if not isinstance(self.anchored, bool):
            raise ValueError(f"anchored must be True or False, got {self.anchored!r}")
        if not self.name:
            self.name = f"MPC command {format_radius(self.radius)} m"
            if not self.anchored:
                self.name += ", free first move"
            if self.lookahead:
                self.name += f", lookahead {self.lookahead}"
            if self.decimation:
                self.name += f", held {self.decimation} ticks"
        self._controller: Any = None
        self._k = 0
        self._vel_start: int | None = None
        self._lo: list[float] = []
        self._hi: list[float] = []

    @property
    def key(self) -> str:
        suffix = f"_ahead{self.lookahead}" if self.lookahead else ""
        suffix += f"_dec{self.decimation}" if self.decimation else ""
        suffix += "" if self.anchored else "_free"
        return f"mpc_command_{format_radius(self.radius)}{suffix}"

    def env_kwargs(self) -> dict[str, Any]:
        """``{"decimation": d}`` when the method sets the command rate, else ``{}``."""
        return {} if self.decimation is None else {"decimation": self.decimation}

    def params(self) -> dict[str, Any]:
        return {"method": "mpc_command", "radius": self.radius, "lookahead": self.lookahead,
                "decimation": self.decimation, "anchored": self.anchored}

    def reset(self, env: Any, info: Mapping[str, Any]) -> None:
        u = env.unwrapped
        # One decision per env step: ctrl_dt * decimation seconds (see the docstring); not
        # anchored: a first-move rate bound wider than the input box.
        step = float(u.dt) if self.anchored else FREE_FIRST_MOVE_S
        if (self._controller is None or self._k != int(u.num_obstacles)
                or self._controller.ctrl_dt != step):
            self._k = int(u.num_obstacles)
            self._controller = DavgCfMpcController.baseline(
                self.radius, num_obstacles=self._k, ctrl_dt=step,
                mpc=CfMpc(self._mpc_config, self._k, step),
            )
        self._controller.reset()
        # moving obstacles: the velocity field is the last 2K entries of the actor vector
        self._vel_start = (int(u.obs_dim) - 2 * self._k
                           if getattr(u, "moving_obstacles", False) else None)
        self._lo = [float(v) for v in u.u_min]
        self._hi = [float(v) for v in u.u_max]

    def act(self, obs: Any, env: Any) -> np.ndarray:
        x = np.asarray(actor_observation(obs), dtype=np.float64)
        k = self._k
        pose = np.array([x[0], x[1], math.atan2(x[2], x[3])])
        goal = np.array([x[4], x[5], math.atan2(x[6], x[7])])
        centers = np.ascontiguousarray(x[12 : 12 + 2 * k].reshape(k, 2))
        # Anchored: the rate bounds start from the command actually sent (the observation's
        # previous command), which differs from this controller's own last output when a
        # student acts. Not anchored: from rest, whatever was sent.
        self._controller.set_previous_command(
            x[12 + 4 * k : 12 + 4 * k + 3] if self.anchored else _REST)
        velocities = None
        if self._vel_start is not None:  # body frame -> world, with the estimated heading
            vb = x[self._vel_start : self._vel_start + 2 * k].reshape(k, 2)
            c, s = math.cos(pose[2]), math.sin(pose[2])
            velocities = np.stack([c * vb[:, 0] - s * vb[:, 1], s * vb[:, 0] + c * vb[:, 1]],
                                  axis=1)
        command, _ = self._controller.command(pose, goal, centers, velocities=velocities)
        a = [c / hi if c >= 0.0 else -c / lo if lo < 0.0 else 0.0
             for c, lo, hi in zip(command.tolist(), self._lo, self._hi)]
        return np.clip(np.array(a), -1.0, 1.0).astype(np.float32)


__all__ = ["FREE_FIRST_MOVE_S", "FixedRadiusMpc", "MpcCommand", "lead_config"]
