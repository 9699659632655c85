"""The configuration rule shared by every config: :func:`resolve_config` (flat shortcuts over
the dataclasses, contradictions named), :func:`replace`, field helpers and global limits.
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

from raven_gym._validation import (
    renamed_error,
    require_finite_scalar,
    require_range,
)

#: Largest |x|, |y| [m] of a start, goal or obstacle centre given at reset. Far beyond any arena
#: (the default one is 9 m x 6 m); it keeps positions where float64 physics stays accurate and
#: far from the park position of unused obstacles (-100 m) and MuJoCo's own reset limit.
MAX_COORDINATE = 1000.0


#: Default ``render_width`` / ``render_height`` of ``render_mode="rgb_array"`` [pixels].
RENDER_WIDTH = 640


RENDER_HEIGHT = 480


def float_tuple(cfg: object, name: str, n: int, what: str) -> tuple[float, ...]:
    """Field ``name`` of ``cfg`` as a tuple of ``n`` finite floats (stored back as a tuple)."""
    value = getattr(cfg, name)
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != n:
        raise ValueError(f"{name} must have {n} entries ({what}), got {value!r}")
    out = tuple(require_finite_scalar(name, v) for v in value)
    object.__setattr__(cfg, name, out)
    return out


def str_field(cfg: object, name: str) -> str:
    value = getattr(cfg, name)
    if not isinstance(value, str) or not value:
        raise ValueError(f"{name} must be a non-empty string, got {value!r}")
    return value


def as_range(name: str, value: float | tuple[float, float]) -> float | tuple[float, float]:
    low, high = require_range(name, value, non_negative=True)
    return low if low == high else (low, high)


def check_weights(cfg: object) -> None:
    for f in dataclasses.fields(cfg):  # type: ignore[arg-type]
        require_finite_scalar(f.name, getattr(cfg, f.name))


def replace(cfg, **changes):
    """``dataclasses.replace`` that re-runs validation (it does, since __post_init__ runs)."""
    return dataclasses.replace(cfg, **changes)


C = TypeVar("C")


def resolve_config(
    cls: type[C],
    given: C | dict[str, Any] | None,
    arg_name: str,
    shortcuts: dict[str, tuple[str, Any]] | None = None,
) -> C:
    """The config of one layer from a config argument and its flat shortcut arguments.

    Args:
        cls: the config dataclass.
        given: ``None`` (defaults), an instance of ``cls``, or a dict of some of its fields.
        arg_name: the user-facing name of ``given`` (``"mpc_config"``), used in messages.
        shortcuts: ``field -> (flat argument name, value)``; a value of ``None`` means "not
            given".

    Rules: with ``given`` omitted, the shortcuts set their fields on the defaults. With
    ``given`` passed, it is used as is, and a shortcut whose value differs from the config's
    field raises ``ValueError`` naming both (``mpc_solver='osqp' contradicts
    mpc_config.solver='daqp-native'``); an equal value is accepted. Validation errors name the
    argument the user passed (``mpc_config.horizon must be ...``, ``mpc_solver must be ...``).
    """
    fields = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    if given is None:
        cfg = None
    elif isinstance(given, cls):
        cfg = given
    elif isinstance(given, dict):
        unknown = sorted(str(k) for k in set(given) - fields)
        if unknown:
            raise ValueError(
                f"{arg_name} has no field(s) {unknown}; {cls.__name__} fields are "
                f"{sorted(fields)}"
            )
        try:
            cfg = cls(**given)
        except ValueError as exc:
            raise _prefixed(exc, given, arg_name) from None
    else:
        raise ValueError(
            f"{arg_name} must be a {cls.__name__}, a dict of its fields or None, got {given!r}"
        )
    flat = {f: nv for f, nv in (shortcuts or {}).items() if nv[1] is not None}
    if cfg is None:
        try:
            return cls(**{f: v for f, (_, v) in flat.items()})
        except ValueError as exc:
            raise _prefixed(exc, {f: n for f, (n, _) in flat.items()}, None) from None
    for f, (name, value) in flat.items():
        try:
            normalised = getattr(dataclasses.replace(cfg, **{f: value}), f)
        except ValueError as exc:
            raise renamed_error(exc, f, name) from None
        if normalised != getattr(cfg, f):
            raise ValueError(
                f"{name}={value!r} contradicts {arg_name}.{f}={getattr(cfg, f)!r}; pass one of "
                f"them (or the same value in both)"
            )
    return cfg


def _prefixed(exc: ValueError, names: dict[str, Any], arg_name: str | None) -> ValueError:
    """Re-word a validation error to name the user's argument.

    ``arg_name`` given: fields are shown as ``arg_name.field``; otherwise ``names`` maps each
    field to the flat argument that set it.
    """
    msg = str(exc)
    for field in sorted(names, key=len, reverse=True):
        if msg.startswith(field) and msg[len(field) : len(field) + 1] in (" ", "/", ":"):
            user = f"{arg_name}.{field}" if arg_name is not None else names[field]
            return renamed_error(exc, field, user)
    return ValueError(f"{arg_name}: {msg}") if arg_name is not None else exc
