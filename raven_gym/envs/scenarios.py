"""Navigation scenarios: start pose, goal pose and obstacle centres.

A :class:`Scenario` is what an episode is made of. Random scenarios follow DESIGN §3: start and
goal headings uniform, start–goal distance in ``ScenarioConfig.start_goal_distance``, K
obstacles placed so that the straight start–goal line is usually blocked, start and goal clear of
every keep-out circle, everything inside the arena. Named fixed scenarios (``"paper"`` is the
paper's §V example) are selected by name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from raven_gym._validation import require_array
from raven_gym.config import ScenarioConfig, TaskConfig


@dataclass(frozen=True)
class Scenario:
    """One navigation problem.

    Attributes:
        start: (3,) start pose (x [m], y [m], psi [rad]) in the world frame.
        goal: (3,) goal pose (x, y, psi).
        centers: (K, 2) obstacle centres [m].
        name: scenario name (``"random"`` for sampled ones).
    """

    start: np.ndarray
    goal: np.ndarray
    centers: np.ndarray
    name: str = "custom"

    @property
    def num_obstacles(self) -> int:
        return int(self.centers.shape[0])

    @classmethod
    def from_values(cls, start, goal, centers, name: str = "custom") -> Scenario:
        """Validated constructor from array-likes (raises ValueError naming the field)."""
        start_a = require_array("start", start, (3,))
        goal_a = require_array("goal", goal, (3,))
        centers_a = require_array("obstacles", np.reshape(centers, (-1, 2)), (None, 2))
        return cls(start_a, goal_a, centers_a, name)


#: Named fixed scenarios. Each value is (start, goal, centers).
NAMED_SCENARIOS: dict[
    str, tuple[tuple[float, ...], tuple[float, ...], tuple[tuple[float, float], ...]]
] = {
    # The paper's representative scenario (§V-A, Fig. "example").
    "paper": ((3.0, -1.0, -1.57), (6.0, 1.8, 0.0), ((5.4, -1.4), (4.4, 1.0), (3.0, 1.5))),
    # A narrow gap between two keep-out circles straight ahead, a third one behind it.
    "gap": ((0.5, 0.0, 0.0), (8.0, 0.3, 0.0), ((4.0, 1.15), (4.0, -1.15), (6.3, 0.6))),
    # Slalom: alternate sides.
    "slalom": ((0.5, 0.0, 0.0), (8.5, 0.0, 0.0), ((2.5, 0.5), (4.5, -0.5), (6.5, 0.5))),
}


def named_scenario(name: str, num_obstacles: int) -> Scenario:
    """Return the named fixed scenario; it must have ``num_obstacles`` obstacles."""
    if name not in NAMED_SCENARIOS:
        raise ValueError(
            f"scenario must be 'random' or one of {tuple(NAMED_SCENARIOS)}, got {name!r}"
        )
    start, goal, centers = NAMED_SCENARIOS[name]
    if len(centers) != num_obstacles:
        raise ValueError(
            f"scenario {name!r} has {len(centers)} obstacles but num_obstacles={num_obstacles}; "
            f"use num_obstacles={len(centers)} or scenario='random'"
        )
    return Scenario(
        np.array(start, dtype=np.float64),
        np.array(goal, dtype=np.float64),
        np.array(centers, dtype=np.float64).reshape(-1, 2),
        name,
    )


def _segment_point_distance(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Distance from points p (n, 2) to the segment a–b."""
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(a + t[:, None] * ab - p, axis=1)


def sample_scenario(
    rng: np.random.Generator,
    config: ScenarioConfig,
    task: TaskConfig,
    max_tries: int = 100,
) -> Scenario:
    """Sample a random scenario (DESIGN §3 "Episodes").

    Start and goal: the distance d ~ U(start_goal_distance) and the direction are drawn first
    (directions that cannot fit d inside the arena shrunk by ``start_goal_margin`` are redrawn),
    then the midpoint uniformly among the positions that keep both ends inside, so d is exactly
    uniform. Headings uniform in [-pi, pi). Obstacles: with probability ``blocked_fraction`` the
    first centre lies within ``0.6 r_pen`` of the middle part of the start–goal segment, so the
    straight line is blocked; the others are placed near the corridor (within 2.5 m of the
    segment). Every centre lies in the arena and keeps ``r_pen + clearance`` from start and goal
    and ``min_obstacle_gap`` from the other centres.

    Candidates are drawn in fixed-size batches and the first valid one is taken, so the number
    of draws depends only on the generator state: the same seed gives the same scenario, bit
    for bit.
    """
    cx, cy = config.arena_center
    hx, hy = 0.5 * config.arena[0], 0.5 * config.arena[1]
    lo = np.array([cx - hx, cy - hy])
    hi = np.array([cx + hx, cy + hy])
    margin = config.start_goal_margin
    keep = task.r_pen + config.clearance
    d_lo, d_hi = config.start_goal_distance
    k = config.num_obstacles
    batch = 64
    span = (hi - lo) - 2.0 * margin  # room for the start-goal vector per axis
    for _ in range(max_tries):
        dist = rng.uniform(d_lo, d_hi)
        ang = rng.uniform(-math.pi, math.pi, size=batch)
        vec = dist * np.column_stack([np.cos(ang), np.sin(ang)])
        fits = np.all(np.abs(vec) <= span, axis=1)
        mid_u = rng.uniform(0.0, 1.0, size=2)
        headings = rng.uniform(-math.pi, math.pi, size=2)
        blocked = rng.uniform() < config.blocked_fraction
        # Obstacle candidates: along-segment parameter t and lateral offset, per obstacle.
        t_first = rng.uniform(0.3, 0.7, size=batch)
        off_first = rng.uniform(-0.6, 0.6, size=batch) * task.r_pen
        t_other = rng.uniform(0.1, 0.9, size=(max(k, 1), batch))
        off_other = rng.uniform(-2.5, 2.5, size=(max(k, 1), batch))
        if not np.any(fits):
            continue
        v = vec[int(np.argmax(fits))]
        # Midpoints keeping both ends inside: a box of size span - |v| per axis.
        mid = lo + margin + 0.5 * np.abs(v) + mid_u * (span - np.abs(v))
        start_xy, goal_xy = mid - 0.5 * v, mid + 0.5 * v
        seg = goal_xy - start_xy
        normal = np.array([-seg[1], seg[0]]) / max(float(np.linalg.norm(seg)), 1e-12)
        centers = np.zeros((k, 2))
        ok = True
        for j in range(k):
            if j == 0 and blocked:
                t, off = t_first, off_first
            else:
                t, off = t_other[j], off_other[j]
            cand = start_xy + t[:, None] * seg + off[:, None] * normal
            valid = np.all((cand >= lo) & (cand <= hi), axis=1)
            valid &= np.linalg.norm(cand - start_xy, axis=1) >= keep
            valid &= np.linalg.norm(cand - goal_xy, axis=1) >= keep
            for q in range(j):
                valid &= np.linalg.norm(cand - centers[q], axis=1) >= config.min_obstacle_gap
            if not np.any(valid):
                ok = False
                break
            centers[j] = cand[int(np.argmax(valid))]
        if not ok:
            continue
        start = np.array([start_xy[0], start_xy[1], headings[0]])
        goal = np.array([goal_xy[0], goal_xy[1], headings[1]])
        return Scenario(start, goal, centers, "random")
    raise RuntimeError(  # pragma: no cover - the defaults succeed within a few tries
        f"could not sample a scenario in {max_tries} batches with {config!r}"
    )


def line_blocked(scenario: Scenario, r_pen: float) -> bool:
    """Whether the straight start–goal segment enters any keep-out circle."""
    if scenario.num_obstacles == 0:
        return False
    d = _segment_point_distance(scenario.start[:2], scenario.goal[:2], scenario.centers)
    return bool(np.any(d < r_pen))
