"""Success-gated curriculum: the gate's arithmetic against hand-counted windows, config
errors, and a real training run whose first stage is won at the first tick (so the episode
lengths, read from the envs' Monitor, show when the gate opened), resumed in the same stage."""

from __future__ import annotations

import json
import pickle

import pytest

pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from raven_gym.training import TrainConfig, default_config, train
from raven_gym.training.curriculum import (
    CurriculumState,
    describe_advances,
    gate_rates,
    next_stage,
)

GATE = {"success": 0.8, "falls": 0.1, "episodes": 10}


def _cfg(stages):
    return TrainConfig(env_id="DirectNav-v0", curriculum=stages)


def test_gate_defaults_and_errors_name_the_field():
    cfg = _cfg([{"advance": {"success": 0.5}, "env_kwargs": {}}])
    assert cfg.curriculum[0]["advance"] == {"success": 0.5, "falls": 1.0, "episodes": 200,
                                            "min_steps": 0}
    for gate, match in (
        ({"falls": 0.1}, "'success'"),
        ({"success": 1.5}, r"\['success'\] must be a rate in \[0, 1\], got 1.5"),
        ({"success": 0.5, "falls": -0.1}, r"\['falls'\]"),
        ({"success": 0.5, "episodes": 0}, r"\['episodes'\] must be an int >= 1"),
        ({"success": 0.5, "min_steps": 2.5}, r"\['min_steps'\]"),
        ({"success": 0.5, "window": 3}, r"unknown keys \['window'\]"),
    ):
        with pytest.raises(ValueError, match=match):
            _cfg([{"advance": gate, "env_kwargs": {}}])
    with pytest.raises(ValueError, match=r"curriculum\[0\] must be"):
        _cfg([{"env_kwargs": {}}])  # neither until nor advance
    # until stays strictly increasing over the stages that have one
    with pytest.raises(ValueError, match="strictly increasing"):
        _cfg([{"until": 50, "env_kwargs": {}}, {"advance": {"success": 0.5}, "env_kwargs": {}},
              {"until": 40, "env_kwargs": {}}])


def test_gate_opens_on_the_last_episodes_only():
    cfg = _cfg([{"advance": GATE, "env_kwargs": {}}, {"until": 1000, "env_kwargs": {}}])
    ok, fail, fall = (True, False), (False, False), (False, True)
    # 8 of the last 10 succeed, 1 falls: 0.8 >= 0.8 and 0.1 <= 0.1 -> open
    state = CurriculumState(window=[fail] * 5 + [ok] * 8 + [fall, fail])
    assert gate_rates(state.window[-10:]) == (0.8, 0.1)
    stage, rec = next_stage(cfg, state, 500)
    assert stage == 1 and rec == {"stage": 1, "step": 500, "reason": "gate", "success": 0.8,
                                  "falls": 0.1, "episodes": 10}
    # 7 of 10: closed; 8 of 10 but 2 falls: closed; 9 episodes only: closed
    for window in ([ok] * 7 + [fail] * 3, [ok] * 8 + [fall] * 2, [ok] * 9):
        assert next_stage(cfg, CurriculumState(window=window), 500) == (0, None)
    # the next stage's until has passed too: skipped straight to the full task
    stage, rec = next_stage(cfg, CurriculumState(window=[ok] * 10), 1000)
    assert (stage, rec["stage"]) == (2, 2)
    # min_steps counts from the stage's start
    slow = _cfg([{"advance": {**GATE, "min_steps": 300}, "env_kwargs": {}}])
    assert next_stage(slow, CurriculumState(since=100, window=[ok] * 10), 399) == (0, None)
    assert next_stage(slow, CurriculumState(since=100, window=[ok] * 10), 400)[0] == 1
    # until ends a gated stage that never opens
    capped = _cfg([{"until": 200, "advance": GATE, "env_kwargs": {}}])
    assert next_stage(capped, CurriculumState(window=[fail] * 10), 199) == (0, None)
    assert next_stage(capped, CurriculumState(window=[fail] * 10), 200)[1]["reason"] == "until"


def test_a_gated_run_advances_when_its_stage_is_won_and_resumes_there(tmp_path):
    """Stage 0 has a 50 m tolerance, so every episode succeeds at its first step (length 1):
    the gate over 4 episodes opens before the second rollout; the full task's episodes last
    longer. A resume goes on in the full task with the saved advances."""
    base = default_config("DirectNav-v0")
    cfg = base.replace(
        policy_kwargs={**base.policy_kwargs, "actor_arch": [16], "critic_arch": [16]},
        algo_kwargs={**base.algo_kwargs, "n_steps": 32, "batch_size": 32, "n_epochs": 1},
        env_kwargs={"max_episode_seconds": 1.0, "decimation": 5},
        curriculum=[{"advance": {"success": 1.0, "episodes": 4},
                     "env_kwargs": {"eps_pos": 50.0, "eps_psi": 3.2}}],
        n_envs=2, vec_env="dummy", eval_episodes=1, eval_every=0, checkpoint_every=0,
        total_timesteps=128,
    )
    train(cfg, tmp_path, progress_bar=False)
    state = pickle.loads((tmp_path / "checkpoint" / "state.pkl").read_bytes())
    adv = state["curriculum"]["advances"]
    assert state["curriculum"]["stage"] == 1 and len(adv) == 1
    # the first rollout (64 steps of 2 envs) is all one-step successes; the gate opens at 64
    assert adv[0] == {"stage": 1, "step": 64, "reason": "gate", "success": 1.0, "falls": 0.0,
                      "episodes": 4}
    # the Monitor's episode lengths: 1 step in stage 0, longer in the full task
    rows = [json.loads(x) for x in (tmp_path / "curves.jsonl").read_text().splitlines()]
    lengths = {r["step"]: r["values"]["rollout/ep_len_mean"] for r in rows
               if "rollout/ep_len_mean" in r["values"]}
    assert lengths[64] == 1.0 and lengths[128] > 1.0, lengths
    log = (tmp_path / "train.log").read_text()
    assert "curriculum: stage 1 from env step 64 (success 1.000" in log
    card = (tmp_path / "README.md").read_text()
    assert "- stage 0: 0–64, gate passed (success 100.0%" in card
    assert "- full task: from 64" in card
    # resumed in the full task: a real task horizon (10 steps of 5 ticks), no gate re-opened
    train(cfg.replace(total_timesteps=192), tmp_path, resume=True, progress_bar=False)
    state2 = pickle.loads((tmp_path / "checkpoint" / "state.pkl").read_bytes())
    assert state2["curriculum"]["advances"] == adv and state2["num_timesteps"] == 192
    assert describe_advances(cfg, adv)[2].startswith("- stage 0: 0–64")
