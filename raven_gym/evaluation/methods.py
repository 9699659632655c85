"""Navigation methods compared by the evaluation.

A *method* turns observations into actions of one registered environment. Every method
satisfies the :class:`Method` protocol:

* ``name``: the column label of the results table (``"MPC 1.0 m"``, ``"RAVEN"``, ...);
* ``key``: a short path-safe identifier (recording entity paths, JSON keys);
* ``env_id``: the environment it acts in (``"RavenMeta-v0"`` or ``"DirectNav-v0"``);
* ``env_kwargs()``: environment arguments the method itself needs (e.g. a wider radius range);
  the evaluation settings (delay, noise, scenario) are added by the runner;
* ``params()``: its parameters as a JSON-serialisable ``dict``;
* ``reset(env, info)`` after every ``env.reset`` and ``act(obs, env) -> action`` every step.

Methods act only on the **actor** part of the observation (the noisy, delayed estimate a robot
has); none reads the clean state.

Methods here:

* :class:`FixedRadiusMpc` — the paper's MPC baseline: DAVG + cf-MPC with one constant planning
  radius for every obstacle.
* :class:`InflationHeuristic` — the hand-made delay-aware alternative to learning: the radius of
  an obstacle ahead grows with the distance the robot travels "blind" during the command delay
  and the locomotion lag.
* :class:`LearnedPolicy` — a trained policy (RAVEN meta-policy on ``RavenMeta-v0`` or the
  end-to-end RL baseline on ``DirectNav-v0``) loaded from a model directory.
"""

from __future__ import annotations

import importlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from raven_gym._validation import (
    require_finite_scalar,
    require_int,
    require_non_negative,
    require_positive,
)
from raven_gym.config import MpcConfig, profile_from
from raven_gym.envs.raven_meta import action_from_radius
from raven_gym.planning.gaps import GAP_MARGIN, keep_gap_topology, open_pairs, pair_distances

#: Environment ids a learned policy can act in.
LEARNED_ENV_IDS = ("RavenMeta-v0", "DirectNav-v0")

#: Default model directories of the learned methods, relative to the repository root.
DEFAULT_MODEL_DIRS: dict[str, str] = {
    "rl": "models/direct_nav_base",
    "raven": "models/raven_meta_base",
}


def default_model_dir(method: str, locomotion: str | None = None) -> str:
    """The shipped model directory of learned ``method`` (``"rl"`` or ``"raven"``) for a
    locomotion backend, relative to the repository root: ``models/raven_meta_<backend>`` and
    ``models/direct_nav_<backend>`` (``None``: the env's default backend, ``base``)."""
    if method not in DEFAULT_MODEL_DIRS:
        raise ValueError(f"method must be one of {sorted(DEFAULT_MODEL_DIRS)}, got {method!r}")
    base = DEFAULT_MODEL_DIRS[method]
    if locomotion is None or locomotion == "base":
        return base
    return base[: -len("base")] + str(locomotion)


#: Default radius range of ``RavenMeta-v0`` [m]; a method needing radii outside it widens it.
_R_MIN, _R_MAX = 0.8, 1.5

#: Environment arguments of a model's ``config.json`` that fix the observation/action layout
#: the policy was trained with; evaluation settings (delay, noise, scenario) are not copied.
STRUCTURAL_ENV_KWARGS = (
    "num_obstacles",
    "decimation",
    "r_min",
    "r_max",
    "keep_gaps",
    "action_config",
    "u_min",
    "u_max",
    "planner_shape",
    "planner_sides",
    "turn_weight",
    "r_pen",
    "obstacle_radius",
    "pose_history",
    "command_history",
    "observation_config",
)


class Method(Protocol):
    """What the evaluation runner needs from a method (see the module docstring)."""

    name: str
    key: str
    env_id: str

    def env_kwargs(self) -> dict[str, Any]: ...

    def params(self) -> dict[str, Any]: ...

    def reset(self, env: Any, info: Mapping[str, Any]) -> None: ...

    def act(self, obs: Any, env: Any) -> np.ndarray: ...


@runtime_checkable
class PolicyLike(Protocol):
    """A policy object a :class:`LearnedPolicy` acts through (an SB3 model has this shape).

    ``predict(actor_obs, deterministic=True)`` receives the raw actor observation (d,) float32
    of the environment (normalisation, if any, is the policy's own business) and returns the
    action, or an ``(action, state)`` tuple as Stable-Baselines3 does.
    """

    def predict(self, observation: np.ndarray, deterministic: bool = True) -> Any: ...


def actor_observation(obs: Any) -> np.ndarray:
    """The actor part of an observation: ``obs["actor"]`` of the ``Dict`` observation, or the
    observation itself when the env was made with ``privileged_obs=False``."""
    if isinstance(obs, Mapping):
        return obs["actor"]
    return obs


def format_radius(radius: float) -> str:
    """``1.0`` -> ``"1.0"``, ``1.25`` -> ``"1.25"`` (labels keep one decimal at least)."""
    text = f"{radius:g}"
    return text if any(c in text for c in ".e") else text + ".0"


def _radius_range(*radii: float) -> dict[str, float]:
    return {"r_min": min(_R_MIN, *radii), "r_max": max(_R_MAX, *radii)}


@dataclass
class FixedRadiusMpc:
    """The paper's MPC baseline: ``RavenMeta-v0``'s DAVG + cf-MPC inner loop with every planning
    radius fixed at ``radius`` [m] (the paper uses 1.0 m). ``lookahead`` j > 0 runs it with
    ``MpcConfig.command_lookahead = j`` (the command sent is the plan's input j MPC steps
    ahead: the lead-compensated MPC).

    The constant meta action is the inverse of the env's radius map,
    a = 2 (radius − r_min) / (r_max − r_min) − 1; :meth:`env_kwargs` widens [r_min, r_max] from
    the default [0.8, 1.5] m when ``radius`` lies outside it.
    """

    radius: float = 1.0
    lookahead: int = 0
    name: str = ""
    env_id: str = "RavenMeta-v0"

    def __post_init__(self) -> None:
        self.radius = require_positive("radius", self.radius)
        self.lookahead = require_int("lookahead", self.lookahead, minimum=0)
        _lead_config(self.lookahead)  # the horizon check
        if not self.name:
            self.name = f"MPC {format_radius(self.radius)} m"
            if self.lookahead:
                self.name += f", lead {self.lookahead}"
        self._action: np.ndarray | None = None

    @property
    def key(self) -> str:
        suffix = f"_lead{self.lookahead}" if self.lookahead else ""
        return f"mpc_{format_radius(self.radius)}{suffix}"

    def env_kwargs(self) -> dict[str, Any]:
        """The radius range, and with a lookahead ``mpc_config.command_lookahead``."""
        kwargs: dict[str, Any] = _radius_range(self.radius)
        if self.lookahead:
            kwargs["mpc_config"] = {"command_lookahead": self.lookahead}
        return kwargs

    def params(self) -> dict[str, Any]:
        out: dict[str, Any] = {"method": "mpc", "radius": self.radius}
        if self.lookahead:
            out["lookahead"] = self.lookahead
        return out

    def reset(self, env: Any, info: Mapping[str, Any]) -> None:
        u = env.unwrapped
        a = action_from_radius(self.radius, u.r_min, u.r_max)
        self._action = np.full(u.num_obstacles, a, dtype=np.float32)

    def act(self, obs: Any, env: Any) -> np.ndarray:
        return self._action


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
        self._r_min, self._r_max = _R_MIN, _R_MAX

    def env_kwargs(self) -> dict[str, Any]:
        return _radius_range(self.r_base, self.r_cap)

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


def _lead_config(lookahead: int) -> MpcConfig:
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
        self._mpc_config = _lead_config(self.lookahead)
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
        from raven_gym.planning.cfmpc import CfMpc
        from raven_gym.planning.controller import DavgCfMpcController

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
        command, _ = self._controller.command(pose, goal, centers)
        a = [c / hi if c >= 0.0 else -c / lo if lo < 0.0 else 0.0
             for c, lo, hi in zip(command.tolist(), self._lo, self._hi)]
        return np.clip(np.array(a), -1.0, 1.0).astype(np.float32)


class ModelNotFoundError(FileNotFoundError):
    """A learned method's model directory does not exist (the message says how to train one)."""


class LearnedMethodUnavailable(RuntimeError):
    """The policy loader (``raven_gym.training``) or its dependencies are not installed."""


def train_command(env_id: str, model_dir: str | Path) -> str:
    """The command line that trains a model for ``env_id`` into ``model_dir``."""
    return f"python train.py --algo ppo --env {env_id} --out {model_dir}"


def load_policy(model_dir: str | Path) -> PolicyLike:
    """Load a trained policy with ``raven_gym.training.load_policy`` (imported lazily, so the
    evaluation works without the training extra until a learned method is asked for)."""
    try:
        training = importlib.import_module("raven_gym.training")
    except ModuleNotFoundError as exc:
        if exc.name is not None and exc.name.startswith("raven_gym.training"):
            raise LearnedMethodUnavailable(
                "learned methods need raven_gym.training (the trainer), which this installation "
                "does not have"
            ) from None
        raise LearnedMethodUnavailable(
            f"learned methods need the training extra ({exc.name} is missing): "
            "pip install -e '.[train]'"
        ) from None
    loader = getattr(training, "load_policy", None)
    if loader is None:
        raise LearnedMethodUnavailable("raven_gym.training has no load_policy(model_dir)")
    return loader(Path(model_dir))


class LearnedPolicy:
    """A trained policy acting in ``env_id`` through ``policy.predict(actor_obs, True)``.

    Args:
        model_dir: the model directory (``model.zip``, normaliser, ``config.json``); the policy
            is loaded from it with ``raven_gym.training.load_policy`` unless ``policy`` is given.
            When it holds a ``config.json`` with ``"env_id"``, that id must equal ``env_id``; its
            ``"env_kwargs"`` entries that fix the observation/action layout
            (:data:`STRUCTURAL_ENV_KWARGS`) are used for the evaluation env.
        env_id: ``"RavenMeta-v0"`` (RAVEN) or ``"DirectNav-v0"`` (end-to-end RL).
        policy: an already loaded :class:`PolicyLike` (then ``model_dir`` may be ``None``).
        name: column label; default ``"RAVEN"`` or ``"RL"`` by ``env_id``.
        torch_threads: when the policy is loaded from ``model_dir``, the process's torch
            intra-op threads are set to this (``torch.set_num_threads``, process-wide);
            ``None`` leaves torch as it is. One thread is the fastest for one observation at a
            time and keeps evaluation processes that share the cores from oversubscribing them:
            two processes on this 2-core machine with torch's default (2 threads each) ran
            their episodes 3.8x slower than with 1 (``benchmarks/bench_eval_threads.py``).

    Raises:
        ModelNotFoundError: ``model_dir`` does not exist (the message has the training command).
        LearnedMethodUnavailable: the loader is not installed.
        ValueError: a bad ``env_id``, or one that disagrees with the model's ``config.json``.
    """

    def __init__(
        self,
        model_dir: str | Path | None,
        env_id: str,
        *,
        policy: PolicyLike | None = None,
        name: str | None = None,
        torch_threads: int | None = 1,
    ) -> None:
        if torch_threads is not None:
            torch_threads = require_int("torch_threads", torch_threads, minimum=1)
        if env_id not in LEARNED_ENV_IDS:
            raise ValueError(f"env_id must be one of {LEARNED_ENV_IDS}, got {env_id!r}")
        self.env_id = env_id
        self.name = name or ("RAVEN" if env_id == "RavenMeta-v0" else "RL")
        self.key = "raven" if env_id == "RavenMeta-v0" else "rl"
        self.model_dir = None if model_dir is None else Path(model_dir)
        self._env_kwargs: dict[str, Any] = {}
        if self.model_dir is not None:
            if not self.model_dir.is_dir():
                raise ModelNotFoundError(
                    f"no {self.name} model at {self.model_dir} (a directory written by train.py); "
                    f"train one with: {train_command(env_id, self.model_dir)}"
                )
            self._read_config(self.model_dir / "config.json")
        if policy is None:
            if self.model_dir is None:
                raise ValueError("LearnedPolicy needs a model_dir or a policy")
            policy = load_policy(self.model_dir)
            if torch_threads is not None:
                import torch

                torch.set_num_threads(torch_threads)
        if not callable(getattr(policy, "predict", None)):
            raise ValueError(
                f"policy must have a predict(obs, deterministic) method, got {policy!r}"
            )
        self.policy = policy
        self._shape: tuple[int, ...] = ()

    def _read_config(self, path: Path) -> None:
        if not path.is_file():
            return
        try:
            config = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise ValueError(f"model config {path} is not readable JSON: {exc}") from None
        trained_id = config.get("env_id")
        if trained_id is not None and trained_id != self.env_id:
            raise ValueError(
                f"the model in {self.model_dir} was trained on {trained_id}, not {self.env_id}"
            )
        kwargs = config.get("env_kwargs") or {}
        self._env_kwargs = {k: kwargs[k] for k in STRUCTURAL_ENV_KWARGS if k in kwargs}
        if "observation_config" not in self._env_kwargs:
            # The layout the model was trained with: its own histories, else those of the
            # profile it was trained under (if any), else none; an evaluation profile must not
            # change them.
            trained = profile_from(kwargs.get("profile"))
            for k in ("pose_history", "command_history"):
                self._env_kwargs.setdefault(k, 0 if trained is None else getattr(trained, k))

    def env_kwargs(self) -> dict[str, Any]:
        return dict(self._env_kwargs)

    def params(self) -> dict[str, Any]:
        return {
            "method": self.key,
            "env_id": self.env_id,
            "model_dir": None if self.model_dir is None else str(self.model_dir),
            "policy": type(self.policy).__name__,
            "deterministic": True,
            "env_kwargs": self.env_kwargs(),
        }

    def reset(self, env: Any, info: Mapping[str, Any]) -> None:
        u = env.unwrapped
        self._shape = tuple(env.action_space.shape)
        expected = int(u.obs_dim)  # the env's actor size (obstacles, meta, pose history)
        space = getattr(self.policy, "observation_space", None)
        shape = getattr(space, "shape", None)
        if shape is not None and tuple(shape) != (expected,):
            raise ValueError(
                f"{self.name} policy expects observations of shape {tuple(shape)}, but "
                f"{self.env_id} with num_obstacles={u.num_obstacles} and pose_history="
                f"{u.pose_history} gives ({expected},)"
            )

    def act(self, obs: Any, env: Any) -> np.ndarray:
        out = self.policy.predict(actor_observation(obs), deterministic=True)
        if isinstance(out, tuple):
            out = out[0]
        return np.asarray(out, dtype=np.float32).reshape(self._shape)


__all__ = [
    "DEFAULT_MODEL_DIRS",
    "LEARNED_ENV_IDS",
    "STRUCTURAL_ENV_KWARGS",
    "FixedRadiusMpc",
    "InflationHeuristic",
    "LearnedMethodUnavailable",
    "LearnedPolicy",
    "Method",
    "ModelNotFoundError",
    "PolicyLike",
    "actor_observation",
    "default_model_dir",
    "format_radius",
    "load_policy",
    "train_command",
]
