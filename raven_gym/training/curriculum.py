"""The training curriculum: which stage a run is in, and the callback that moves it on.

A stage ends at its ``until`` env step or, with a success gate (``advance``), as soon as its
last ``episodes`` training episodes reached the goal at a rate of at least ``success`` with
falls at most ``falls`` (see :class:`~raven_gym.training.config.TrainConfig`). The stage, the
step it began at, the gate's window of outcomes and the list of advances are the
:class:`CurriculumState`, saved with every checkpoint so that ``--resume`` goes on in the same
stage with the same window.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from raven_gym.training.config import TrainConfig


@dataclass
class CurriculumState:
    """Where a run is in its curriculum.

    Attributes:
        stage: the current stage (``len(curriculum)``: the full task).
        since: env step at which the current stage began.
        window: the gate's outcomes of the stage's latest training episodes, oldest first,
            ``(success, fell)`` pairs (at most the gate's ``episodes``).
        advances: one dict per stage change: ``stage`` (the new one), ``step``, ``reason``
            (``"until"`` or ``"gate"``) and, for a gate, the window's ``success`` and ``falls``
            rates and its ``episodes``.
    """

    stage: int = 0
    since: int = 0
    window: list[tuple[bool, bool]] = field(default_factory=list)
    advances: list[dict[str, Any]] = field(default_factory=list)

    @classmethod
    def start(cls, cfg: TrainConfig, step: int, saved: dict[str, Any] | None) -> CurriculumState:
        """The state of a run at env step ``step``: the ``saved`` one (a checkpoint's), or for a
        fresh run (or a checkpoint from before gates existed) the stage of ``step`` by the
        steps alone."""
        if saved:
            return cls(stage=int(saved["stage"]), since=int(saved["since"]),
                       window=[(bool(a), bool(b)) for a, b in saved["window"]],
                       advances=[dict(a) for a in saved["advances"]])
        stage = cfg.stage_at(step)
        return cls(stage=stage, since=0 if stage == 0 else step)

    def to_dict(self) -> dict[str, Any]:
        return {"stage": self.stage, "since": self.since,
                "window": [list(w) for w in self.window],
                "advances": [dict(a) for a in self.advances]}


def gate_rates(window: list[tuple[bool, bool]]) -> tuple[float, float]:
    """Success and fall rates of a window of ``(success, fell)`` outcomes (NaN when empty)."""
    if not window:
        return float("nan"), float("nan")
    arr = np.asarray(window, dtype=float)
    return float(arr[:, 0].mean()), float(arr[:, 1].mean())


def next_stage(cfg: TrainConfig, state: CurriculumState, step: int
               ) -> tuple[int, dict[str, Any] | None]:
    """The stage the run should be in at ``step``, and the record of the first advance if it
    moves (``None`` if it stays): the current stage's gate may end it; then stages whose
    ``until`` has passed are skipped."""
    stage, record = state.stage, None
    if stage < len(cfg.curriculum):
        st = cfg.curriculum[stage]
        gate = st.get("advance")
        until = st.get("until")
        if until is not None and step >= until:
            record = {"reason": "until"}
        elif gate is not None and len(state.window) >= gate["episodes"] and (
                step - state.since >= gate["min_steps"]):
            success, falls = gate_rates(state.window[-gate["episodes"]:])
            if success >= gate["success"] and falls <= gate["falls"]:
                record = {"reason": "gate", "success": success, "falls": falls,
                          "episodes": gate["episodes"]}
    if record is None:
        return stage, None
    stage = cfg.stage_at(step, stage + 1)
    return stage, {"stage": stage, "step": int(step), **record}


class CurriculumCallback(BaseCallback):
    """Moves the training envs to the next curriculum stage when its ``until`` step passes or
    its success gate opens (checked before each rollout). The new envs come from
    ``rebuild(stage, seed)`` with seed ``cfg.seed + step`` and start fresh episodes; the
    normaliser keeps its statistics (its discounted-return accumulator restarts with the
    episodes). Logs ``train/curriculum_stage`` every rollout, ``train/gate_success`` and
    ``train/gate_falls`` (the gate's window) while a gated stage runs, and a line per advance
    in ``train.log``."""

    def __init__(self, cfg: TrainConfig, venv: VecNormalize, state: CurriculumState,
                 rebuild: Callable[[int, int], VecEnv]) -> None:
        super().__init__()
        self.cfg, self.venv, self.state, self.rebuild = cfg, venv, state, rebuild

    def _gate(self) -> dict[str, Any] | None:
        if self.state.stage >= len(self.cfg.curriculum):
            return None
        return self.cfg.curriculum[self.state.stage].get("advance")

    def _on_step(self) -> bool:
        gate = self._gate()
        if gate is None:
            return True
        for done, info in zip(self.locals["dones"], self.locals["infos"]):
            if done and "episode_metrics" in info:
                m = info["episode_metrics"]
                self.state.window.append((bool(m.success), bool(m.fell)))
        del self.state.window[:-gate["episodes"]]
        return True

    def _on_rollout_start(self) -> None:
        step = int(self.model.num_timesteps)
        stage, record = next_stage(self.cfg, self.state, step)
        if record is not None:
            self._advance(stage, record, step)
        self.logger.record("train/curriculum_stage", self.state.stage)
        if self._gate() is not None:
            success, falls = gate_rates(self.state.window)
            if self.state.window:
                self.logger.record("train/gate_success", success)
                self.logger.record("train/gate_falls", falls)

    def _advance(self, stage: int, record: dict[str, Any], step: int) -> None:
        old = self.venv.venv
        self.venv.venv = self.rebuild(stage, self.cfg.seed + step)
        old.close()
        self.state.stage, self.state.since, self.state.window = stage, step, []
        self.state.advances.append(record)
        self.model._last_obs = self.venv.reset()
        self.model._last_episode_starts = np.ones((self.venv.num_envs,), dtype=bool)
        why = (f"success {record['success']:.3f}, falls {record['falls']:.3f} over the last "
               f"{record['episodes']} training episodes" if record["reason"] == "gate"
               else "its until step")
        self.logger.log(f"curriculum: stage {stage} from env step {step:,} ({why})")


def describe_advances(cfg: TrainConfig, advances: list[dict[str, Any]]) -> list[str]:
    """Markdown lines for a model card: each stage's env step range and why it ended."""
    if not cfg.curriculum:
        return []
    lines = ["Curriculum (stage: env steps, how it ended):", ""]
    starts = [0, *(a["step"] for a in advances)]
    stages = [0, *(a["stage"] for a in advances)]
    for k, (stage, begin) in enumerate(zip(stages, starts)):
        end = advances[k] if k < len(advances) else None
        name = "full task" if stage >= len(cfg.curriculum) else f"stage {stage}"
        if end is None:
            lines.append(f"- {name}: from {begin:,}")
        elif end["reason"] == "gate":
            lines.append(f"- {name}: {begin:,}–{end['step']:,}, gate passed (success "
                         f"{end['success']:.1%}, falls {end['falls']:.1%} over "
                         f"{end['episodes']} episodes)")
        else:
            lines.append(f"- {name}: {begin:,}–{end['step']:,}, its until step")
    return [*lines, ""]


__all__ = ["CurriculumCallback", "CurriculumState", "describe_advances", "gate_rates",
           "next_stage"]
