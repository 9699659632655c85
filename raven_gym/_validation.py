"""Boundary validation helpers.

Every public constructor and entry point validates its arguments with these helpers, so that bad
input fails early with a ``ValueError`` that names the argument, shows the value received and
says what is allowed. Inside ``step`` nothing raises for expected runtime failures; those become
status fields in ``info``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 120 else text[:117] + "..."


def require_finite_scalar(name: str, value: Any) -> float:
    """Return ``value`` as a float, raising if it is not a finite real number.

    Only real numbers are accepted (Python or numpy ints and floats, 0-d arrays); strings (also
    numeric ones such as ``"1.0"``) and bools are rejected, so a config never stores a string
    where a number belongs.
    """
    if isinstance(value, (str, bytes, bool, np.bool_)):
        raise ValueError(f"{name} must be a finite number, got {_show(value)}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number, got {_show(value)}") from None
    if not math.isfinite(out):
        raise ValueError(f"{name} must be a finite number, got {_show(value)}")
    return out


def require_positive(name: str, value: Any) -> float:
    out = require_finite_scalar(name, value)
    if out <= 0.0:
        raise ValueError(f"{name} must be > 0, got {_show(value)}")
    return out


def require_non_negative(name: str, value: Any) -> float:
    out = require_finite_scalar(name, value)
    if out < 0.0:
        raise ValueError(f"{name} must be >= 0, got {_show(value)}")
    return out


def require_int(name: str, value: Any, minimum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {_show(value)}")
    out = int(value)
    if minimum is not None and out < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {_show(value)}")
    return out


def require_bool(name: str, value: Any) -> bool:
    """``value`` as a bool; only ``True``/``False`` (also numpy bools) are accepted."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {_show(value)}")
    return bool(value)


def require_choice(name: str, value: Any, allowed: Iterable[str]) -> str:
    allowed = tuple(allowed)
    if value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {_show(value)}")
    return value


def require_array(
    name: str,
    value: Any,
    shape: Sequence[int | None],
    *,
    finite: bool = True,
    minimum: float | None = None,
) -> np.ndarray:
    """Return ``value`` as a fresh float64 array of the given shape (``None`` = any length).

    Raises ``ValueError`` naming ``name`` when the shape does not match, an entry is not
    finite, or (with ``minimum``) an entry is below ``minimum``.
    """
    if _has_text(value):
        raise ValueError(
            f"{name} must be a numeric array of shape {_shape_text(shape)}, got {_show(value)}"
        )
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be a numeric array of shape {_shape_text(shape)}, got {_show(value)}"
        ) from None
    # Plain loops and one sum: this runs on every call of the public entry points, where
    # numpy's per-call overhead (~1 µs per reduction) would dominate the check.
    ok = arr.ndim == len(shape)
    if ok:
        for got, want in zip(arr.shape, shape):
            if want is not None and got != want:
                ok = False
                break
    if not ok:
        raise ValueError(
            f"{name} must have shape {_shape_text(shape)}, got shape {arr.shape}: {_show(value)}"
        )
    # Small arrays are checked on Python floats: inf and nan propagate through the sum (which
    # overflows silently; a finite array whose sum overflows takes the elementwise test).
    small = arr.size <= 64
    vals = arr.ravel().tolist() if small else []
    if finite and not ((small and math.isfinite(sum(vals))) or np.isfinite(arr).all()):
        raise ValueError(f"{name} must contain only finite values, got {_show(arr.tolist())}")
    if minimum is not None and arr.size and (min(vals) if small else arr.min()) < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {_show(arr.tolist())}")
    return arr


def require_range(name: str, value: Any, *, non_negative: bool = True) -> tuple[float, float]:
    """A scalar ``v`` (the fixed range ``(v, v)``) or a ``(low, high)`` pair with low <= high."""
    if np.ndim(value) == 0:
        v = require_finite_scalar(name, value)
        low = high = v
    else:
        arr = require_array(name, value, (2,))
        low, high = float(arr[0]), float(arr[1])
        if low > high:
            raise ValueError(f"{name} range must have low <= high, got {_show(value)}")
    if non_negative and low < 0.0:
        raise ValueError(f"{name} must be >= 0, got {_show(value)}")
    return (low, high)


def _shape_text(shape: Sequence[int | None]) -> str:
    return (
        "("
        + ", ".join("n" if s is None else str(s) for s in shape)
        + ("," if len(shape) == 1 else "")
        + ")"
    )


def _has_text(value: Any) -> bool:
    """Whether ``value`` is or contains a string (numpy would parse ``"1.0"`` as a number)."""
    if isinstance(value, (str, bytes)):
        return True
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "USO" and any(_has_text(v) for v in value.ravel().tolist())
    if isinstance(value, (list, tuple)):
        return any(_has_text(v) for v in value)
    return False


def renamed_error(exc: ValueError, field: str, user_name: str) -> ValueError:
    """``exc`` re-worded to name the argument the user passed instead of the internal field.

    Validation messages start with the field name (``"horizon must be ..."``); the result
    starts with ``user_name`` instead (``"mpc_config.horizon must be ..."``). Messages that do
    not start with the field name get ``"<user_name>: "`` in front.
    """
    msg = str(exc)
    if msg.startswith(field) and msg[len(field) : len(field) + 1] in (" ", "/", ":", ""):
        return ValueError(user_name + msg[len(field) :])
    return ValueError(f"{user_name}: {msg}")
