"""Delays in whole control ticks, shared by the command delay (:mod:`~raven_gym.envs.actuation`)
and the state delay (:mod:`~raven_gym.envs.estimation`).

Delays are given in seconds, either fixed or as a ``(low, high)`` range sampled uniformly once
per episode at ``reset``, and quantised to control ticks by :func:`delay_to_ticks`:

    d = floor(delay / ctrl_dt + 1/2 + 1e-9)

i.e. the nearest whole tick, ties rounded up (towards the longer delay). Rounding to nearest
(never truncation) makes every whole multiple exact although the division is not: ``0.06 /
0.02`` is exactly 3 ticks and ``0.58 / 0.02`` (= 28.999999999999996 in binary floating point) is
exactly 29. The tolerance makes ties consistent despite float error: ``0.03 / 0.02``
(= 1.4999999999999998) gives 2 like ``0.05 / 0.02`` (= 2.5000000000000004) gives 3.

A :class:`DelaySampler` consumes exactly one uniform per ``sample`` (even for a fixed delay),
so the generator state after ``reset`` does not depend on the delay configuration.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from raven_gym._validation import require_array, require_non_negative, require_positive

#: Tolerance (in ticks) that absorbs floating-point error in ``delay / ctrl_dt``.
TICK_TOLERANCE = 1e-9


DelaySpec = float | tuple[float, float]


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


def as_delay_range(name: str, value: Any) -> tuple[float, float]:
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


class DelaySampler:
    """A delay in seconds, fixed or ``U(low, high)`` per episode, quantised to ticks.

    ``sample(rng)`` always consumes exactly one uniform draw from ``rng`` (also for a fixed
    delay), so the generator state after ``reset`` does not depend on the delay configuration.
    Until the first ``sample`` the delay is the quantised ``low``.
    """

    def __init__(self, name: str, delay: Any, ctrl_dt: float) -> None:
        self.name = name
        self.low, self.high = as_delay_range(name, delay)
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

    def set_ticks(self, ticks: int) -> int:
        """Fix this episode's delay at ``ticks`` (>= 0) control ticks instead of a sample (a delay
        drawn elsewhere, e.g. by a robustness profile); the next :meth:`sample` draws again."""
        ticks = int(ticks)
        if ticks < 0:
            raise ValueError(f"ticks must be >= 0, got {ticks!r}")
        self.ticks = ticks
        self.seconds_sampled = ticks * self.ctrl_dt
        return ticks

    @property
    def seconds(self) -> float:
        """The effective (quantised) delay ``ticks * ctrl_dt`` [s]."""
        return self.ticks * self.ctrl_dt


def checked_array(name: str, value: Any, shape: tuple[int | None, ...]) -> np.ndarray:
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


def require_generator(rng: Any) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    return rng


class DelayInfo:
    """``delay_ticks`` / ``delay_seconds`` / ``delay_range`` of a wrapper holding a
    ``DelaySampler`` in ``self._delay``."""

    _delay: DelaySampler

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


__all__ = [
    "TICK_TOLERANCE",
    "DelayInfo",
    "DelaySampler",
    "DelaySpec",
    "as_delay_range",
    "checked_array",
    "delay_to_ticks",
    "require_generator",
]
