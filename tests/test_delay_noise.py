"""Tests of the command delay and the state estimators (raven_gym.envs.actuation, .estimation).

Oracles are independent of the implementation: explicit index arithmetic for the FIFO, the
analytic distribution of a quantised uniform, and standard errors of sample moments.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from raven_gym._angles import wrap_angle
from raven_gym.config import DelayNoiseConfig
from raven_gym.envs.actuation import CommandDelay, make_command_delay
from raven_gym.envs.delays import delay_to_ticks
from raven_gym.envs.estimation import Estimate, StateDelay, StateNoise, TrueState, make_estimator

CTRL_DT = 0.02


class RecordingLocomotion:
    """Minimal real implementation of the ``Locomotion`` interface (kinematic unicycle).

    Integrates the commanded body velocity exactly for one tick and records the command it
    executed at every tick. It also consumes its generator every tick (like locomotion velocity
    noise would), to show that the estimator's noise does not depend on that.
    """

    def __init__(self, num_obstacles: int = 3, ctrl_dt: float = CTRL_DT) -> None:
        self.config = None
        self.model = None
        self.data = None
        self.ctrl_dt = ctrl_dt
        self.sim_dt = ctrl_dt / 10
        self.num_obstacles = num_obstacles
        self.centers = np.zeros((num_obstacles, 2))
        self.goal = np.zeros(3)
        self._pose = np.zeros(3)
        self._vel = np.zeros(3)
        self._cmd = np.zeros(3)
        self._time = 0.0
        self._rng: np.random.Generator | None = None
        self.executed: list[np.ndarray] = []

    def set_obstacles(self, centers: np.ndarray) -> None:
        self.centers = np.array(centers, dtype=float)

    def set_goal(self, pose: np.ndarray) -> None:
        self.goal = np.array(pose, dtype=float)

    def reset(self, pose: np.ndarray, rng: np.random.Generator) -> None:
        self._pose = np.array(pose, dtype=float)
        self._vel = np.zeros(3)
        self._cmd = np.zeros(3)
        self._time = 0.0
        self._rng = rng
        self.executed = []

    def set_command(self, command: np.ndarray) -> None:
        self._cmd = np.array(command, dtype=float)

    def step(self) -> None:
        assert self._rng is not None
        self._rng.standard_normal(3)  # stands in for locomotion velocity noise
        self.executed.append(self._cmd.copy())
        vx, vy, wz = self._cmd
        c, s = math.cos(self._pose[2]), math.sin(self._pose[2])
        self._pose = self._pose + self.ctrl_dt * np.array([c * vx - s * vy, s * vx + c * vy, wz])
        self._vel = self._cmd.copy()
        self._time += self.ctrl_dt

    def base_pose(self) -> np.ndarray:
        return self._pose.copy()

    def base_velocity(self) -> np.ndarray:
        return self._vel.copy()

    @property
    def time(self) -> float:
        return self._time

    @property
    def fallen(self) -> bool:
        return False

    @property
    def obstacle_contact(self) -> bool:
        return False


def _make_locomotion(num_obstacles: int = 3) -> Any:
    """The real locomotion once it exists, else the recording double.

    The delay tests need to observe the command the inner object executes, so they always use
    the double; this helper is for the interface/forwarding test.
    """
    try:
        from raven_gym.robot.locomotion import make_locomotion
    except ImportError:
        return RecordingLocomotion(num_obstacles)
    from raven_gym.config import LocomotionConfig

    return make_locomotion(LocomotionConfig(), num_obstacles)


# --------------------------------------------------------------------------------------------
# delay quantisation
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("delay", "ticks"),
    [(0.0, 0), (0.02, 1), (0.04, 2), (0.06, 3), (0.08, 4), (0.1, 5), (0.2, 10)],
)
def test_delay_to_ticks_exact_multiples(delay: float, ticks: int) -> None:
    assert delay_to_ticks(delay, CTRL_DT) == ticks


def test_delay_to_ticks_absorbs_float_error() -> None:
    assert int(0.58 / 0.02) == 28  # the trap: truncation loses a tick
    for k in range(200):
        for delay in (k * 0.02, k / 50.0, k * 0.002 * 10):
            assert delay_to_ticks(delay, 0.02) == k
        assert delay_to_ticks(k * 0.002, 0.002) == k


def test_delay_to_ticks_nearest_ties_up() -> None:
    assert delay_to_ticks(0.0099, CTRL_DT) == 0
    assert delay_to_ticks(0.01, CTRL_DT) == 1  # tie -> longer delay
    assert delay_to_ticks(0.0101, CTRL_DT) == 1
    assert delay_to_ticks(0.05, CTRL_DT) == 3  # 0.05 / 0.02 = 2.5000000000000004
    assert delay_to_ticks(0.03, CTRL_DT) == 2  # 0.03 / 0.02 = 1.4999999999999998, still a tie
    assert delay_to_ticks(0.069, CTRL_DT) == 3


# --------------------------------------------------------------------------------------------
# command delay
# --------------------------------------------------------------------------------------------


def _run_distinct_commands(delay: float | tuple[float, float], n: int, seed: int = 0):
    loco = RecordingLocomotion()
    wrapped = CommandDelay(loco, delay)
    wrapped.reset(np.zeros(3), np.random.default_rng(seed))
    sent = [np.array([0.01 * (t + 1), -0.001 * (t + 1), 0.1]) for t in range(n)]
    for c in sent:
        wrapped.set_command(c)
        wrapped.step()
    return wrapped, sent, loco.executed


@pytest.mark.parametrize(("delay", "d"), [(0.0, 0), (0.02, 1), (0.06, 3), (0.08, 4)])
def test_command_arrives_exactly_d_ticks_later(delay: float, d: int) -> None:
    n = 12
    wrapped, sent, executed = _run_distinct_commands(delay, n)
    assert wrapped.delay_ticks == d
    assert wrapped.delay_seconds == pytest.approx(d * CTRL_DT, abs=1e-15)
    assert len(executed) == n
    for t in range(n):
        expected = sent[t - d] if t >= d else np.zeros(3)
        np.testing.assert_array_equal(executed[t], expected, err_msg=f"tick {t}")


def test_held_command_is_delayed_like_a_resent_one() -> None:
    loco = RecordingLocomotion()
    wrapped = CommandDelay(loco, 0.06)
    wrapped.reset(np.zeros(3), np.random.default_rng(0))
    c = np.array([0.5, 0.1, -0.2])
    for t in range(10):
        if t == 2:
            wrapped.set_command(c)  # set once, then held
        wrapped.step()
    for t, u in enumerate(loco.executed):
        np.testing.assert_array_equal(u, c if t >= 2 + 3 else np.zeros(3), err_msg=f"tick {t}")


def test_impulse_response_of_delayed_robot_is_shifted() -> None:
    """The robot's trajectory under a delayed command equals the undelayed one, shifted by d."""
    n = 15
    _, _, executed0 = _run_distinct_commands(0.0, n)
    _, _, executed3 = _run_distinct_commands(0.06, n)
    for t in range(3, n):
        np.testing.assert_array_equal(executed3[t], executed0[t - 3])


def test_reset_clears_queue_and_held_command() -> None:
    loco = RecordingLocomotion()
    wrapped = CommandDelay(loco, 0.04)
    rng = np.random.default_rng(0)
    wrapped.reset(np.zeros(3), rng)
    for _ in range(5):
        wrapped.set_command(np.ones(3))
        wrapped.step()
    wrapped.reset(np.zeros(3), rng)
    np.testing.assert_array_equal(wrapped.pending_commands, np.zeros((2, 3)))
    np.testing.assert_array_equal(wrapped.held_command, np.zeros(3))
    for _ in range(3):
        wrapped.step()
    for u in loco.executed:
        np.testing.assert_array_equal(u, np.zeros(3))


def test_command_is_copied() -> None:
    loco = RecordingLocomotion()
    wrapped = CommandDelay(loco, 0.02)
    wrapped.reset(np.zeros(3), np.random.default_rng(0))
    c = np.array([0.3, 0.0, 0.0])
    wrapped.set_command(c)
    c[0] = 99.0  # caller reuses its buffer
    wrapped.step()
    wrapped.step()
    np.testing.assert_array_equal(loco.executed[1], [0.3, 0.0, 0.0])


def test_delay_range_covers_range_with_quantised_uniform_distribution() -> None:
    wrapped = CommandDelay(RecordingLocomotion(), (0.0, 0.08))
    rng = np.random.default_rng(123)
    n = 8000
    ticks = np.empty(n, dtype=int)
    for i in range(n):
        wrapped.reset(np.zeros(3), rng)
        ticks[i] = wrapped.delay_ticks
        assert wrapped.delay_seconds == pytest.approx(ticks[i] * CTRL_DT, abs=1e-15)
    # U(0, 4) ticks rounded to nearest (ties up): P = 1/8, 1/4, 1/4, 1/4, 1/8 for d = 0..4.
    p = np.array([1, 2, 2, 2, 1]) / 8
    counts = np.bincount(ticks, minlength=5)
    assert counts.size == 5 and np.all(counts > 0)
    se = np.sqrt(p * (1 - p) / n)
    np.testing.assert_array_less(np.abs(counts / n - p), 5 * se)


def test_delay_range_is_reproducible_under_seed() -> None:
    def ticks(seed: int) -> list[int]:
        wrapped = CommandDelay(RecordingLocomotion(), (0.0, 0.08))
        rng = np.random.default_rng(seed)
        out = []
        for _ in range(50):
            wrapped.reset(np.zeros(3), rng)
            out.append(wrapped.delay_ticks)
        return out

    assert ticks(7) == ticks(7)
    assert ticks(7) != ticks(8)


def test_fixed_and_range_delays_consume_the_same_randomness() -> None:
    """One uniform per reset either way, so the inner robot's stream does not depend on it."""
    states = []
    for delay in (0.06, (0.0, 0.08)):
        rng = np.random.default_rng(5)
        CommandDelay(RecordingLocomotion(), delay).reset(np.zeros(3), rng)
        states.append(rng.random())
    assert states[0] == states[1]


def test_interface_is_forwarded() -> None:
    inner = _make_locomotion(3)
    wrapped = CommandDelay(inner, 0.06)
    wrapped.reset(np.array([1.0, -2.0, 0.5]), np.random.default_rng(0))
    wrapped.set_obstacles(np.array([[5.0, 5.0], [6.0, 6.0], [7.0, 7.0]]))
    wrapped.set_goal(np.array([3.0, 0.0, 0.0]))
    # No attribute forwarding: backend internals are reached through .locomotion only.
    for name in ("config", "model", "data", "sim_dt", "num_obstacles"):
        assert not hasattr(wrapped, name)
        assert getattr(wrapped.locomotion, name) is getattr(inner, name)
    assert wrapped.ctrl_dt == inner.ctrl_dt
    assert wrapped.locomotion is inner
    np.testing.assert_allclose(wrapped.base_pose(), inner.base_pose())
    np.testing.assert_allclose(wrapped.base_velocity(), inner.base_velocity())
    wrapped.set_command(np.array([0.5, 0.0, 0.0]))
    for _ in range(5):
        wrapped.step()
    assert wrapped.time == pytest.approx(inner.time)
    assert wrapped.time == pytest.approx(5 * inner.ctrl_dt)
    assert wrapped.fallen == inner.fallen
    assert wrapped.obstacle_contact == inner.obstacle_contact
    with pytest.raises(AttributeError):
        _ = wrapped.no_such_attribute


def test_real_locomotion_trajectory_is_shifted_by_delay() -> None:
    """With the real backend: the 0.06 s-delayed run is the undelayed run 3 ticks later."""
    loc_mod = pytest.importorskip("raven_gym.robot.locomotion")
    from raven_gym.config import LocomotionConfig

    def run(delay: float) -> np.ndarray:
        inner = loc_mod.make_locomotion(LocomotionConfig(), 3)
        loco = CommandDelay(inner, delay)
        loco.set_obstacles(np.array([[50.0, 50.0], [60.0, 50.0], [70.0, 50.0]]))
        loco.set_goal(np.array([5.0, 0.0, 0.0]))
        loco.reset(np.zeros(3), np.random.default_rng(0))
        poses = []
        for _ in range(40):
            loco.set_command(np.array([0.5, 0.0, 0.0]))
            loco.step()
            poses.append(loco.base_pose())
        return np.array(poses)

    p0, p3 = run(0.0), run(0.06)
    np.testing.assert_allclose(p3[:3, :2], 0.0, atol=1e-4)  # stands still for 3 ticks
    assert p0[20, 0] > p3[20, 0] + 1e-3  # the delayed robot lags behind ...
    np.testing.assert_allclose(p3[3:], p0[:-3], atol=2e-4)  # ... by exactly 3 ticks


def test_make_command_delay_uses_config() -> None:
    wrapped = make_command_delay(RecordingLocomotion(), DelayNoiseConfig(command_delay=0.06))
    assert wrapped.delay_ticks == 3
    assert wrapped.delay_range == (0.06, 0.06)
    wrapped = make_command_delay(RecordingLocomotion(), DelayNoiseConfig())
    assert wrapped.delay_range == (0.0, 0.08)


# --------------------------------------------------------------------------------------------
# estimators
# --------------------------------------------------------------------------------------------


def _truth(t: int, k: int = 3) -> tuple[np.ndarray, np.ndarray]:
    pose = np.array([0.1 * t, -0.05 * t, wrap_angle(0.3 * t)])
    centers = np.array([[1.0 + 0.01 * t + j, 2.0 - j] for j in range(k)]).reshape(k, 2)
    return pose, centers


def test_true_state_returns_fresh_copies() -> None:
    est = TrueState()
    est.reset(np.random.default_rng(0))
    pose, centers = _truth(1)
    out = est.measure(pose, centers)
    assert isinstance(out, Estimate)
    np.testing.assert_array_equal(out.pose, pose)
    np.testing.assert_array_equal(out.centers, centers)
    pose[0] = 100.0
    centers[0, 0] = 100.0
    assert out.pose[0] != 100.0 and out.centers[0, 0] != 100.0


def test_noise_has_configured_mean_and_deviation() -> None:
    sig_pos, sig_psi, sig_obs = 0.02, 0.03, 0.05
    est = StateNoise(TrueState(), sig_pos, sig_psi, sig_obs)
    est.reset(np.random.default_rng(2024))
    n, k = 20000, 3
    pose, centers = np.array([1.0, -2.0, 0.4]), np.array([[3.0, 1.0], [4.0, -1.0], [5.0, 0.0]])
    err = np.empty((n, 3 + 2 * k))
    for i in range(n):
        out = est.measure(pose, centers)
        err[i, :3] = out.pose - pose
        err[i, 3:] = (out.centers - centers).ravel()
    sig = np.array([sig_pos, sig_pos, sig_psi] + [sig_obs] * (2 * k))
    # Mean: SE = sigma / sqrt(n). Std: SE ~= sigma / sqrt(2 n). Tolerance 5 SE.
    np.testing.assert_array_less(np.abs(err.mean(axis=0)), 5 * sig / np.sqrt(n))
    np.testing.assert_array_less(np.abs(err.std(axis=0, ddof=1) - sig), 5 * sig / np.sqrt(2 * n))
    # Independent components (fresh per axis, per obstacle): |corr| within 5 / sqrt(n).
    corr = np.corrcoef(err.T)
    off = corr[~np.eye(corr.shape[0], dtype=bool)]
    assert np.max(np.abs(off)) < 5 / np.sqrt(n)
    # Fresh every tick: lag-1 autocorrelation ~ 0.
    lag1 = np.array([np.corrcoef(err[1:, c], err[:-1, c])[0, 1] for c in range(err.shape[1])])
    assert np.max(np.abs(lag1)) < 5 / np.sqrt(n)


def test_heading_noise_wraps() -> None:
    sigma = 0.1
    est = StateNoise(TrueState(), 0.0, sigma, 0.0)
    est.reset(np.random.default_rng(1))
    psi = math.pi - 1e-3
    n = 4000
    out = np.array([est.measure([0.0, 0.0, psi], np.zeros((0, 2))).pose[2] for _ in range(n)])
    assert np.all(out >= -math.pi) and np.all(out < math.pi)
    assert np.mean(out < 0) > 0.3  # about half crossed the +-pi seam
    err = np.angle(np.exp(1j * (out - psi)))  # independent wrap
    assert abs(err.mean()) < 5 * sigma / np.sqrt(n)
    assert abs(err.std(ddof=1) - sigma) < 5 * sigma / np.sqrt(2 * n)


@pytest.mark.parametrize(
    "angle",
    [
        0.0,
        1.0,
        -1.0,
        math.pi,
        -math.pi,
        3 * math.pi,
        -3 * math.pi,
        7.5,
        -7.5,
        100.0,
        float(np.nextafter(-math.pi, -np.inf)),
        float(np.nextafter(math.pi, np.inf)),
        -1e-17,
    ],
)
def test_wrap_angle_range_and_value(angle: float) -> None:
    from raven_gym._angles import wrap_scalar as _wrap_scalar

    for out in (wrap_angle(angle), _wrap_scalar(angle)):
        assert -math.pi <= out < math.pi
        assert math.isclose(math.cos(out), math.cos(angle), abs_tol=1e-12)
        assert math.isclose(math.sin(out), math.sin(angle), abs_tol=1e-12)
    vec = wrap_angle(np.array([angle, angle + 2 * math.pi]))
    assert vec.shape == (2,) and np.all(vec >= -math.pi) and np.all(vec < math.pi)


def test_zero_sigma_is_exact_truth() -> None:
    est = make_estimator(DelayNoiseConfig.clean(), CTRL_DT)
    est.reset(np.random.default_rng(0))
    for t in range(5):
        pose, centers = _truth(t)
        out = est.measure(pose, centers)
        np.testing.assert_array_equal(out.pose, pose)
        np.testing.assert_array_equal(out.centers, centers)


@pytest.mark.parametrize(("delay", "d"), [(0.0, 0), (0.02, 1), (0.06, 3), (0.08, 4)])
def test_state_delay_returns_exactly_d_ticks_old_truth(delay: float, d: int) -> None:
    est = StateDelay(TrueState(), delay, CTRL_DT)
    est.reset(np.random.default_rng(0))
    assert est.delay_ticks == d
    for t in range(12):
        out = est.measure(*_truth(t))
        old_pose, old_centers = _truth(max(t - d, 0))  # before history: the first measurement
        np.testing.assert_array_equal(out.pose, old_pose, err_msg=f"tick {t}")
        np.testing.assert_array_equal(out.centers, old_centers, err_msg=f"tick {t}")


def test_state_delay_range_and_reset_clears_history() -> None:
    est = StateDelay(TrueState(), (0.02, 0.1), CTRL_DT)
    rng = np.random.default_rng(3)
    seen = set()
    for _ in range(40):
        est.reset(rng)
        d = est.delay_ticks
        seen.add(d)
        assert 1 <= d <= 5
        for t in range(8):
            out = est.measure(*_truth(t + 100 * d))
            np.testing.assert_array_equal(out.pose, _truth(max(t - d, 0) + 100 * d)[0])
    assert seen == {1, 2, 3, 4, 5}


def test_state_delay_outputs_are_fresh() -> None:
    est = StateDelay(TrueState(), 0.06, CTRL_DT)
    est.reset(np.random.default_rng(0))
    a = est.measure(*_truth(0))
    a.pose[0] = 42.0
    b = est.measure(*_truth(1))
    assert b.pose[0] == _truth(0)[0][0]


def test_noise_before_delay_ordering() -> None:
    """make_estimator: output at t == noise-only output at t - d (noise attached at measurement)."""
    noisy = DelayNoiseConfig(state_delay=0.0)
    delayed = DelayNoiseConfig(state_delay=0.06)
    a, b = make_estimator(noisy, CTRL_DT), make_estimator(delayed, CTRL_DT)
    a.reset(np.random.default_rng(11))
    b.reset(np.random.default_rng(11))
    outs_a = [a.measure(*_truth(t)) for t in range(15)]
    outs_b = [b.measure(*_truth(t)) for t in range(15)]
    for t in range(15):
        np.testing.assert_array_equal(outs_b[t].pose, outs_a[max(t - 3, 0)].pose)
        np.testing.assert_array_equal(outs_b[t].centers, outs_a[max(t - 3, 0)].centers)


def _noise_stream(seed: int, config: DelayNoiseConfig, n: int = 30) -> np.ndarray:
    est = make_estimator(config, CTRL_DT)
    est.reset(np.random.default_rng(seed))
    pose, centers = np.array([1.0, 2.0, 0.1]), np.array([[3.0, 4.0], [5.0, 6.0]])
    return np.array(
        [
            np.concatenate([o.pose, o.centers.ravel()])
            for o in (est.measure(pose, centers) for _ in range(n))
        ]
    )


def test_same_seed_same_stream_bit_for_bit() -> None:
    cfg = DelayNoiseConfig()
    np.testing.assert_array_equal(_noise_stream(9, cfg), _noise_stream(9, cfg))
    assert not np.array_equal(_noise_stream(9, cfg), _noise_stream(10, cfg))


def test_noise_stream_independent_of_commands_and_shared_generator_use() -> None:
    """Same seed, different command sequences: the measurement noise is identical.

    The locomotion double shares the generator and consumes it every tick, and the commands
    change the trajectory (the truth), yet the noise is the same sequence.
    """
    cfg = DelayNoiseConfig(command_delay=(0.0, 0.08), state_delay=0.0)

    def noise(
        command_fn: Callable[[int], np.ndarray],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        rng = np.random.default_rng(77)
        loco = make_command_delay(RecordingLocomotion(2), cfg)
        est = make_estimator(cfg, CTRL_DT)
        centers = np.array([[3.0, 0.0], [4.0, 1.0]])
        loco.reset(np.zeros(3), rng)
        est.reset(rng)
        pose_err, obs_err, poses = [], [], []
        for t in range(60):
            loco.set_command(command_fn(t))
            loco.step()
            pose = loco.base_pose()
            out = est.measure(pose, centers)
            poses.append(pose)
            pose_err.append(
                np.concatenate([out.pose[:2] - pose[:2], [wrap_angle(out.pose[2] - pose[2])]])
            )
            obs_err.append(out.centers - centers)
            if t % 7 == 0:
                rng.random(int(command_fn(t)[0] * 10) + 1)  # action-dependent use elsewhere
        return np.array(pose_err), np.array(obs_err), np.array(poses)

    pe_a, oe_a, poses_a = noise(lambda t: np.zeros(3))
    pe_b, oe_b, poses_b = noise(lambda t: np.array([0.8, 0.2 * math.sin(t), 0.5]))
    assert not np.allclose(poses_a, poses_b)  # the truths differ ...
    np.testing.assert_array_equal(oe_a, oe_b)  # ... the noise does not
    np.testing.assert_allclose(pe_a, pe_b, rtol=0, atol=1e-12)


def test_obstacle_count_zero_is_supported() -> None:
    est = make_estimator(DelayNoiseConfig(), CTRL_DT)
    est.reset(np.random.default_rng(0))
    out = est.measure(np.zeros(3), np.zeros((0, 2)))
    assert out.centers.shape == (0, 2)


def test_measure_before_reset_raises() -> None:
    with pytest.raises(RuntimeError, match="reset"):
        StateNoise(TrueState(), 0.1, 0.1, 0.1).measure(np.zeros(3), np.zeros((1, 2)))


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("delay", "fragment"),
    [
        (-0.02, "-0.02"),
        ((0.08, 0.02), "low <= high"),
        ((-0.1, 0.02), ">= 0"),
        (math.nan, "nan"),
        (math.inf, "inf"),
        ((0.0, math.nan), "finite"),
        ((0.0, 0.02, 0.04), "shape"),
        ("soon", "soon"),
    ],
)
def test_bad_delay_raises_naming_argument(delay: object, fragment: str) -> None:
    for make in (
        lambda: CommandDelay(RecordingLocomotion(), delay),
        lambda: StateDelay(TrueState(), delay, CTRL_DT),
    ):
        with pytest.raises(ValueError, match="delay") as info:
            make()
        assert fragment in str(info.value)


@pytest.mark.parametrize("ctrl_dt", [0.0, -0.02, math.nan])
def test_bad_ctrl_dt_raises(ctrl_dt: float) -> None:
    with pytest.raises(ValueError, match="ctrl_dt"):
        StateDelay(TrueState(), 0.06, ctrl_dt)
    with pytest.raises(ValueError, match="ctrl_dt"):
        delay_to_ticks(0.06, ctrl_dt)


def test_ctrl_dt_must_match_locomotion() -> None:
    with pytest.raises(ValueError, match=r"ctrl_dt.*0\.02.*0\.01"):
        CommandDelay(RecordingLocomotion(ctrl_dt=0.02), 0.06, ctrl_dt=0.01)
    assert CommandDelay(RecordingLocomotion(), 0.06, ctrl_dt=0.02).delay_ticks == 3


def test_not_a_locomotion_raises() -> None:
    with pytest.raises(ValueError, match="locomotion"):
        CommandDelay(object(), 0.06, ctrl_dt=0.02)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", ["sigma_pos", "sigma_psi", "sigma_obs"])
@pytest.mark.parametrize("value", [-0.01, math.nan, math.inf])
def test_bad_sigma_raises_naming_argument(name: str, value: float) -> None:
    kwargs = {"sigma_pos": 0.02, "sigma_psi": 0.02, "sigma_obs": 0.02, name: value}
    with pytest.raises(ValueError, match=name) as info:
        StateNoise(TrueState(), **kwargs)
    assert repr(value) in str(info.value) or str(value) in str(info.value)


@pytest.mark.parametrize(
    ("command", "fragment"),
    [(np.zeros(2), "shape"), (np.zeros((3, 1)), "shape"), ([0.1, math.nan, 0.0], "finite")],
)
def test_bad_command_raises(command: object, fragment: str) -> None:
    wrapped = CommandDelay(RecordingLocomotion(), 0.06)
    with pytest.raises(ValueError, match="command") as info:
        wrapped.set_command(command)  # type: ignore[arg-type]
    assert fragment in str(info.value)


@pytest.mark.parametrize(
    ("pose", "centers", "name"),
    [
        (np.zeros(2), np.zeros((3, 2)), "pose"),
        (np.array([0.0, math.inf, 0.0]), np.zeros((3, 2)), "pose"),
        (np.zeros(3), np.zeros((3, 3)), "centers"),
        (np.zeros(3), np.zeros(6), "centers"),
        (np.zeros(3), np.full((1, 2), math.nan), "centers"),
    ],
)
def test_bad_measurement_raises(pose: np.ndarray, centers: np.ndarray, name: str) -> None:
    est = make_estimator(DelayNoiseConfig(), CTRL_DT)
    est.reset(np.random.default_rng(0))
    with pytest.raises(ValueError, match=name):
        est.measure(pose, centers)


def test_bad_rng_raises() -> None:
    with pytest.raises(ValueError, match="rng"):
        make_estimator(DelayNoiseConfig(), CTRL_DT).reset(42)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="rng"):
        CommandDelay(RecordingLocomotion(), 0.06).reset(np.zeros(3), 42)  # type: ignore[arg-type]


def test_config_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="command_delay"):
        DelayNoiseConfig(command_delay=(0.08, 0.0))
    with pytest.raises(ValueError, match="state_delay"):
        DelayNoiseConfig(state_delay=-0.02)
    with pytest.raises(ValueError, match="sigma_obs"):
        DelayNoiseConfig(sigma_obs=-1.0)


def test_trusted_truth_noise_matches_the_validating_path() -> None:
    """StateNoise over TrueState(validate=False) (the environments' estimator) gives the same
    stream bit for bit as over the validating TrueState, with fresh arrays (the inputs are
    never written, and the outputs are not views of them)."""
    pose = np.array([1.0, -2.0, 3.1])
    centers = np.array([[0.5, 0.25], [-1.0, 4.0], [2.0, 2.0]])
    fast = StateNoise(TrueState(validate=False), 0.1, 0.3, 0.2)
    slow = StateNoise(TrueState(validate=True), 0.1, 0.3, 0.2)
    fast.reset(np.random.default_rng(4))
    slow.reset(np.random.default_rng(4))
    for _ in range(50):
        a, b = fast.measure(pose, centers), slow.measure(pose, centers)
        np.testing.assert_array_equal(a.pose, b.pose)
        np.testing.assert_array_equal(a.centers, b.centers)
        assert -np.pi <= a.pose[2] < np.pi
        assert not np.shares_memory(a.pose, pose) and not np.shares_memory(a.centers, centers)
    np.testing.assert_array_equal(pose, [1.0, -2.0, 3.1])
    np.testing.assert_array_equal(centers, [[0.5, 0.25], [-1.0, 4.0], [2.0, 2.0]])
