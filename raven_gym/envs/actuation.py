"""The command path between a controller and the robot: :class:`CommandDelay` wraps a
locomotion backend (the ``Locomotion`` interface of :mod:`raven_gym.robot.locomotion`) and
delays the body-velocity command ``u = (vx, vy, wz)`` by ``d`` control ticks through a FIFO,
identically for every method (MPC, RL, RAVEN). The delay is fixed or drawn per episode
(:mod:`~raven_gym.envs.delays`); its one uniform draw comes from the generator passed to
``reset``.
"""

from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from raven_gym._validation import require_positive
from raven_gym.envs.delays import (
    DelayInfo,
    DelaySampler,
    DelaySpec,
    checked_array,
    require_generator,
)

if TYPE_CHECKING:
    from raven_gym.config import DelayNoiseConfig


@runtime_checkable
class LocomotionLike(Protocol):
    """The part of the ``Locomotion`` interface that :class:`CommandDelay` relies on."""

    ctrl_dt: float

    def reset(self, pose: np.ndarray, rng: np.random.Generator) -> None: ...

    def set_command(self, command: np.ndarray) -> None: ...

    def step(self) -> None: ...


class CommandDelay(DelayInfo):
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
        self._delay = DelaySampler("delay", delay, ctrl_dt)
        self._held = np.zeros(3)
        self._fifo: deque[np.ndarray] = deque()
        self._reset_fifo()

    # -- queue (delay_ticks, delay_seconds, delay_range come from DelayInfo) -------------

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
        require_generator(rng)
        self._delay.sample(rng)
        self._reset_fifo()
        self._inner.reset(pose, rng)

    def set_delay_ticks(self, ticks: int) -> None:
        """Replace this episode's delay by ``ticks`` control ticks (>= 0) and clear the FIFO
        to zeros: for a delay drawn elsewhere (a robustness profile). Call it right after
        :meth:`reset`, before the first :meth:`step`; the next :meth:`reset` samples again."""
        self._delay.set_ticks(ticks)
        self._reset_fifo()

    def set_command(self, command: np.ndarray) -> None:
        """Hold ``command`` (3,) = (vx [m/s], vy [m/s], wz [rad/s]) body frame; it reaches the
        inner locomotion ``delay_ticks`` steps later."""
        self._held = checked_array("command", command, (3,)) if self._validate else command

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


__all__ = ["CommandDelay", "LocomotionLike", "make_command_delay"]
