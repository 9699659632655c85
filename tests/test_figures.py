"""Figures: files are written and hold a real picture (pixel content, and the adaptive method's
planning circles change the image)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from raven_gym.evaluation import (
    Evaluation,
    FixedRadiusMpc,
    InflationHeuristic,
    TraceObserver,
    setting_env_kwargs,
)
from raven_gym.metrics import EpisodeMetrics
from raven_gym.viz.figures import plot_episode_grid, plot_scenario, plot_tradeoff


def _nontrivial(png: Path) -> np.ndarray:
    assert png.stat().st_size > 15_000
    img = imread(png)[..., :3]
    not_white = np.any(img < 0.95, axis=2).mean()
    colours = len(np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0))
    assert not_white > 0.03 and colours > 50, (not_white, colours)
    return img


@pytest.fixture(scope="module")
def paper_traces():
    tracer = TraceObserver(1)
    ev = Evaluation(
        [FixedRadiusMpc(1.0), InflationHeuristic()],
        [0.06],
        episodes=1,
        env_kwargs=setting_env_kwargs("paper"),
    )
    ev.run(observers=[tracer])
    ev.close()
    return {lab.split(" @ ")[0]: tr[0] for lab, tr in tracer.traces.items()}


def test_scenario_figure_draws_the_adaptive_circles(tmp_path: Path, paper_traces) -> None:
    assert paper_traces["Heuristic"].radii_vary and not paper_traces["MPC 1.0 m"].radii_vary
    with_circles = _nontrivial(plot_scenario(paper_traces, tmp_path / "a.png", title="paper"))
    without = _nontrivial(plot_scenario(paper_traces, tmp_path / "b.png", circles=[]))
    assert with_circles.shape == without.shape
    assert np.mean(np.any(np.abs(with_circles - without) > 0.05, axis=2)) > 0.005


def test_episode_grid(tmp_path: Path, paper_traces) -> None:
    out = plot_episode_grid({"a": paper_traces, "b": paper_traces, "c": paper_traces},
                            tmp_path / "sub" / "grid.png", ncols=2)  # fmt: skip
    img = _nontrivial(out)
    assert img.shape[1] > img.shape[0]  # 2 columns x 2 rows at 6.0 x 4.8 in per panel
    with pytest.raises(ValueError, match="panels"):
        plot_episode_grid({}, tmp_path / "x.png")


def _metrics(length: float, pen: float) -> EpisodeMetrics:
    return EpisodeMetrics(length, 5.0, pen, 1.0 - pen, True, False, 5.0, 250)


def test_tradeoff_plot(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    sweep = {
        r: [_metrics(8 + 2 * r + rng.normal(0, 0.1), max(0.0, 0.3 - 0.2 * r)) for _ in range(20)]
        for r in (0.8, 1.0, 1.2, 1.4)
    }
    points = {"RAVEN": [_metrics(9.5, 0.01) for _ in range(20)], "RL": [_metrics(11, 0.05)]}
    _nontrivial(plot_tradeoff(sweep, points, tmp_path / "t.png", title="0.06 s"))
    with pytest.raises(ValueError, match="at least one episode"):
        plot_tradeoff({}, {"A": []}, tmp_path / "u.png")


def test_tradeoff_view_keeps_the_curve_region_and_drops_far_points():
    from raven_gym.viz.figures import _view_box

    curve = [(0.0, 7.0), (0.02, 6.8), (0.06, 6.75)]
    near, far = (0.01, 6.9), (0.04, 10.9)
    x0, x1, y0, y1 = _view_box(curve, [near, far])
    for x, y in [*curve, near]:
        assert x0 <= x <= x1 and y0 <= y <= y1
    assert not y0 <= far[1] <= y1  # 10.9 m is 3.9 m above a 0.25 m high curve
    assert _view_box(curve[:1], [near]) is None
