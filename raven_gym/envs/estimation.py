"""The measurement path: what the MPC and the actor see of the true state.

An :class:`Estimator` turns the true state (robot pose, obstacle centres) into the estimate:
:class:`TrueState` (the truth), :class:`StateNoise` (additive Gaussian noise) and
:class:`StateDelay` (transport delay, in whole ticks: :mod:`~raven_gym.envs.delays`).
:func:`make_estimator` composes them as ``StateDelay(StateNoise(TrueState()))``, identically for
every method.

Randomness and determinism. Every stochastic layer draws from the ``np.random.Generator``
passed to its ``reset`` (the environment derives it from ``self.np_random``) and consumes a
*fixed* amount of it: one uniform per delay at ``reset`` (even when the delay is fixed) and
exactly ``3 + 2K`` standard normals per :meth:`StateNoise.measure` call (even when a sigma is
zero). :class:`StateNoise` moreover takes a private child generator at ``reset``, so its noise
stream depends only on the seed — never on the commands sent, on the delay configuration or on
what else consumes the parent generator during the episode.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from raven_gym._angles import wrap_scalar
from raven_gym._validation import require_non_negative
from raven_gym.envs.delays import (
    DelayInfo,
    DelaySampler,
    DelaySpec,
    checked_array,
    require_generator,
)

if TYPE_CHECKING:
    from raven_gym.config import DelayNoiseConfig


@dataclass(frozen=True, eq=False)
class Estimate:
    """What the MPC and the actor see at one control tick.

    Attributes:
        pose: (3,) robot pose (x [m], y [m], psi [rad]) in the world frame.
        centers: (K, 2) obstacle centres (x, y) [m] in the world frame.
    """

    pose: np.ndarray
    centers: np.ndarray

    def copy(self) -> Estimate:
        """A deep copy (fresh arrays)."""
        return Estimate(pose=self.pose.copy(), centers=self.centers.copy())


class Estimator(ABC):
    """State estimate interface: true state -> estimate, once per control tick.

    Call :meth:`reset` at the start of every episode, then :meth:`measure` exactly once per
    control tick (wrappers with memory, such as :class:`StateDelay`, count ticks by calls).
    """

    @abstractmethod
    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode; all randomness of the episode comes from ``rng``."""

    @abstractmethod
    def measure(self, pose: np.ndarray, centers: np.ndarray) -> Estimate:
        """Estimate from the true ``pose`` (3,) and true obstacle ``centers`` (K, 2).

        Returns an :class:`Estimate` with fresh arrays (never views of the inputs).
        """


class TrueState(Estimator):
    """The truth: returns copies of the inputs (validated: pose (3,), centers (K, 2), finite).

    Args:
        validate: check shapes and finiteness on every call. ``False`` only copies, for a
            caller that passes float64 arrays it has checked already (the environments: the
            pose comes from the simulator, the centres were checked at reset).
    """

    def __init__(self, validate: bool = True) -> None:
        self.validate = bool(validate)

    def reset(self, rng: np.random.Generator) -> None:
        require_generator(rng)

    def measure(self, pose: np.ndarray, centers: np.ndarray) -> Estimate:
        if not self.validate:
            return Estimate(pose=pose.copy(), centers=centers.copy())
        return Estimate(
            pose=checked_array("pose", pose, (3,)),
            centers=checked_array("centers", centers, (None, 2)),
        )

    def __repr__(self) -> str:
        return "TrueState()" if self.validate else "TrueState(validate=False)"


class EstimatorWrapper(Estimator):
    """Base of estimator wrappers: holds the inner estimator and forwards ``reset``."""

    def __init__(self, estimator: Estimator) -> None:
        if not isinstance(estimator, Estimator):
            raise ValueError(
                f"estimator must be an Estimator (TrueState or a wrapper), "
                f"got {type(estimator).__name__}"
            )
        self.estimator = estimator

    def reset(self, rng: np.random.Generator) -> None:
        self.estimator.reset(require_generator(rng))

    @property
    def unwrapped(self) -> Estimator:
        """The innermost estimator."""
        inner: Estimator = self.estimator
        while isinstance(inner, EstimatorWrapper):
            inner = inner.estimator
        return inner


class StateNoise(EstimatorWrapper):
    """Additive zero-mean Gaussian measurement noise, drawn fresh every tick.

    With ``n ~ N(0, I)`` of size ``3 + 2K`` drawn each :meth:`measure` call (always that many,
    also when a sigma is zero):

        x' = x + sigma_pos * n_0,   y' = y + sigma_pos * n_1,
        psi' = wrap(psi + sigma_psi * n_2)                        (to [-pi, pi)),
        o'_j = o_j + sigma_obs * (n_{3+2j}, n_{4+2j})             (j = 0..K-1, per obstacle)

    At :meth:`reset` one integer is drawn from the given generator to seed a private child
    generator, so the noise sequence is a function of the seed alone.

    Args:
        estimator: inner estimator (usually :class:`TrueState`).
        sigma_pos: std of robot position noise per axis [m], >= 0.
        sigma_psi: std of heading noise [rad], >= 0.
        sigma_obs: std of obstacle position noise per axis [m], >= 0.
    """

    def __init__(
        self, estimator: Estimator, sigma_pos: float, sigma_psi: float, sigma_obs: float
    ) -> None:
        super().__init__(estimator)
        self.sigma_pos = require_non_negative("sigma_pos", sigma_pos)
        self.sigma_psi = require_non_negative("sigma_psi", sigma_psi)
        self.sigma_obs = require_non_negative("sigma_obs", sigma_obs)
        self._rng: np.random.Generator | None = None
        self._scale = np.zeros(0)  # per-draw std [sigma_pos, sigma_pos, sigma_psi, sigma_obs...]

    def set_sigmas(self, sigma_pos: float, sigma_psi: float, sigma_obs: float) -> None:
        """Change the three noise levels (a robustness profile's draw); the draws per
        :meth:`measure` stay the same."""
        self.sigma_pos = require_non_negative("sigma_pos", sigma_pos)
        self.sigma_psi = require_non_negative("sigma_psi", sigma_psi)
        self.sigma_obs = require_non_negative("sigma_obs", sigma_obs)
        self._scale = np.zeros(0)  # rebuilt at the next measure

    def reset(self, rng: np.random.Generator) -> None:
        require_generator(rng)
        self._rng = np.random.default_rng(int(rng.integers(0, 2**63)))
        self.estimator.reset(rng)

    def measure(self, pose: np.ndarray, centers: np.ndarray) -> Estimate:
        if self._rng is None:
            raise RuntimeError("StateNoise.measure called before reset(rng)")
        inner = self.estimator
        trusted_truth = type(inner) is TrueState and not inner.validate
        if trusted_truth:  # the truth itself: the sums below are the fresh arrays
            k = centers.shape[0]
        else:
            est = inner.measure(pose, centers)  # fresh arrays: safe to modify in place
            k = est.centers.shape[0]
        if self._scale.shape[0] != 3 + 2 * k:
            self._scale = np.array(
                [self.sigma_pos, self.sigma_pos, self.sigma_psi] + [self.sigma_obs] * (2 * k)
            )
        noise = self._rng.standard_normal(3 + 2 * k)
        noise *= self._scale
        if trusted_truth:
            noisy_pose = pose + noise[:3]
            noisy_centers = centers + noise[3:].reshape(k, 2)
            est = Estimate(pose=noisy_pose, centers=noisy_centers)
        else:
            noisy_pose, noisy_centers = est.pose, est.centers
            noisy_pose += noise[:3]
            noisy_centers += noise[3:].reshape(k, 2)
        noisy_pose[2] = wrap_scalar(noisy_pose.item(2))
        return est  # fresh arrays, now noisy

    def __repr__(self) -> str:
        return (
            f"StateNoise(sigma_pos={self.sigma_pos}, sigma_psi={self.sigma_psi}, "
            f"sigma_obs={self.sigma_obs}, estimator={self.estimator!r})"
        )


class StateDelay(DelayInfo, EstimatorWrapper):
    """Transport delay of the estimate by ``d`` control ticks.

    With ``e_t`` the inner estimate at the ``t``-th :meth:`measure` call after :meth:`reset`
    (t = 0, 1, ...), the output is ``e_{max(t - d, 0)}``: the estimate from ``d`` ticks ago,
    or — before ``d`` ticks of history exist — the oldest one available (the first measurement
    of the episode). ``d = 0`` returns the current estimate.

    Args:
        estimator: inner estimator.
        delay: delay [s], fixed or a ``(low, high)`` range sampled uniformly at every
            :meth:`reset` (one uniform draw, always), quantised with :func:`delay_to_ticks`.
        ctrl_dt: control tick [s] (the rate at which :meth:`measure` is called).
    """

    def __init__(self, estimator: Estimator, delay: DelaySpec, ctrl_dt: float) -> None:
        super().__init__(estimator)
        self._delay = DelaySampler("delay", delay, ctrl_dt)
        self._history: deque[Estimate] = deque(maxlen=self._delay.ticks + 1)

    @property
    def ctrl_dt(self) -> float:
        return self._delay.ctrl_dt

    def reset(self, rng: np.random.Generator) -> None:
        require_generator(rng)
        self._delay.sample(rng)
        self._history = deque(maxlen=self._delay.ticks + 1)
        self.estimator.reset(rng)

    def measure(self, pose: np.ndarray, centers: np.ndarray) -> Estimate:
        est = self.estimator.measure(pose, centers)
        if self._delay.ticks == 0:
            return est  # fresh, and never handed out again
        self._history.append(est)
        return self._history[0].copy()

    def __repr__(self) -> str:
        return (
            f"StateDelay(delay={self.delay_range}, delay_ticks={self.delay_ticks}, "
            f"ctrl_dt={self.ctrl_dt}, estimator={self.estimator!r})"
        )


def make_estimator(
    config: DelayNoiseConfig, ctrl_dt: float, *, validate: bool = True
) -> StateDelay:
    """The estimator of ``config``: ``StateDelay(StateNoise(TrueState()))``.

    Order: noise is added to the measurement when it is taken, then the noisy measurement
    travels through the transport delay — as on the robot, where the localisation/perception
    output (already noisy) reaches the planner late. Consequences: the estimate at tick ``t``
    is ``truth_{t-d} + noise_{t-d}``; the noise sample attached to a given true state does not
    depend on the delay; and since both layers are always present (a zero sigma or a zero delay
    is a no-op that still consumes its fixed draws), the random streams are identical for every
    configuration, method and action sequence under a given seed.

    Args:
        config: delay/noise configuration (``state_delay``, ``sigma_pos``, ``sigma_psi``,
            ``sigma_obs``).
        ctrl_dt: control tick [s].
        validate: passed to :class:`TrueState` (``False``: inputs are trusted).
    """
    noisy = StateNoise(
        TrueState(validate=validate),
        sigma_pos=config.sigma_pos,
        sigma_psi=config.sigma_psi,
        sigma_obs=config.sigma_obs,
    )
    return StateDelay(noisy, config.state_delay, ctrl_dt)


__all__ = [
    "Estimate",
    "Estimator",
    "EstimatorWrapper",
    "StateDelay",
    "StateNoise",
    "TrueState",
    "make_estimator",
]
