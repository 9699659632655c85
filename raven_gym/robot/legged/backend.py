"""``legged`` locomotion backend: the free-floating 23-DoF T1 walking on its own legs.

Per control tick (``ctrl_dt`` = 0.02 s, :meth:`LeggedLocomotion.step`):

1. **Command slew** (as the ``base`` backend and Booster's deploy code), per axis i::

       s_k = s_{k-1} + clip(u_k - s_{k-1}, -A_i h, +A_i h)        A = accel_max, h = ctrl_dt

2. **Observation** o_k (85,) of the joystick interface (:mod:`.interface`) from the current
   state, the command s_k, the previous action a_{k-1} and the gait phase phi_k.
3. **Policy** a_k = pi(o_k) (23,) in [-1, 1]; joint position targets ctrl = q_home + a_k.
4. **Physics**: ``ctrl_dt / sim_dt`` (10) MuJoCo substeps with the targets held (position
   servos tau = kp (ctrl - q), joint damping, force limits: ``scene.py``, ``"free"`` mount).
5. phi_{k+1} = wrap(phi_k + 2 pi 1.5 Hz h); fall checks.

Falls (latched until :meth:`reset`), :attr:`fall_reason` says which:

* ``"obstacle"``: a robot collision geom touches an obstacle cylinder (the task's fall);
* ``"tipped"``: the Trunk's up axis tilts more than 60 deg from vertical (z-component of the
  Trunk z axis < cos 60 deg = :data:`MIN_UPRIGHT`);
* ``"low"``: the Trunk origin is below :data:`MIN_TRUNK_HEIGHT` = 0.45 m (standing: 0.665 m);
* ``"policy"``: the policy returned a non-finite action (the previous targets are held, the
  physics goes on);
* ``"physics"``: MuJoCo flagged an unstable state (BADQPOS / BADQVEL / BADQACC) and reset it.

Pose and velocity: :meth:`base_pose` is the Trunk origin (x, y) and its heading
psi = atan2(R_10, R_00) (yaw of the Trunk x axis); :meth:`base_velocity` is the Trunk-origin
world velocity rotated into the heading frame (vx forward, vy left) and the world yaw rate.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import mujoco
import numpy as np

from raven_gym._validation import require_array
from raven_gym.config import PROFILE_DYNAMICS, LocomotionConfig
from raven_gym.robot import constants as c
from raven_gym.robot.legged import interface as jf
from raven_gym.robot.legged.policy import Policy, load_policy
from raven_gym.robot.locomotion import SceneLocomotion, wrap_angle

MIN_UPRIGHT = math.cos(math.radians(60.0))  # Trunk up-axis z-component below this: tipped
MIN_TRUNK_HEIGHT = 0.45  # m, Trunk origin below this: fallen
FALL_REASONS = ("obstacle", "tipped", "low", "policy", "physics")


class LeggedLocomotion(SceneLocomotion):
    """The free-floating T1 driven by a joint-level walking policy (joystick interface).

    Args:
        config: :class:`~raven_gym.config.LocomotionConfig`; uses ``sim_dt``, ``ctrl_dt``,
            ``accel_max`` (command slew), ``standing_height`` (initial Trunk height),
            ``obstacle_radius`` / ``obstacle_height`` and ``policy_path`` (``None``: the shipped
            policy; else a ``.npz``, TorchScript or ONNX file in the joystick interface).
        num_obstacles: K.
        policy: optional callable obs (85,) -> action (23,) used instead of ``policy_path``
            (training and tests; its interface is checked like a file's).

    Raises:
        ValueError: a bad config, a missing or malformed policy file (see
            :func:`~raven_gym.robot.legged.policy.load_policy`).
    """

    def __init__(
        self, config: LocomotionConfig, num_obstacles: int, policy: Policy | None = None
    ) -> None:
        super().__init__(config, num_obstacles, mount="free")
        if policy is None:
            self.policy = load_policy(getattr(config, "policy_path", None))
        else:
            if not callable(policy):
                raise ValueError(f"policy must be callable obs -> action, got {policy!r}")
            a = np.asarray(policy(np.zeros(jf.OBS_DIM)), dtype=np.float64)
            if a.size != jf.ACTION_DIM:
                raise ValueError(
                    f"policy must return {jf.ACTION_DIM} joint targets, returned {a.size}"
                )
            self.policy = policy
        ids = self.ids
        if len(ids.joint_qpos) != jf.ACTION_DIM or ids.root_qpos < 0:
            raise ValueError("the free-mount scene must have a free joint and 23 hinges")
        q0, d0 = int(ids.joint_qpos[0]), int(ids.joint_dof[0])
        self._jq = slice(q0, q0 + jf.ACTION_DIM)
        self._jd = slice(d0, d0 + jf.ACTION_DIM)
        self._rq = int(ids.root_qpos)
        self._rd = int(ids.root_dof)
        a0 = int(ids.joint_actuators[0])
        if not np.array_equal(ids.joint_actuators, np.arange(a0, a0 + jf.ACTION_DIM)):
            raise ValueError("joint servos must be contiguous, in JOINT_NAMES order")
        self._act = slice(a0, a0 + jf.ACTION_DIM)
        self.home = c.home_joint_pose()
        self._lo = np.asarray(ids.joint_range[:, 0], dtype=np.float64)
        self._hi = np.asarray(ids.joint_range[:, 1], dtype=np.float64)
        h = self.ctrl_dt
        self._dphi = jf.phase_step(h)
        self._qpos, self._qvel, self._ctrl = self.data.qpos, self.data.qvel, self.data.ctrl
        self._obs = np.zeros(jf.OBS_DIM)
        self._rot = np.zeros(9)
        self._action = np.zeros(jf.ACTION_DIM)
        self._phase = jf.PHASE_START
        self._fall_reason: str | None = None
        self._rng = np.random.default_rng(0)
        # Nominal values that set_dynamics scales (read once from the compiled model).
        m = self.model
        self._floor = int(ids.floor_geom)
        self._trunk = int(ids.trunk_body)
        self._kp0 = m.actuator_gainprm[self._act, 0].copy()
        self._mass0 = float(m.body_mass[self._trunk])
        self._inertia0 = m.body_inertia[self._trunk].copy()
        self._push_speed = 0.0
        self._push_ticks = 0  # 0: no pushes
        self._push_count = 0
        self.reset(np.zeros(3), np.random.default_rng(0))

    # -- interface ------------------------------------------------------------------------

    #: ``set_dynamics`` keys: ``friction`` (the floor's sliding friction; the scene's is 0.6),
    #: ``kp_scale`` (multiplier of the 23 joint servos' stiffness), ``trunk_mass`` (mass added
    #: to the Trunk [kg], its inertia scaled with it), ``push_speed`` [m/s] and
    #: ``push_interval`` [s] (every interval, the Trunk's horizontal velocity changes by
    #: push_speed in a direction uniform in [-pi, pi) drawn from the reset generator).
    dynamics_names = PROFILE_DYNAMICS["legged"]  # what the profile draws for it

    def set_dynamics(self, params: Mapping[str, float]) -> None:
        """Write the floor friction, servo stiffness and trunk mass into this backend's private
        model and arm the pushes (:attr:`dynamics_names`), for the episodes to come."""
        super().set_dynamics(params)
        m = self.model
        friction, scale = float(params["friction"]), float(params["kp_scale"])
        mass = self._mass0 + float(params["trunk_mass"])
        interval, speed = float(params["push_interval"]), float(params["push_speed"])
        for name, v in (("friction", friction), ("kp_scale", scale), ("trunk mass", mass),
                        ("push_interval", interval)):
            if not v > 0.0:
                raise ValueError(f"{name} must be > 0, got {v!r}")
        if not speed >= 0.0:
            raise ValueError(f"push_speed must be >= 0, got {speed!r}")
        m.geom_friction[self._floor, 0] = friction
        kp = self._kp0 * scale
        m.actuator_gainprm[self._act, 0] = kp
        m.actuator_biasprm[self._act, 1] = -kp
        m.body_mass[self._trunk] = mass
        m.body_inertia[self._trunk] = self._inertia0 * (mass / self._mass0)
        mujoco.mj_setConst(m, self.data)
        self._push_speed = speed
        self._push_ticks = max(1, round(interval / self.ctrl_dt)) if speed > 0.0 else 0

    def reset(self, pose: np.ndarray, rng: np.random.Generator) -> None:
        """Home pose at (x, y, psi) = ``pose``, Trunk at ``standing_height``, at rest.

        Command, slewed command and previous action 0, gait phase (0, pi). Deterministic: the
        backend draws no random numbers, except the push directions once ``set_dynamics``
        armed pushes (from ``rng``).
        """
        p = require_array("pose", pose, (3,))
        self._rng = self._check_rng(rng)
        self._reset_common()
        q = self._qpos
        q[self._rq] = p[0]
        q[self._rq + 1] = p[1]
        half = 0.5 * wrap_angle(float(p[2]))
        q[self._rq + 3 : self._rq + 7] = (math.cos(half), 0.0, 0.0, math.sin(half))
        self._ctrl[self._act] = self.home
        self._action[:] = 0.0
        self._phase = jf.PHASE_START
        self._fall_reason = None
        self._push_count = 0
        mujoco.mj_forward(self.model, self.data)

    def step(self) -> None:
        self._slew()
        obs = self._observe()
        action = self.policy(obs)
        if isinstance(action, np.ndarray) and action.shape == (jf.ACTION_DIM,):
            finite = bool(np.isfinite(action).all())
        else:
            action = np.asarray(action, dtype=np.float64).reshape(-1)
            finite = action.shape == (jf.ACTION_DIM,) and bool(np.isfinite(action).all())
        if finite:
            self._action[:] = action
            # ctrl = home + a; MuJoCo clamps it to ctrlrange (= joint range) itself.
            np.add(self.home, self._action, out=self._ctrl[self._act])
        elif self._fall_reason is None:
            self._fall_reason = "policy"  # previous targets held
        if self._push_ticks:
            self._push_count += 1
            if self._push_count >= self._push_ticks:
                self._push_count = 0
                theta = float(self._rng.uniform(-math.pi, math.pi))
                d = self._rd
                self._qvel[d] += self._push_speed * math.cos(theta)
                self._qvel[d + 1] += self._push_speed * math.sin(theta)
        mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)
        pl, pr = self._phase
        dphi = self._dphi
        self._phase = (jf.wrap_phase(pl + dphi), jf.wrap_phase(pr + dphi))
        self._update_contacts()
        self._check_fall()

    def base_pose(self) -> np.ndarray:
        q = self._qpos
        r = self._rq
        w, x, y, z = q[r + 3], q[r + 4], q[r + 5], q[r + 6]
        psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        return np.array([q[r], q[r + 1], wrap_angle(psi)])

    def base_velocity(self) -> np.ndarray:
        v = self._qvel
        q = self._qpos
        r, d = self._rq, self._rd
        w, x, y, z = q[r + 3], q[r + 4], q[r + 5], q[r + 6]
        psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        cs, sn = math.cos(psi), math.sin(psi)
        xd, yd = v[d], v[d + 1]
        # world yaw rate = (R omega_body)_z
        wx, wy, wz = v[d + 3], v[d + 4], v[d + 5]
        r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
        return np.array([cs * xd + sn * yd, -sn * xd + cs * yd, r20 * wx + r21 * wy + r22 * wz])

    @property
    def fallen(self) -> bool:
        return self._fall_reason is not None

    @property
    def fall_reason(self) -> str | None:
        """Why the robot fell (one of :data:`FALL_REASONS`), or ``None``."""
        return self._fall_reason

    # -- extras -------------------------------------------------------------------------------

    @property
    def gait_phase(self) -> tuple[float, float]:
        """The gait clock (phi_L, phi_R) [rad] for the next tick."""
        return self._phase

    @property
    def last_action(self) -> np.ndarray:
        """(23,) fresh copy of the last finite action."""
        return self._action.copy()

    def observation(self) -> np.ndarray:
        """(85,) fresh copy of the observation the next tick would feed the policy.

        Uses the current slewed command (the next tick slews first)."""
        return self._observe().copy()

    def joint_positions(self) -> np.ndarray:
        """(23,) fresh array of the joint angles [rad], ``constants.JOINT_NAMES`` order."""
        return self._qpos[self._jq].copy()

    def trunk_height(self) -> float:
        """Trunk-origin height above the floor [m]."""
        return float(self._qpos[self._rq + 2])

    def upright(self) -> float:
        """z-component of the Trunk's up axis (1 upright, 0 lying, < 0 upside down)."""
        q = self._qpos
        r = self._rq
        x, y = q[r + 4], q[r + 5]
        return float(1.0 - 2.0 * (x * x + y * y))

    # -- internals ------------------------------------------------------------------------

    def _observe(self) -> np.ndarray:
        """Fill the (85,) observation buffer in place (see :mod:`.interface`)."""
        q, v, o, rot = self._qpos, self._qvel, self._obs, self._rot
        r, d = self._rq, self._rd
        mujoco.mju_quat2Mat(rot, q[r + 3 : r + 7])
        m = rot.reshape(3, 3)
        # R^T v: rows of R^T are the columns of R.
        np.matmul(v[d : d + 3], m, out=o[0:3])
        o[3:6] = v[d + 3 : d + 6]
        o[6:9] = m[2]
        np.negative(o[6:9], out=o[6:9])  # R^T (0, 0, -1) = -(third row of R)
        o[9:12] = self._slewed_tuple
        np.subtract(q[self._jq], self.home, out=o[12:35])
        o[35:58] = v[self._jd]
        o[12:14] = 0.0
        o[35:37] = 0.0
        o[58:81] = self._action
        s0, s1, s2 = self._slewed_tuple
        if s0 * s0 + s1 * s1 + s2 * s2 < jf.STANDING_COMMAND_NORM**2:
            pl, pr = jf.STANDING_PHASE
        else:
            pl, pr = self._phase
        o[81] = math.cos(pl)
        o[82] = math.cos(pr)
        o[83] = math.sin(pl)
        o[84] = math.sin(pr)
        return o

    def _check_fall(self) -> None:
        if self._fall_reason is not None:
            return
        if self._contact:
            self._fall_reason = "obstacle"
        elif self.upright() < MIN_UPRIGHT:
            self._fall_reason = "tipped"
        elif self.trunk_height() < MIN_TRUNK_HEIGHT:
            self._fall_reason = "low"
        elif self.physics_warnings():
            self._fall_reason = "physics"
        self._fallen = self._fall_reason is not None


__all__ = [
    "FALL_REASONS",
    "MIN_TRUNK_HEIGHT",
    "MIN_UPRIGHT",
    "LeggedLocomotion",
]
