"""Observation builders (paper Tables "meta_policy_obs" and "obs_direct").

Layout of the actor vector for K obstacles (world frame W, robot body frame B; psi robot
heading, psi_g goal heading, R(psi) the planar rotation):

    ===========  =====  ===================================================
    slice        dim    content
    ===========  =====  ===================================================
    0:4          4      robot pose W: x, y, sin psi, cos psi
    4:8          4      goal pose W: g_x, g_y, sin psi_g, cos psi_g
    8:12         4      goal pose B: R(psi)^T (g - p), sin(psi_g - psi), cos(psi_g - psi)
    12:12+2K     2K     obstacle centres W: o_1x, o_1y, ..., o_Kx, o_Ky
    ..+2K        2K     obstacle centres B: R(psi)^T (o_j - p)
    ..+3         3      previous velocity command (vx, vy, wz), body frame
    ..+K         K      RavenMeta only: previous meta action a_{t-1} in [-1, 1]
    ===========  =====  ===================================================

The actor sees it computed from the noisy/delayed estimate; the critic sees
``[actor, same vector from the clean state]``.
"""

from __future__ import annotations

import math

import numpy as np


def wrap_angle(angle):
    """Wrap an angle (float or array) to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def nav_obs_dim(num_obstacles: int, meta: bool) -> int:
    """Actor observation dimension: 15 + 4K (DirectNav) or 15 + 5K (RavenMeta)."""
    return 15 + (5 if meta else 4) * num_obstacles


def nav_features(
    out: np.ndarray,
    pose: np.ndarray,
    goal: np.ndarray,
    centers: np.ndarray,
    prev_command: np.ndarray,
    prev_action: np.ndarray | None = None,
) -> np.ndarray:
    """Fill ``out`` (float32, length ``nav_obs_dim``) with the observation vector; return it.

    Args:
        out: destination array of shape (15 + 4K,) or (15 + 5K,).
        pose: (3,) robot pose (x [m], y [m], psi [rad]).
        goal: (3,) goal pose.
        centers: (K, 2) obstacle centres [m].
        prev_command: (3,) previous velocity command (vx, vy, wz).
        prev_action: (K,) previous meta action, RavenMeta only.
    """
    x, y, psi = float(pose[0]), float(pose[1]), float(pose[2])
    c, s = math.cos(psi), math.sin(psi)
    gx, gy, gpsi = float(goal[0]), float(goal[1]), float(goal[2])
    dx, dy = gx - x, gy - y
    dpsi = gpsi - psi
    k = centers.shape[0]
    out[0:12] = (
        x, y, s, c,
        gx, gy, math.sin(gpsi), math.cos(gpsi),
        c * dx + s * dy, -s * dx + c * dy, math.sin(dpsi), math.cos(dpsi),
    )  # fmt: skip
    i = 12
    if k:
        out[i : i + 2 * k] = centers.reshape(-1)
        i += 2 * k
        rel = centers - (x, y)
        body = np.empty((k, 2))
        body[:, 0] = c * rel[:, 0] + s * rel[:, 1]
        body[:, 1] = -s * rel[:, 0] + c * rel[:, 1]
        out[i : i + 2 * k] = body.reshape(-1)
        i += 2 * k
    out[i : i + 3] = prev_command
    i += 3
    if prev_action is not None:
        out[i : i + k] = prev_action
    return out
