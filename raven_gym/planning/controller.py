"""DAVG + cf-MPC navigation controller: pose, goal and obstacles in, body velocity out.

Every control tick::

    path      = planner.plan_checked(state, goal, centers, radii)   # DAVG, radii R_j per obstacle
    reference = build_reference(path, state, goal, ref_cfg, N, dt)   # starts at the projection
    result    = mpc.solve(state, reference, centers, mpc_radii, u_prev)  # see collision_radii
    u_prev    = result.command

Collision radii of the MPC (``collision_radii``, reported as ``info["mpc_radii"]``):

* ``"requested"`` (default): the radii passed in, except for an obstacle whose circle contains
  the goal, which keeps the planner's shrunk radius (else the goal would be unreachable).
* ``"planner"``: ``path.radii``, the radii the planner used after shrinking.

Why the default differs from the planner's radii: when the robot slips slightly inside a circle
(locomotion lag, delay, noise), the planner shrinks that obstacle to just exclude the robot;
an MPC constrained by the shrunk radius has no reason to move back out, and as this repeats
every tick the penetration ratchets up (measured: up to 0.11 m in random scenes with the
kinematic T1 model, against <= 0.04 m with the requested radii, whose violated half-planes
push the robot back out through the slack penalty). Nothing here raises for a runtime
failure: planner and MPC report through ``info["plan_status"]`` and ``info["mpc_status"]``.

The paper's MPC baseline is this controller with every radius fixed at 1.0 m:
:meth:`DavgCfMpcController.baseline` builds it, and its :meth:`~DavgCfMpcController.command`
then takes ``radii=None``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from raven_gym._validation import require_array, require_choice, require_int, require_positive
from raven_gym.config import MpcConfig, ReferenceConfig
from raven_gym.planning.cfmpc import CfMpc, MpcResult
from raven_gym.planning.davg import Path, VisibilityGraphPlanner
from raven_gym.planning.reference import Reference, sample_reference

__all__ = ["COLLISION_RADII", "DavgCfMpcController"]

#: Choices of ``DavgCfMpcController(collision_radii=...)``.
COLLISION_RADII = ("requested", "planner")


class DavgCfMpcController:
    """DAVG planner + reference + cf-MPC, with the previous command kept as ``u_prev``.

    Args:
        planner: DAVG planner (default ``VisibilityGraphPlanner()``).
        mpc: cf-MPC (default ``CfMpc(MpcConfig(), num_obstacles, ctrl_dt)``); its
            ``num_obstacles`` and ``ctrl_dt`` must match the arguments below.
        reference: reference parameters (default ``ReferenceConfig()``).
        num_obstacles: K.
        ctrl_dt: control tick [s].
        fixed_radius: if set, the radius [m] of every obstacle when :meth:`command` gets
            ``radii=None`` (the MPC baseline uses 1.0 m).
        collision_radii: which radii the MPC's half-planes use, ``"requested"`` (default) or
            ``"planner"`` (see the module docstring).

    Raises:
        ValueError: on an inconsistent ``mpc`` or a bad argument.
    """

    def __init__(
        self,
        planner: VisibilityGraphPlanner | None = None,
        mpc: CfMpc | None = None,
        reference: ReferenceConfig | None = None,
        num_obstacles: int = 3,
        ctrl_dt: float = 0.02,
        fixed_radius: float | None = None,
        collision_radii: str = "requested",
    ) -> None:
        self.num_obstacles = require_int("num_obstacles", num_obstacles, minimum=0)
        self.ctrl_dt = require_positive("ctrl_dt", ctrl_dt)
        self.planner = VisibilityGraphPlanner() if planner is None else planner
        if mpc is None:
            mpc = CfMpc(MpcConfig(), self.num_obstacles, self.ctrl_dt)
        if not isinstance(mpc, CfMpc):
            raise ValueError(f"mpc must be a CfMpc, got {type(mpc).__name__}")
        if mpc.num_obstacles != self.num_obstacles:
            raise ValueError(
                f"mpc.num_obstacles must equal num_obstacles={self.num_obstacles}, "
                f"got {mpc.num_obstacles}"
            )
        if mpc.ctrl_dt != self.ctrl_dt:
            raise ValueError(f"mpc.ctrl_dt must equal ctrl_dt={self.ctrl_dt}, got {mpc.ctrl_dt}")
        self.mpc = mpc
        self.reference_config = ReferenceConfig() if reference is None else reference
        if not isinstance(self.reference_config, ReferenceConfig):
            raise ValueError(
                f"reference must be a ReferenceConfig, got {type(self.reference_config).__name__}"
            )
        self.fixed_radius = None if fixed_radius is None else require_positive(
            "fixed_radius", fixed_radius)
        self.collision_radii = require_choice("collision_radii", collision_radii, COLLISION_RADII)
        self._u_prev = np.zeros(3)

    @classmethod
    def baseline(cls, radius: float = 1.0, **kwargs: Any) -> DavgCfMpcController:
        """The paper's MPC baseline: DAVG + cf-MPC with every obstacle radius fixed.

        ``kwargs`` go to the constructor (``num_obstacles``, ``ctrl_dt``, ``mpc``, ...). Call
        :meth:`command` with ``radii=None``.
        """
        return cls(fixed_radius=radius, **kwargs)

    @property
    def u_prev(self) -> np.ndarray:
        """(3,) the last command sent (zeros after :meth:`reset`)."""
        return self._u_prev.copy()

    def set_previous_command(self, command: np.ndarray) -> None:
        """Replace ``u_prev`` (the command the rate bounds of the next tick start from) by the
        command actually sent, when something other than this controller chose it (e.g. a
        learned policy it is labelling for)."""
        u = require_array("command", command, shape=(3,))
        self._u_prev = np.array(u, dtype=np.float64)

    def reset(self) -> None:
        """Start of an episode: zero previous command, MPC warm start and plan forgotten."""
        self._u_prev = np.zeros(3)
        self.mpc.reset()

    def command(
        self,
        state: np.ndarray,
        goal: np.ndarray,
        centers: np.ndarray,
        radii: np.ndarray | None = None,
        velocities: np.ndarray | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """One control tick.

        Args:
            state: (3,) estimated robot pose ``(x [m], y [m], psi [rad])``.
            goal: (3,) goal pose.
            centers: (K, 2) obstacle centres [m].
            radii: (K,) planning radii [m]; ``None`` means ``fixed_radius`` for every obstacle.
            velocities: (K, 2) estimated obstacle velocities [m/s] for the MPC's
                constant-velocity prediction (``None``: static obstacles). The planner
                replans every tick around the centres predicted
                ``MpcConfig.planner_lead`` seconds ahead (1 s; 0: where they are now).

        Returns:
            ``(command, info)``: the body-frame command ``(v_x, v_y, w_z)`` (3,) and
            ``info`` with ``plan_status`` (str), ``mpc_status`` (str), ``path``
            (:class:`~raven_gym.planning.davg.Path`), ``reference``
            (:class:`~raven_gym.planning.reference.Reference`) and ``mpc``
            (:class:`~raven_gym.planning.cfmpc.MpcResult`), ``mpc_radii`` (K,) the collision
            radii the MPC used. No timings (determinism).

        Raises:
            ValueError: wrong shape or non-finite input, or ``radii=None`` without
                ``fixed_radius``.
        """
        return self.command_checked(*self._checked_inputs(state, goal, centers, radii),
                                    velocities=self.mpc.check_velocities(velocities))

    def command_checked(
        self, state: np.ndarray, goal: np.ndarray, centers: np.ndarray, radii: np.ndarray,
        velocities: np.ndarray | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """:meth:`command` for a caller that has already checked its inputs (the environment).

        ``state``, ``goal`` (3,), ``centers`` (K, 2) C-contiguous and ``radii`` (K,) >= 0 must be
        finite float64 arrays; they are only read. Nothing is validated. Same result as
        :meth:`command` bit for bit.
        """
        lead = self.mpc.config.planner_lead
        plan_centers = centers
        if velocities is not None and lead > 0.0:  # plan around where they will be soon
            plan_centers = np.ascontiguousarray(centers + lead * velocities)
        path: Path = self.planner.plan_checked(state, goal, plan_centers, radii)
        reference: Reference = sample_reference(
            path, state, goal, self.reference_config, self.mpc.horizon, self.mpc.dt
        )
        if self.collision_radii == "planner" or self.num_obstacles == 0:
            mpc_radii = np.array(path.radii, dtype=np.float64)
        else:
            # K is small: Python floats (math.hypot; it could differ from np.hypot only in
            # the last bit, which matters only for a goal within 1 ulp of a circle).
            gx, gy = goal.item(0), goal.item(1)
            planned = path.radii.tolist()
            # a moving obstacle over the goal will leave it: its circle is kept (the robot
            # waits outside) instead of shrunk to let the robot in beside it
            moving = ([False] * self.num_obstacles if velocities is None
                      else [bool(vx or vy) for vx, vy in velocities.tolist()])
            mpc_radii = np.array([
                planned[j] if math.hypot(cx - gx, cy - gy) < r and not moving[j] else r
                for j, ((cx, cy), r) in enumerate(zip(centers.tolist(), radii.tolist()))
            ])
        # Everything passed on is checked by the caller or built here from checked arrays.
        result: MpcResult = self.mpc.solve_trusted(state, reference.states, centers, mpc_radii,
                                                   self._u_prev, velocities)
        lead = self.mpc.config.command_lookahead
        # The caller's own copy (info["mpc"] keeps the plan); with a lookahead, the plan's
        # input that many MPC steps ahead (MpcConfig.command_lookahead).
        command = (result.inputs[lead] if lead else result.command).copy()
        self._u_prev = command.copy()
        info = {
            "plan_status": path.status,
            "mpc_status": result.status,
            "path": path,
            "reference": reference,
            "mpc": result,
            "mpc_radii": mpc_radii,
        }
        return command, info

    def _checked_inputs(
        self, state: Any, goal: Any, centers: Any, radii: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The four inputs as fresh float64 arrays (``ValueError`` naming a bad argument)."""
        n_k = self.num_obstacles
        state = require_array("state", state, (3,))
        goal = require_array("goal", goal, (3,))
        if n_k == 0 and np.size(centers) == 0:
            centers = np.zeros((0, 2))
        centers = require_array("centers", centers, (n_k, 2))
        if radii is None:
            if self.fixed_radius is None:
                raise ValueError(
                    "radii must be a (K,) array unless the controller has a fixed_radius "
                    "(see DavgCfMpcController.baseline), got None"
                )
            radii = np.full(n_k, self.fixed_radius)
        radii = require_array("radii", radii, (n_k,))
        if n_k and float(radii.min()) < 0.0:
            raise ValueError(f"radii must be >= 0, got {radii.tolist()}")
        return state, goal, centers, radii
