"""Training configuration: one frozen dataclass, per-environment defaults in JSON files shipped
with the package (``raven_gym/training/configs/<env_id>.json``).

A config file holds any subset of :class:`TrainConfig`'s fields; missing fields keep the
dataclass defaults. ``algo_kwargs`` go to the algorithm's constructor (for PPO: ``n_steps``,
``batch_size``, ``n_epochs``, ``gamma``, ``gae_lambda``, ``clip_range``, ``ent_coef``, ...),
``policy_kwargs`` to :class:`~raven_gym.training.policy.AsymmetricActorCriticPolicy`,
``env_kwargs`` to ``gymnasium.make(env_id, **env_kwargs)``.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from raven_gym._validation import require_finite_scalar
from raven_gym.baselines import FixedRadiusMpc, InflationHeuristic, MpcCommand
from raven_gym.training.vec_env import VEC_ENV_KINDS

ENV_IDS = ("RavenMeta-v0", "DirectNav-v0")

#: Imitation teachers by name (``imitation["teacher"]``): the classical controllers of
#: :mod:`raven_gym.baselines`, built with ``imitation["teacher_kwargs"]``.
TEACHERS: dict[str, type] = {
    "heuristic": InflationHeuristic,
    "mpc": FixedRadiusMpc,
    "mpc_command": MpcCommand,
}

#: Actor losses of the regression: ``"mse"`` ||mode π(o) − a||² (the conditional mean of the
#: teacher's actions), ``"l1"`` ||mode π(o) − a||₁ (their conditional median per dimension: where
#: the teacher's actions at similar states split between two manoeuvres, e.g. passing an
#: obstacle left or right, the median follows the majority instead of averaging them into a
#: command that goes between).
#: ``"nll"`` −log π(a | o), the negative log-likelihood of the teacher's action under the
#: policy's distribution: with ``action_dist="mixture"`` the components spread over the
#: manoeuvres the teacher chooses between, and the deterministic action (the heaviest
#: component's mean) commits to one; with a Gaussian and its fixed log-std it is the squared
#: error scaled by 1/(2σ²).
ACTOR_LOSSES = ("mse", "l1", "nll")


def _positive_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 1


def _non_negative_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def _non_negative_number(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and v >= 0


@dataclass(frozen=True)
class ImitationConfig:
    """The imitation warm start (``TrainConfig.imitation``, :mod:`raven_gym.training.imitation`):
    the one home of its settings and defaults. ``TrainConfig`` keeps it as the dict of these
    fields (:func:`check_imitation`), so ``config.json`` files stay plain JSON.

    Attributes:
        teacher: the teacher's name in :data:`TEACHERS` (required).
        teacher_kwargs: its constructor arguments.
        steps: teacher-labelled env steps of the first rollouts.
        epochs: passes over the dataset per fit.
        batch_size: minibatch size of the regression.
        learning_rate: Adam's learning rate (> 0).
        value_coef: weight of the critic's regression on the discounted returns.
        dagger_rounds: DAgger rounds after the first fit (the student acts, the teacher labels).
        dagger_steps: env steps per DAgger round.
        augment: add the mirror images of every sample (:mod:`raven_gym.training.symmetry`).
        loss: actor loss, one of :data:`ACTOR_LOSSES`.
        fall_weight: weight of the last ``fall_window`` samples before each fall (1: none).
        fall_window: env steps before a fall that ``fall_weight`` applies to.
        input_noise: ``{actor field: σ}``, Gaussian noise on those fields in the fit only.
        workers: processes for the rollouts (the dataset is the serial one bit for bit).
    """

    teacher: str | None = None
    teacher_kwargs: dict[str, Any] = field(default_factory=dict)
    steps: int = 20_000
    epochs: int = 20
    batch_size: int = 256
    learning_rate: float = 1e-3
    value_coef: float = 1.0
    dagger_rounds: int = 0
    dagger_steps: int = 20_000
    augment: bool = False
    loss: str = "mse"
    fall_weight: float = 1.0
    fall_window: int = 20
    input_noise: dict[str, float] = field(default_factory=dict)
    workers: int = 1

    def __post_init__(self) -> None:
        names = tuple(TEACHERS)
        if self.teacher not in names:
            raise ValueError(f"imitation.teacher must be one of {names}, got {self.teacher!r}")
        if not isinstance(self.teacher_kwargs, Mapping):
            raise ValueError(
                f"imitation.teacher_kwargs must be a dict, got {self.teacher_kwargs!r}")
        for key in ("steps", "epochs", "batch_size", "dagger_steps", "workers"):
            v = getattr(self, key)
            if not _positive_int(v):
                raise ValueError(f"imitation.{key} must be a positive int, got {v!r}")
        if self.loss not in ACTOR_LOSSES:
            raise ValueError(f"imitation.loss must be one of {ACTOR_LOSSES}, got {self.loss!r}")
        if not isinstance(self.augment, bool):
            raise ValueError(f"imitation.augment must be true or false, got {self.augment!r}")
        if not _non_negative_int(self.dagger_rounds):
            raise ValueError(
                f"imitation.dagger_rounds must be an int >= 0, got {self.dagger_rounds!r}")
        if not _non_negative_int(self.fall_window):
            raise ValueError(
                f"imitation.fall_window must be an int >= 0 (env steps), got {self.fall_window!r}")
        noise = self.input_noise
        if not isinstance(noise, Mapping) or not all(
            isinstance(k, str) and _non_negative_number(v) for k, v in noise.items()
        ):
            raise ValueError("imitation.input_noise must be a dict of observation field name -> "
                             f"std >= 0 (e.g. {{'previous_command': 0.2}}), got {noise!r}")
        for key in ("learning_rate", "value_coef", "fall_weight"):
            v = getattr(self, key)
            if not _non_negative_number(v):
                raise ValueError(f"imitation.{key} must be a number >= 0, got {v!r}")
        if not self.learning_rate > 0:
            raise ValueError(f"imitation.learning_rate must be > 0, got {self.learning_rate!r}")


#: The fields of :class:`ImitationConfig` with their defaults (``teacher`` is required).
IMITATION_DEFAULTS: dict[str, Any] = {
    f.name: (f.default_factory() if f.default is dataclasses.MISSING else f.default)
    for f in dataclasses.fields(ImitationConfig)
}


def check_imitation(spec: Any) -> dict[str, Any]:
    """``TrainConfig.imitation`` with its defaults filled in; ``{}`` stays ``{}`` (no warm
    start). Raises ``ValueError`` naming the key for unknown keys or bad values."""
    if not isinstance(spec, Mapping):
        raise ValueError(f"imitation must be a dict, got {spec!r}")
    if not spec:
        return {}
    unknown = sorted(set(spec) - set(IMITATION_DEFAULTS))
    if unknown:
        raise ValueError(
            f"imitation: unknown keys {unknown}; allowed: {sorted(IMITATION_DEFAULTS)}"
        )
    checked = ImitationConfig(**spec)
    return {f.name: getattr(checked, f.name) for f in dataclasses.fields(ImitationConfig)}


def teacher_names() -> tuple[str, ...]:
    """Names accepted as ``imitation["teacher"]``."""
    return tuple(TEACHERS)


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run needs (and ``config.json`` records).

    Attributes:
        env_id: Gymnasium id.
        algo: algorithm name in :data:`raven_gym.training.algos.ALGOS`.
        total_timesteps: environment steps to train for (summed over the parallel envs); 0
            with ``imitation`` saves the warm-started policy without any PPO update.
        seed: seeds the algorithm (torch, numpy) and the envs (env i gets seed + i).
        n_envs: parallel environments.
        vec_env: ``"dummy"`` (one process), ``"subproc"`` (one process per env) or
            ``"sharded"`` (``n_workers`` processes, several envs each).
        n_workers: worker processes of ``vec_env="sharded"``.
        torch_threads: torch threads while collecting rollouts.
        update_threads: torch threads during the gradient updates (the env workers are idle;
            2 measured several times slower than 1 on the shared two-core machine).
        env_kwargs: keyword arguments of ``gymnasium.make``.
        policy_kwargs: keyword arguments of the policy.
        algo_kwargs: keyword arguments of the algorithm.
        normalize_obs: running mean/std normalisation of every observation key.
        normalize_obs_slots: the K obstacle slots share their normaliser statistics entry by
            entry (:mod:`raven_gym.training.normalizer`): permuting the raw obstacle order then
            permutes the normalised one, so a set actor (``actor_items``) is invariant
            (equivariant) on the raw observation, not only on the normalised one. Off: SB3's
            per-entry statistics.
        normalize_reward: divide rewards by the running std of the discounted return.
        reward_scale: fixed factor applied to the env reward before normalisation.
        clip_obs: clip of the normalised observations.
        clip_reward: clip of the normalised rewards.
        eval_every: environment steps between evaluations (0: only at the end).
        eval_episodes: episodes per evaluation (seeds ``eval_seed + i``, deterministic actions).
        eval_seed: first evaluation seed.
        checkpoint_every: environment steps between checkpoints (0: only at the end).
        curriculum: training stages before the full task, a list of
            ``{"until": N, "env_kwargs": {...}}`` and/or ``{"advance": {...}, "env_kwargs":
            {...}}``: a stage's training envs use ``env_kwargs`` updated by the stage's (dict
            values such as ``scenario_config`` or ``reward_weights`` updated key by key). A
            stage ends at env step ``until`` (strictly increasing over the stages that have
            one) or, with ``advance`` (a success gate: ``{"success": s, "falls": f,
            "episodes": W, "min_steps": m}``; ``falls`` 1, ``episodes`` 200, ``min_steps`` 0
            unless given), as soon as the last ``W`` training episodes of the stage succeeded
            at a rate >= ``s`` with falls <= ``f`` (checked before each rollout, after at least
            ``m`` steps in the stage), whichever comes first; after the last stage, the full
            ``env_kwargs``. Evaluations always use the full ``env_kwargs``. Empty: no
            curriculum.
        imitation: warm start of a fresh run by imitation of a teacher before the first PPO
            update (:mod:`raven_gym.training.imitation`): ``{"teacher": "heuristic" | "mpc",
            "teacher_kwargs": {...}, "steps": N, "epochs": E, "batch_size": B,
            "learning_rate": lr, "value_coef": c}`` (defaults filled in). Empty: none.
        init_from: a fresh run starts from the policy and observation/return normaliser of the
            run saved in this directory (``model.zip``, ``vecnormalize.pkl``; e.g. a model of
            the same env on another locomotion backend) instead of a random network; the
            optimiser and the step count start anew. Observation and action spaces must match.
            With ``imitation`` the warm start begins from that policy and normaliser (DAgger
            rounds from an existing student, e.g. when its aggregated dataset is gone: its
            rollouts, not a random network's, are labelled from round 1 on; the normaliser's
            statistics go on from the source's). ``None``: a random network.
        init_log_std: with ``init_from``: the policy's log std is set to this after the copy
            (the source's exploration may be far smaller than PPO needs: an imitation
            student keeps its ``log_std_init``); ``None``: the source's.
        critic_warmup: env steps of PPO at the start of the run (after any warm start) during
            which only the critic learns: the actor's parameters (and its log-std) are frozen,
            so the value function is fitted on the returns of the policy PPO starts from before
            the first actor update uses its advantages. 0: none.
    """

    env_id: str = "RavenMeta-v0"
    algo: str = "ppo"
    total_timesteps: int = 1_000_000
    seed: int = 0
    n_envs: int = 8
    vec_env: str = "sharded"
    n_workers: int = 2
    torch_threads: int = 1
    update_threads: int = 1
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    policy_kwargs: dict[str, Any] = field(default_factory=dict)
    algo_kwargs: dict[str, Any] = field(default_factory=dict)
    normalize_obs: bool = True
    normalize_obs_slots: bool = False
    normalize_reward: bool = True
    reward_scale: float = 1.0
    clip_obs: float = 10.0
    clip_reward: float = 10.0
    eval_every: int = 50_000
    eval_episodes: int = 10
    eval_seed: int = 1_000_000
    checkpoint_every: int = 100_000
    curriculum: list[dict[str, Any]] = field(default_factory=list)
    imitation: dict[str, Any] = field(default_factory=dict)
    init_from: str | None = None
    init_log_std: float | None = None
    critic_warmup: int = 0

    def __post_init__(self) -> None:
        for name in (
            "n_envs", "n_workers", "torch_threads", "update_threads", "eval_episodes",
        ):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ValueError(f"{name} must be a positive int, got {v!r}")
        for name in ("total_timesteps", "seed", "eval_every", "checkpoint_every", "eval_seed"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                raise ValueError(f"{name} must be a non-negative int, got {v!r}")
        if self.vec_env not in VEC_ENV_KINDS:
            raise ValueError(f"vec_env must be one of {VEC_ENV_KINDS}, got {self.vec_env!r}")
        for name in ("env_kwargs", "policy_kwargs", "algo_kwargs"):
            if not isinstance(getattr(self, name), dict):
                raise ValueError(f"{name} must be a dict, got {getattr(self, name)!r}")
        for name in ("normalize_obs", "normalize_reward", "normalize_obs_slots"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be true or false, got {getattr(self, name)!r}")
        for name in ("reward_scale", "clip_obs", "clip_reward"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
                raise ValueError(f"{name} must be a positive number, got {v!r}")

        if self.normalize_obs_slots and not self.normalize_obs:
            raise ValueError("normalize_obs_slots needs normalize_obs true (there are no "
                             "statistics to share without it)")
        object.__setattr__(self, "curriculum", _check_curriculum(self.curriculum))
        if not _non_negative_int(self.critic_warmup):
            raise ValueError(f"critic_warmup must be an int >= 0 (env steps), got "
                             f"{self.critic_warmup!r}")
        object.__setattr__(self, "imitation", check_imitation(self.imitation))
        if self.init_from is not None:
            if isinstance(self.init_from, os.PathLike):
                object.__setattr__(self, "init_from", os.fspath(self.init_from))
            if not isinstance(self.init_from, str) or not self.init_from:
                raise ValueError(
                    f"init_from must be None or a run directory, got {self.init_from!r}"
                )
        if self.init_log_std is not None:
            if self.init_from is None:
                raise ValueError("init_log_std needs init_from (a fresh network takes "
                                 "policy_kwargs.log_std_init), got init_from=None")
            require_finite_scalar("init_log_std", self.init_log_std)
        if self.total_timesteps == 0 and not (self.imitation or self.init_from):
            raise ValueError(
                "total_timesteps must be >= 1 (0, 'the warm start only', needs imitation or "
                "init_from), got 0"
            )

    def env_kwargs_of(self, stage: int) -> dict[str, Any]:
        """The training envs' ``gymnasium.make`` keywords in curriculum stage ``stage``
        (``len(curriculum)``: the full task)."""
        if stage < len(self.curriculum):
            return _update(self.env_kwargs, self.curriculum[stage]["env_kwargs"])
        return dict(self.env_kwargs)

    def env_kwargs_at(self, step: int) -> dict[str, Any]:
        """The training envs' keywords at env step ``step`` by the steps alone (``until``)."""
        return self.env_kwargs_of(self.stage_at(step))

    def stage_at(self, step: int, stage: int = 0) -> int:
        """The curriculum stage at env step ``step`` by the steps alone, from stage ``stage``
        on: the first whose ``until`` is above ``step`` or that has none (a success-gated
        stage ends on the training episodes' outcomes, see :class:`CurriculumCallback
        <raven_gym.training.curriculum.CurriculumCallback>`); ``len(curriculum)`` for the
        full task."""
        for i in range(stage, len(self.curriculum)):
            until = self.curriculum[i].get("until")
            if until is None or step < until:
                return i
        return len(self.curriculum)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "config") -> TrainConfig:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"{source}: unknown fields {unknown}; allowed: {sorted(known)}")
        return cls(**data)

    def replace(self, **changes: Any) -> TrainConfig:
        return dataclasses.replace(self, **changes)


def _update(base: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in changes.items():
        out[k] = {**out[k], **v} if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


#: A success gate's keys (``advance``) and their defaults; ``success`` has none.
GATE_DEFAULTS = {"falls": 1.0, "episodes": 200, "min_steps": 0}


def _check_curriculum(stages: Any) -> list[dict[str, Any]]:
    """The stages, checked, with the success gates' defaults filled in (new dicts)."""
    if not isinstance(stages, list):
        raise ValueError(f"curriculum must be a list of stages, got {stages!r}")
    last, out = 0, []
    for i, st in enumerate(stages):
        if (not isinstance(st, dict) or "env_kwargs" not in st
                or not set(st) - {"env_kwargs"} or not set(st) <= {"until", "advance",
                                                                   "env_kwargs"}):
            raise ValueError(
                f"curriculum[{i}] must be {{'until': N, 'env_kwargs': {{...}}}} and/or "
                f"{{'advance': {{'success': s, ...}}, 'env_kwargs': {{...}}}}, got {st!r}"
            )
        if not isinstance(st["env_kwargs"], dict):
            raise ValueError(f"curriculum[{i}]['env_kwargs'] must be a dict, got {st!r}")
        out.append({**st, **({"advance": _check_gate(i, st["advance"])}
                              if "advance" in st else {})})
        if "until" not in st:
            continue
        until = st["until"]
        if not isinstance(until, int) or isinstance(until, bool) or until <= last:
            raise ValueError(
                f"curriculum[{i}]['until'] must be an int > {last} (strictly increasing), "
                f"got {until!r}"
            )
        last = until
    return out


def _check_gate(i: int, gate: Any) -> dict[str, Any]:
    """A stage's success gate with its defaults filled in; ``ValueError`` naming the field."""
    where = f"curriculum[{i}]['advance']"
    if not isinstance(gate, dict) or "success" not in gate:
        raise ValueError(f"{where} must be a dict with 'success' (and optionally "
                         f"{sorted(GATE_DEFAULTS)}), got {gate!r}")
    unknown = set(gate) - {"success", *GATE_DEFAULTS}
    if unknown:
        raise ValueError(f"{where}: unknown keys {sorted(unknown)}; allowed: 'success', "
                         f"{', '.join(repr(k) for k in GATE_DEFAULTS)}")
    out = {**GATE_DEFAULTS, **gate}
    for key in ("success", "falls"):
        v = out[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v <= 1.0:
            raise ValueError(f"{where}['{key}'] must be a rate in [0, 1], got {v!r}")
        out[key] = float(v)
    if not _non_negative_int(out["episodes"]) or out["episodes"] < 1:
        raise ValueError(f"{where}['episodes'] must be an int >= 1, got {out['episodes']!r}")
    if not _non_negative_int(out["min_steps"]):
        raise ValueError(f"{where}['min_steps'] must be an int >= 0, got {out['min_steps']!r}")
    return out


def shipped_configs() -> list[str]:
    """Names of the config files shipped in ``raven_gym/training/configs``."""
    files = resources.files("raven_gym.training").joinpath("configs").iterdir()
    return sorted(f.name[: -len(".json")] for f in files if f.name.endswith(".json"))


def shipped_config(name: str) -> TrainConfig:
    """A shipped config by name: ``"RavenMeta-v0"``, ``"DirectNav-v0"`` (the defaults) or
    ``"DirectNav-v0-easy"`` (no obstacles, a close goal, a progress reward: learns in ~20k
    steps; used by the learning test and the action-distribution comparison) or
    ``"DirectNav-v0-shaped"`` (re-weighted reward terms and a curriculum from close, unblocked
    goals to the full task: the earlier PPO-only DirectNav model) or ``"DirectNav-v0-dagger"``
    (a mixture-head actor without the previous command, DAgger from the hold-aware MPC: the
    shipped DirectNav models); :func:`shipped_configs` lists every name."""
    names = shipped_configs()
    if name not in names:
        raise ValueError(f"config name must be one of {names}, got {name!r}")
    text = resources.files("raven_gym.training").joinpath(f"configs/{name}.json").read_text()
    return TrainConfig.from_dict(json.loads(text), source=f"configs/{name}.json")


def default_config(env_id: str) -> TrainConfig:
    """The shipped defaults of ``env_id`` (``configs/<env_id>.json``)."""
    if env_id not in ENV_IDS:
        raise ValueError(f"env must be one of {ENV_IDS}, got {env_id!r}")
    return shipped_config(env_id)


def load_config(path: str | Path, base: TrainConfig | None = None) -> TrainConfig:
    """A JSON config file; its fields override ``base`` (default: the env's shipped config).

    Dict fields (``env_kwargs``, ``policy_kwargs``, ``algo_kwargs``) are merged key by key.
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise ValueError(f"--config file {str(p)!r} does not exist") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"--config file {str(p)!r} is not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"--config file {str(p)!r} must hold a JSON object")
    if base is None:
        base = default_config(data.get("env_id", TrainConfig.env_id))
    return merge(base, data, source=str(p))


def merge(base: TrainConfig, data: dict[str, Any], source: str = "config") -> TrainConfig:
    """``base`` with the fields of ``data``; dict fields merged key by key."""
    out = base.to_dict()
    for k, v in data.items():
        if k in ("env_kwargs", "policy_kwargs", "algo_kwargs") and isinstance(v, dict):
            out[k] = {**out[k], **v}
        else:
            out[k] = v
    return TrainConfig.from_dict(out, source=source)


__all__ = [
    "ENV_IDS",
    "TrainConfig",
    "default_config",
    "load_config",
    "merge",
    "shipped_config",
    "shipped_configs",
]
