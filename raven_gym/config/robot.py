"""Configs of the robot layer: the locomotion backend and the estimation (delay and noise).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from raven_gym._validation import (
    require_non_negative,
    require_positive,
)
from raven_gym.config._common import as_range, float_tuple, str_field


@dataclass(frozen=True)
class LocomotionConfig:
    """Locomotion layer: body-velocity command -> motion of the T1 in MuJoCo.

    ``base`` backend chain, per axis i in (vx, vy, wz), body frame:

    1. slew limit at the control rate (as Booster's deploy code):
       s_k = s_{k-1} + clip(u_k - s_{k-1}, -accel_max_i * ctrl_dt, +accel_max_i * ctrl_dt);
    2. first-order lag in every physics substep (MuJoCo ``filterexact`` activation):
       a_dot = (s + sway + noise - a) / tau_i;
    3. body-frame velocity servo on the Trunk's imu site, force limited:
       f_i = clamp(kv_i * (a - v_i), -force_max_i, +force_max_i).

    Step response from rest to a step of size U (|U| small enough that the servo does not
    saturate): s ramps at accel_max to U in U / accel_max seconds; v follows s through the lag
    (tau) plus the servo lag m / kv (about 3 ms with the defaults, m = 31.6 kg, I_z = 0.49 kg m^2);
    the steady-state error of a single-axis step is zero; combined walking and turning needs the
    centripetal force m v w at the CoM (0.064 m ahead of the servo point), held by the
    proportional servos with errors m v w / kv_y (vy) and 0.064 m v w / kv_wz (wz, 0.5 % of w at
    0.8 m/s, 0.5 rad/s); the peak
    acceleration is accel_max * h / (tau (1 - exp(-h / tau))) with h = ctrl_dt (1.068 * accel_max
    at the defaults, because the slew output is held for one tick).

    Attributes:
        backend: locomotion backend name, one of
            ``raven_gym.robot.locomotion.registered_backends()`` (``"base"`` built in; add
            your own with ``register_locomotion``). Checked when the backend is made.
        sim_dt: physics step [s].
        ctrl_dt: control tick [s]; ``ctrl_dt / sim_dt`` must be an integer.
        tau: first-order lag time constant per axis (vx, vy, wz) [s]; a command step smaller
            than accel_max * ctrl_dt (no slew) gives v(t) = U (1 - exp(-t / tau)).
        accel_max: slew limit of the commanded velocity (m/s^2, m/s^2, rad/s^2).
        kv: velocity-servo gains (N s/m, N s/m, N m s/rad); servo time constant m / kv.
        force_max: servo force limits (N, N, N m); bound the push into an obstacle.
        gait_frequency: gait phase frequency while walking [Hz] (Booster Gym player: 1.5).
        sway_amplitude: lateral gait sway amplitude of the base [m] (0 disables), a sinusoid
            at ``gait_frequency`` in the body y direction.
        velocity_noise: std of zero-mean Gaussian noise added to the lag input once per
            control tick (m/s, m/s, rad/s) (0 disables); drawn from the reset rng.
        standing_height: Trunk-origin height above the floor on the planar mount [m].
        obstacle_radius: physical radius of the obstacle cylinders [m].
        obstacle_height: height of the obstacle cylinders [m] (taller than the 1.16 m T1).
        policy_path: ``legged`` backend only: walking-policy file in the T1 joystick interface
            (85 observations -> 23 joint targets; ``.npz`` weights, TorchScript ``.pt``, or
            ``.onnx`` with onnxruntime installed); ``None`` uses the shipped policy. The file is
            checked when the backend is made.
    """

    backend: str = "base"
    sim_dt: float = 0.002
    ctrl_dt: float = 0.02
    tau: tuple[float, float, float] = (0.15, 0.15, 0.15)
    accel_max: tuple[float, float, float] = (1.0, 1.0, 2.0)
    kv: tuple[float, float, float] = (1.0e4, 1.0e4, 150.0)
    force_max: tuple[float, float, float] = (600.0, 600.0, 100.0)
    gait_frequency: float = 1.5
    sway_amplitude: float = 0.0
    velocity_noise: tuple[float, float, float] = (0.0, 0.0, 0.0)
    standing_height: float = 0.665
    obstacle_radius: float = 0.5
    obstacle_height: float = 1.6
    policy_path: str | None = None

    def __post_init__(self) -> None:
        str_field(self, "backend")
        if self.policy_path is not None:
            if isinstance(self.policy_path, os.PathLike):
                object.__setattr__(self, "policy_path", os.fspath(self.policy_path))
            if not isinstance(self.policy_path, str) or not self.policy_path:
                raise ValueError(
                    f"policy_path must be None or a non-empty file path, got {self.policy_path!r}"
                )
        require_positive("sim_dt", self.sim_dt)
        require_positive("ctrl_dt", self.ctrl_dt)
        ratio = self.ctrl_dt / self.sim_dt
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            raise ValueError(
                f"ctrl_dt / sim_dt must be an integer, got ctrl_dt={self.ctrl_dt}, "
                f"sim_dt={self.sim_dt} (ratio {ratio})"
            )
        for name in ("tau", "accel_max", "kv", "force_max"):
            for v in float_tuple(self, name, 3, "x, y, yaw"):
                require_positive(name, v)
        for v in float_tuple(self, "velocity_noise", 3, "vx, vy, wz"):
            require_non_negative("velocity_noise", v)
        require_non_negative("gait_frequency", self.gait_frequency)
        require_non_negative("sway_amplitude", self.sway_amplitude)
        require_positive("standing_height", self.standing_height)
        require_positive("obstacle_radius", self.obstacle_radius)
        require_positive("obstacle_height", self.obstacle_height)

    @property
    def n_substeps(self) -> int:
        return int(round(self.ctrl_dt / self.sim_dt))


@dataclass(frozen=True)
class DelayNoiseConfig:
    """Delay and noise between the layers, identical for every method.

    ``command_delay`` and ``state_delay`` are seconds, either a fixed value or a ``(low, high)``
    range sampled uniformly per episode; they are quantised to control ticks, nearest tick
    with ties rounded up (``raven_gym.envs.delays.delay_to_ticks``; 0.06 s at 50 Hz is
    exactly 3 ticks).
    Noise is zero-mean Gaussian, drawn fresh every control tick; the measurement is noised first,
    then delayed (``raven_gym.envs.estimation.make_estimator``). Training default: command delay
    U(0, 0.08) s, sigmas 0.02; ``clean()`` disables everything.

    Attributes:
        command_delay: delay of the velocity command [s].
        state_delay: delay of the state estimate [s].
        sigma_pos: std of robot position noise [m].
        sigma_psi: std of robot heading noise [rad].
        sigma_obs: std of obstacle position noise [m].
        sigma_obs_vel: std of the noise of the estimated obstacle velocities [m/s] (moving
            obstacles only, ``ScenarioConfig.obstacle_motion``; delayed like the positions).
    """

    command_delay: float | tuple[float, float] = (0.0, 0.08)
    state_delay: float | tuple[float, float] = 0.0
    sigma_pos: float = 0.02
    sigma_psi: float = 0.02
    sigma_obs: float = 0.02
    sigma_obs_vel: float = 0.05

    def __post_init__(self) -> None:
        object.__setattr__(self, "command_delay", as_range("command_delay", self.command_delay))
        object.__setattr__(self, "state_delay", as_range("state_delay", self.state_delay))
        require_non_negative("sigma_pos", self.sigma_pos)
        require_non_negative("sigma_psi", self.sigma_psi)
        require_non_negative("sigma_obs", self.sigma_obs)
        require_non_negative("sigma_obs_vel", self.sigma_obs_vel)

    @classmethod
    def clean(cls) -> DelayNoiseConfig:
        """No delay, no noise."""
        return cls(command_delay=0.0, state_delay=0.0, sigma_pos=0.0, sigma_psi=0.0, sigma_obs=0.0,
                   sigma_obs_vel=0.0)
