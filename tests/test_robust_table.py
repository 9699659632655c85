"""Table II and the transfer table (raven_gym.results.table2, make_results --profile robust)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import gymnasium as gym
import pytest

import raven_gym  # noqa: F401
from raven_gym.evaluation.runner import EpisodeResult
from raven_gym.metrics import EpisodeMetrics
from raven_gym.results.table2 import (
    DELAY_BINS,
    RobustConfig,
    RobustResult,
    by_delay_bin,
    delay_bin,
    profile_draws,
    room,
)

ROOT = Path(__file__).resolve().parent.parent


def _ep(seed, path, pen, success=True, fell=False):
    return EpisodeResult(seed, EpisodeMetrics(path, 10.0 if success else None, pen, 1.0 - pen,
                                              success, fell, 10.0, 500))


def test_delay_bins_split_whole_ticks():
    ticks = [round(d / 0.02) for d in (0.0, 0.08, 0.1, 0.18, 0.2, 0.3)]
    assert [delay_bin(t * 0.02) for t in ticks] == [0, 0, 1, 1, 2, 2]
    assert DELAY_BINS[0][0] == 0.0 and DELAY_BINS[-1][1] == 0.3
    draws = {1: {"command_delay": 0.04}, 2: {"command_delay": 0.26}, 3: {"command_delay": 0.1}}
    parts = by_delay_bin([_ep(1, 7, 0), _ep(2, 7, 0), _ep(3, 7, 0)], draws)
    assert [[r.seed for r in p] for p in parts] == [[1], [3], [2]]


def test_room_is_the_best_rival_against_the_oracle():
    """Hand-made columns: MPC 1.0 m penetrates 0.1 m; 'safe' and 'short' rivals, a falling
    one; the rule picks the shortest admissible rival ('safe', 7.5 m, pen 0.02 <= 0.025)."""
    seeds = range(100)
    table = {
        "MPC 1.0 m": [_ep(s, 7.0, 0.1) for s in seeds],
        "short": [_ep(s, 7.1, 0.05) for s in seeds],  # too much penetration
        "safe": [_ep(s, 7.5, 0.02) for s in seeds],
        "falls": [_ep(s, 7.2, 0.0, success=s > 5, fell=s <= 5) for s in seeds],
        "oracle": [_ep(s, 7.3, 0.01) for s in seeds],
    }
    res = RobustResult(RobustConfig(), {}, {}, table, "oracle", {}, {}, {}, {}, [])
    rm = room(res)
    assert rm["best"] == "safe"
    assert rm["path_m"] == pytest.approx(0.2)
    assert rm["penetration_m"] == pytest.approx(0.01)
    assert rm["fall"] == 0.0


def test_the_draws_are_those_every_env_id_sees():
    setting = RobustConfig().setting()
    draws = profile_draws(setting, [500000, 500001])
    env = gym.make("RavenMeta-v0", **setting, r_min=0.9, r_max=1.2, decimation=4)
    for seed, d in draws.items():
        assert env.reset(seed=seed)[1]["profile"] == d


def test_config_errors():
    with pytest.raises(ValueError, match="profile must be a robustness profile"):
        RobustConfig(profile="paper")
    with pytest.raises(ValueError, match="overlap"):
        RobustConfig(eval_seed=400050, tuning_seed=400000)
    with pytest.raises(ValueError, match=r"reference 1\.0 m"):
        RobustConfig(sweep_radii=(1.1, 1.2))


def _script():
    spec = importlib.util.spec_from_file_location("make_results", ROOT / "docs" / "make_results.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_quick_robust_run_writes_table2_and_transfer(tmp_path):
    models = tmp_path / "models"
    models.mkdir()
    out, cache = tmp_path / "results", tmp_path / "cache"
    assert _script().main(["--profile", "robust", "--quick", "--out", str(out), "--models",
                           str(models), "--cache-dir", str(cache)]) == 0
    d = out / "base" / "robust"
    assert {p.name for p in d.iterdir()} == {"table2.md", "results.json", "tradeoff.png",
                                             "transfer.md", "transfer.json"}
    data = json.loads((d / "results.json").read_text())
    cols = data["columns"]
    assert next(iter(cols)) == "MPC 1.0 m" and data["oracle"] in cols
    assert data["room"]["best"] != data["oracle"]
    setting = RobustConfig().setting()
    truth = profile_draws(setting, [500000, 500001])
    for label, episodes in cols.items():
        assert [e["seed"] for e in episodes] == [500000, 500001], label
        for e in episodes:
            assert e["profile"] == truth[e["seed"]]
    md = (d / "table2.md").read_text()
    for part in ("## Tuning", "## Table II", "## By drawn delay", "## The fixed-radius curve",
                 "## The room the profile leaves", "(oracle)", "lead 1"):
        assert part in md
    transfer = json.loads((d / "transfer.json").read_text())
    assert transfer["locomotion"] == "legged"
    assert list(transfer["columns"])[:1] == ["MPC 1.0 m"]
    assert (cache / "table2_base.pkl").is_file()
