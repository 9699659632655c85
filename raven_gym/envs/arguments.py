"""The argument documentation both environments share (appended to their docstrings, so that
``help(env.unwrapped)`` lists every argument)."""


#: The arguments shared by both environments, as rows of their docstring tables.
COMMON_ARGUMENTS = """\
    =========================  ==========================================================
    argument (default)         meaning
    =========================  ==========================================================
    ``num_obstacles`` (3)      K; ``scenario_config.num_obstacles``. With random
                               scenarios at most the count that fits the arena with its
                               margins (8 at the defaults; checked at construction).
    ``scenario`` ("random")    ``"random"`` or a named scenario (``"paper"``, ``"gap"``,
                               ``"slalom"``); with moving obstacles also ``"crossing"``,
                               ``"head_on"``, ``"pursuer"``; ``scenario_config.name``.
    ``obstacle_motion``        ``"static"`` (default), ``"constant_velocity"`` or
    ("static")                 ``"pursuit"``: moving obstacles, their estimated velocities
                               a field after the paper's, the true ones in ``info``;
                               ``scenario_config.obstacle_motion``.
    ``max_obstacle_speed``     largest obstacle speed [m/s]; ``scenario_config``.
    (0.5)
    ``delay`` ((0, 0.08))      command delay [s], fixed or a ``(low, high)`` range sampled
                               per episode, <= ``max_episode_seconds``;
                               ``delay_noise_config.command_delay``.
    ``state_delay`` (0)        state-estimate delay [s], same form and limit;
                               ``delay_noise_config.state_delay``.
    ``sigma_pos`` (0.02)       std of robot position noise [m]; ``delay_noise_config``.
    ``sigma_psi`` (0.02)       std of robot heading noise [rad]; ``delay_noise_config``.
    ``sigma_obs`` (0.02)       std of obstacle position noise [m]; ``delay_noise_config``.
    ``locomotion`` ("base")    locomotion backend, any name registered with
                               ``raven_gym.robot.register_locomotion``;
                               ``locomotion_config.backend``.
    ``obstacle_radius`` (0.5)  physical cylinder radius [m], < ``r_pen``;
                               ``locomotion_config.obstacle_radius``.
    ``r_pen`` (1.0)            keep-out radius [m]; ``task_config.r_pen``.
    ``eps_pos`` (0.2)          success position tolerance [m]; ``task_config``.
    ``eps_psi`` (0.2)          success heading tolerance [rad]; ``task_config``.
    ``max_episode_seconds``    horizon [s] (20 s = 1000 ticks), a whole number of ticks;
    (20.0)                     the env truncates itself (no ``TimeLimit``);
                               ``task_config.max_episode_seconds``.
    ``decimation`` (1)         control ticks per env step, <= the horizon in ticks; the
                               last step of an episode stops at the horizon;
                               ``task_config.decimation``.
    ``privileged_obs`` (True)  ``Dict(actor, critic)`` observation, else the actor Box;
                               ``observation_config.privileged_obs``.
    ``pose_history`` (0)       H past observed poses appended to the observation (field
                               ``pose_history``, 3H entries; 0 = the paper's layout);
                               ``observation_config.pose_history``.
    ``command_history`` (0)    C past commands appended after it (field
                               ``command_history``, 3C entries);
                               ``observation_config.command_history``.
    ``profile`` (None)         per-episode randomisation: ``None`` / ``"paper"`` (the
                               fixed delay and noise above), ``"robust"``, a
                               :class:`~raven_gym.config.RobustProfile` or a dict of its
                               fields. At every reset it draws the command delay (0-0.3 s
                               in whole ticks), σ_pos, σ_ψ, σ_obs (0-0.05 each), the
                               locomotion's response (``base``: lag, tracking gains, yaw
                               bias; ``legged``: floor friction, servo stiffness, trunk
                               mass, pushes) and the scenario kind (random or narrow
                               gaps); ``info["profile"]`` reports the draw, the actor
                               never sees it, the critic does (``critic_draw``). It sets
                               ``pose_history`` and ``command_history`` to 10 unless they
                               are given; ``delay`` and the sigmas must not be given.
    ``locomotion_config``      :class:`~raven_gym.config.LocomotionConfig` or dict (rates,
                               lag, slew, servo gains, sway, velocity noise, obstacles).
    ``scenario_config``        :class:`~raven_gym.config.ScenarioConfig` or dict (arena,
                               distances, margins of random scenarios).
    ``task_config``            :class:`~raven_gym.config.TaskConfig` or dict.
    ``delay_noise_config``     :class:`~raven_gym.config.DelayNoiseConfig` or dict.
    ``observation_config``     :class:`~raven_gym.config.ObservationConfig` or dict.
    ``render_mode`` (None)     ``None`` or ``"rgb_array"`` (headless: ``MUJOCO_GL=egl``).
    ``render_width`` (640)     image width [px], ``render_height`` (480) its height.
    =========================  ==========================================================

    A flat argument left at ``None`` takes the config's value; one that contradicts an
    explicitly passed config object raises ``ValueError`` naming both. Config objects may be
    given as dicts of their fields. Errors name the argument passed (``mpc_config.horizon``).
    ## Randomisation (``profile="robust"``)
    Per episode, from the env's ``np_random``: command delay 0–0.3 s in whole ticks, σ_pos,
    σ_ψ, σ_obs in 0–0.05, the locomotion's response (``base``: lag ×0.5–2, tracking gains
    0.8–1.1 per axis, yaw drift ±0.05 rad/s; ``legged``: floor friction 0.4–1.0, joint kp
    ×0.9–1.15, trunk payload −1…+2 kg, pushes 0–0.2 m/s every 2–5 s) and the scenario kind
    (60 % random, 40 % a narrow gap); ranges in :class:`~raven_gym.config.RobustProfile`.
    ``info["profile"]`` is the draw; the actor does not see it, the critic gets it appended
    (``critic_dim = 2 d + 10``); ``pose_history`` and ``command_history`` default to 10.
"""


__all__ = ["COMMON_ARGUMENTS"]
