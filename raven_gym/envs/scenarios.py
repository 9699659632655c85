"""Navigation scenarios: start pose, goal pose and obstacle centres.

A :class:`Scenario` is what an episode is made of. Random scenarios: start and goal headings
uniform, start–goal distance in ``ScenarioConfig.start_goal_distance``, K
obstacles placed so that the straight start–goal line is usually blocked, start and goal clear of
every keep-out circle, everything inside the arena. Named fixed scenarios (``"paper"`` is the
paper's §V example) are selected by name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from raven_gym._validation import require_array
from raven_gym.config import MAX_COORDINATE, ScenarioConfig, TaskConfig, replace


def _has_rows(value) -> bool:
    """Whether ``value`` has a non-empty first axis (``[[]]`` has one row of length 0)."""
    return np.ndim(value) >= 2 and np.shape(value)[0] > 0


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
    def from_values(
        cls, start, goal, centers, name: str = "custom", num_obstacles: int | None = None
    ) -> Scenario:
        """Validated constructor from array-likes (raises ValueError naming the field).

        ``start`` and ``goal`` must have shape (3,), ``centers`` shape (K, 2) with K =
        ``num_obstacles`` when given (an empty list is accepted for K = 0); nothing is
        reshaped. Every coordinate must satisfy |x|, |y| <= ``MAX_COORDINATE``.
        """
        start_a = require_array("start", start, (3,))
        goal_a = require_array("goal", goal, (3,))
        if num_obstacles == 0 and np.size(centers) == 0 and not _has_rows(centers):
            centers = np.zeros((0, 2))
        centers_a = require_array("obstacles", centers, (num_obstacles, 2))
        for label, xy in (("start", start_a[:2]), ("goal", goal_a[:2]), ("obstacles", centers_a)):
            if np.any(np.abs(xy) > MAX_COORDINATE):
                raise ValueError(
                    f"{label} coordinates must satisfy |x|, |y| <= {MAX_COORDINATE:g} m (far "
                    f"beyond any arena; keeps the physics accurate), got {xy.tolist()!r}"
                )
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


def replace_name(scenario: Scenario, name: str) -> Scenario:
    """``scenario`` under another name (a scenario kind's, e.g. ``"crossing"``)."""
    return Scenario(scenario.start, scenario.goal, scenario.centers, name)


def arena_bounds(config: ScenarioConfig, task: TaskConfig):
    """(lo, hi, keep, span) of random scenarios: the arena's corners (2,), the distance start
    and goal keep from every centre (r_pen + clearance), and the room for the start-goal
    vector per axis."""
    return _arena(config, task)


def _arena(config: ScenarioConfig, task: TaskConfig):
    """(lo, hi, keep, span) of random scenarios: the arena's corners, the distance start and
    goal keep from every centre, and the room for the start-goal vector per axis."""
    cx, cy = config.arena_center
    hx, hy = 0.5 * config.arena[0], 0.5 * config.arena[1]
    lo = np.array([cx - hx, cy - hy])
    hi = np.array([cx + hx, cy + hy])
    keep = task.r_pen + config.clearance
    span = (hi - lo) - 2.0 * config.start_goal_margin
    return lo, hi, keep, span


def _ends(lo: np.ndarray, margin: float, span: np.ndarray, v: np.ndarray, mid_u: np.ndarray):
    """Start and goal (x, y) of a start-goal vector ``v`` whose midpoint is placed by
    ``mid_u`` in [0, 1)^2 among the midpoints that keep both ends inside, and the unit normal
    of the segment."""
    mid = lo + margin + 0.5 * np.abs(v) + mid_u * (span - np.abs(v))
    start_xy, goal_xy = mid - 0.5 * v, mid + 0.5 * v
    seg = goal_xy - start_xy
    normal = np.array([-seg[1], seg[0]]) / max(float(np.linalg.norm(seg)), 1e-12)
    return start_xy, goal_xy, seg, normal


def _scenario(start_xy: np.ndarray, goal_xy: np.ndarray, headings: np.ndarray,
              centers: np.ndarray, name: str) -> Scenario:
    return Scenario(np.array([start_xy[0], start_xy[1], headings[0]]),
                    np.array([goal_xy[0], goal_xy[1], headings[1]]), centers, name)


def sample_scenario(
    rng: np.random.Generator,
    config: ScenarioConfig,
    task: TaskConfig,
    max_tries: int = 100,
) -> Scenario:
    """Sample a random scenario.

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
    lo, hi, keep, span = _arena(config, task)
    margin = config.start_goal_margin
    d_lo, d_hi = config.start_goal_distance
    k = config.num_obstacles
    batch = 64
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
        start_xy, goal_xy, seg, normal = _ends(lo, margin, span, v, mid_u)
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
        return _scenario(start_xy, goal_xy, headings, centers, "random")
    raise RuntimeError(  # pragma: no cover - the defaults succeed within a few tries
        f"could not sample a scenario in {max_tries} batches with {config!r}"
    )


#: Width range [m] of the gap between the two keep-out circles of a ``"gaps"`` scenario,
#: D - 2 r_pen with D the distance of the pair's centres: from 0.2 m of overlap (closed at the
#: paper's radius r_pen) to 0.6 m open (passable up to a radius of r_pen + 0.3 m).
GAP_WIDTH = (-0.2, 0.6)


def sample_gap_scenario(
    rng: np.random.Generator,
    config: ScenarioConfig,
    task: TaskConfig,
    max_tries: int = 200,
) -> Scenario:
    """Sample a narrow-gap scenario (the profile's ``"gaps"`` kind; K >= 2).

    Start, goal and headings are drawn as in :func:`sample_scenario`. Obstacles 0 and 1 form a
    pair across the start-goal segment: its midpoint at a fraction t ~ U(0.35, 0.65) along the
    segment, shifted sideways by U(-0.3, 0.3) m, the two centres on the segment's normal
    D = 2 r_pen + w apart with w ~ U(:data:`GAP_WIDTH`), so the straight line runs through the
    gap and the gap is open at the paper's radius for w > 0 only. The other obstacles are
    placed near the corridor as in :func:`sample_scenario`. Every centre lies in the arena and
    keeps ``r_pen + clearance`` from start and goal; the pair's partners keep
    ``min_obstacle_gap`` from the other obstacles.
    """
    k = config.num_obstacles
    if k < 2:
        raise ValueError(f"a gaps scenario needs num_obstacles >= 2, got {k}")
    lo, hi, keep, span = _arena(config, task)
    margin = config.start_goal_margin
    d_lo, d_hi = config.start_goal_distance
    for _ in range(max_tries):
        dist = rng.uniform(d_lo, d_hi)
        ang = rng.uniform(-math.pi, math.pi)
        mid_u = rng.uniform(0.0, 1.0, size=2)
        headings = rng.uniform(-math.pi, math.pi, size=2)
        t_pair = rng.uniform(0.35, 0.65)
        shift = rng.uniform(-0.3, 0.3)
        width = rng.uniform(*GAP_WIDTH)
        t_other = rng.uniform(0.1, 0.9, size=max(k - 2, 1))
        off_other = rng.uniform(-2.5, 2.5, size=max(k - 2, 1))
        v = dist * np.array([math.cos(ang), math.sin(ang)])
        if np.any(np.abs(v) > span):
            continue
        start_xy, goal_xy, seg, normal = _ends(lo, margin, span, v, mid_u)
        half = 0.5 * (2.0 * task.r_pen + width)
        gap_mid = start_xy + t_pair * seg + shift * normal
        centers = np.zeros((k, 2))
        centers[0] = gap_mid + half * normal
        centers[1] = gap_mid - half * normal
        for j in range(2, k):
            centers[j] = start_xy + t_other[j - 2] * seg + off_other[j - 2] * normal
        ok = bool(np.all((centers >= lo) & (centers <= hi)))
        ok &= bool(np.all(np.linalg.norm(centers - start_xy, axis=1) >= keep))
        ok &= bool(np.all(np.linalg.norm(centers - goal_xy, axis=1) >= keep))
        for j in range(2, k):
            ok &= bool(np.all(np.linalg.norm(centers[:j] - centers[j], axis=1)
                              >= config.min_obstacle_gap))
        if not ok:
            continue
        return _scenario(start_xy, goal_xy, headings, centers, "gaps")
    raise RuntimeError(  # pragma: no cover - checked feasible when the env is made
        f"could not sample a gaps scenario in {max_tries} tries with {config!r}"
    )


#: A random scenario configuration must sample in one batch at least this often (estimated
#: over ``FEASIBILITY_TRIALS`` seeded batches); then a reset fails to find a scenario in all
#: ``max_tries = 100`` batches with probability below (1 - 0.2)^100 = 2e-10.
MIN_BATCH_SUCCESS = 0.2
FEASIBILITY_TRIALS = 200


def batch_success_rate(config: ScenarioConfig, task: TaskConfig) -> float:
    """Estimated probability that one batch of :func:`sample_scenario` finds a scenario.

    Deterministic (a private generator seeded 0) and stops early once the rate is certain to
    reach ``MIN_BATCH_SUCCESS``.
    """
    rng = np.random.default_rng(0)
    need = math.ceil(MIN_BATCH_SUCCESS * FEASIBILITY_TRIALS)
    ok = 0
    for i in range(FEASIBILITY_TRIALS):
        try:
            sample_scenario(rng, config, task, max_tries=1)
            ok += 1
        except RuntimeError:
            pass
        if ok >= need and i < FEASIBILITY_TRIALS - 1:
            return max(ok / (i + 1), MIN_BATCH_SUCCESS)
    return ok / FEASIBILITY_TRIALS


def check_random_scenarios(config: ScenarioConfig, task: TaskConfig, name: str) -> None:
    """Raise ValueError unless random scenarios of ``config`` can be sampled reliably.

    The obstacle centres must lie in the arena, keep ``min_obstacle_gap`` from each other and
    ``task.r_pen + clearance`` from start and goal, near the start-goal corridor; too many
    obstacles (or a large ``r_pen``) make that impossible or rare. The message gives the largest
    obstacle count that fits with these margins. ``name`` is the argument the user passed.
    """
    if batch_success_rate(config, task) >= MIN_BATCH_SUCCESS:
        return
    fit = config.num_obstacles - 1
    while fit > 0 and batch_success_rate(replace(config, num_obstacles=fit), task) < (
        MIN_BATCH_SUCCESS
    ):
        fit -= 1
    raise ValueError(
        f"{name}={config.num_obstacles} obstacles do not fit random scenarios reliably: at most "
        f"{fit} obstacles fit the arena {config.arena} m with these margins (min_obstacle_gap "
        f"{config.min_obstacle_gap} m between centres, r_pen + clearance = "
        f"{task.r_pen + config.clearance} m from start and goal, start_goal_distance "
        f"{config.start_goal_distance} m); use fewer obstacles, a larger arena, smaller "
        f"margins or a named scenario"
    )
