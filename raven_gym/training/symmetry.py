"""The navigation task's symmetries, as data augmentation for the imitation warm start.

A navigation episode looks the same after

* **relabelling the obstacles** (any permutation of the K slots: the planner, the MPC, the
  rewards and the metrics treat obstacles alike), and
* **mirroring the arena** about its centre line y = c_y, about x = c_x, or both (the point
  reflection): the arena, the scenario sampler, the noise, the delay and the reduced-order
  robot are mirror symmetric, and the DAVG planner and cf-MPC are equivariant.

So for a teacher's labelled sample (o, a), (g·o, g·a) is another sample of the same teacher for
every such g (up to the teacher's tie-breaking between equally short paths). A student fitted
on one random g per sample and epoch sees up to 4 · K! times more distinct situations than
were simulated, and learns that the world frame position and the obstacle order do not matter —
what an MLP that gets world coordinates and an arbitrarily ordered obstacle list otherwise has
to learn from data.

Action of a mirror on the observation (layout of :mod:`raven_gym.envs.observations`; a mirror
flips the sense of rotation, so every body-frame lateral coordinate and every yaw quantity
changes sign; both mirrors together are the rotation by π about the centre, which flips none):

    ======================  ================================  ================================
    entry                   mirror y -> 2 c_y - y             mirror x -> 2 c_x - x
    ======================  ================================  ================================
    x, y (robot, goal W)    (x, 2c_y - y)                     (2c_x - x, y)
    sin ψ, cos ψ            (-sin ψ, cos ψ)   (ψ -> -ψ)       (sin ψ, -cos ψ)   (ψ -> π - ψ)
    goal B, obstacle B      (b_x, -b_y)                       (b_x, -b_y)
    sin, cos (ψ_g - ψ)      (-sin, cos)                       (-sin, cos)
    obstacle W              (o_x, 2c_y - o_y)                 (2c_x - o_x, o_y)
    command (v_x, v_y, ω)   (v_x, -v_y, -ω)                   (v_x, -v_y, -ω)
    pose history (d_x,      (d_x, -d_y, -dψ)                  (d_x, -d_y, -dψ)
    d_y, dψ), B
    ======================  ================================  ================================

Actions: ``DirectNav-v0``'s command action maps like the command (a_x, -a_y, -a_ω) (exact when
the v_y and ω limits are symmetric, which :class:`TaskSymmetry` checks); ``RavenMeta-v0``'s
per-obstacle radii and the previous meta action are only permuted. A critic observation
(``[noisy, clean]``) gets the same g in both halves.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th

from raven_gym.envs.observations import nav_obs_dim

__all__ = ["TaskSymmetry"]


class TaskSymmetry:
    """Random symmetries g of the navigation task applied to raw (unnormalised) batches.

    Args:
        num_obstacles: K.
        meta: ``True`` for ``RavenMeta-v0`` (action = K radii), ``False`` for ``DirectNav-v0``
            (action = the 3-vector command).
        arena_center: (c_x, c_y) [m], the centre of the mirrors.
        u_min, u_max: DirectNav's command limits; the v_y and ω limits must be symmetric
            (u_min = -u_max) for the mirrored action to be the mirrored command.
        pose_history: H, the past poses after the paper's entries (``ObservationConfig``);
            their body-frame lateral offsets and heading differences flip under a mirror.
        command_history: C, the past commands at the end of the vector; their v_y and ω flip
            under a mirror.

    Raises:
        ValueError: asymmetric v_y or ω limits for DirectNav.
    """

    def __init__(self, num_obstacles: int, meta: bool, arena_center: tuple[float, float],
                 u_min: Any = None, u_max: Any = None, pose_history: int = 0,
                 command_history: int = 0) -> None:
        self.k = int(num_obstacles)
        self.meta = bool(meta)
        h = int(pose_history)
        c_hist = int(command_history)
        self.dim = nav_obs_dim(self.k, self.meta, h, c_hist)
        self.cx, self.cy = (float(v) for v in arena_center)
        if not self.meta:
            lo, hi = np.asarray(u_min, dtype=float), np.asarray(u_max, dtype=float)
            for i, axis in ((1, "vy"), (2, "wz")):
                if lo[i] != -hi[i]:
                    raise ValueError(
                        f"augmentation needs symmetric {axis} limits (u_min = -u_max), "
                        f"got u_min={lo[i]}, u_max={hi[i]}"
                    )
        k = self.k
        self._wo = 12  # obstacle centres, world frame
        self._bo = 12 + 2 * k  # obstacle centres, body frame
        self._cmd = 12 + 4 * k
        # Entries whose sign flips under either mirror: every body-frame lateral coordinate,
        # the relative yaw's sine, the command's v_y and ω.
        flip = [9, 10, self._cmd + 1, self._cmd + 2]
        flip += [self._bo + 2 * j + 1 for j in range(k)]
        history = self.dim - 3 * h - 3 * c_hist
        flip += [history + 3 * j + c for j in range(h) for c in (1, 2)]
        commands = self.dim - 3 * c_hist
        flip += [commands + 3 * j + c for j in range(c_hist) for c in (1, 2)]
        self._flip = th.tensor(flip)
        # Mirror y: world y's and the headings' sines; mirror x: world x's and the cosines.
        self._world_y = th.tensor([1, 5] + [self._wo + 2 * j + 1 for j in range(k)])
        self._world_x = th.tensor([0, 4] + [self._wo + 2 * j for j in range(k)])
        self._sin_heading = th.tensor([2, 6])
        self._cos_heading = th.tensor([3, 7])

    @classmethod
    def for_env(cls, env: Any) -> TaskSymmetry:
        """The symmetry of a ``RavenMeta-v0`` / ``DirectNav-v0`` instance (any wrapper)."""
        u = env.unwrapped
        if getattr(u, "moving_obstacles", False):
            raise ValueError(
                "symmetry augmentation supports static obstacles only, got obstacle_motion="
                f"{u.scenario_config.obstacle_motion!r} (its velocity field is not mirrored)")
        meta = hasattr(u, "r_min")
        return cls(int(u.num_obstacles), meta, tuple(u.scenario_config.arena_center),
                   None if meta else u.u_min, None if meta else u.u_max,
                   pose_history=int(u.pose_history),
                   command_history=int(u.command_history))

    def sample(self, n: int, gen: th.Generator) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """n random group elements: (mirror_y (n,) bool, mirror_x (n,) bool, perm (n, K))."""
        my = th.rand(n, generator=gen) < 0.5
        mx = th.rand(n, generator=gen) < 0.5
        perm = th.argsort(th.rand(n, self.k, generator=gen), dim=1)
        return my, mx, perm

    def apply_obs(self, obs: th.Tensor, g: tuple[th.Tensor, th.Tensor, th.Tensor]) -> th.Tensor:
        """g·obs for raw observations (n, m·dim): each block of ``dim`` columns (the actor
        vector, or the noisy and clean halves of a critic vector) transformed alike."""
        n, width = obs.shape
        if width % self.dim:
            raise ValueError(
                f"observation width {width} is not a multiple of {self.dim} (a critic with a "
                f"robustness profile's draw appended? its yaw bias would need a mirror too: "
                f"make the env with profile={{..., 'critic_draw': False}} to augment)"
            )
        m = width // self.dim
        my, mx, perm = g
        k = self.k
        # Permutation of the obstacle slots: new slot j holds old obstacle perm[j] (world and
        # body centres, and for RavenMeta the previous meta action).
        idx = th.arange(self.dim).repeat(n, 1)
        for c in (0, 1):
            idx[:, self._wo + c : self._wo + 2 * k : 2] = self._wo + 2 * perm + c
            idx[:, self._bo + c : self._bo + 2 * k : 2] = self._bo + 2 * perm + c
        if self.meta:
            idx[:, self._cmd + 3 : self._cmd + 3 + k] = self._cmd + 3 + perm
        blocks = th.gather(obs.reshape(n, m, self.dim), 2, idx[:, None, :].expand(n, m, self.dim))
        mirror = my ^ mx  # the point reflection (both) is a rotation: no flip
        sign = th.ones(n, 1, self.dim)
        sign[:, :, self._flip] = th.where(mirror, -1.0, 1.0)[:, None, None]
        sign[:, :, self._sin_heading] = th.where(my, -1.0, 1.0)[:, None, None]
        sign[:, :, self._cos_heading] = th.where(mx, -1.0, 1.0)[:, None, None]
        offset = th.zeros(n, 1, self.dim)
        offset[:, :, self._world_y] = th.where(my, 2 * self.cy, 0.0)[:, None, None]
        offset[:, :, self._world_x] = th.where(mx, 2 * self.cx, 0.0)[:, None, None]
        sign[:, :, self._world_y] = th.where(my, -1.0, 1.0)[:, None, None]
        sign[:, :, self._world_x] = th.where(mx, -1.0, 1.0)[:, None, None]
        return (blocks * sign + offset).reshape(n, width)

    def apply_action(self, action: th.Tensor,
                     g: tuple[th.Tensor, th.Tensor, th.Tensor]) -> th.Tensor:
        """g·action: the K radii permuted (RavenMeta), the command mirrored (DirectNav)."""
        my, mx, perm = g
        if self.meta:
            return th.gather(action, 1, perm)
        out = action.clone()
        flip = th.where(my ^ mx, -1.0, 1.0)
        out[:, 1] = out[:, 1] * flip
        out[:, 2] = out[:, 2] * flip
        return out
