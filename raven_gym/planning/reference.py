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
from numba import njit

from raven_gym._validation import require_array, require_int, require_positive
from raven_gym.config import ReferenceConfig
from raven_gym.planning.davg.path_kernels import project_table, sample_table

if TYPE_CHECKING:  # the planner module is only needed for the type
    from raven_gym.planning.davg import Path

__all__ = ["Reference", "build_reference", "sample_reference"]

_TWO_PI = 2.0 * math.pi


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
        path: planned :class:`~raven_gym.planning.davg.Path` (its segment table, length,
            start and goal are read).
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
    table, starts = path.segment_table
    states, s, speed, s0 = _reference(
        table, starts, float(path.length), path.start.item(0), path.start.item(1),
        path.goal.item(2), state, goal.item(2), float(config.v_max), float(config.k_goal),
        float(config.heading_blend_distance), horizon, dt)
    states.flags.writeable = False
    s.flags.writeable = False
    return Reference(states=states, speed=speed, s0=s0, s=s)


@njit(cache=True)
def _reference(table, starts, length, start_x, start_y, path_heading, state, psi_goal, v_max,
               k_goal, blend_distance, horizon, dt):  # pragma: no cover - compiled
    """``(states (N+1, 3), s (N+1,), v_ref, s_0)`` of the module docstring for a path given by
    its segment table (:attr:`~raven_gym.planning.davg.Path.segment_table`)."""
    pi = math.pi
    s0 = 0.0
    if table.shape[0]:
        s0 = min(max(project_table(table, starts, length, state[0], state[1]), 0.0), length)
    speed = min(v_max, k_goal * (length - s0))
    c = speed * dt
    s = np.empty(horizon + 1)
    for k in range(horizon + 1):
        s[k] = min(k * c + s0, length)
    xy = np.empty((horizon + 1, 2))
    psi = np.empty(horizon + 1)
    sample_table(table, starts, length, s, start_x, start_y, path_heading, xy, psi)
    if not (blend_distance > 0.0 and s[horizon] <= length - blend_distance):
        # Some sample lies in the blend zone: psi = psi_g - (1 - w) wrap(psi_g - theta),
        # written so that w == 1 gives psi_g exactly. (Without one, psi = theta up to a
        # multiple of 2 pi, which the unwrap below removes anyway.)
        for k in range(horizon + 1):
            d = length - s[k]
            if blend_distance <= 0.0:
                w = 1.0 if d <= 0.0 else 0.0
            else:
                t = min(max(1.0 - d / blend_distance, 0.0), 1.0)
                w = t * t * (3.0 - 2.0 * t)
            err = (psi_goal - psi[k] + pi) % _TWO_PI - pi  # wrap_angle, [-pi, pi)
            if err >= pi:
                err -= _TWO_PI
            psi[k] = psi_goal - (1.0 - w) * err
    # Unwrap: consecutive samples differ by far less than pi, so wrapping the steps and summing
    # them gives the continuous sequence; then the branch nearest the robot heading.
    first = psi[0] + _TWO_PI * np.rint((state[2] - psi[0]) / _TWO_PI)
    states = np.empty((horizon + 1, 3))
    states[0, 0], states[0, 1], states[0, 2] = xy[0, 0], xy[0, 1], 0.0 + first
    acc = 0.0
    for k in range(1, horizon + 1):
        acc += (psi[k] - psi[k - 1] + pi) % _TWO_PI - pi
        states[k, 0], states[k, 1], states[k, 2] = xy[k, 0], xy[k, 1], acc + first
    return states, s, speed, s0
