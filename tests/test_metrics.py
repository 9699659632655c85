"""Tests of the episode metrics (raven_gym.metrics) against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from raven_gym.metrics import (
    TABLE_ROWS,
    EpisodeMetrics,
    MetricsTracker,
    episode_metrics,
    format_table,
    summarize,
    table_rows,
)

DT = 0.02


def _track(
    positions: np.ndarray,
    centers: np.ndarray,
    *,
    r_pen: float = 1.0,
    success: bool = True,
    fell: bool = False,
    dt: float = DT,
) -> EpisodeMetrics:
    tracker = MetricsTracker(r_pen)
    per_tick = centers.ndim == 3
    tracker.reset(positions[0], centers[0] if per_tick else centers, time=0.0)
    for t in range(1, len(positions)):
        tracker.update(positions[t], centers[t] if per_tick else centers, t * dt)
    return tracker.finish(success=success, fell=fell)


def _line(y: float, x0: float = 0.0, x1: float = 10.0, n: int = 101) -> np.ndarray:
    xs = np.linspace(x0, x1, n)
    return np.stack([xs, np.full(n, y), np.zeros(n)], axis=1)  # poses (x, y, psi)


def test_straight_line_past_obstacle_closest_approach() -> None:
    # y = 0.5 past an obstacle at (5, 0): closest approach 0.5 m at x = 5 (a sample).
    poses = _line(0.5)
    m = _track(poses, np.array([[5.0, 0.0]]))
    assert m.path_length == pytest.approx(10.0, abs=1e-12)
    assert m.max_penetration == pytest.approx(0.5, abs=1e-12)
    assert m.min_clearance == pytest.approx(-0.5, abs=1e-12)
    assert m.time_to_completion == pytest.approx(100 * DT)
    assert m.duration == pytest.approx(100 * DT)
    assert m.n_steps == 100
    assert m.success and not m.fell


def test_straight_line_clear_of_obstacle() -> None:
    m = _track(_line(-1.5), np.array([[5.0, 0.0]]))
    assert m.max_penetration == 0.0
    assert m.min_clearance == pytest.approx(0.5, abs=1e-12)


def test_closest_approach_between_samples_uses_samples() -> None:
    # Samples at x = 0, 1, ..., 10 on y = 0.5; obstacle at x = 4.5: nearest samples at
    # x = 4 and 5, distance sqrt(0.5^2 + 0.5^2).
    m = _track(_line(0.5, n=11), np.array([[4.5, 0.0]]))
    d = math.sqrt(0.5)
    assert m.min_clearance == pytest.approx(d - 1.0, abs=1e-12)
    assert m.max_penetration == pytest.approx(1.0 - d, abs=1e-12)


def test_max_over_obstacles_and_r_pen() -> None:
    # Obstacles at distance 0.9 (x = 2) and 0.3 (x = 7) from the line y = 0.
    centers = np.array([[2.0, 0.9], [7.0, -0.3], [20.0, 20.0]])
    m = _track(_line(0.0), centers, r_pen=1.2)
    assert m.max_penetration == pytest.approx(1.2 - 0.3, abs=1e-12)
    assert m.min_clearance == pytest.approx(0.3 - 1.2, abs=1e-12)


def test_reset_state_counts() -> None:
    # Start inside the keep-out circle, then leave: the reset state sets the maximum.
    poses = np.array([[0.2, 0.0, 0.0], [1.5, 0.0, 0.0], [3.0, 0.0, 0.0]])
    m = _track(poses, np.array([[0.0, 0.0]]))
    assert m.max_penetration == pytest.approx(0.8)
    assert m.path_length == pytest.approx(2.8)


def test_path_length_of_polygon() -> None:
    # Regular N-gon inscribed in a circle of radius R, traversed once: N * 2 R sin(pi / N).
    n_sides, radius = 37, 2.0
    ang = np.linspace(0.0, 2 * np.pi, n_sides + 1)
    poses = np.stack([radius * np.cos(ang), radius * np.sin(ang), ang], axis=1)
    m = _track(poses, np.array([[0.0, 0.0]]), r_pen=1.0)
    assert m.path_length == pytest.approx(n_sides * 2 * radius * math.sin(math.pi / n_sides))
    assert m.min_clearance == pytest.approx(1.0)
    assert m.max_penetration == 0.0


def test_heading_changes_do_not_add_path_length() -> None:
    poses = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [3.0, 4.0, 2.0], [3.0, 4.0, -3.0]])
    m = _track(poses, np.zeros((0, 2)))
    assert m.path_length == pytest.approx(5.0)


def test_failure_has_no_time_to_completion() -> None:
    m = _track(_line(0.5), np.array([[5.0, 0.0]]), success=False, fell=True)
    assert m.time_to_completion is None
    assert m.fell and not m.success
    assert m.duration == pytest.approx(2.0)
    m = _track(_line(0.5), np.array([[5.0, 0.0]]), success=False, fell=False)  # truncated
    assert m.time_to_completion is None and not m.fell


def test_no_obstacles() -> None:
    m = _track(_line(0.0), np.zeros((0, 2)))
    assert m.max_penetration == 0.0
    assert m.min_clearance == math.inf


def test_time_to_completion_from_reset_time() -> None:
    tracker = MetricsTracker()
    tracker.reset([0.0, 0.0, 0.0], [[5.0, 5.0]], time=3.0)
    tracker.update([1.0, 0.0, 0.0], [[5.0, 5.0]], 3.5)
    tracker.update([2.0, 0.0, 0.0], [[5.0, 5.0]], 4.25)
    assert tracker.finish(True, False).time_to_completion == pytest.approx(1.25)


def test_tracker_reset_starts_fresh_and_running_values() -> None:
    tracker = MetricsTracker()
    tracker.reset([0.0, 0.0, 0.0], [[0.0, 0.5]])
    tracker.update([10.0, 0.0, 0.0], [[0.0, 0.5]], 1.0)
    assert tracker.path_length == pytest.approx(10.0)
    assert tracker.max_penetration == pytest.approx(0.5)
    tracker.reset([0.0, 0.0, 0.0], [[0.0, 3.0]])
    assert tracker.path_length == 0.0
    assert tracker.min_clearance == pytest.approx(2.0)
    m = tracker.finish(False, False)
    assert m.n_steps == 0 and m.path_length == 0.0 and m.duration == 0.0


def test_tracker_matches_vectorised_on_random_walk() -> None:
    rng = np.random.default_rng(0)
    n, k = 300, 4
    pos = np.cumsum(rng.normal(scale=0.05, size=(n, 2)), axis=0)
    poses = np.concatenate([pos, rng.uniform(-3, 3, size=(n, 1))], axis=1)
    centers = rng.uniform(-1.5, 1.5, size=(k, 2)) + 0.01 * np.cumsum(
        rng.normal(size=(n, k, 2)), axis=0
    )
    a = _track(poses, centers, r_pen=0.7, success=True)
    b = episode_metrics(poses, centers, np.arange(n) * DT, r_pen=0.7, success=True, fell=False)
    for name in ("path_length", "max_penetration", "min_clearance", "duration"):
        assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-12, abs=1e-12)
    assert a.time_to_completion == pytest.approx(b.time_to_completion)
    assert a.n_steps == b.n_steps == n - 1
    # and against a brute-force loop
    brute = min(math.dist(poses[t, :2], centers[t, j]) - 0.7 for t in range(n) for j in range(k))
    assert a.min_clearance == pytest.approx(brute, abs=1e-12)


def test_vectorised_static_centers_and_positions_2d() -> None:
    poses = _line(0.5)
    m = episode_metrics(poses[:, :2], [[5.0, 0.0]], np.arange(101) * DT, success=False, fell=False)
    assert m.path_length == pytest.approx(10.0)
    assert m.max_penetration == pytest.approx(0.5)
    assert m.time_to_completion is None


# --------------------------------------------------------------------------------------------
# summary
# --------------------------------------------------------------------------------------------


def _episode(
    length: float, ttc: float | None, pen: float, clr: float, fell: bool = False
) -> EpisodeMetrics:
    return EpisodeMetrics(
        path_length=length,
        time_to_completion=ttc,
        max_penetration=pen,
        min_clearance=clr,
        success=ttc is not None,
        fell=fell,
        duration=ttc if ttc is not None else 20.0,
        n_steps=100,
    )


def test_summarize_hand_computed() -> None:
    episodes = [
        _episode(9.0, 11.0, 0.0, 0.2),
        _episode(10.0, 12.0, 0.1, -0.1),
        _episode(4.0, None, 0.4, -0.4, fell=True),
        _episode(8.0, None, 0.0, 0.5),  # truncated
    ]
    s = summarize(episodes)
    assert s["n_episodes"] == 4
    assert s["n_success"] == 2
    assert s["n_fall"] == 1
    assert s["success_rate"] == pytest.approx(0.5)
    assert s["fall_rate"] == pytest.approx(0.25)
    assert s["mean_path_length"] == pytest.approx((9 + 10 + 4 + 8) / 4)
    assert s["mean_path_length_success"] == pytest.approx(9.5)
    assert s["mean_time_to_completion"] == pytest.approx(11.5)
    assert s["mean_max_penetration"] == pytest.approx(0.5 / 4)
    assert s["max_max_penetration"] == pytest.approx(0.4)
    assert s["mean_min_clearance"] == pytest.approx(0.2 / 4)
    assert s["min_min_clearance"] == pytest.approx(-0.4)


def test_summarize_without_successes_and_empty() -> None:
    s = summarize([_episode(4.0, None, 0.4, -0.4, fell=True)])
    assert s["n_success"] == 0 and s["success_rate"] == 0.0 and s["fall_rate"] == 1.0
    assert math.isnan(s["mean_time_to_completion"])
    assert math.isnan(s["mean_path_length_success"])
    s = summarize([])
    assert s["n_episodes"] == 0
    assert math.isnan(s["mean_path_length"]) and math.isnan(s["success_rate"])


def test_table_rows_and_markdown() -> None:
    summaries = {
        "MPC": summarize([_episode(11.25, 12.32, 0.128, -0.128)]),
        "RAVEN": summarize([_episode(9.33, 11.58, 0.03, -0.03)]),
        "none": summarize([_episode(3.0, None, 0.0, 0.1, fell=True)]),
    }
    rows = table_rows(summaries)
    assert rows[0] == ["Metric", "MPC", "RAVEN", "none"]
    assert len(rows) == 1 + len(TABLE_ROWS)
    by_label = {r[0]: r[1:] for r in rows[1:]}
    assert by_label["Average Path Length (m)"] == ["11.250", "9.330", "3.000"]
    assert by_label["Average Time to Completion (s)"] == ["12.32", "11.58", "n/a"]
    assert by_label["Ave. Max Obstacle Penetration Depth (m)"][0] == "0.128"
    assert by_label["Episodes (success / total)"] == ["1 / 1", "1 / 1", "0 / 1"]
    text = format_table(summaries)
    assert text.count("\n") == len(rows)  # header, separator, rows
    assert "| Average Path Length (m)" in text


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("r_pen", [0.0, -1.0, math.nan])
def test_bad_r_pen(r_pen: float) -> None:
    with pytest.raises(ValueError, match="r_pen"):
        MetricsTracker(r_pen)


def test_bad_tracker_input() -> None:
    tracker = MetricsTracker()
    with pytest.raises(RuntimeError, match="reset"):
        tracker.update([0.0, 0.0, 0.0], [[1.0, 1.0]], 0.0)
    with pytest.raises(ValueError, match="pose"):
        tracker.reset([0.0, 0.0, 0.0, 0.0], [[1.0, 1.0]])
    with pytest.raises(ValueError, match="pose"):
        tracker.reset([0.0, math.nan, 0.0], [[1.0, 1.0]])
    with pytest.raises(ValueError, match="centers"):
        tracker.reset([0.0, 0.0, 0.0], [1.0, 1.0])
    tracker.reset([0.0, 0.0, 0.0], [[1.0, 1.0]], time=1.0)
    with pytest.raises(ValueError, match="time"):
        tracker.update([0.0, 0.0, 0.0], [[1.0, 1.0]], 0.5)
    with pytest.raises(ValueError, match="time"):
        tracker.update([0.0, 0.0, 0.0], [[1.0, 1.0]], math.inf)
    with pytest.raises(ValueError, match="success"):
        tracker.finish(True, True)
    with pytest.raises(ValueError, match="success"):
        tracker.finish(1, False)  # type: ignore[arg-type]


def test_bad_vectorised_input() -> None:
    with pytest.raises(ValueError, match="positions"):
        episode_metrics(np.zeros((5, 4)), [[0.0, 0.0]], np.zeros(5), success=False, fell=False)
    with pytest.raises(ValueError, match="times"):
        episode_metrics(np.zeros((5, 2)), [[0.0, 0.0]], np.zeros(4), success=False, fell=False)
    with pytest.raises(ValueError, match="times"):
        episode_metrics(np.zeros((3, 2)), [[0.0, 0.0]], [0.0, 2.0, 1.0], success=False, fell=False)
    with pytest.raises(ValueError, match="centers"):
        episode_metrics(
            np.zeros((3, 2)), np.zeros((4, 1, 2)), np.zeros(3), success=False, fell=False
        )
    with pytest.raises(ValueError, match="episodes"):
        summarize([{"path_length": 1.0}])  # type: ignore[list-item]
