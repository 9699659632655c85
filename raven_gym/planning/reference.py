"""Reference trajectory for the cf-MPC, re-sampled from the planned path every control tick.

Given an arc-length parametrised path ``s -> (x(s), y(s))`` of length ``L`` (a DAVG
:class:`~raven_gym.planning.davg.Path`), the robot pose ``(x, y, psi)`` and the goal
pose ``(x_g, y_g, psi_g)``, the reference of horizon ``N`` and step ``dt`` is

::

    s_0     = argmin_s |p(s) - p_robot|                  (closest-point projection)
    v_ref   = min(v_max, k_goal (L - s_0))               (remaining path length to the goal)
    s_k     = min(s_0 + k v_ref dt, L),   k = 0..N
    psi_k   = psi_g - (1 - w(s_k)) wrap(psi_g - theta(s_k))

with ``theta(s)`` the path tangent heading and ``w`` the smoothstep blend weight that rises from
0 to 1 over the last ``heading_blend_distance`` metres of path (``w = 1`` exactly at ``s = L``,
so at the goal the heading reference *is* the goal heading and a robot that has arrived turns
in place). Restarting at the projection every tick is what keeps a delayed or slowed robot from
being left behind by a reference that runs away on a clock. Near the goal ``v_ref`` shrinks with
the remaining distance and the clamped samples pile up at the goal.

The heading sequence is unwrapped (continuous) and shifted by a multiple of 2 pi so that its first
sample lies within pi of the robot's current heading, which makes a plain quadratic heading cost
in the MPC meaningful. The blend turns the shorter way from the tangent to the goal heading; when
the two are almost exactly opposite inside the blend zone that choice can flip between samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from raven_gym._validation import require_array, require_int, require_positive
from raven_gym.config import ReferenceConfig
from raven_gym.planning.geometry import wrap_angle

if TYPE_CHECKING:  # the planner module is only needed for the type
    from raven_gym.planning.davg import Path

__all__ = ["Reference", "build_reference", "sample_reference"]

_TWO_PI = 2.0 * np.pi
_STEPS: dict[int, np.ndarray] = {}  # horizon -> arange(horizon + 1)
# Up to this horizon the reference is sampled on Python floats (the path's own float path
# covers up to 48 samples).
_PY_HORIZON_MAX = 47


@dataclass(frozen=True)
class Reference:
    """Reference states for one MPC solve.

    Attributes:
        states: (N+1, 3) reference ``(x [m], y [m], psi [rad])`` at ``t = k dt``, ``k = 0..N``;
            ``psi`` continuous (unwrapped) and ``states[0, 2]`` within pi of the robot heading.
        speed: v_ref [m/s] used for the spacing ``v_ref * dt`` of the samples.
        s0: arc length [m] of the robot's closest-point projection onto the path.
        s: (N+1,) arc lengths [m] of the samples (clamped to the path length).
    """

    states: np.ndarray
    speed: float
    s0: float
    s: np.ndarray

    @property
    def horizon(self) -> int:
        """N, the number of MPC steps this reference covers."""
        return self.states.shape[0] - 1


def build_reference(
    path: Path,
    state: np.ndarray,
    goal: np.ndarray,
    config: ReferenceConfig,
    horizon: int,
    dt: float,
) -> Reference:
    """Sample the reference of ``horizon + 1`` states from ``path`` (see the module docstring).

    Args:
        path: planned path (anything with ``length``, ``project(p) -> s`` and
            ``sample(s) -> (points (n, 2), tangent_heading (n,))``, ``s`` clamped to [0, L]).
        state: (3,) robot pose ``(x, y, psi)`` [m, m, rad].
        goal: (3,) goal pose ``(x, y, psi)`` [m, m, rad].
        config: reference parameters (``v_max``, ``k_goal``, ``heading_blend_distance``).
        horizon: N >= 1, number of MPC steps.
        dt: MPC step dt_mpc [s].

    Returns:
        The :class:`Reference` (fresh read-only arrays).

    Raises:
        ValueError: on a wrong shape, a non-finite value, ``horizon < 1`` or ``dt <= 0``.
    """
    st = require_array("state", state, (3,))
    gl = require_array("goal", goal, (3,))
    horizon = require_int("horizon", horizon, minimum=1)
    dt = require_positive("dt", dt)
    return sample_reference(path, st, gl, config, horizon, dt)


def sample_reference(
    path: Path,
    state: np.ndarray,
    goal: np.ndarray,
    config: ReferenceConfig,
    horizon: int,
    dt: float,
) -> Reference:
    """:func:`build_reference` for a caller that has already checked its arguments.

    ``state`` and ``goal`` must be finite float64 arrays of shape (3,), ``horizon >= 1`` an
    ``int`` and ``dt > 0`` finite; nothing is checked here. Same result as
    :func:`build_reference`.
    """
    st, gl = state, goal
    psi_goal = float(gl[2])

    length = float(path.length)
    s0 = min(max(float(path.project(st[:2])), 0.0), length)
    remaining = length - s0
    speed = min(config.v_max, config.k_goal * remaining)
    if horizon <= _PY_HORIZON_MAX and path.segments and hasattr(path, "sample_floats"):
        return _sample_floats(path, st, psi_goal, config, horizon, dt, length, s0, speed)

    s = _steps(horizon) * (speed * dt)  # a fresh array
    s += s0
    np.minimum(s, length, out=s)
    points, tangent = path.sample(s)
    tangent = np.asarray(tangent, dtype=np.float64)

    blend_distance = config.heading_blend_distance
    if blend_distance > 0.0 and float(s[-1]) <= length - blend_distance:
        # No sample in the blend zone (w = 0): psi = psi_g - wrap(psi_g - theta) is theta up to
        # a multiple of 2 pi, which the unwrap below removes anyway.
        psi = tangent
    else:
        blend = _blend_weight(length - s, blend_distance)
        # Written as psi_g - (1 - w) * error so that w == 1 gives psi_g exactly (no round-off).
        psi = psi_goal - (1.0 - blend) * wrap_angle(psi_goal - tangent)
    states = np.empty((horizon + 1, 3))
    states[:, :2] = points
    # Unwrap: consecutive samples differ by far less than pi, so wrapping the steps and summing
    # them gives the continuous sequence; then the branch nearest the robot heading.
    first = float(psi[0])
    first += _TWO_PI * round((float(st[2]) - first) / _TWO_PI)
    step = psi[1:] - psi[:-1]  # contiguous scratch for the wrapped steps
    step += math.pi
    np.mod(step, _TWO_PI, out=step)
    step -= math.pi
    np.add.accumulate(step, out=step)  # the cumulative sum
    states[0, 2] = 0.0 + first  # (0.0 + first: -0.0 becomes +0.0 as in a shifted sum)
    np.add(step, first, out=states[1:, 2])
    states.flags.writeable = False
    s.flags.writeable = False
    return Reference(states=states, speed=float(speed), s0=s0, s=s)


def _sample_floats(path: Path, st: np.ndarray, psi_goal: float, config: ReferenceConfig,
                   horizon: int, dt: float, length: float, s0: float, speed: float
                   ) -> Reference:
    """The rest of :func:`sample_reference` on Python floats (a short horizon: numpy's
    per-call overhead would dominate). Every step is the numpy path's elementwise operation in
    the same order (``%`` is ``np.mod``'s floor modulo; ``np.add.accumulate`` is a sequential
    sum), so the result is the same bit for bit."""
    c = speed * dt
    s = [min(float(k) * c + s0, length) for k in range(horizon + 1)]
    xy, heads = path.sample_floats(s)
    blend_distance = config.heading_blend_distance
    pi, two_pi = math.pi, _TWO_PI
    if blend_distance > 0.0 and s[-1] <= length - blend_distance:
        psi = heads  # no sample in the blend zone (see sample_reference)
    else:
        psi = []
        for sk, h in zip(s, heads):
            d = length - sk
            if blend_distance <= 0.0:
                w = 1.0 if d <= 0.0 else 0.0
            else:
                t = min(max(1.0 - d / blend_distance, 0.0), 1.0)
                w = t * t * (3.0 - 2.0 * t)
            err = (psi_goal - h + pi) % two_pi - pi  # wrap_angle, [-pi, pi)
            if err >= pi:
                err -= two_pi
            psi.append(psi_goal - (1.0 - w) * err)
    first = psi[0]
    first += two_pi * round((float(st[2]) - first) / two_pi)
    flat = [xy[0], xy[1], 0.0 + first]
    acc = 0.0
    prev = psi[0]
    for k in range(1, horizon + 1):
        cur = psi[k]
        step = (cur - prev + pi) % two_pi - pi
        acc = step if k == 1 else acc + step
        prev = cur
        flat += (xy[2 * k], xy[2 * k + 1], acc + first)
    states = np.array(flat, dtype=np.float64).reshape(horizon + 1, 3)
    s_arr = np.array(s, dtype=np.float64)
    states.flags.writeable = False
    s_arr.flags.writeable = False
    return Reference(states=states, speed=float(speed), s0=s0, s=s_arr)


def _steps(horizon: int) -> np.ndarray:
    """``arange(horizon + 1)`` as float64, cached and read-only (do not write into it)."""
    base = _STEPS.get(horizon)
    if base is None:
        base = _STEPS[horizon] = np.arange(horizon + 1, dtype=np.float64)
        base.flags.writeable = False
    return base


def _blend_weight(distance_to_end: np.ndarray, blend_distance: float) -> np.ndarray:
    """Smoothstep weight: 0 more than ``blend_distance`` before the path end, 1 at the end.

    ``3 t^2 - 2 t^3`` with ``t = 1 - d / D`` has zero slope at both ends, so the heading reference
    has no kink where the blend starts or where it reaches the goal heading.
    """
    if blend_distance <= 0.0:
        return (distance_to_end <= 0.0).astype(np.float64)
    t = np.minimum(np.maximum(1.0 - distance_to_end / blend_distance, 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)
