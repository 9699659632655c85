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
    ..+3H        3H     only with ``ObservationConfig.pose_history`` H > 0: for j = 1..H
                        the pose observed j env steps ago in the body frame of the
                        pose observed now, R(psi)^T (p_j - p), wrap(psi_j - psi)
    ..+3C        3C     only with ``ObservationConfig.command_history`` C > 0: for
                        j = 1..C the ``previous command`` field of the observation
                        j env steps ago (zeros before the episode's first steps)
    ..+2K        2K     only with moving obstacles (``ScenarioConfig.obstacle_motion``
                        not ``"static"``): the estimated obstacle velocities B,
                        R(psi)^T v_j (world velocities turned into the body frame)
    ===========  =====  ===================================================

The actor sees it computed from the noisy/delayed estimate; the critic sees
``[actor, same vector from the clean state]`` and, under a robustness profile with
``critic_draw``, the episode's draw after them (``RobustProfile.draw_names``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from raven_gym._angles import wrap_scalar


def nav_obs_dim(num_obstacles: int, meta: bool, pose_history: int = 0,
                command_history: int = 0, obstacle_velocities: bool = False) -> int:
    """Actor observation dimension: 15 + 4K (DirectNav) or 15 + 5K (RavenMeta), plus 3H with
    ``pose_history`` H, 3C with ``command_history`` C and 2K with ``obstacle_velocities``."""
    return (15 + (5 if meta else 4) * num_obstacles + 3 * int(pose_history)
            + 3 * int(command_history) + (2 * num_obstacles if obstacle_velocities else 0))


def actor_fields(num_obstacles: int, meta: bool, pose_history: int = 0,
                 command_history: int = 0, obstacle_velocities: bool = False
                 ) -> dict[str, slice]:
    """The named slices of the actor vector (the table above), in order: ``robot_pose_world``,
    ``goal_pose_world``, ``goal_pose_body``, ``obstacles_world``, ``obstacles_body``,
    ``previous_command``, for ``RavenMeta-v0`` (``meta``) ``previous_action``, with
    ``pose_history`` H > 0 ``pose_history``, with ``command_history`` C > 0
    ``command_history`` and with moving obstacles ``obstacle_velocities``."""
    k = int(num_obstacles)
    sizes = [("robot_pose_world", 4), ("goal_pose_world", 4), ("goal_pose_body", 4),
             ("obstacles_world", 2 * k), ("obstacles_body", 2 * k), ("previous_command", 3)]
    if meta:
        sizes.append(("previous_action", k))
    if pose_history:
        sizes.append(("pose_history", 3 * int(pose_history)))
    if command_history:
        sizes.append(("command_history", 3 * int(command_history)))
    if obstacle_velocities:
        sizes.append(("obstacle_velocities", 2 * k))
    out, start = {}, 0
    for name, size in sizes:
        out[name] = slice(start, start + size)
        start += size
    return out


def indices_of(names: list[str] | tuple[str, ...], fields: Mapping[str, slice]) -> list[int]:
    """The indices of the named ``fields`` (a layout from :func:`actor_fields`), sorted and
    unique; plain ints pass through. Raises ``ValueError`` naming an unknown field and listing
    the known ones."""
    out: list[int] = []
    for name in names:
        if isinstance(name, str):
            if name not in fields:
                raise ValueError(
                    f"unknown observation field {name!r}; fields: {sorted(fields)}")
            out.extend(range(fields[name].start, fields[name].stop))
        elif isinstance(name, (int, np.integer)) and not isinstance(name, bool):
            out.append(int(name))
        else:
            raise ValueError(f"observation fields are names or indices, got {name!r}")
    return sorted(set(out))


def field_indices(names: list[str] | tuple[str, ...], num_obstacles: int, meta: bool,
                  pose_history: int = 0, command_history: int = 0) -> list[int]:
    """:func:`indices_of` the named fields in the layout of :func:`actor_fields`."""
    return indices_of(names, actor_fields(num_obstacles, meta, pose_history, command_history))


def env_actor_fields(env_id: str, env_kwargs: Mapping[str, Any]) -> dict[str, slice]:
    """:func:`actor_fields` of ``gym.make(env_id, **env_kwargs)``: its obstacle count and pose
    history are read from a probe env (closed again), and ``RavenMeta`` ids have the meta
    layout."""
    probe = gym.make(env_id, **dict(env_kwargs))
    try:
        u = probe.unwrapped
        k = int(u.num_obstacles)
        h = int(u.observation_config.pose_history)
        c = int(u.observation_config.command_history)
        moving = bool(u.moving_obstacles)
    finally:
        probe.close()
    return actor_fields(k, meta=env_id.startswith("RavenMeta"), pose_history=h,
                        command_history=c, obstacle_velocities=moving)


def env_field_indices(env_id: str, env_kwargs: Mapping[str, Any],
                      names: list[str] | tuple[str, ...]) -> list[int]:
    """:func:`indices_of` the named fields of ``gym.make(env_id, **env_kwargs)``
    (:func:`env_actor_fields`)."""
    return indices_of(list(names), env_actor_fields(env_id, env_kwargs))


def obstacle_items(fields: Mapping[str, slice]) -> list[list[int]]:
    """Per-obstacle index groups of an actor layout (:func:`actor_fields`): for obstacle i its
    world centre, body-frame centre and (RavenMeta) previous meta action a_{t-1,i}, i.e. the
    entries that follow obstacle i when the obstacles are permuted (the policy's
    ``actor_items``), and with moving obstacles its velocity."""
    k = (fields["obstacles_world"].stop - fields["obstacles_world"].start) // 2
    w, b = fields["obstacles_world"].start, fields["obstacles_body"].start
    groups = [[w + 2 * i, w + 2 * i + 1, b + 2 * i, b + 2 * i + 1] for i in range(k)]
    if "previous_action" in fields:
        for i in range(k):
            groups[i].append(fields["previous_action"].start + i)
    if "obstacle_velocities" in fields:
        v = fields["obstacle_velocities"].start
        for i in range(k):
            groups[i] += [v + 2 * i, v + 2 * i + 1]
    return groups


def velocity_features(psi: float, velocities: Any) -> list[float]:
    """The ``obstacle_velocities`` field: every world velocity (vx, vy) of ``velocities``
    turned into the body frame of heading ``psi``, ``R(psi)^T v``."""
    c, s = math.cos(psi), math.sin(psi)
    out: list[float] = []
    for vx, vy in velocities:
        out += (c * vx + s * vy, -s * vx + c * vy)
    return out


def pose_history_features(pose: tuple[float, float, float],
                          history: Any) -> list[float]:
    """The ``pose_history`` field: for every past pose (x_j, y_j, psi_j) in ``history`` (most
    recent first), ``R(psi)^T (p_j - p)`` and ``wrap(psi_j - psi)`` for the current ``pose``."""
    x, y, psi = pose
    c, s = math.cos(psi), math.sin(psi)
    out: list[float] = []
    for xj, yj, psij in history:
        dx, dy = xj - x, yj - y
        out += (c * dx + s * dy, -s * dx + c * dy, wrap_scalar(psij - psi))
    return out


def nav_features(
    pose: np.ndarray,
    goal: np.ndarray,
    centers: np.ndarray,
    prev_command: np.ndarray,
    prev_action: np.ndarray | None = None,
) -> list[float]:
    """The observation vector (length ``nav_obs_dim``) as a list of floats.

    Args:
        pose: (3,) robot pose (x [m], y [m], psi [rad]).
        goal: (3,) goal pose.
        centers: (K, 2) obstacle centres [m].
        prev_command: (3,) previous velocity command (vx, vy, wz).
        prev_action: (K,) previous meta action, RavenMeta only.
    """
    # Plain floats: with K ~ 3 this is several times faster than numpy's per-call overhead.
    x, y, psi = pose.tolist()
    c, s = math.cos(psi), math.sin(psi)
    gx, gy, gpsi = goal.tolist()
    dx, dy = gx - x, gy - y
    dpsi = gpsi - psi
    v = [
        x, y, s, c,
        gx, gy, math.sin(gpsi), math.cos(gpsi),
        c * dx + s * dy, -s * dx + c * dy, math.sin(dpsi), math.cos(dpsi),
    ]  # fmt: skip
    flat = centers.ravel().tolist()
    v += flat
    for i in range(0, len(flat), 2):
        ox, oy = flat[i] - x, flat[i + 1] - y
        v.append(c * ox + s * oy)
        v.append(-s * ox + c * oy)
    v += prev_command.tolist()
    if prev_action is not None:
        v += prev_action.tolist()
    return v
