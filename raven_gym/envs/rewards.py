"""Reward functions, exactly the paper's two tables.

Every function returns ``(reward, terms)`` where ``terms`` maps ``"reward_<name>"`` to the
*weighted* contribution of each term; the contributions sum to the reward (up to float
rounding), and the environments merge ``terms`` into ``info``.

Quantities are computed from the true (clean) state. With ``decimation`` control ticks per
environment step, the per-tick terms (time, path, collision, penetration) are summed over the
ticks of the step; with the default ``decimation=1`` this is the paper's per-tick reward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from raven_gym.config import DirectNavRewardConfig, RavenRewardConfig


@dataclass
class StepAccumulator:
    """Per-tick quantities summed over the control ticks of one environment step.

    Attributes:
        ticks: number of control ticks.
        path: sum of ||p_t - p_{t-1}|| [m].
        collision: sum over ticks of the number of keep-out circles the robot is inside.
        penetration: sum over ticks of sum_i max(0, r_pen - ||p_t - o_i||) [m].
    """

    ticks: int = 0
    path: float = 0.0
    collision: float = 0.0
    penetration: float = 0.0

    def clear(self) -> None:
        self.ticks = 0
        self.path = 0.0
        self.collision = 0.0
        self.penetration = 0.0

    def add(self, step_length: float, distances: list[float], r_pen: float) -> None:
        """Add one tick: ``distances`` (K floats) from the robot to each obstacle centre."""
        self.ticks += 1
        self.path += step_length
        for d in distances:
            if d < r_pen:
                self.collision += 1.0
                self.penetration += r_pen - d


def raven_reward(
    w: RavenRewardConfig,
    acc: StepAccumulator,
    radii: np.ndarray,
    prev_radii: np.ndarray,
    success: bool,
    fell: bool,
    max_penetration_gain: float = 0.0,
) -> tuple[float, dict[str, float]]:
    """RAVEN meta-policy reward (paper Table "raven_reward").

    r = w_time * 1 + w_path * ||p_t - p_{t-1}|| + w_col * sum_i 1{d_i < r_pen}
        + w_inside * sum_i max(0, r_pen - d_i) + w_ar * sum_i (r_{t,i} - r_{t-1,i})^2
        + R_succ * 1{success} + R_fall * 1{fall} + w_P * (P_t - P_{t-1})

    The last term is not the paper's (``w.max_penetration``, 0 by default, then absent):
    ``max_penetration_gain`` = P_t - P_{t-1}, the growth of the episode's max penetration P
    (:mod:`raven_gym.metrics`) over the step, so that its sum over an episode is w_P * P, the
    evaluation's penetration metric itself.
    """
    dr = radii - prev_radii
    terms = {
        "reward_time": w.time * acc.ticks,
        "reward_path": w.path * acc.path,
        "reward_collision": w.collision * acc.collision,
        "reward_penetration": w.penetration * acc.penetration,
        "reward_action_rate": w.action_rate * float(dr @ dr),
        "reward_success": w.success if success else 0.0,
        "reward_fall": w.fall if fell else 0.0,
    }
    if w.max_penetration:
        terms["reward_max_penetration"] = w.max_penetration * max_penetration_gain
    return float(sum(terms.values())), terms


def direct_nav_reward(
    w: DirectNavRewardConfig,
    acc: StepAccumulator,
    pose: np.ndarray,
    prev_pose: np.ndarray,
    goal: np.ndarray,
    command: np.ndarray,
    prev_command: np.ndarray,
    success: bool,
    fell: bool,
    geodesic: tuple[float, float] | None = None,
) -> tuple[float, dict[str, float]]:
    """End-to-end baseline reward (paper Table "reward_direct").

    With d_t = ||p_t - g||:
    r = s_pos d_t + s_yaw |wrap(psi_t - psi_g)| + s_col sum_i 1{..} + s_inside sum_i max(0, ..)
        + s_prog (d_{t-1} - d_t) + s_smooth ||u_t - u_{t-1}||^2
        + s_fwd (p_t - p_{t-1})^T (g - p_t)/||g - p_t|| + s_time + s_succ 1{success}
        + s_fall 1{fall}
    ``p_{t-1}`` is the position at the start of the environment step. With a nonzero
    ``w.geodesic_progress`` (not the paper's), ``geodesic = (D_{t-1}, D_t)``, the free-space
    shortest-path distances to the goal, adds ``reward_geodesic_progress`` =
    ``w.geodesic_progress (D_{t-1} - D_t)``.
    """
    x, y, psi = pose.tolist()
    px, py = float(prev_pose[0]), float(prev_pose[1])
    gx, gy, gpsi = goal.tolist()
    tx, ty = gx - x, gy - y
    d = math.hypot(tx, ty)
    d_prev = math.hypot(gx - px, gy - py)
    yaw_err = abs((psi - gpsi + math.pi) % (2.0 * math.pi) - math.pi)
    forward = ((x - px) * tx + (y - py) * ty) / d if d > 1e-9 else 0.0
    du = (command - prev_command).tolist()
    smooth = du[0] * du[0] + du[1] * du[1] + du[2] * du[2]
    terms = {
        "reward_position": w.position * d,
        "reward_yaw": w.yaw * yaw_err,
        "reward_collision": w.collision * acc.collision,
        "reward_penetration": w.penetration * acc.penetration,
        "reward_progress": w.progress * (d_prev - d),
        "reward_smoothness": w.smoothness * smooth,
        "reward_forward": w.forward * forward,
        "reward_time": w.time * acc.ticks,
        "reward_success": w.success if success else 0.0,
        "reward_fall": w.fall if fell else 0.0,
    }
    if w.geodesic_progress:
        if geodesic is None:
            raise ValueError("geodesic_progress needs geodesic=(D_prev, D_now)")
        terms["reward_geodesic_progress"] = w.geodesic_progress * (geodesic[0] - geodesic[1])
    return float(sum(terms.values())), terms
