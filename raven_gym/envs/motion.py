"""Moving obstacles: the kinematic motion of the obstacle centres, one step per control tick.

Modes (``ScenarioConfig.obstacle_motion``):

* ``"static"``: nothing moves (the paper; no object of this module is built).
* ``"constant_velocity"``: obstacle j moves at a constant velocity ``v_j`` (speed drawn
  uniformly in ``[0, max_obstacle_speed]``, direction uniform); its centre is reflected at the
  arena's border (specular: the position is mirrored back inside and the normal velocity
  component flips), so with ``L`` the arena length along an axis and ``lo`` its lower border
  the centre is the triangle wave ``lo + tri(x_0 - lo + v t)``, ``tri(s) = L - |L - s mod 2L|``.
* ``"pursuit"``: obstacle j moves at its drawn speed ``s_j`` along its heading ``theta_j``,
  which turns towards the robot's true position by at most ``pursuit_turn_rate * ctrl_dt``
  per tick (the pursuit law of the DAVG cf-MPC paper's opponents, with bounded speed and turn
  rate); reflected at the border like the others (the heading follows the reflected velocity).

Scenario kinds that make the motion matter (:data:`MOTION_SCENARIO_KINDS`; a random scenario
first, then its motion): ``"crossing"`` (every obstacle crosses the straight start-goal line
at right angles, timed to be on the line when a robot at 0.7 m/s would get there),
``"head_on"`` (the obstacle nearest the goal starts on the line, 70 % of the way, and comes
straight at the start; the others move at constant velocity) and ``"pursuer"`` (one obstacle
pursues the robot; the others move at constant velocity). Their speeds are drawn in
``[max_obstacle_speed / 2, max_obstacle_speed]``.

Obstacles are mocap bodies in MuJoCo: they move through each other, and touching the robot is
a fall as with static ones.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from raven_gym._angles import wrap_scalar

__all__ = ["MOTION_SCENARIO_KINDS", "MotionDraw", "ObstacleMotion", "VelocityEstimator",
           "draw_motion", "reflect_axis"]

#: Scenario kinds whose obstacles move in a pattern of their own (need a moving
#: ``obstacle_motion``).
MOTION_SCENARIO_KINDS = ("crossing", "head_on", "pursuer")

#: The robot speed the ``"crossing"`` timing assumes [m/s].
CROSSING_ROBOT_SPEED = 0.7
#: Where ``"head_on"``'s obstacle starts, as a fraction of the start-goal line.
HEAD_ON_FRACTION = 0.7


@dataclass(frozen=True)
class MotionDraw:
    """The initial motion of an episode's obstacles.

    Attributes:
        centers: (K, 2) initial centres [m] (a kind may move them off the scenario's).
        velocities: (K, 2) initial velocities [m/s], world frame.
        pursuers: (K,) bool, the obstacles that steer towards the robot.
    """

    centers: np.ndarray
    velocities: np.ndarray
    pursuers: np.ndarray


def reflect_axis(x: float, v: float, lo: float, hi: float) -> tuple[float, float]:
    """One axis of the border reflection: ``x`` mirrored back into ``[lo, hi]`` and ``v``
    flipped if it left (a step shorter than the arena, so one mirror suffices)."""
    if x < lo:
        return 2.0 * lo - x, -v
    if x > hi:
        return 2.0 * hi - x, -v
    return x, v


class ObstacleMotion:
    """The obstacle centres and velocities of one episode, advanced tick by tick.

    Args:
        lo, hi: (2,) the arena's lower and upper corners [m]; the centres stay inside.
        turn_rate: largest turn rate of a pursuer [rad/s].
        dt: control tick [s].
    """

    def __init__(self, lo: np.ndarray, hi: np.ndarray, turn_rate: float, dt: float) -> None:
        self.lo = (float(lo[0]), float(lo[1]))
        self.hi = (float(hi[0]), float(hi[1]))
        self.max_turn = float(turn_rate) * float(dt)
        self.dt = float(dt)
        self._pos: list[list[float]] = []
        self._vel: list[list[float]] = []
        self._speed: list[float] = []
        self._heading: list[float] = []
        self._pursuer: list[bool] = []

    def reset(self, draw: MotionDraw) -> None:
        self._pos = draw.centers.tolist()
        self._vel = draw.velocities.tolist()
        self._speed = [math.hypot(vx, vy) for vx, vy in self._vel]
        self._heading = [math.atan2(vy, vx) for vx, vy in self._vel]
        self._pursuer = [bool(p) for p in draw.pursuers.tolist()]

    def step(self, robot_x: float, robot_y: float) -> None:
        """Advance every obstacle one tick (pursuers turn towards ``(robot_x, robot_y)``)."""
        dt, (lx, ly), (hx, hy) = self.dt, self.lo, self.hi
        pursuer, heading, max_turn = self._pursuer, self._heading, self.max_turn
        for j, (p, v) in enumerate(zip(self._pos, self._vel)):
            px, py = p
            if pursuer[j]:
                want = math.atan2(robot_y - py, robot_x - px)
                turn = wrap_scalar(want - heading[j])
                turn = min(max_turn, max(-max_turn, turn))
                theta = heading[j] + turn
                sp = self._speed[j]
                vx, vy = sp * math.cos(theta), sp * math.sin(theta)
            else:
                vx, vy = v
            x, y = px + dt * vx, py + dt * vy
            if x < lx or x > hx:  # reflect_axis, inlined (the common case skips it)
                x, vx = reflect_axis(x, vx, lx, hx)
            if y < ly or y > hy:
                y, vy = reflect_axis(y, vy, ly, hy)
            p[0], p[1], v[0], v[1] = x, y, vx, vy
            if pursuer[j] and (vx or vy):
                heading[j] = math.atan2(vy, vx)

    @property
    def centers_list(self) -> list[list[float]]:
        """The current centres as lists (the caller must not modify them)."""
        return self._pos

    @property
    def velocities_list(self) -> list[list[float]]:
        """The current velocities as lists (the caller must not modify them)."""
        return self._vel

    @property
    def centers(self) -> np.ndarray:
        """(K, 2) fresh array of the current centres [m]."""
        return np.array(self._pos, dtype=np.float64).reshape(-1, 2)

    @property
    def velocities(self) -> np.ndarray:
        """(K, 2) fresh array of the current velocities [m/s]."""
        return np.array(self._vel, dtype=np.float64).reshape(-1, 2)


class VelocityEstimator:
    """The estimated obstacle velocities: the truth plus N(0, sigma^2) per axis, drawn fresh
    every tick (2K normals per tick, always), then delayed by the state estimate's delay in
    ticks (as the positions: ``raven_gym.envs.estimation.make_estimator``).

    Args:
        sigma: std of the velocity noise [m/s] (``DelayNoiseConfig.sigma_obs_vel``).
    """

    #: Ticks of noise drawn at a time (one ``standard_normal`` call per block).
    BLOCK = 256

    def __init__(self, sigma: float) -> None:
        self.sigma = float(sigma)
        self._rng = np.random.default_rng(0)
        self._history: deque = deque(maxlen=1)
        self._noise: list[list[float]] = []
        self._next = 0

    def reset(self, rng: np.random.Generator, delay_ticks: int) -> None:
        self._rng = rng
        self._history = deque(maxlen=int(delay_ticks) + 1)
        self._noise, self._next = [], 0

    def measure(self, velocities: list[list[float]]) -> list[list[float]]:
        """This tick's estimate from the true ``velocities`` (K pairs); fresh lists. The
        noise comes in blocks of :attr:`BLOCK` ticks from the episode's stream (the same
        numbers, in the same order, as one draw of 2K per tick)."""
        if self._next == len(self._noise):
            k = len(velocities)
            block = self.sigma * self._rng.standard_normal((self.BLOCK, 2 * k))
            self._noise, self._next = block.tolist(), 0
        n = self._noise[self._next]
        self._next += 1
        noisy = [[vx + n[2 * j], vy + n[2 * j + 1]] for j, (vx, vy) in enumerate(velocities)]
        self._history.append(noisy)
        return self._history[0]


def _uniform_directions(rng: np.random.Generator, speeds: np.ndarray) -> np.ndarray:
    angle = rng.uniform(-math.pi, math.pi, size=speeds.shape[0])
    return np.stack([speeds * np.cos(angle), speeds * np.sin(angle)], axis=1)


def draw_motion(kind: str, mode: str, start: np.ndarray, goal: np.ndarray,
                centers: np.ndarray, lo: np.ndarray, hi: np.ndarray, max_speed: float,
                keep: float, rng: np.random.Generator) -> MotionDraw:
    """The initial motion of an episode.

    Args:
        kind: the scenario kind (one of :data:`MOTION_SCENARIO_KINDS` sets its own pattern;
            any other kind gets ``mode``'s draw).
        mode: ``"constant_velocity"`` or ``"pursuit"``.
        start, goal: (3,) poses; centers: (K, 2) the scenario's centres.
        lo, hi: (2,) arena corners. max_speed: [m/s]. keep: the distance a moved centre keeps
            from the start and the goal (r_pen + clearance) [m].
        rng: the episode's motion stream (a fixed number of draws per kind).
    """
    k = centers.shape[0]
    centers = np.array(centers, dtype=np.float64).reshape(k, 2)
    speeds = rng.uniform(0.0, max_speed, size=k)
    velocities = _uniform_directions(rng, speeds)
    pursuers = np.full(k, mode == "pursuit")
    if kind not in MOTION_SCENARIO_KINDS or k == 0:
        return MotionDraw(centers, velocities, pursuers)
    pursuers[:] = False
    fast = rng.uniform(0.5 * max_speed, max_speed, size=k)
    sides = np.where(rng.uniform(size=k) < 0.5, -1.0, 1.0)
    s_xy, g_xy = np.asarray(start[:2], float), np.asarray(goal[:2], float)
    line = g_xy - s_xy
    length = float(np.hypot(*line))
    u = line / length if length > 0 else np.array([1.0, 0.0])
    n = np.array([-u[1], u[0]])
    if kind == "crossing":
        for j in range(k):
            along = float(np.clip((centers[j] - s_xy) @ u, 0.0, length))
            on_line = s_xy + along * u
            offset = fast[j] * along / CROSSING_ROBOT_SPEED
            for side in (sides[j], -sides[j]):  # the drawn side, else the other one
                c = on_line + side * offset * n
                if _inside(c, lo, hi) and _clear(c, s_xy, g_xy, keep):
                    centers[j], velocities[j] = c, -side * fast[j] * n
                    break
            else:  # neither side fits the arena: cross at the drawn side from the line itself
                velocities[j] = -sides[j] * fast[j] * n
    elif kind == "head_on":
        j = int(np.argmin(np.hypot(*(centers - g_xy).T)))
        centers[j] = s_xy + HEAD_ON_FRACTION * line
        velocities[j] = -fast[j] * u
    else:  # "pursuer": the obstacle farthest from the start
        j = int(np.argmax(np.hypot(*(centers - s_xy).T)))
        pursuers[j] = True
        theta = math.atan2(s_xy[1] - centers[j, 1], s_xy[0] - centers[j, 0])
        velocities[j] = fast[j] * np.array([math.cos(theta), math.sin(theta)])
    return MotionDraw(centers, velocities, pursuers)


def _inside(c: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    return bool(np.all(c >= lo) and np.all(c <= hi))


def _clear(c: np.ndarray, s_xy: np.ndarray, g_xy: np.ndarray, keep: float) -> bool:
    return bool(np.hypot(*(c - s_xy)) >= keep and np.hypot(*(c - g_xy)) >= keep)
