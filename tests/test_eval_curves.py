"""The evaluation curves of a run (eval_curves.png): points and wall times read from the
curves a run writes, against hand-computed values."""

from __future__ import annotations

import json

import pytest

from raven_gym.training.logging import eval_points, plot_eval_curves


def _row(step, **values):
    return {"step": step, "values": {k.replace("__", "/"): v for k, v in values.items()}}


def _metrics(s):
    return dict(eval__success_rate=s, eval__fall_rate=1 - s, eval__path_length=7 + s,
                eval__max_penetration=s / 100)


def test_wall_time_sums_the_segments_of_a_resumed_run(tmp_path):
    rows = [
        _row(100, time__time_elapsed=10.0),
        _row(200, time__time_elapsed=20.0, **_metrics(0.5)),
        _row(300, time__time_elapsed=30.0),
        _row(400, time__time_elapsed=5.0),  # resumed: SB3's clock restarts
        _row(500, time__time_elapsed=15.0, **_metrics(0.75)),
        _row(500, **_metrics(0.8)),  # the final evaluation at the same step replaces it
        _row(600, time__time_elapsed=25.0, eval__wall_time=99.0, **_metrics(1.0)),
    ]
    path = tmp_path / "curves.jsonl"
    path.write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    pts = eval_points([json.loads(line) for line in path.read_text().splitlines()])
    assert [p["step"] for p in pts] == [200, 500, 600]
    assert [p["wall_time"] for p in pts] == [20.0, 30.0 + 15.0, 99.0]  # recorded clock wins
    assert pts[1]["eval/success_rate"] == 0.8
    assert pts[2]["eval/max_penetration"] == pytest.approx(0.01)
    png = tmp_path / "eval_curves.png"
    assert plot_eval_curves(path, png, "ppo X") and png.stat().st_size > 1000


def test_no_evaluation_no_figure(tmp_path):
    path = tmp_path / "curves.jsonl"
    path.write_text(json.dumps(_row(100, time__time_elapsed=1.0)) + "\n")
    assert eval_points([_row(100, time__time_elapsed=1.0)]) == []
    assert not plot_eval_curves(path, tmp_path / "x.png")
