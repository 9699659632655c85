"""``base`` locomotion backend: the T1 on a planar mount, driven by body-frame velocity servos.

Chain per control tick k (h = ctrl_dt, axis i in vx, vy, wz, body frame):

1. **Slew limit** at the control rate, exactly Booster's deploy rate limiter
   (``smoothed += clip(cmd - smoothed, +-interval)``)::

       s_k = s_{k-1} + clip(u_k - s_{k-1}, -A_i h, +A_i h)        A = accel_max

2. **Lag input** r_k = s_k + sway_k + noise_k, held for the tick (zero-order hold).
   * sway (body vy only, while walking):
     r_sway = (a omega / |H|) cos(2 pi phi_mid + atan(omega tau_y)) with omega = 2 pi f_gait,
     |H| = 1 / sqrt(1 + (omega tau_y)^2), phi_mid the gait phase at mid-tick; after the lag
     this is the velocity a omega cos(2 pi phi), i.e. a lateral displacement a sin(2 pi phi)
     of amplitude a = ``sway_amplitude`` in steady state.
   * noise: sigma_i * N(0, 1) per tick from the reset rng (``velocity_noise``). Through the
     lag its stationary std is sigma_i sqrt((1 - e^{-h/tau}) / (1 + e^{-h/tau})) (0.26 sigma at
     the defaults).

3. **First-order lag** in every physics substep, MuJoCo ``filterexact`` activation of the base
   servos (exact for the held input): a_{n+1} = r + (a_n - r) exp(-sim_dt / tau_i).

4. **Velocity servo** on the Trunk ``imu`` site, body-frame axes, force limited
   (``general`` actuator, gain kv, bias -kv v)::

       f_i = clamp(kv_i (a_i - v_i), -F_i, +F_i)

   The site transmission maps the body-frame force onto the planar joints with moment arms
   (cos psi, sin psi) / (-sin psi, cos psi), so MuJoCo rotates the body-frame command into world
   x/y in every substep; the whole tick is one ``mj_step(model, data, nstep)`` call. The servo
   adds a lag m / kv (3.2 ms for x/y with m = 31.6 kg, 3.3 ms in yaw with I_z = 0.49 kg m^2)
   and no steady-state error. Contacts with obstacles are physical: the servo pushes with at
   most F_i.

Step-response facts (what ``tests/test_locomotion.py`` measures): from rest, a step U has
s(t) = sign(U) min(|U|, A h ceil(t / h)); v = lag(s) + O(m / kv); steady-state error 0 (for
combined walking and turning the CoM, d = 0.064 m ahead of the servo point, needs the centripetal
force m v w, which the proportional servos hold with errors m v w / kv_y and m v w d / kv_wz); the
acceleration is bounded by A h / (tau (1 - exp(-h / tau))) = 1.068 A at h = 0.02 s,
tau = 0.15 s; a step no larger than A h gives v(t) = U (1 - exp(-t / tau)).

The limbs are animated kinematically from the gait phase (visual only): at every tick 23 joint
angles are computed from a gait pattern (hip/knee/ankle pitch swing and lift, hip roll and yaw
for side steps and turns, arm swing) scaled with the lagged velocity, and written as the limb
bodies' ``body_quat`` of the backend's private model (the base scene has no hinge joints, so the
robot is one rigid multi-body whose shape changes per tick; its collision geoms follow the
gait). The gait phase advances at ``gait_frequency`` while the slew-limited command is non-zero
(Booster deploy: gait off when ||smoothed command|| < 1e-5) and is reset to 0 by ``reset``.

Contacts: the only geom pairs that can collide are robot-obstacle pairs (contype/conaffinity), so
a tick in which no robot geom can reach any cylinder is stepped with MuJoCo's contact detection
switched off (``mjDSBL_CONTACT``): it would find nothing, and the result is the same bit for bit.
A robot geom lies within ``reach`` of the Trunk origin in the xy-plane (the largest
``|xy(geom) - xy(Trunk)| + rbound`` over the gait's pose box, sampled at construction, plus
``REACH_MARGIN``), and the Trunk moves by about ``(|v| + a_max h) h`` in a tick, with
``a_max = 2 |F_xy| / m`` (twice the planar servo force limit over the mass, for the yaw
coupling of the off-centre CoM); detection stays on whenever an obstacle centre is within
``reach + r_obstacle + (|v| + a_max h) h`` of the Trunk. ``REACH_MARGIN`` (0.15 m) absorbs the
gaps between the sampled poses and any acceleration beyond ``a_max`` (at the default limits
the Trunk moves less than 0.02 m per tick beyond ``|v| h``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import mujoco
import numpy as np

from raven_gym._validation import require_array
from raven_gym.config import PROFILE_DYNAMICS, LocomotionConfig
from raven_gym.robot import constants as c
from raven_gym.robot.locomotion import SceneLocomotion, wrap_angle

# Gait is on while ||s|| exceeds this (Booster deploy threshold) [m/s, rad/s mixed norm].
WALK_THRESHOLD = 1e-5
# Velocities that give full gait amplitude (vx [m/s], vy [m/s], wz [rad/s]).
GAIT_FULL_SPEED = (0.8, 0.5, 1.0)
# Minimum step-lift scale while the gait is on (marching in place at small commands).
GAIT_MIN_LIFT = 0.3
# Gait amplitudes [rad] at full speed.
HIP_SWING = 0.35  # hip pitch fore-aft swing
KNEE_LIFT = 0.6  # knee flexion at mid-swing (hip and ankle share it, foot stays flat)
HIP_ROLL_STEP = 0.15  # hip roll of the swing leg for side steps
HIP_YAW_STEP = 0.2  # hip yaw of the swing leg for turns
ARM_SWING = 0.3  # shoulder pitch swing opposite to the same-side leg
# Slack [m] added to the sampled robot reach before contact detection may be skipped (covers
# poses between the samples; the sampled reach is about 0.5 m).
REACH_MARGIN = 0.15
# Random gait poses sampled (besides the corners of the coefficient box) for the reach.
_REACH_SAMPLES = 256


def _gait_basis() -> np.ndarray:
    """(23, 7) joint-space directions of the gait coefficients.

    Columns: 0 fore-aft swing (left leg forward, right leg back, arms opposite), 1 left lift,
    2 right lift, 3 left side step, 4 right side step, 5 left turn, 6 right turn. Hip pitch
    positive moves the foot backward (rotation about +y), so "forward" is negative hip pitch;
    the ankle pitch takes -(hip + knee) so the sole stays parallel to the floor.
    """
    j = {name: i for i, name in enumerate(c.JOINT_NAMES)}
    basis = np.zeros((len(c.JOINT_NAMES), 7))
    for side, sign in (("Left", 1.0), ("Right", -1.0)):
        basis[j[f"{side}_Hip_Pitch"], 0] = -sign * HIP_SWING
        basis[j[f"{side}_Ankle_Pitch"], 0] = sign * HIP_SWING
        basis[j[f"{side}_Shoulder_Pitch"], 0] = sign * ARM_SWING
    for col, side in ((1, "Left"), (2, "Right")):
        basis[j[f"{side}_Hip_Pitch"], col] = -0.5 * KNEE_LIFT
        basis[j[f"{side}_Knee_Pitch"], col] = KNEE_LIFT
        basis[j[f"{side}_Ankle_Pitch"], col] = -0.5 * KNEE_LIFT
    for col, side in ((3, "Left"), (4, "Right")):
        # Swing leg moves toward +y for a positive vy (rotation about +x moves the foot +y).
        basis[j[f"{side}_Hip_Roll"], col] = HIP_ROLL_STEP
        basis[j[f"{side}_Ankle_Roll"], col] = -HIP_ROLL_STEP
    for col, side in ((5, "Left"), (6, "Right")):
        basis[j[f"{side}_Hip_Yaw"], col] = HIP_YAW_STEP
    return basis


class BaseLocomotion(SceneLocomotion):
    """Planar-mount T1 with slew-limited, lagged, force-limited body-velocity servos.

    See the module docstring for the exact chain and the measurable step-response facts.
    Parameters come from :class:`~raven_gym.config.LocomotionConfig` (``tau``, ``accel_max``,
    ``kv``, ``force_max``, ``gait_frequency``, ``sway_amplitude``, ``velocity_noise``,
    ``standing_height``, ``obstacle_radius``, ``obstacle_height``).
    """

    def __init__(self, config: LocomotionConfig, num_obstacles: int) -> None:
        super().__init__(config, num_obstacles, mount="planar")
        self._setup_servos(config)
        self._setup_limbs()
        self._setup_gait(config)
        self._init_state(config)

    def _setup_servos(self, config: LocomotionConfig) -> None:
        """This config's servo parameters, written into our private model copy."""
        m, ids = self.model, self.ids
        for i, act in enumerate(ids.base_actuators):
            kv, fmax = float(config.kv[i]), float(config.force_max[i])
            m.actuator_dynprm[act, 0] = float(config.tau[i])
            m.actuator_gainprm[act, 0] = kv
            m.actuator_biasprm[act, :3] = (0.0, 0.0, -kv)
            m.actuator_forcerange[act] = (-fmax, fmax)
        self._qx, self._qy, self._qyaw = (int(a) for a in ids.base_qpos)
        self._dx, self._dy, self._dyaw = (int(a) for a in ids.base_dof)
        self._base_act = np.asarray(ids.base_actuators)
        self._base_act_slice = slice(int(ids.base_actuators[0]), int(ids.base_actuators[-1]) + 1)

    def _setup_limbs(self) -> None:
        """The limb animation's precomputed quaternion map."""
        m, ids = self.model, self.ids
        # Limb animation: body_quat of the body moved by joint j is q0_j (x) r(axis_j, theta_j),
        # r = (cos(theta/2), sin(theta/2) e_axis), so q_j = L(q0_j)[:, (0, 1 + axis_j)] @
        # (cos(theta_j/2), sin(theta_j/2)) with L the left-multiplication matrix of q0_j.
        # The 23 limb bodies are contiguous in the model (tree order), so the result is written
        # straight into a view of the private model's body_quat.
        limb = np.asarray(ids.joint_bodies)
        if not np.array_equal(limb, np.arange(limb[0], limb[0] + len(limb))):
            raise ValueError(f"limb bodies must be contiguous, got {limb.tolist()}")
        n_limb = len(limb)
        q0 = m.body_quat[limb].copy()
        w, x, y, z = q0.T
        left_cols = (
            np.stack([w, x, y, z], axis=1),
            np.stack([-x, w, z, -y], axis=1),
            np.stack([-y, -z, w, x], axis=1),
            np.stack([-z, y, -x, w], axis=1),
        )
        self._quat_map = np.empty((n_limb, 4, 2))  # (23, 4, 2): [cos-column, sin-column]
        for j, a in enumerate(c.JOINT_AXES):
            self._quat_map[j, :, 0] = left_cols[0][j]
            self._quat_map[j, :, 1] = left_cols[1 + int(a)][j]
        self._quat_out = m.body_quat[int(limb[0]) : int(limb[0]) + n_limb].reshape(n_limb, 4, 1)
        if not np.shares_memory(self._quat_out, m.body_quat):
            raise RuntimeError("body_quat slice is not a view")  # numpy/mujoco layout changed
        # (46,) interleaved [theta_j/2, theta_j/2 - pi/2]: one cos() gives cos and sin.
        self._cs = np.zeros((n_limb, 2, 1))
        # act index of each base servo (filter state = lagged velocity).
        self._act_slice = slice(
            int(m.actuator_actadr[ids.base_actuators[0]]),
            int(m.actuator_actadr[ids.base_actuators[-1]]) + 1,
        )


    def _setup_gait(self, config: LocomotionConfig) -> None:
        """Velocity noise, the lateral sway and the gait's affine map to the joint angles."""
        ids = self.ids
        n_limb = len(ids.joint_bodies)
        h = self.ctrl_dt
        self._noise_std = np.asarray(config.velocity_noise, dtype=np.float64)
        self._noise_on = bool(np.any(self._noise_std > 0.0))
        self._freq = float(config.gait_frequency)
        self._phase_step = self._freq * h  # gait cycles per tick
        self._sway_on = config.sway_amplitude > 0.0 and self._freq > 0.0
        self._set_sway(float(config.tau[1]))
        basis = _gait_basis()
        home = c.home_joint_pose()
        # Interval bound of theta - home = B k over k in [K_LO, K_HI] (lifts are >= 0).
        k_lo = np.array([-1.0, 0.0, 0.0, -1.0, -1.0, -1.0, -1.0])
        k_hi = np.ones(7)
        low = home + np.minimum(basis * k_lo, basis * k_hi).sum(axis=1)
        high = home + np.maximum(basis * k_lo, basis * k_hi).sum(axis=1)
        if np.any(low < ids.joint_range[:, 0]) or np.any(high > ids.joint_range[:, 1]):
            raise ValueError("gait amplitudes would leave the joint ranges")  # constants bug
        # Affine map coefficients (k, 1) -> interleaved half angles (46,):
        # row 2j = theta_j / 2, row 2j+1 = theta_j / 2 - pi / 2 (cos of it = sin(theta_j / 2)).
        affine = np.zeros((2 * n_limb, 8))
        affine[0::2, :7] = 0.5 * basis
        affine[1::2, :7] = 0.5 * basis
        affine[0::2, 7] = 0.5 * home
        affine[1::2, 7] = 0.5 * home - 0.5 * math.pi
        self._angle_map = affine


    def _init_state(self, config: LocomotionConfig) -> None:
        """Per-episode state, MjData views, contact gating; then a reset and the integrator."""
        m, ids = self.model, self.ids
        # Randomised response (set_dynamics; off until it is called): per-axis tracking gains
        # on the slewed command and a yaw-rate bias while walking.
        self._dyn_on = False
        self._gain = (1.0, 1.0, 1.0)
        self._yaw_bias = 0.0
        # Lag input r per axis (vx, vy, wz) as a float tuple, like u and s (SceneLocomotion).
        self._lag_tuple = (0.0, 0.0, 0.0)
        self._coeff = np.zeros(8)  # 7 gait coefficients and a constant 1
        self._coeff[7] = 1.0
        self._phase = 0.0
        self._walking = False
        self._limbs_at_home = False
        self._rng = np.random.default_rng(0)
        # Views into the MjData buffers (valid for the lifetime of self.data), cheaper than
        # re-fetching the attributes every tick.
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        self._ctrl, self._act = self.data.ctrl, self.data.act
        # Contact gating (module docstring): obstacle centres and radii as floats.
        self.reach = self._robot_reach() + REACH_MARGIN
        obstacle_geoms = np.asarray(ids.obstacle_geoms)
        self._obstacle_radii = [float(r) for r in m.geom_size[obstacle_geoms, 0]
                                + m.geom_margin[obstacle_geoms]]
        self._obstacle_list: list[tuple[float, float]] = []
        mass = float(m.body_subtreemass[int(ids.trunk_body)])
        self._max_accel = 2.0 * math.hypot(config.force_max[0], config.force_max[1]) / mass
        self._contact_flag = int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        self.reset(np.zeros(3), np.random.default_rng(0))
        self.integrator = self._choose_integrator()

    # -- interface ------------------------------------------------------------------------

    def set_obstacles(self, centers: np.ndarray) -> None:
        super().set_obstacles(centers)
        self._obstacle_list = [tuple(c) for c in self._obstacle_xyz[:, :2].tolist()]

    def move_obstacles(self, centers: list) -> None:
        super().move_obstacles(centers)
        self._obstacle_list = [(cx, cy) for cx, cy in centers]

    #: ``set_dynamics`` keys: ``lag_scale`` (multiplier of every axis's lag ``tau``), the
    #: tracking gains ``gain_vx``, ``gain_vy``, ``gain_wz`` (lag input = gain × slewed command
    #: per axis, so the steady-state velocity is gain × command) and ``yaw_bias`` [rad/s]
    #: (added to the yaw-rate lag input while walking).
    dynamics_names = PROFILE_DYNAMICS["base"]  # what the profile draws for it

    def set_dynamics(self, params: Mapping[str, float]) -> None:
        """Set the lag scale, tracking gains and yaw bias (:attr:`dynamics_names`) for the
        episodes to come; the lag is written into this backend's private model."""
        super().set_dynamics(params)
        scale = float(params["lag_scale"])
        if not scale > 0.0:
            raise ValueError(f"lag_scale must be > 0, got {scale!r}")
        cfg = self.config
        for i, act in enumerate(self.ids.base_actuators):
            self.model.actuator_dynprm[act, 0] = float(cfg.tau[i]) * scale
        self._gain = (float(params["gain_vx"]), float(params["gain_vy"]),
                      float(params["gain_wz"]))
        self._yaw_bias = float(params["yaw_bias"])
        self._dyn_on = True
        self._set_sway(float(cfg.tau[1]) * scale)

    def _set_sway(self, tau_y: float) -> None:
        """Pre-compensate the lateral lag ``tau_y`` [s]'s gain and phase at the gait frequency
        (module docstring)."""
        omega = 2.0 * math.pi * self._freq
        self._sway_gain = (self.config.sway_amplitude * omega
                           * math.sqrt(1.0 + (omega * tau_y) ** 2))
        self._sway_lead = math.atan(omega * tau_y)

    def reset(self, pose: np.ndarray, rng: np.random.Generator) -> None:
        p = require_array("pose", pose, (3,))
        self._rng = self._check_rng(rng)
        self._reset_common()
        d = self.data
        d.qpos[self._qx] = p[0]
        d.qpos[self._qy] = p[1]
        d.qpos[self._qyaw] = wrap_angle(p[2])
        self._lag_tuple = (0.0, 0.0, 0.0)
        self._phase = 0.0
        self._walking = False
        self._limbs_at_home = False  # force the home pose into body_quat
        self._write_limbs(np.zeros(3))
        mujoco.mj_forward(self.model, d)

    def step(self) -> None:
        # Scalar Python arithmetic on the three axes: cheaper than numpy calls on 3-vectors.
        # 1. slew limit (per tick, Booster deploy)
        s0, s1, s2 = self._slew()
        walking = s0 * s0 + s1 * s1 + s2 * s2 > WALK_THRESHOLD * WALK_THRESHOLD
        # 2. lag input = slewed command + sway + noise, held for the tick
        r0, r1, r2 = s0, s1, s2
        if self._dyn_on:
            g0, g1, g2 = self._gain
            r0, r1, r2 = g0 * s0, g1 * s1, g2 * s2
            if walking:
                r2 += self._yaw_bias
        if walking and self._sway_on:
            phi_mid = self._phase + 0.5 * self._phase_step
            r1 += self._sway_gain * math.cos(2.0 * math.pi * phi_mid + self._sway_lead)
        if self._noise_on:
            n0, n1, n2 = (self._noise_std * self._rng.standard_normal(3)).tolist()
            r0 += n0
            r1 += n1
            r2 += n2
        self._lag_tuple = (r0, r1, r2)
        self._ctrl[self._base_act_slice] = self._lag_tuple
        # limbs: kinematic gait pose from the phase and the lagged velocity
        self._walking = walking
        self._write_limbs(self._act[self._act_slice])
        # 3.+4. lag and servo inside MuJoCo, one call for the whole tick; contact detection only
        # when a cylinder is within reach this tick (module docstring).
        opt = self.model.opt
        if self._contact_possible():
            opt.disableflags &= ~self._contact_flag
        else:
            opt.disableflags |= self._contact_flag
        mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)
        self._update_contacts()
        if walking:
            self._phase = (self._phase + self._phase_step) % 1.0

    def base_pose(self) -> np.ndarray:
        q = self._qpos  # .item(): Python floats, cheaper than numpy scalars (same values)
        return np.array([q.item(self._qx), q.item(self._qy), wrap_angle(q.item(self._qyaw))])

    def base_velocity(self) -> np.ndarray:
        v = self._qvel
        psi = self._qpos[self._qyaw]
        cs, sn = math.cos(psi), math.sin(psi)
        xd, yd = v[self._dx], v[self._dy]
        return np.array([cs * xd + sn * yd, -sn * xd + cs * yd, v[self._dyaw]])

    # -- extras -------------------------------------------------------------------------------

    @property
    def lag_input(self) -> np.ndarray:
        """(3,) fresh copy of the lag input r = s + sway + noise of the last tick."""
        return np.array(self._lag_tuple)

    @property
    def lagged_command(self) -> np.ndarray:
        """(3,) fresh copy of the lag state a (the servo's velocity reference) [m/s, rad/s]."""
        return self.data.act[self._act_slice].copy()

    @property
    def gait_phase(self) -> float:
        """Gait phase in [0, 1) (left swing centred at 0.25, right at 0.75, Booster Gym)."""
        return self._phase

    @property
    def walking(self) -> bool:
        """True while the gait clock runs (slewed command non-zero)."""
        return self._walking

    # -- internals ------------------------------------------------------------------------

    def _contact_possible(self) -> bool:
        """Whether a robot geom may touch a cylinder during the coming tick (docstring)."""
        q, v, h = self._qpos, self._qvel, self.ctrl_dt
        x, y = q.item(self._qx), q.item(self._qy)
        speed = math.hypot(v.item(self._dx), v.item(self._dy))
        reach = self.reach + (speed + self._max_accel * h) * h
        for (cx, cy), r in zip(self._obstacle_list, self._obstacle_radii):
            if math.hypot(cx - x, cy - y) <= reach + r:
                return True
        return False

    def _robot_reach(self) -> float:
        """Largest xy distance [m] of a robot geom's bounding sphere from the Trunk origin over
        gait poses: the corners of the coefficient box and random interior points."""
        m, d = self.model, mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(m, d, self._key_id)
        geoms = np.asarray(self.ids.robot_geoms)
        trunk = int(self.ids.trunk_body)
        lo = np.array([-1.0, 0.0, 0.0, -1.0, -1.0, -1.0, -1.0])
        corners = (np.arange(128)[:, None] >> np.arange(7)) & 1
        rng = np.random.default_rng(0)
        samples = np.concatenate([lo + corners * (1.0 - lo),
                                  lo + rng.random((_REACH_SAMPLES, 7)) * (1.0 - lo)])
        saved = m.body_quat.copy()
        reach = 0.0
        try:
            for k in samples:
                self._coeff[:7] = k
                self._apply_pose()
                mujoco.mj_kinematics(m, d)
                rel = d.geom_xpos[geoms, :2] - d.xpos[trunk, :2]
                reach = max(reach, float(np.max(np.hypot(rel[:, 0], rel[:, 1])
                                                + m.geom_rbound[geoms] + m.geom_margin[geoms])))
        finally:
            m.body_quat[:] = saved
            self._coeff[:7] = 0.0
        return reach

    def _write_limbs(self, lagged: np.ndarray) -> None:
        """Set the gait pose for the current phase: limb body_quat of the private model.

        Coefficients k (module constants give the amplitudes): g = clip(a / GAIT_FULL_SPEED,
        -1, 1) per axis; lift scale m = min(1, ||g||), at least GAIT_MIN_LIFT while walking;
        x = 2 pi (phi - 0.25); k = (g_x sin x, lift_L, lift_R, g_y lift_L, g_y lift_R,
        g_w lift_L, g_w lift_R) with lift_L = m max(0, cos x)^2, lift_R = m max(0, -cos x)^2.
        Joint angles theta = home + B k (B = ``_gait_basis()``; |k_i| <= 1 keeps theta inside
        the joint ranges, checked at construction).
        """
        f0, f1, f2 = GAIT_FULL_SPEED
        a0, a1, a2 = lagged.tolist()
        gx = min(1.0, max(-1.0, a0 / f0))
        gy = min(1.0, max(-1.0, a1 / f1))
        gw = min(1.0, max(-1.0, a2 / f2))
        lift = min(1.0, math.sqrt(gx * gx + gy * gy + gw * gw))
        if self._walking:
            lift = max(lift, GAIT_MIN_LIFT)
        elif lift < 1e-9:
            # Standing still: the home pose; write it once, not every tick.
            if not self._limbs_at_home:
                self._coeff[:7] = 0.0
                self._apply_pose()
                self._limbs_at_home = True
            return
        self._limbs_at_home = False
        x = 2.0 * math.pi * (self._phase - 0.25)
        cx = math.cos(x)
        lift_l = lift * max(0.0, cx) ** 2
        lift_r = lift * max(0.0, -cx) ** 2
        self._coeff[:7] = (gx * math.sin(x), lift_l, lift_r, gy * lift_l, gy * lift_r,
                           gw * lift_l, gw * lift_r)
        self._apply_pose()

    def _apply_pose(self) -> None:
        """Coefficients -> half joint angles -> limb body quaternions of the private model."""
        cs = self._cs.reshape(-1)
        np.matmul(self._angle_map, self._coeff, out=cs)
        np.cos(cs, out=cs)
        np.matmul(self._quat_map, self._cs, out=self._quat_out)

    def joint_positions(self) -> np.ndarray:
        """(23,) fresh array of the animated joint angles [rad], ``constants.JOINT_NAMES`` order.

        The base scene has no hinge joints; renderers that drive the standalone ``t1.xml``
        (free joint + 23 hinges) use these angles with :meth:`base_pose` and the standing height.
        """
        return 2.0 * (self._angle_map[0::2] @ self._coeff)

    def _choose_integrator(self) -> str:
        """Semi-implicit Euler when the explicit servo is well damped, else ``implicitfast``.

        The servo pole per substep is 1 - sim_dt kv_i / M_ii (M_ii: mass, yaw inertia of the
        whole robot in the home pose); Euler is used when sim_dt kv_i / M_ii <= 0.8 for every
        axis (monotone, no ringing; 0.63 x/y and 0.61 yaw at the defaults). Euler is about 15 %
        cheaper than ``implicitfast``, which integrates the servo damping implicitly and is
        stable for any kv.
        """
        mass_matrix = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, mass_matrix)
        dofs = (self._dx, self._dy, self._dyaw)
        ratio = max(
            self.sim_dt * float(self.config.kv[i]) / mass_matrix[dof, dof]
            for i, dof in enumerate(dofs)
        )
        if ratio <= 0.8:
            self.model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
            return "euler"
        self.model.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        return "implicitfast"


__all__ = ["BaseLocomotion"]
