"""The locomotion interface: body-velocity command -> motion of the T1 in MuJoCo.

Every backend (``base``: planar mount + velocity servos; ``legged``: the free-floating 23-DoF
T1 driven by a joint-level walking policy, see :mod:`raven_gym.robot.legged`) implements
:class:`Locomotion`. The environment core only talks to this interface:

    loco = make_locomotion(LocomotionConfig(), num_obstacles=3)
    loco.set_obstacles(centers)            # (K, 2) world [m]
    loco.set_goal(goal_pose)               # (3,) x [m], y [m], psi [rad]
    loco.reset(start_pose, rng)            # at rest, command 0, gait phase 0
    for _ in range(n):
        loco.set_command(u)                # (3,) body frame vx [m/s], vy [m/s], wz [rad/s]
        loco.step()                        # one control tick = ctrl_dt / sim_dt physics steps
        pose, vel = loco.base_pose(), loco.base_velocity()
        if loco.fallen: ...

Rates: ``ctrl_dt`` (0.02 s) per :meth:`Locomotion.step`, ``sim_dt`` (0.002 s) per physics step.
All randomness comes from the generator given to :meth:`Locomotion.reset`.

:class:`SceneLocomotion` is the shared partial implementation over the MuJoCo scene of
``scene.py`` (obstacle / goal placement, contact-based fall detection, input validation); a
backend adds its command handling and its ``step``.

Backends are found by name in one registry: :func:`register_locomotion` adds one (from any
package), :func:`registered_backends` lists them, and ``LocomotionConfig(backend=name)`` or the
environments' ``locomotion=name`` argument selects one::

    class SlowBase(BaseLocomotion): ...
    register_locomotion("slow", SlowBase)        # factory(config, num_obstacles)
    env = gymnasium.make("DirectNav-v0", locomotion="slow")
"""

from __future__ import annotations

import abc
import importlib
import math
from collections.abc import Callable, Mapping

import mujoco
import numpy as np

from raven_gym._angles import wrap_scalar as wrap_angle
from raven_gym._validation import require_array, require_int
from raven_gym.config import LocomotionConfig
from raven_gym.robot import constants as c
from raven_gym.robot.scene import Scene, build_scene

TWO_PI = 2.0 * np.pi

# MuJoCo warnings that mean the physics state was unstable (and reset by MuJoCo).
_WARNING_NAMES = tuple(
    (int(getattr(mujoco.mjtWarning, f"mjWARN_{n}")), n) for n in ("BADQPOS", "BADQVEL", "BADQACC")
)


class Locomotion(abc.ABC):
    """Abstract locomotion backend.

    Attributes:
        config: the backend's :class:`~raven_gym.config.LocomotionConfig`.
        model: the backend's own compiled ``MjModel`` (scene with K obstacles).
        data: the ``MjData`` it steps.
        ctrl_dt: control tick [s] (one :meth:`step`).
        sim_dt: physics step [s].
        num_obstacles: K.
    """

    config: LocomotionConfig
    model: mujoco.MjModel
    data: mujoco.MjData
    ctrl_dt: float
    sim_dt: float
    num_obstacles: int

    @abc.abstractmethod
    def set_obstacles(self, centers: np.ndarray) -> None:
        """Move the K obstacle cylinders to ``centers`` (K, 2) world x, y [m] (no recompile)."""

    def move_obstacles(self, centers: list) -> None:
        """Moving obstacles, once per control tick before :meth:`step`: the K centres
        ``centers`` (K pairs of floats, world x, y [m], trusted) take effect at the next
        physics step. The default is :meth:`set_obstacles`; scene backends write the mocap
        positions alone (no ``mj_forward``)."""
        self.set_obstacles(np.array(centers, dtype=np.float64).reshape(-1, 2))

    @abc.abstractmethod
    def set_goal(self, pose: np.ndarray) -> None:
        """Move the goal marker to ``pose`` (3,) = x [m], y [m], psi [rad] (visual only)."""

    @abc.abstractmethod
    def reset(self, pose: np.ndarray, rng: np.random.Generator) -> None:
        """Put the base at ``pose`` (3,) = x, y, psi, at rest; command 0; gait phase 0.

        ``rng`` is the only source of randomness until the next reset (velocity noise, ...).
        Clears the fall latch. Obstacles and goal keep their last positions.
        """

    @abc.abstractmethod
    def set_command(self, command: np.ndarray) -> None:
        """Set the body-frame velocity command (3,) = vx [m/s], vy [m/s], wz [rad/s].

        Held until the next call.
        """

    @abc.abstractmethod
    def step(self) -> None:
        """Advance one control tick (``ctrl_dt / sim_dt`` physics substeps)."""

    @abc.abstractmethod
    def base_pose(self) -> np.ndarray:
        """(3,) fresh array: x [m], y [m], psi [rad] wrapped to [-pi, pi) of the Trunk origin."""

    @abc.abstractmethod
    def base_velocity(self) -> np.ndarray:
        """(3,) fresh array: actual body-frame vx [m/s], vy [m/s], wz [rad/s] of the Trunk."""

    @property
    @abc.abstractmethod
    def time(self) -> float:
        """Simulation time since reset [s]."""

    @property
    @abc.abstractmethod
    def fallen(self) -> bool:
        """True once the robot fell (touched an obstacle; legged: also height/orientation).

        Latched until :meth:`reset`.
        """

    @property
    @abc.abstractmethod
    def obstacle_contact(self) -> bool:
        """True if a robot geom touches an obstacle geom after the last tick."""

    @property
    def fall_reason(self) -> str | None:
        """Why the robot fell (``None`` while it has not): ``"obstacle"`` by default; a backend
        with more ways to fall (``legged``: ``"tipped"``, ``"low"``, ``"policy"``, ``"physics"``)
        overrides this."""
        return "obstacle" if self.fallen else None

    def physics_warnings(self) -> tuple[str, ...]:
        """Names of simulator warnings since the last reset (none by default)."""
        return ()

    #: Names of the parameters :meth:`set_dynamics` takes (none by default).
    dynamics_names: tuple[str, ...] = ()

    def set_dynamics(self, params: Mapping[str, float]) -> None:
        """Change the response of the locomotion for the episodes to come (a robustness
        profile's draw; call it before :meth:`reset`). ``params`` must hold exactly
        :attr:`dynamics_names`; a backend without randomisable dynamics takes only ``{}``."""
        if set(params) != set(self.dynamics_names):
            raise ValueError(
                f"{type(self).__name__}.set_dynamics takes exactly {list(self.dynamics_names)}, "
                f"got {sorted(params)}"
            )


class SceneLocomotion(Locomotion):
    """Shared implementation over the ``scene.py`` world: obstacles, goal, contacts, validation,
    and the slew-limited body-velocity command.

    Subclasses implement :meth:`reset`, :meth:`step`, :meth:`base_pose`, :meth:`base_velocity`;
    they call :meth:`_slew` at the start of a tick, :meth:`_update_contacts` after its physics
    and :meth:`_reset_common` inside ``reset``. ``mount`` is the scene's mount (``"planar"`` or
    ``"free"``, see ``raven_gym.robot.scene``).

    Instances hold MuJoCo buffers and views into them; they cannot be copied or pickled (a
    copy would step its own data while the views still pointed at the original's). Build a new
    backend instead.
    """

    def __init__(self, config: LocomotionConfig, num_obstacles: int, mount: str) -> None:
        if not isinstance(config, LocomotionConfig):
            raise ValueError(f"config must be a LocomotionConfig, got {type(config).__name__}")
        k = require_int("num_obstacles", num_obstacles, minimum=0)
        self.config = config
        self.num_obstacles = k
        self.scene: Scene = build_scene(
            k,
            mount,
            obstacle_radius=config.obstacle_radius,
            obstacle_height=config.obstacle_height,
            standing_height=config.standing_height,
        )
        self.model = self.scene.model
        self.model.opt.timestep = config.sim_dt
        self.data = mujoco.MjData(self.model)
        self.sim_dt = float(config.sim_dt)
        self.ctrl_dt = float(config.ctrl_dt)
        self.n_substeps = config.n_substeps
        self.ids = self.scene.ids
        self._key_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, c.HOME_KEYFRAME)
        # Masks over geoms: a contact counts as an obstacle contact if it pairs the two sets.
        self._is_obstacle_geom = np.zeros(self.model.ngeom, dtype=bool)
        self._is_obstacle_geom[self.ids.obstacle_geoms] = True
        self._is_robot_geom = np.zeros(self.model.ngeom, dtype=bool)
        self._is_robot_geom[self.ids.robot_geoms] = True
        self._obstacle_xyz = np.zeros((k, 3))
        self._obstacle_xyz[:, :2] = self.data.mocap_pos[self.ids.obstacle_mocap, :2]
        self._goal_pos = np.zeros(3)
        self._goal_quat = np.array([1.0, 0.0, 0.0, 0.0])
        self._fallen = False
        self._contact = False
        # Warning counters of self.data, fetched once (each lookup builds a wrapper object).
        self._warning_stats = tuple((self.data.warning[i], name) for i, name in _WARNING_NAMES)
        # Per-axis (vx, vy, wz) held command u and slewed command s as float tuples (scalar
        # Python arithmetic on three axes is cheaper than numpy calls on 3-vectors), and the
        # per-tick slew limit A_i h (A = accel_max, h = ctrl_dt).
        self._command_tuple = (0.0, 0.0, 0.0)
        self._slewed_tuple = (0.0, 0.0, 0.0)
        self._slew_limit = tuple(float(a) * self.ctrl_dt for a in config.accel_max)

    # -- obstacles and goal ---------------------------------------------------------------

    def set_obstacles(self, centers: np.ndarray) -> None:
        arr = require_array("centers", centers, (self.num_obstacles, 2))
        self._obstacle_xyz[:, :2] = arr
        self._apply_markers()
        mujoco.mj_forward(self.model, self.data)

    def move_obstacles(self, centers: list) -> None:
        xyz = self._obstacle_xyz
        for j, (cx, cy) in enumerate(centers):
            xyz[j, 0], xyz[j, 1] = cx, cy
        self.data.mocap_pos[self.ids.obstacle_mocap] = xyz

    def set_goal(self, pose: np.ndarray) -> None:
        p = require_array("pose", pose, (3,))
        self._goal_pos[:2] = p[:2]
        half = 0.5 * p[2]
        self._goal_quat[:] = (np.cos(half), 0.0, 0.0, np.sin(half))
        self._apply_markers()
        mujoco.mj_forward(self.model, self.data)

    def obstacle_centers(self) -> np.ndarray:
        """(K, 2) fresh array of the obstacle centres currently in the scene [m]."""
        return self._obstacle_xyz[:, :2].copy()

    def _apply_markers(self) -> None:
        self.data.mocap_pos[self.ids.obstacle_mocap] = self._obstacle_xyz
        self.data.mocap_pos[self.ids.goal_mocap] = self._goal_pos
        self.data.mocap_quat[self.ids.goal_mocap] = self._goal_quat

    # -- common state -----------------------------------------------------------------------

    def _reset_common(self) -> None:
        """Home keyframe (limbs, ctrl, act = 0), markers re-applied, latches cleared, command
        and slewed command 0."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self._key_id)
        self._apply_markers()
        self._fallen = False
        self._contact = False
        self._command_tuple = (0.0, 0.0, 0.0)
        self._slewed_tuple = (0.0, 0.0, 0.0)

    # -- command --------------------------------------------------------------------------

    def set_command(self, command: np.ndarray) -> None:
        if type(command) is np.ndarray and command.shape == (3,):
            # Per-tick fast path: three Python floats, checked with math.isfinite.
            u = command.tolist()
            if math.isfinite(u[0]) and math.isfinite(u[1]) and math.isfinite(u[2]):
                self._command_tuple = (float(u[0]), float(u[1]), float(u[2]))
                return
        u = require_array("command", command, (3,))
        self._command_tuple = (float(u[0]), float(u[1]), float(u[2]))

    def _slew(self) -> tuple[float, float, float]:
        """Advance the slewed command one tick and return it (Booster's deploy code)::

            s_k = s_{k-1} + clip(u_k - s_{k-1}, -A_i h, +A_i h)   per axis i
        """
        u0, u1, u2 = self._command_tuple
        s0, s1, s2 = self._slewed_tuple
        d0, d1, d2 = self._slew_limit
        s = (
            s0 + min(d0, max(-d0, u0 - s0)),
            s1 + min(d1, max(-d1, u1 - s1)),
            s2 + min(d2, max(-d2, u2 - s2)),
        )
        self._slewed_tuple = s
        return s

    @property
    def command(self) -> np.ndarray:
        """(3,) fresh copy of the held command u (vx, vy, wz)."""
        return np.array(self._command_tuple)

    @property
    def slewed_command(self) -> np.ndarray:
        """(3,) fresh copy of the slew-limited command s of the last tick."""
        return np.array(self._slewed_tuple)

    def _update_contacts(self) -> None:
        """Evaluate robot-obstacle contact from ``data.contact`` and latch the fall flag."""
        ncon = self.data.ncon
        if ncon == 0:
            self._contact = False
            return
        geom = self.data.contact.geom[:ncon]
        g1, g2 = geom[:, 0], geom[:, 1]
        hit = (self._is_obstacle_geom[g1] & self._is_robot_geom[g2]) | (
            self._is_obstacle_geom[g2] & self._is_robot_geom[g1]
        )
        self._contact = bool(hit.any())
        if self._contact:
            self._fallen = True

    @property
    def time(self) -> float:
        return float(self.data.time)

    def physics_warnings(self) -> tuple[str, ...]:
        """Names of the MuJoCo warnings raised since the last reset (``"BADQACC"``, ...).

        MuJoCo resets the simulation state itself on an unstable or non-finite state
        (``BADQPOS``, ``BADQVEL``, ``BADQACC``); the environments report these in ``info``.
        """
        stats = self._warning_stats
        if not (stats[0][0].number or stats[1][0].number or stats[2][0].number):
            return ()
        return tuple(name for stat, name in stats if stat.number > 0)

    def __reduce_ex__(self, protocol):  # copy.copy, copy.deepcopy and pickle all use it
        raise TypeError(
            f"{type(self).__name__} cannot be copied or pickled (it holds MuJoCo buffers and "
            f"views into them); build a new one with make_locomotion(config, num_obstacles)"
        )

    @property
    def fallen(self) -> bool:
        return self._fallen

    @property
    def obstacle_contact(self) -> bool:
        return self._contact

    @staticmethod
    def _check_rng(rng: np.random.Generator) -> np.random.Generator:
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        return rng


# ---------------------------------------------------------------------------------------------
# registry
# ---------------------------------------------------------------------------------------------

LocomotionFactory = Callable[[LocomotionConfig, int], Locomotion]

# name -> factory, or "module:attribute" resolved lazily (avoids an import cycle with base.py).
_REGISTRY: dict[str, LocomotionFactory | str] = {
    "base": "raven_gym.robot.planar:BaseLocomotion",
    "legged": "raven_gym.robot.legged.backend:LeggedLocomotion",
}


def register_locomotion(name: str, factory: LocomotionFactory | str) -> None:
    """Register a backend ``name`` -> ``factory(config, num_obstacles)`` (or "module:attr").

    ``factory`` returns a :class:`Locomotion` (a class such as a ``BaseLocomotion`` subclass
    is a factory). Registering an existing name replaces it. The name is then accepted by
    ``LocomotionConfig(backend=name)`` and by the environments' ``locomotion`` argument.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a non-empty string, got {name!r}")
    if not (callable(factory) or (isinstance(factory, str) and factory.count(":") == 1)):
        raise ValueError(
            f"factory must be a callable (config, num_obstacles) -> Locomotion or a "
            f"'module:attribute' string, got {factory!r}"
        )
    _REGISTRY[name] = factory


def require_backend(name: str, backend: str) -> str:
    """``backend`` if it is registered; else ValueError naming ``name`` and listing them all."""
    if backend not in _REGISTRY:
        raise ValueError(
            f"{name} must be one of the registered locomotion backends {registered_backends()} "
            f"(add one with raven_gym.robot.register_locomotion), got {backend!r}"
        )
    return backend


def registered_backends() -> tuple[str, ...]:
    """Names accepted by :func:`make_locomotion`."""
    return tuple(_REGISTRY)


def make_locomotion(config: LocomotionConfig, num_obstacles: int) -> Locomotion:
    """Build the locomotion backend named by ``config.backend`` for K = ``num_obstacles``.

    Raises:
        ValueError: unknown backend (the message lists the registered ones), a config that is
            not a :class:`LocomotionConfig`, or a bad ``num_obstacles``.
    """
    if not isinstance(config, LocomotionConfig):
        raise ValueError(f"config must be a LocomotionConfig, got {type(config).__name__}")
    require_int("num_obstacles", num_obstacles, minimum=0)
    require_backend("config.backend", config.backend)
    entry = _REGISTRY[config.backend]
    if isinstance(entry, str):
        module, attr = entry.split(":")
        entry = getattr(importlib.import_module(module), attr)
        _REGISTRY[config.backend] = entry
    loco = entry(config, num_obstacles)
    if not isinstance(loco, Locomotion):
        raise ValueError(
            f"locomotion backend {config.backend!r} must return a Locomotion, got "
            f"{type(loco).__name__}"
        )
    return loco


__all__ = [
    "Locomotion",
    "LocomotionFactory",
    "SceneLocomotion",
    "make_locomotion",
    "register_locomotion",
    "registered_backends",
    "require_backend",
    "wrap_angle",
]
