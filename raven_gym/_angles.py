"""Angle wrapping, the one implementation every layer uses."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

TWO_PI = 2.0 * math.pi


def wrap_scalar(angle: float) -> float:
    """Wrap one angle [rad] to [-pi, pi): ``(a + pi) mod 2pi - pi`` on Python floats.

    ``(a + pi) mod 2pi`` can round up to 2pi itself for a tiny negative ``a + pi``; that case is
    mapped back into the half-open interval.
    """
    out = (angle + math.pi) % TWO_PI - math.pi
    return out - TWO_PI if out >= math.pi else out


def wrap_angle(angle: ArrayLike) -> float | np.ndarray:
    """Wrap angles [rad] to [-pi, pi), elementwise; a float for a scalar input, else an array of
    the input's shape (see :func:`wrap_scalar` for the rounding edge case)."""
    out = np.mod(np.asarray(angle, dtype=np.float64) + math.pi, TWO_PI) - math.pi
    out = np.where(out >= math.pi, out - TWO_PI, out)
    return float(out) if out.ndim == 0 else out
