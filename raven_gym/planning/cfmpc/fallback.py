"""Plans that do not come from a solver: projection onto the bounds, model rollout, fallbacks.

After a solver failure the MPC reuses the previous plan shifted by the time elapsed (if it is
younger than ``max_plan_age``) or brakes towards zero as fast as the rate bounds allow. Every
returned plan, solved or not, goes through :func:`project_inputs`.
"""

from __future__ import annotations

import math

import numpy as np

from raven_gym.planning.cfmpc import kernels
from raven_gym.planning.cfmpc.problem import QpBuilder, TickData

__all__ = ["brake_plan", "project_inputs", "rollout", "shifted_plan", "violation"]


def project_inputs(builder: QpBuilder, inputs: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
    """``inputs`` (N, 3) made to satisfy the input box and the rate bounds exactly (fresh).

    ``u'_k = clip_box(u_prev + sum_{i<=k} clip(u_i - u_{i-1}, +-du_i))``: clipping the steps
    bounds every step of the unclipped chain, and the box clip is 1-Lipschitz and leaves
    ``u_prev`` (in the box) fixed, so each step of the result is still within its bound. On a
    converged solution this moves the inputs by at most the solver's tolerance.
    """
    return kernels.project_steps(inputs, u_prev, builder.rate_lo, builder.rate_hi,
                                 builder.box)


def rollout(builder: QpBuilder, tick: TickData, inputs: np.ndarray) -> np.ndarray:
    """(N+1, 3) states of the QP's model driven by ``inputs`` (N, 3) from ``tick.x0``."""
    states = np.empty((builder.N + 1, 3))
    states[0] = tick.x0
    np.add(kernels.relative_states(tick.rot, np.ascontiguousarray(inputs, dtype=np.float64),
                                   builder.dt), tick.x0, out=states[1:])
    return states


def violation(tick: TickData, states: np.ndarray) -> np.ndarray:
    """(K,) largest half-plane violation ``max_k (R_j - n_kj . (p_k - o_j))^+`` of ``states``."""
    if tick.normals.shape[1] == 0:
        return np.zeros(0)
    nx, ny = tick.normals.real, tick.normals.imag
    lhs = nx * (states[1:, 0:1] - tick.x0[0]) + ny * (states[1:, 1:2] - tick.x0[1])
    return np.maximum((tick.offsets - lhs).max(axis=0), 0.0)


def shifted_plan(builder: QpBuilder, tick: TickData, plan: np.ndarray, age_s: float
                 ) -> np.ndarray | None:
    """The previous plan ``plan`` (N, 3), computed ``age_s`` seconds ago, shifted to now.

    Shifted by whole MPC steps (the last input repeated) and projected onto the bounds around
    this tick's ``u_prev``; ``None`` if the shift reaches past the horizon.
    """
    shift = math.floor(age_s / builder.dt + 1e-9)
    if shift >= builder.N:
        return None
    shifted = np.concatenate([plan[shift:], np.repeat(plan[-1:], shift, axis=0)])
    return project_inputs(builder, shifted, tick.u_prev)


def brake_plan(builder: QpBuilder, tick: TickData) -> np.ndarray:
    """(N, 3) inputs that move each axis towards zero as fast as the rate bounds allow."""
    mag = np.maximum(np.abs(tick.u_prev) - builder.reach, 0.0)
    return np.sign(tick.u_prev) * mag
