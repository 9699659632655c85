"""Table I pipeline: the selection rule and the curve on hand-built sweeps (answers worked out by
hand), the goals checker on hand-made summaries, parallel runs against the serial runner, and
the one-command script's quick mode writing every artifact."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

from raven_gym.evaluation import Evaluation, FixedRadiusMpc, InflationHeuristic, setting_env_kwargs
from raven_gym.results.goals import Summary, check_goals, curve_path_at, select_best
from raven_gym.results.jobs import Job, heuristic_spec, mpc_spec, run_jobs
from raven_gym.results.table1 import Table1Config

ROOT = Path(__file__).resolve().parent.parent


def S(path: float, pen: float, success: float = 1.0, fall: float = 0.0, n: int = 200) -> Summary:
    return Summary(path, pen, success, fall, n)


# ---------------------------------------------------------------- selection rule


REF = S(6.00, 0.040)  # MPC 1.0 m: bound 0.25 x 0.040 = 0.010 m


def test_select_best_shortest_admissible_path():
    sweep = {
        0.9: S(5.90, 0.080),  # too much penetration
        1.1: S(6.10, 0.012),  # 0.012 > 0.010: not admissible
        1.2: S(6.25, 0.009),  # admissible
        1.3: S(6.20, 0.004),  # admissible and shorter than 1.2 (the rule minimises L, not r)
        1.4: S(6.50, 0.000),  # admissible, longer
    }
    sel = select_best(sweep, REF)
    assert sel.value == 1.3
    assert sel.admissible == (1.2, 1.3, 1.4)
    assert sel.reference_penetration == pytest.approx(0.010)
    assert "edge" not in sel.reason
    # The best at the end of the grid: said so (the optimum may lie beyond it).
    assert "edge of the candidate grid" in select_best({1.2: S(6.2, 0.0), 1.3: S(6.3, 0.0)},
                                                       REF).reason  # fmt: skip


def test_select_best_bound_is_inclusive_and_ties_go_to_the_smaller():
    sweep = {1.1: S(6.10, 0.010), 1.2: S(6.10, 0.001)}
    sel = select_best(sweep, REF)
    assert sel.admissible == (1.1, 1.2) and sel.value == 1.1


def test_select_best_excludes_unreliable_candidates():
    sweep = {
        1.2: S(6.05, 0.000, success=0.985),  # safe and short, but fails too often
        1.3: S(6.10, 0.000, fall=0.015),  # falls too often
        1.4: S(6.40, 0.002),
    }
    assert select_best(sweep, REF).value == 1.4


def test_select_best_fallback_smallest_penetration():
    sweep = {1.1: S(6.1, 0.030), 1.2: S(6.2, 0.020), 1.3: S(6.3, 0.001, success=0.5)}
    sel = select_best(sweep, REF)
    # 1.3 is safest but unreliable; among the reliable ones 1.2 has the least penetration.
    assert sel.value == 1.2 and sel.admissible == () and "fallback" in sel.reason
    # With no reliable candidate at all: the least penetration overall.
    assert select_best({1.3: S(6.3, 0.001, success=0.5), 1.4: S(6.4, 0.002, success=0.5)},
                       REF).value == 1.3  # fmt: skip
    # A looser ratio changes the admissible set: 0.030 <= 0.75 x 0.040.
    assert select_best(sweep, REF, pen_ratio=0.75).value == 1.1
    with pytest.raises(ValueError, match="candidates"):
        select_best({}, REF)


# ---------------------------------------------------------------- the fixed-radius curve


CURVE = {1.0: S(6.0, 0.04), 1.2: S(6.4, 0.02), 1.4: S(7.0, 0.00)}


def test_curve_path_at_interpolates_between_radii():
    # Between (0.04, 6.0) and (0.02, 6.4): at P = 0.03 the segment gives 6.2 m.
    assert curve_path_at(CURVE, 0.03) == pytest.approx(6.2)
    # Between (0.02, 6.4) and (0.0, 7.0): at P = 0.005, 7.0 - 0.25 x 0.6 = 6.85 m.
    assert curve_path_at(CURVE, 0.005) == pytest.approx(6.85)
    assert curve_path_at(CURVE, 0.02) == pytest.approx(6.4)  # a vertex
    assert curve_path_at(CURVE, 0.10) == pytest.approx(6.0)  # less safe than all: shortest
    assert math.isinf(curve_path_at({1.0: S(6.0, 0.04)}, 0.01))


def test_curve_path_at_non_monotone_curve_takes_the_lower_envelope():
    # A sweep where a larger radius is noisily shorter: the envelope takes the best point.
    curve = {1.0: S(6.0, 0.04), 1.2: S(6.5, 0.01), 1.3: S(6.3, 0.005)}
    assert curve_path_at(curve, 0.01) == pytest.approx(6.3)


# ---------------------------------------------------------------- goals


def _table(raven: Summary | None, rl: Summary | None, ref: Summary = REF):
    out = {}
    for setting in ("no noise", "noise"):
        for d in (0.0, 0.06, 0.12):
            cols = {"MPC 1.0 m": ref}
            if raven is not None:
                cols["RAVEN"] = raven
            if rl is not None:
                cols["RL"] = rl
            out[(setting, d)] = cols
    return out


def _status(goals, prefix):
    return {g.status for g in goals if g.goal.startswith(prefix)}


def test_goals_all_met():
    raven = S(6.05, 0.008, success=0.995, fall=0.005)  # 20 % penetration, +0.83 % path
    goals = check_goals(_table(raven, S(6.3, 0.1, 0.92, 0.04)), {("noise", 0.06): CURVE})
    assert {g.status for g in goals} == {"met"}
    # rates at 6 settings, penetration at 4 (0.06 and 0.12 s twice), one curve, RL at 6.
    assert len(goals) == 6 + 4 + 1 + 6
    # Below the curve: at P = 0.008 the curve needs 7.0 - 0.4 x 0.6 = 6.76 m > 6.05 m.
    curve_goal = next(g for g in goals if "curve" in g.goal)
    assert "6.760" in curve_goal.detail


@pytest.mark.parametrize(
    ("raven", "missed"),
    [
        (S(6.05, 0.008, success=0.985), "RAVEN success"),  # success below 99 %
        (S(6.05, 0.008, fall=0.02), "RAVEN success"),  # falls above 1 %
        (S(6.05, 0.0101), "RAVEN penetration"),  # 25.25 % of MPC 1.0 m
        (S(6.07, 0.002), "RAVEN penetration"),  # path +1.17 %
    ],
)
def test_goals_missed(raven, missed):
    goals = check_goals(_table(raven, None), {})
    assert _status(goals, missed) == {"missed"}
    others = {g.status for g in goals if not g.goal.startswith(missed) and g.goal[:2] == "RA"}
    assert others <= {"met"}


def test_goal_curve_missed_and_rl_missed():
    # At P = 0.02 the curve offers 6.4 m; a RAVEN path of 6.4 m is not strictly below it.
    goals = check_goals(_table(S(6.4, 0.02), S(6.3, 0.1, 0.89, 0.0)), {("noise", 0.12): CURVE})
    assert _status(goals, "RAVEN strictly below") == {"missed"}
    assert _status(goals, "RL") == {"missed"}
    goals = check_goals(_table(S(6.39, 0.02), S(6.3, 0.1, 0.95, 0.06)), {("noise", 0.12): CURVE})
    assert _status(goals, "RAVEN strictly below") == {"met"}
    assert _status(goals, "RL") == {"missed"}  # falls 6 % > 5 %


def test_goals_without_learned_models_are_not_evaluated():
    goals = check_goals(_table(None, None), {("noise", 0.06): CURVE})
    assert {g.status for g in goals} == {"not evaluated"}
    assert all(g.line().startswith("[n/a") for g in goals)


# ---------------------------------------------------------------- parallel == serial


def test_parallel_results_equal_the_serial_runner():
    """Two worker processes, one seed per task (so consecutive seeds run in different
    processes), against the runner's own serial loop over one env per column."""
    kwargs = setting_env_kwargs("random", (0.02, 0.02, 0.02), locomotion="base")
    seeds = [100000, 100001, 100002]
    ev = Evaluation(
        [FixedRadiusMpc(1.2), InflationHeuristic(gain=2.0)], [0.06], episodes=3,
        seed=seeds[0], env_kwargs=kwargs,
    )  # fmt: skip
    ev.run()
    serial = [c.results for c in ev.columns]
    ev.close()
    jobs = [
        Job.make(mpc_spec(1.2), {**kwargs, "delay": 0.06}, seeds),
        Job.make(heuristic_spec(2.0), {**kwargs, "delay": 0.06}, seeds),
    ]
    parallel = run_jobs(jobs, workers=2, chunk=1)
    assert parallel == serial  # EpisodeResult equality: every float bit for bit
    assert [r.seed for r in parallel[0]] == seeds
    assert parallel[0] != parallel[1]  # the methods differ, so the check has teeth


def test_config_rejects_overlapping_seeds_and_bad_sweeps():
    with pytest.raises(ValueError, match="overlap"):
        Table1Config(eval_seed=0, episodes=200, tuning_seed=150, tuning_episodes=10)
    with pytest.raises(ValueError, match=r"1\.0 m"):
        Table1Config(sweep_radii=(1.1, 1.2))
    with pytest.raises(ValueError, match="curve delay"):
        Table1Config(delays=(0.0,), curve_delays=(0.06,))
    with pytest.raises(ValueError, match="duplicates"):
        Table1Config(heuristic_gains=(1.0, 1.0))
    with pytest.raises(ValueError, match="heuristic_reach"):
        Table1Config(heuristic_reach=-1.0)
    with pytest.raises(ValueError, match="needs heuristic_reach"):
        Table1Config(heuristic_reach_ramp=1.0)


# ---------------------------------------------------------------- the script, quick mode


def _script():
    spec = importlib.util.spec_from_file_location("make_results", ROOT / "docs" / "make_results.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("backend", ["base", "legged"])
def test_the_bare_command_has_the_settings_of_the_shipped_table(backend):
    """Oracle: the command recorded in the shipped ``docs/results/<backend>/table1.md``. The
    bare ``make_results.py --locomotion base legged`` must configure each backend as that
    command did (all but the worker count and the recorded command line); a flag still wins."""
    import dataclasses
    import shlex

    line = next(x for x in (ROOT / "docs" / "results" / backend / "table1.md").read_text()
                .splitlines() if x.startswith("Regenerate: "))
    recorded = shlex.split(line.removeprefix("Regenerate: ").strip("`"))[2:]
    mod = _script()
    # The recorded command may have regenerated several backends: this backend's config.
    (old,) = [c for c in mod.configs(recorded) if c.locomotion == backend]
    (bare,) = [c for c in mod.configs(["--locomotion", "base", "legged"])
               if c.locomotion == backend]
    skip = {"workers", "command"}
    for f in dataclasses.fields(old):
        if f.name not in skip:
            assert getattr(bare, f.name) == getattr(old, f.name), f.name
    (flagged,) = mod.configs(["--locomotion", backend, "--tuning-episodes", "7",
                              "--heuristic-reach", "0"])
    assert flagged.tuning_episodes == 7 and flagged.heuristic_reach is None
    assert flagged.curve_radii == old.curve_radii
    (plain,) = mod.configs(["--locomotion", backend, "--no-shipped"])
    assert plain.tuning_episodes == Table1Config().tuning_episodes
    (gaps,) = mod.configs(["--locomotion", backend, "--heuristic-keep-gaps", "1"])
    assert gaps.heuristic_keep_gaps == 1.0 and gaps.heuristic_shape()["keep_gaps"] == 1.0
    (off,) = mod.configs(["--locomotion", backend, "--heuristic-keep-gaps", "0"])
    assert off.heuristic_keep_gaps is None and "keep_gaps" not in off.heuristic_shape()


def test_heuristic_shape_reads_back_from_its_tuning_record():
    """The heuristic's arguments recorded in ``tuning.json`` name the same jobs as the config
    that wrote them, also for a record written before ``keep_gaps`` existed."""
    from raven_gym.results.table1 import heuristic_shape

    for cfg in (Table1Config(), Table1Config(heuristic_reach=2.0, heuristic_reach_ramp=1.0),
                Table1Config(heuristic_keep_gaps=1.0)):
        record = {"turn_lever": cfg.heuristic_turn_lever, "reach": cfg.heuristic_reach,
                  "reach_ramp": cfg.heuristic_reach_ramp, "keep_gaps": cfg.heuristic_keep_gaps}
        assert heuristic_shape(record) == cfg.heuristic_shape()
    old = {"turn_lever": 1.0, "reach": 2.0, "reach_ramp": 1.0}  # no keep_gaps key
    assert heuristic_shape(old) == {"turn_lever": 1.0, "reach": 2.0, "reach_ramp": 1.0}
    with pytest.raises(ValueError, match="heuristic_keep_gaps"):
        Table1Config(heuristic_keep_gaps=-1.0)


@pytest.mark.slow
def test_quick_mode_writes_every_artifact(tmp_path, capsys):
    models = tmp_path / "models"
    models.mkdir()
    out = tmp_path / "results"
    cache = tmp_path / "cache"
    assert _script().main(["--quick", "--out", str(out), "--models", str(models),
                           "--cache-dir", str(cache), "--heuristic-reach", "2",
                           "--heuristic-reach-ramp", "1", "--heuristic-keep-gaps", "1"]) == 0
    assert (cache / "table1_base.pkl").is_file()  # not in the checkout's runs/
    text = capsys.readouterr().out
    assert "RAVEN skipped" in text and "RL skipped" in text and "goals:" in text
    d = out / "base"
    names = {p.name for p in d.iterdir()}
    assert names == {
        "tuning.json", "table_no_noise.json", "table_noise.json", "curve.json", "goals.json",
        "table1.md", "paper_scenario.png", "tradeoff_0.06s.png",
    }  # fmt: skip
    for p in d.glob("*.png"):
        assert p.stat().st_size > 15_000
    table = json.loads((d / "table_noise.json").read_text())
    import mujoco
    import numpy

    assert table["versions"]["mujoco"] == mujoco.__version__
    assert table["versions"]["numpy"] == numpy.__version__
    labels = {(c["label"], c["delay"]) for c in table["columns"]}
    assert len(labels) == 3 * 2  # three methods x the quick delays 0, 0.06
    for c in table["columns"]:
        assert [e["seed"] for e in c["episodes"]] == [100000, 100001]
        assert c["paired_reference"] == "MPC 1.0 m"
    ref = next(c for c in table["columns"] if c["label"] == "MPC 1.0 m" and c["delay"] == 0.06)
    assert ref["paired_differences"]["path_length"]["estimate"] == 0.0
    tuning = json.loads((d / "tuning.json").read_text())
    assert [e["seed"] for e in tuning["radii"]["1"]["episodes"]] == [200000, 200001]
    assert tuning["best_radius"]["value"] in (1.0, 1.2)
    assert tuning["heuristic"] == {"turn_lever": 1.0, "reach": 2.0, "reach_ramp": 1.0,
                                   "keep_gaps": 1.0}
    md = (d / "table1.md").read_text()
    for part in ("## Goals", "## Tuning", "## Table I, no noise", "## Table I, noise",
                 "Paired differences", "(paper_scenario.png)", "(tradeoff_0.06s.png)",
                 "k·(|v| + 1 m·|ω|)·(delay + 0.15 s)", "for obstacles ahead within 2 m",
                 f"mujoco {mujoco.__version__}"):  # fmt: skip
        assert part in md
    goals = json.loads((d / "goals.json").read_text())
    assert {g["status"] for g in goals["goals"]} == {"not evaluated"}


def test_episodes_from_results_reads_nothing_from_a_missing_folder_and_names_a_bad_file(
        tmp_path):
    from raven_gym.results import table1 as t1

    assert t1.episodes_from_results(tmp_path / "nothing") == {}
    (tmp_path / "table_noise.json").write_text("{")
    with pytest.raises(ValueError, match=r"table_noise\.json: not JSON"):
        t1.episodes_from_results(tmp_path)
    (tmp_path / "table_noise.json").write_text(json.dumps({"methods": []}))
    with pytest.raises(ValueError, match=r"not a Table I result.*KeyError"):
        t1.episodes_from_results(tmp_path)


@pytest.mark.slow
def test_reuse_reruns_only_the_columns_that_changed(tmp_path, monkeypatch):
    """``run_table1(reuse=...)`` against fresh runs: its raw JSON read back
    (``episodes_from_results``) equals the result's columns and reruns nothing (unless the
    learned method records no fingerprint); a byte copy of the RL model elsewhere
    reruns nothing; the same model with another config.json (a new fingerprint) reruns
    exactly the RL columns, which come out equal to the fresh ones; more episodes rerun every
    evaluation column but no tuning candidate. What ran is counted at ``run_jobs``."""
    import shutil

    from raven_gym.results import jobs
    from raven_gym.results import table1 as t1
    from raven_gym.results.table1_report import make_table1

    ran: list[int] = []
    real = jobs.run_jobs

    def counting(jobs, **kwargs):
        ran.append(sum(len(j.seeds) for j in jobs))
        return real(jobs, **kwargs)

    monkeypatch.setattr(jobs, "run_jobs", counting)  # what run_or_reuse runs
    a, b = tmp_path / "a", tmp_path / "b"
    shutil.copytree(ROOT / "models" / "direct_nav_base", a, ignore=shutil.ignore_patterns(
        "checkpoint", "*.rrd"))
    shutil.copytree(a, b)

    def run(model, reuse=None, episodes=2):
        cfg = Table1Config(episodes=episodes, tuning_episodes=2, sweep_radii=(1.0, 1.2),
                           curve_radii=(1.0, 1.2), heuristic_gains=(1.0,), delays=(0.06,),
                           curve_delays=(0.06,), workers=1, chunk=1, models={"rl": model},
                           out=tmp_path / "out")
        ran.clear()
        result = make_table1(cfg, log=lambda s: None, reuse=reuse)
        return result, sum(ran)

    fresh, n = run(a)
    # tuning 3 candidates x 2; evaluation: MPC 1.0, best fixed, heuristic, RL x 2 settings x
    # 2 episodes, plus the curve's radius that is not a table column (if any)
    assert n >= 3 * 2 + 4 * 2 * 2
    # The raw JSON it wrote holds every column, bit for bit (a fresh clone's --reuse) ...
    from_json = t1.episodes_from_results(tmp_path / "out")
    assert from_json == t1.episodes_by_job(fresh)
    again, n_again = run(b, reuse=from_json)
    assert n_again == 0 and again.table == fresh.table and again.curves == fresh.curves
    # ... but a learned column whose method records no fingerprint (a result from before
    # fingerprints) names only a directory whose model may have changed: it reruns.
    for f in (tmp_path / "out").glob("table_*.json"):
        data = json.loads(f.read_text())
        for m in data["methods"]:
            m.pop("fingerprint", None)
        f.write_text(json.dumps(data))
    old_json = t1.episodes_from_results(tmp_path / "out")
    assert {j.spec.kind for j in old_json} == {"mpc", "heuristic"}
    _, n_old = run(a, reuse=old_json)
    assert n_old == 2 * 2  # the RL column of each setting
    copy, n_copy = run(b, reuse=fresh)
    assert n_copy == 0 and copy.table == fresh.table and copy.curves == fresh.curves
    assert any("episodes taken from an earlier run" in x for x in copy.notes)
    (b / "config.json").write_text((b / "config.json").read_text() + " ")
    changed, n_changed = run(b, reuse=fresh)
    assert n_changed == 2 * 2  # the RL column of each setting, 2 episodes
    assert changed.table == fresh.table  # same weights: the rerun gives the same episodes
    more, n_more = run(a, reuse=fresh, episodes=3)
    assert n_more == n - 3 * 2 + (n - 3 * 2) // 2  # every evaluation job, 3 seeds not 2
    assert more.tuning_radii == fresh.tuning_radii
