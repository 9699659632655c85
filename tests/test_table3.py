"""Table III (moving obstacles): the pipeline end to end on a few episodes, its columns
against the same methods run directly, and its configuration errors."""

from __future__ import annotations

import json

import pytest

from raven_gym.baselines import FixedRadiusMpc, format_radius
from raven_gym.evaluation import Evaluation
from raven_gym.results.table3 import NO_PREDICTION, MotionConfig, make_table3


def test_table3_columns_equal_the_methods_run_directly(tmp_path) -> None:
    cfg = MotionConfig(out=tmp_path, motions=("constant_velocity",), episodes=2,
                       tuning_episodes=1, sweep_radii=(1.2,), workers=1, chunk=1)
    md, js = make_table3(cfg, log=lambda s: None)
    text = md.read_text()
    assert "## `constant_velocity`" in text and NO_PREDICTION in text and "## Goals" in text
    data = json.loads(js.read_text())
    cols = data["columns"]["constant_velocity"]
    best = data["selections"]["constant_velocity"]["radius"]
    assert best in (1.0, 1.2)
    assert set(cols) == {"MPC 1.0 m", NO_PREDICTION, "Heuristic",
                         f"best fixed radius ({format_radius(best)} m)"}
    for method, label in ((FixedRadiusMpc(1.0), "MPC 1.0 m"),
                          (FixedRadiusMpc(1.0, predict=False), NO_PREDICTION)):
        ev = Evaluation([method], [cfg.delay], episodes=2, seed=cfg.eval_seed,
                        env_kwargs={"obstacle_motion": "constant_velocity",
                                    "max_obstacle_speed": cfg.max_obstacle_speed,
                                    "locomotion": "base"})
        ev.run()
        want = [r.metrics.path_length for r in ev.columns[0].results]
        assert [e["path_length"] for e in cols[label]] == pytest.approx(want, abs=0)


def test_table3_config_errors_name_the_field() -> None:
    with pytest.raises(ValueError, match="motions must be among"):
        MotionConfig(motions=("static",))
    with pytest.raises(ValueError, match="max_obstacle_speed must be > 0"):
        MotionConfig(max_obstacle_speed=0.0)
    with pytest.raises(ValueError, match="sweep_radii"):
        MotionConfig(sweep_radii=())


def test_make_results_motion_flags_build_the_config() -> None:
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    spec = importlib.util.spec_from_file_location("make_results", root / "docs" / "make_results.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    (cfg,) = mod.motion_configs(["--motion", "pursuit", "--max-obstacle-speed", "0.3",
                                 "--motion-delay", "0.1", "--episodes", "7"])
    assert cfg.motions == ("pursuit",) and cfg.max_obstacle_speed == 0.3
    assert cfg.delay == 0.1 and cfg.episodes == 7 and cfg.out.parts[-2:] == ("base", "motion")
    assert cfg.models["raven"].name == "raven_meta_base"
    with pytest.raises(SystemExit):
        mod.motion_configs(["--motion", "pursuit", "--max-obstacle-speed", "0"])


def test_table3_moving_trained_raven_column_and_its_goals(tmp_path) -> None:
    """A model trained on moving obstacles gets its own column and the RAVEN goals, computed
    here again from the episodes in results.json."""
    model = "models/experiments/raven_meta_motion_start"
    cfg = MotionConfig(out=tmp_path, motions=("constant_velocity",), episodes=2,
                       tuning_episodes=1, sweep_radii=(1.2,), workers=1, chunk=1,
                       moving_models={"raven": model})
    md, js = make_table3(cfg, log=lambda s: None)
    data = json.loads(js.read_text())
    cols = data["columns"]["constant_velocity"]
    assert "RAVEN (moving-trained)" in cols and data["moving_models"] == {"raven": model}
    mine, heur = cols["RAVEN (moving-trained)"], cols["Heuristic"]

    def mean(col, key):
        return sum(float(e[key]) for e in col) / len(col)

    text = md.read_text()
    succ = 100 * mean(mine, "success")
    assert f"RAVEN (moving-trained) on constant_velocity: success {succ:.1f} %" in text
    assert (f"path {mean(mine, 'path_length'):.3f} m vs {mean(heur, 'path_length'):.3f} m"
            in text)
    assert (f"penetration {mean(mine, 'max_penetration'):.3f} m vs "
            f"{mean(heur, 'max_penetration'):.3f} m" in text)
    met = "met" if succ >= 98 else "MISSED"
    assert f"- {met}: RAVEN (moving-trained) on constant_velocity: success" in text
