"""The tracking reference written with numpy calls on ``Path.project``/``Path.sample`` (the
formulation before it was compiled); an oracle for the tests."""

from __future__ import annotations

import numpy as np

from raven_gym.planning.geometry import wrap_angle

_TWO_PI = 2.0 * np.pi


def numpy_reference(path, state, goal, config, horizon, dt):
    """``(states (N+1, 3), s (N+1,), speed, s0)`` of the reference module's docstring."""
    length = float(path.length)
    s0 = min(max(float(path.project(state[:2])), 0.0), length)
    speed = min(config.v_max, config.k_goal * (length - s0))
    s = np.minimum(np.arange(horizon + 1) * (speed * dt) + s0, length)
    points, tangent = path.sample(s)
    d_blend = config.heading_blend_distance
    if d_blend <= 0.0:
        w = (length - s <= 0.0).astype(float)
    else:
        t = np.clip(1.0 - (length - s) / d_blend, 0.0, 1.0)
        w = t * t * (3.0 - 2.0 * t)
    psi = goal[2] - (1.0 - w) * wrap_angle(goal[2] - tangent)
    psi = np.unwrap(psi)
    psi += _TWO_PI * round((state[2] - psi[0]) / _TWO_PI)
    return np.column_stack([points, psi]), s, speed, s0


__all__ = ["numpy_reference"]
