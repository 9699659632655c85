"""Delay and noise between the layers: the command delay and the state estimate.

Two places in the loop carry the imperfections of a real robot, and both are composed here as
layers with one effect each, identical for every method (MPC, RL, RAVEN):

* **Command path** — :class:`CommandDelay` wraps a locomotion object (the ``Locomotion``
  interface of ``raven_gym.robot.locomotion``) and delays the body-velocity command
  ``u = (vx, vy, wz)`` by ``d`` control ticks through a FIFO.
* **Measurement path** — an :class:`Estimator` turns the true state (robot pose, obstacle
  centres) into what the MPC and the actor see: :class:`TrueState` (the truth),
  :class:`StateNoise` (additive Gaussian noise) and :class:`StateDelay` (transport delay).
  :func:`make_estimator` composes them as ``StateDelay(StateNoise(TrueState()))``.

Delays are given in seconds, either fixed or as a ``(low, high)`` range sampled uniformly once
per episode at ``reset``, and quantised to control ticks by :func:`delay_to_ticks`:

    d = floor(delay / ctrl_dt + 1/2 + 1e-9)

i.e. the nearest whole tick, ties rounded up (towards the longer delay). Rounding to nearest
(never truncation) makes every whole multiple exact although the division is not: ``0.06 /
0.02`` is exactly 3 ticks and ``0.58 / 0.02`` (= 28.999999999999996 in binary floating point) is
exactly 29. The tolerance makes ties consistent despite float error: ``0.03 / 0.02``
(= 1.4999999999999998) gives 2 like ``0.05 / 0.02`` (= 2.5000000000000004) gives 3.

Randomness and determinism. Every stochastic layer draws from the ``np.random.Generator``
passed to its ``reset`` (the environment derives it from ``self.np_random``) and consumes a
*fixed* amount of it: one uniform per delay at ``reset`` (even when the delay is fixed) and
exactly ``3 + 2K`` standard normals per :meth:`StateNoise.measure` call (even when a sigma is
zero). :class:`StateNoise` moreover takes a private child generator at ``reset``, so its noise
stream depends only on the seed — never on the commands sent, on the delay configuration or on
what else consumes the parent generator during the episode.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from raven_gym._angles import wrap_angle, wrap_scalar
from raven_gym._validation import require_array, require_non_negative, require_positive

if TYPE_CHECKING:
    from raven_gym.config import DelayNoiseConfig

#: Tolerance (in ticks) that absorbs floating-point error in ``delay / ctrl_dt``.
TICK_TOLERANCE = 1e-9

DelaySpec = float | tuple[float, float]


# --------------------------------------------------------------------------------------------
# delay quantisation
# --------------------------------------------------------------------------------------------


def delay_to_ticks(delay: float, ctrl_dt: float) -> int:
    """Quantise a delay in seconds to whole control ticks.

    ``d = floor(delay / ctrl_dt + 1/2 + TICK_TOLERANCE)``: nearest tick, ties rounded up, with a
    tolerance of ``TICK_TOLERANCE`` ticks at ties. Whole multiples are exact despite float
    error, e.g. ``delay_to_ticks(0.06, 0.02) == 3`` and ``delay_to_ticks(0.58, 0.02) == 29``
    although ``0.58 / 0.02 == 28.999999999999996``; ties go up consistently, e.g.
    ``delay_to_ticks(0.03, 0.02) == 2`` although ``0.03 / 0.02 == 1.4999999999999998``.

    Args:
        delay: delay [s], finite and >= 0.
        ctrl_dt: control tick [s], finite and > 0.

    Returns:
        the delay in control ticks (>= 0).
    """
    delay = require_non_negative("delay", delay)
    ctrl_dt = require_positive("ctrl_dt", ctrl_dt)
    return math.floor(delay / ctrl_dt + 0.5 + TICK_TOLERANCE)


def _as_delay_range(name: str, value: Any) -> tuple[float, float]:
    """Validate a fixed delay ``v`` (-> ``(v, v)``) or a ``(low, high)`` range [s]."""
    if np.ndim(value) == 0:
        v = require_non_negative(name, value)
        return (v, v)
    arr = require_array(name, value, (2,))
    low, high = float(arr[0]), float(arr[1])
    if low < 0.0 or high < 0.0:
        raise ValueError(f"{name} must be >= 0 seconds, got {value!r}")
    if low > high:
        raise ValueError(f"{name} range must satisfy low <= high, got {value!r}")
    return (low, high)


class _DelaySampler:
    """A delay in seconds, fixed or ``U(low, high)`` per episode, quantised to ticks.

    ``sample(rng)`` always consumes exactly one uniform draw from ``rng`` (also for a fixed
    delay), so the generator state after ``reset`` does not depend on the delay configuration.
    Until the first ``sample`` the delay is the quantised ``low``.
    """

    def __init__(self, name: str, delay: Any, ctrl_dt: float) -> None:
        self.name = name
        self.low, self.high = _as_delay_range(name, delay)
        self.ctrl_dt = require_positive("ctrl_dt", ctrl_dt)
        self.seconds_sampled = self.low
        self.ticks = delay_to_ticks(self.low, self.ctrl_dt)

    @property
    def is_range(self) -> bool:
        return self.high > self.low

    def sample(self, rng: np.random.Generator) -> int:
        u = float(rng.random())  # one draw, always
        self.seconds_sampled = self.low + u * (self.high - self.low) if self.is_range else self.low
        self.ticks = delay_to_ticks(self.seconds_sampled, self.ctrl_dt)
        return self.ticks

    @property
    def seconds(self) -> float:
        """The effective (quantised) delay ``ticks * ctrl_dt`` [s]."""
        return self.ticks * self.ctrl_dt


def _checked_array(name: str, value: Any, shape: tuple[int | None, ...]) -> np.ndarray:
    """Fresh float64 copy of ``value`` with the given shape (``None`` = any), all finite.

    Fast path for the per-tick case (a float64 ndarray of the right shape); anything else goes
    through :func:`require_array`, which raises the descriptive ``ValueError``.
    """
    if (
        type(value) is np.ndarray
        and value.dtype == np.float64
        and (value.shape == shape or (shape[0] is None and value.shape[1:] == shape[1:]))
        and all(map(math.isfinite, value.ravel().tolist()))
    ):
        return value.copy()
    return require_array(name, value, shape)


def _require_generator(rng: Any) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    return rng


# --------------------------------------------------------------------------------------------
# command path
# --------------------------------------------------------------------------------------------


@runtime_checkable
class LocomotionLike(Protocol):
    """The part of the ``Locomotion`` interface that :class:`CommandDelay` relies on."""

    ctrl_dt: float

    def reset(self, pose: np.ndarray, rng: np.random.Generator) -> None: ...

    def set_command(self, command: np.ndarray) -> None: ...

    def step(self) -> None: ...


class _DelayInfo:
    """``delay_ticks`` / ``delay_seconds`` / ``delay_range`` of a wrapper holding a
    ``_DelaySampler`` in ``self._delay``."""

    _delay: _DelaySampler

    @property
    def delay_ticks(self) -> int:
        """Current delay d [control ticks]."""
        return self._delay.ticks

    @property
    def delay_seconds(self) -> float:
        """Current effective delay ``d * ctrl_dt`` [s] (after quantisation)."""
        return self._delay.seconds

    @property
    def delay_range(self) -> tuple[float, float]:
        """Configured ``(low, high)`` delay [s] (``low == high`` for a fixed delay)."""
        return (self._delay.low, self._delay.high)


class CommandDelay(_DelayInfo):
    """Locomotion wrapper that delays the body-velocity command by ``d`` control ticks.

    Let ``c_t`` be the command held by the caller at control tick ``t`` (the last value passed
    to :meth:`set_command` before the ``t``-th :meth:`step` after ``reset``; zero if none was
    set). The inner locomotion executes, during tick ``t``,

        u_t = c_{t-d}   if t >= d,      u_t = 0 (stand still)   otherwise,

    with ``d = delay_ticks``. The FIFO advances on :meth:`step`, not on :meth:`set_command`, so
    "held until the next call" semantics are preserved exactly: a command that is set once and
    held is delayed like one that is re-sent every tick. ``d = 0`` passes the command through
    in the same tick.

    The rest of the ``Locomotion`` interface that the environments use is passed through
    explicitly: :meth:`set_obstacles`, :meth:`set_goal`, :meth:`base_pose`,
    :meth:`base_velocity`, :attr:`time`, :attr:`fallen`, :attr:`obstacle_contact`. Anything
    else (``model``, ``data``, backend extras) is reached through :attr:`locomotion`.

    Args:
        locomotion: the inner locomotion object.
        delay: command delay [s]; a fixed value or a ``(low, high)`` range sampled uniformly at
            every :meth:`reset` from the generator passed to it.
        ctrl_dt: control tick [s]; defaults to ``locomotion.ctrl_dt`` (if both are given they
            must agree).
        validate: check every command (shape (3,), finite) in :meth:`set_command` and store
            a copy. ``False`` is for a caller that only passes fresh, checked (3,) float64
            arrays it never modifies afterwards (the environments, which validate actions at
            ``step``); the command is then held as given.
    """

    def __init__(
        self,
        locomotion: LocomotionLike,
        delay: DelaySpec,
        ctrl_dt: float | None = None,
        *,
        validate: bool = True,
    ) -> None:
        for method in ("reset", "set_command", "step"):
            if not callable(getattr(locomotion, method, None)):
                raise ValueError(
                    f"locomotion must implement the Locomotion interface (missing {method}()), "
                    f"got {type(locomotion).__name__}"
                )
        inner_dt = getattr(locomotion, "ctrl_dt", None)
        if ctrl_dt is None:
            if inner_dt is None:
                raise ValueError("ctrl_dt must be given when locomotion has no ctrl_dt, got None")
            ctrl_dt = inner_dt
        ctrl_dt = require_positive("ctrl_dt", ctrl_dt)
        if inner_dt is not None and abs(float(inner_dt) - ctrl_dt) > 1e-12:
            raise ValueError(f"ctrl_dt must equal locomotion.ctrl_dt={inner_dt}, got {ctrl_dt}")
        self._inner = locomotion
        self._ctrl_dt = ctrl_dt
        self._validate = bool(validate)
        self._delay = _DelaySampler("delay", delay, ctrl_dt)
        self._held = np.zeros(3)
        self._fifo: deque[np.ndarray] = deque()
        self._reset_fifo()

    # -- queue (delay_ticks, delay_seconds, delay_range come from _DelayInfo) -------------

    @property
    def held_command(self) -> np.ndarray:
        """The command last set by the caller, (3,) body frame (vx, vy, wz); a copy."""
        return self._held.copy()

    @property
    def pending_commands(self) -> np.ndarray:
        """Commands in flight, oldest first, shape (d, 3); row 0 is executed at the next step."""
        if not self._fifo:
            return np.zeros((0, 3))
        return np.array(self._fifo)

    def _reset_fifo(self) -> None:
        self._held = np.zeros(3)
        self._fifo = deque(np.zeros(3) for _ in range(self._delay.ticks))

    # -- Locomotion interface ---------------------------------------------------------------

    @property
    def locomotion(self) -> LocomotionLike:
        """The wrapped (inner) locomotion object."""
        return self._inner

    @property
    def ctrl_dt(self) -> float:
        return self._ctrl_dt

    def reset(self, pose: np.ndarray, rng: np.random.Generator) -> None:
        """Sample the episode's delay (one uniform from ``rng``), clear the FIFO to zeros, then
        reset the inner locomotion with the same ``rng``."""
        _require_generator(rng)
        self._delay.sample(rng)
        self._reset_fifo()
        self._inner.reset(pose, rng)

    def set_delay_ticks(self, ticks: int) -> None:
        """Replace this episode's delay by ``ticks`` control ticks (>= 0) and clear the FIFO
        to zeros: for a delay drawn elsewhere (a robustness profile). Call it right after
        :meth:`reset`, before the first :meth:`step`; the next :meth:`reset` samples again."""
        ticks = int(ticks)
        if ticks < 0:
            raise ValueError(f"ticks must be >= 0, got {ticks!r}")
        d = self._delay
        d.ticks = ticks
        d.seconds_sampled = ticks * d.ctrl_dt
        self._reset_fifo()

    def set_command(self, command: np.ndarray) -> None:
        """Hold ``command`` (3,) = (vx [m/s], vy [m/s], wz [rad/s]) body frame; it reaches the
        inner locomotion ``delay_ticks`` steps later."""
        self._held = _checked_array("command", command, (3,)) if self._validate else command

    def step(self) -> None:
        """One control tick: push the held command, hand the ``d``-ticks-old one to the inner
        locomotion, and step it."""
        if self._delay.ticks == 0:
            out = self._held
        else:
            self._fifo.append(self._held)
            out = self._fifo.popleft()
        self._inner.set_command(out.copy())
        self._inner.step()

    # -- pass-through of the rest of the interface ---------------------------------------

    def set_obstacles(self, centers: np.ndarray) -> None:
        """Inner ``set_obstacles``: obstacle centres (K, 2) world [m]."""
        self._inner.set_obstacles(centers)

    def set_goal(self, pose: np.ndarray) -> None:
        """Inner ``set_goal``: goal pose (3,) (x [m], y [m], psi [rad])."""
        self._inner.set_goal(pose)

    def base_pose(self) -> np.ndarray:
        """Inner ``base_pose()``: (3,) x [m], y [m], psi [rad] (fresh array)."""
        return self._inner.base_pose()

    def base_velocity(self) -> np.ndarray:
        """Inner ``base_velocity()``: (3,) body-frame vx, vy, wz (fresh array)."""
        return self._inner.base_velocity()

    @property
    def time(self) -> float:
        """Inner simulation time since reset [s]."""
        return self._inner.time

    @property
    def fallen(self) -> bool:
        """Inner fall latch."""
        return self._inner.fallen

    @property
    def obstacle_contact(self) -> bool:
        """Inner robot-obstacle contact after the last tick."""
        return self._inner.obstacle_contact

    def __repr__(self) -> str:
        return (
            f"CommandDelay(delay={self.delay_range}, delay_ticks={self.delay_ticks}, "
            f"ctrl_dt={self._ctrl_dt}, locomotion={self._inner!r})"
        )


def make_command_delay(locomotion: LocomotionLike, config: DelayNoiseConfig) -> CommandDelay:
    """Wrap ``locomotion`` with the command delay of ``config.command_delay``."""
    return CommandDelay(locomotion, config.command_delay, ctrl_dt=locomotion.ctrl_dt)


# --------------------------------------------------------------------------------------------
# measurement path
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Estimate:
    """What the MPC and the actor see at one control tick.

    Attributes:
        pose: (3,) robot pose (x [m], y [m], psi [rad]) in the world frame.
        centers: (K, 2) obstacle centres (x, y) [m] in the world frame.
    """

    pose: np.ndarray
    centers: np.ndarray

    def copy(self) -> Estimate:
        """A deep copy (fresh arrays)."""
        return Estimate(pose=self.pose.copy(), centers=self.centers.copy())


class Estimator(ABC):
    """State estimate interface: true state -> estimate, once per control tick.

    Call :meth:`reset` at the start of every episode, then :meth:`measure` exactly once per
    control tick (wrappers with memory, such as :class:`StateDelay`, count ticks by calls).
    """

    @abstractmethod
    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode; all randomness of the episode comes from ``rng``."""

    @abstractmethod
    def measure(self, pose: np.ndarray, centers: np.ndarray) -> Estimate:
        """Estimate from the true ``pose`` (3,) and true obstacle ``centers`` (K, 2).

        Returns an :class:`Estimate` with fresh arrays (never views of the inputs).
        """


class TrueState(Estimator):
    """The truth: returns copies of the inputs (validated: pose (3,), centers (K, 2), finite).

    Args:
        validate: check shapes and finiteness on every call. ``False`` only copies, for a
            caller that passes float64 arrays it has checked already (the environments: the
            pose comes from the simulator, the centres were checked at reset).
    """

    def __init__(self, validate: bool = True) -> None:
        self.validate = bool(validate)

    def reset(self, rng: np.random.Generator) -> None:
        _require_generator(rng)

    def measure(self, pose: np.ndarray, centers: np.ndarray) -> Estimate:
        if not self.validate:
            return Estimate(pose=pose.copy(), centers=centers.copy())
        return Estimate(
            pose=_checked_array("pose", pose, (3,)),
            centers=_checked_array("centers", centers, (None, 2)),
        )

    def __repr__(self) -> str:
        return "TrueState()" if self.validate else "TrueState(validate=False)"


class EstimatorWrapper(Estimator):
    """Base of estimator wrappers: holds the inner estimator and forwards ``reset``."""

    def __init__(self, estimator: Estimator) -> None:
        if not isinstance(estimator, Estimator):
            raise ValueError(
                f"estimator must be an Estimator (TrueState or a wrapper), "
                f"got {type(estimator).__name__}"
            )
        self.estimator = estimator

    def reset(self, rng: np.random.Generator) -> None:
        self.estimator.reset(_require_generator(rng))

    @property
    def unwrapped(self) -> Estimator:
        """The innermost estimator."""
        inner: Estimator = self.estimator
        while isinstance(inner, EstimatorWrapper):
            inner = inner.estimator
        return inner


class StateNoise(EstimatorWrapper):
    """Additive zero-mean Gaussian measurement noise, drawn fresh every tick.

    With ``n ~ N(0, I)`` of size ``3 + 2K`` drawn each :meth:`measure` call (always that many,
    also when a sigma is zero):

        x' = x + sigma_pos * n_0,   y' = y + sigma_pos * n_1,
        psi' = wrap(psi + sigma_psi * n_2)                        (to [-pi, pi)),
        o'_j = o_j + sigma_obs * (n_{3+2j}, n_{4+2j})             (j = 0..K-1, per obstacle)

    At :meth:`reset` one integer is drawn from the given generator to seed a private child
    generator, so the noise sequence is a function of the seed alone.

    Args:
        estimator: inner estimator (usually :class:`TrueState`).
        sigma_pos: std of robot position noise per axis [m], >= 0.
        sigma_psi: std of heading noise [rad], >= 0.
        sigma_obs: std of obstacle position noise per axis [m], >= 0.
    """

    def __init__(
        self, estimator: Estimator, sigma_pos: float, sigma_psi: float, sigma_obs: float
    ) -> None:
        super().__init__(estimator)
        self.sigma_pos = require_non_negative("sigma_pos", sigma_pos)
        self.sigma_psi = require_non_negative("sigma_psi", sigma_psi)
        self.sigma_obs = require_non_negative("sigma_obs", sigma_obs)
        self._rng: np.random.Generator | None = None
        self._scale = np.zeros(0)  # per-draw std [sigma_pos, sigma_pos, sigma_psi, sigma_obs...]

    def set_sigmas(self, sigma_pos: float, sigma_psi: float, sigma_obs: float) -> None:
        """Change the three noise levels (a robustness profile's draw); the draws per
        :meth:`measure` stay the same."""
        self.sigma_pos = require_non_negative("sigma_pos", sigma_pos)
        self.sigma_psi = require_non_negative("sigma_psi", sigma_psi)
        self.sigma_obs = require_non_negative("sigma_obs", sigma_obs)
        self._scale = np.zeros(0)  # rebuilt at the next measure

    def reset(self, rng: np.random.Generator) -> None:
        _require_generator(rng)
        self._rng = np.random.default_rng(int(rng.integers(0, 2**63)))
        self.estimator.reset(rng)

    def measure(self, pose: np.ndarray, centers: np.ndarray) -> Estimate:
        if self._rng is None:
            raise RuntimeError("StateNoise.measure called before reset(rng)")
        inner = self.estimator
        trusted_truth = type(inner) is TrueState and not inner.validate
        if trusted_truth:  # the truth itself: the sums below are the fresh arrays
            k = centers.shape[0]
        else:
            est = inner.measure(pose, centers)  # fresh arrays: safe to modify in place
            k = est.centers.shape[0]
        if self._scale.shape[0] != 3 + 2 * k:
            self._scale = np.array(
                [self.sigma_pos, self.sigma_pos, self.sigma_psi] + [self.sigma_obs] * (2 * k)
            )
        noise = self._rng.standard_normal(3 + 2 * k)
        noise *= self._scale
        if trusted_truth:
            noisy_pose = pose + noise[:3]
            noisy_centers = centers + noise[3:].reshape(k, 2)
            est = Estimate(pose=noisy_pose, centers=noisy_centers)
        else:
            noisy_pose, noisy_centers = est.pose, est.centers
            noisy_pose += noise[:3]
            noisy_centers += noise[3:].reshape(k, 2)
        noisy_pose[2] = wrap_scalar(noisy_pose.item(2))
        return est  # fresh arrays, now noisy

    def __repr__(self) -> str:
        return (
            f"StateNoise(sigma_pos={self.sigma_pos}, sigma_psi={self.sigma_psi}, "
            f"sigma_obs={self.sigma_obs}, estimator={self.estimator!r})"
        )


class StateDelay(_DelayInfo, EstimatorWrapper):
    """Transport delay of the estimate by ``d`` control ticks.

    With ``e_t`` the inner estimate at the ``t``-th :meth:`measure` call after :meth:`reset`
    (t = 0, 1, ...), the output is ``e_{max(t - d, 0)}``: the estimate from ``d`` ticks ago,
    or — before ``d`` ticks of history exist — the oldest one available (the first measurement
    of the episode). ``d = 0`` returns the current estimate.

    Args:
        estimator: inner estimator.
        delay: delay [s], fixed or a ``(low, high)`` range sampled uniformly at every
            :meth:`reset` (one uniform draw, always), quantised with :func:`delay_to_ticks`.
        ctrl_dt: control tick [s] (the rate at which :meth:`measure` is called).
    """

    def __init__(self, estimator: Estimator, delay: DelaySpec, ctrl_dt: float) -> None:
        super().__init__(estimator)
        self._delay = _DelaySampler("delay", delay, ctrl_dt)
        self._history: deque[Estimate] = deque(maxlen=self._delay.ticks + 1)

    @property
    def ctrl_dt(self) -> float:
        return self._delay.ctrl_dt

    def reset(self, rng: np.random.Generator) -> None:
        _require_generator(rng)
        self._delay.sample(rng)
        self._history = deque(maxlen=self._delay.ticks + 1)
        self.estimator.reset(rng)

    def measure(self, pose: np.ndarray, centers: np.ndarray) -> Estimate:
        est = self.estimator.measure(pose, centers)
        if self._delay.ticks == 0:
            return est  # fresh, and never handed out again
        self._history.append(est)
        return self._history[0].copy()

    def __repr__(self) -> str:
        return (
            f"StateDelay(delay={self.delay_range}, delay_ticks={self.delay_ticks}, "
            f"ctrl_dt={self.ctrl_dt}, estimator={self.estimator!r})"
        )


def make_estimator(
    config: DelayNoiseConfig, ctrl_dt: float, *, validate: bool = True
) -> StateDelay:
    """The estimator of ``config``: ``StateDelay(StateNoise(TrueState()))``.

    Order: noise is added to the measurement when it is taken, then the noisy measurement
    travels through the transport delay — as on the robot, where the localisation/perception
    output (already noisy) reaches the planner late. Consequences: the estimate at tick ``t``
    is ``truth_{t-d} + noise_{t-d}``; the noise sample attached to a given true state does not
    depend on the delay; and since both layers are always present (a zero sigma or a zero delay
    is a no-op that still consumes its fixed draws), the random streams are identical for every
    configuration, method and action sequence under a given seed.

    Args:
        config: delay/noise configuration (``state_delay``, ``sigma_pos``, ``sigma_psi``,
            ``sigma_obs``).
        ctrl_dt: control tick [s].
        validate: passed to :class:`TrueState` (``False``: inputs are trusted).
    """
    noisy = StateNoise(
        TrueState(validate=validate),
        sigma_pos=config.sigma_pos,
        sigma_psi=config.sigma_psi,
        sigma_obs=config.sigma_obs,
    )
    return StateDelay(noisy, config.state_delay, ctrl_dt)


__all__ = [
    "TICK_TOLERANCE",
    "CommandDelay",
    "Estimate",
    "Estimator",
    "EstimatorWrapper",
    "LocomotionLike",
    "StateDelay",
    "StateNoise",
    "TrueState",
    "delay_to_ticks",
    "make_command_delay",
    "make_estimator",
    "wrap_angle",
]
