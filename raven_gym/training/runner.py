"""One training run: build the vectorised envs and normaliser, the algorithm with the
asymmetric policy, the callbacks, and write the output directory.

Output directory::

    model.zip          SB3 model (policy, optimiser, step count); PPO.load(path) works as is
    vecnormalize.pkl   per-key observation (and reward) normaliser
    config.json        the resolved TrainConfig + package/SB3/torch versions, command line
    eval.json          periodic deterministic evaluations on fixed seeds
    train.rrd          rerun recording of every logged curve (env_step timeline)
    curves.jsonl       the same curves as JSON lines (source of the PNG and of resumes)
    curves.png         main curves
    eval_curves.png    the evaluation's success, falls, path and penetration (fixed seeds)
                       against env steps and wall time
    README.md          model card (steps, wall time, seed, exact command)
    train.log          the logger's text output
    checkpoint/        latest checkpoint: model.zip, vecnormalize.pkl, state.pkl
    imitation_state.pkl  only while the imitation warm start runs: its state after the last
                       fit (dataset, policy, normaliser), so that ``--resume`` continues a run
                       killed during the warm start with the next DAgger round; removed once
                       the warm-started policy is checkpointed
    imitation_data.pkl only with ``keep_imitation_state``: that state after the last DAgger
                       round, kept so that another run can go on with more rounds
                       (``imitation_from``)
"""

from __future__ import annotations

import json
import pickle
import random
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import HumanOutputFormat, Logger
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecNormalize

from raven_gym._versions import package_versions
from raven_gym.config import LocomotionConfig, ScenarioConfig
from raven_gym.envs.observations import env_actor_fields, indices_of, obstacle_items
from raven_gym.training.algos import get_algo
from raven_gym.training.callbacks import (
    CheckpointCallback,
    EpisodeMetricsCallback,
    EvalCallback,
    TorchThreadsCallback,
    WorkerRestartCallback,
)
from raven_gym.training.config import TrainConfig
from raven_gym.training.curriculum import CurriculumCallback, CurriculumState, describe_advances
from raven_gym.training.deploy import MODEL_FILE, NORMALIZER_FILE
from raven_gym.training.imitation import read_state as read_imitation_state
from raven_gym.training.imitation import run_imitation
from raven_gym.training.logging import CurveWriter, plot_run, read_curves
from raven_gym.training.normalizer import share_slot_statistics
from raven_gym.training.policy import AsymmetricActorCriticPolicy
from raven_gym.training.vec_env import make_vec_env

CONFIG_FILE = "config.json"
CHECKPOINT_DIR = "checkpoint"
STATE_FILE = "state.pkl"
IMITATION_STATE_FILE = "imitation_state.pkl"
IMITATION_KEPT_FILE = "imitation_data.pkl"


class VecRewardScale(VecEnvWrapper):
    """Multiplies rewards by a fixed ``scale`` (the Monitor inside still reports raw returns)."""

    def __init__(self, venv: VecEnv, scale: float) -> None:
        super().__init__(venv)
        self.scale = float(scale)

    def reset(self) -> Any:
        return self.venv.reset()

    def step_wait(self) -> Any:
        obs, rews, dones, infos = self.venv.step_wait()
        return obs, rews * self.scale, dones, infos


def env_objects(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """JSON env kwargs -> ``gym.make`` kwargs: ``scenario_config`` / ``locomotion_config``
    dicts become their config dataclasses; every other key passes through unchanged."""

    out = dict(env_kwargs)
    for key, cls in (("scenario_config", ScenarioConfig), ("locomotion_config", LocomotionConfig)):
        if isinstance(out.get(key), dict):
            fields = {k: tuple(v) if isinstance(v, list) else v for k, v in out[key].items()}
            try:
                out[key] = cls(**fields)
            except TypeError as exc:
                raise ValueError(f"env_kwargs.{key}: {exc}") from None
    for k, v in list(out.items()):
        if isinstance(v, list) and all(isinstance(x, (int, float)) for x in v):
            out[k] = tuple(v)
    return out


def _rng_state() -> dict[str, Any]:
    return {
        "python": random.getstate(),
        # SB3 seeds numpy's legacy global generator (set_random_seed), so that is the state.
        "numpy": np.random.get_state(),  # noqa: NPY002
        "torch": th.get_rng_state(),
    }


def _set_rng_state(state: dict[str, Any]) -> None:
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])  # noqa: NPY002
    th.set_rng_state(state["torch"])


def save_run(model: Any, venv: VecNormalize, target: Path, wall_time: float,
             curriculum: CurriculumState | None = None) -> None:
    """model.zip, vecnormalize.pkl and state.pkl (RNG states, step count, wall time, the
    curriculum's state) into ``target``, written to a temporary folder first so that a crash
    never leaves half a checkpoint."""
    tmp = target.with_name(target.name + ".tmp")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    model.save(tmp / MODEL_FILE)
    venv.save(str(tmp / NORMALIZER_FILE))
    state = {"num_timesteps": int(model.num_timesteps), "wall_time": wall_time, **_rng_state()}
    if curriculum is not None:
        state["curriculum"] = curriculum.to_dict()
    with (tmp / STATE_FILE).open("wb") as f:
        pickle.dump(state, f)
    if target.exists():
        shutil.rmtree(target)
    tmp.rename(target)


def read_state(run_dir: str | Path) -> dict[str, Any]:
    """The latest checkpoint state of a run directory (``num_timesteps``, ``wall_time``, RNG)."""
    path = Path(run_dir) / CHECKPOINT_DIR / STATE_FILE
    if not path.exists():
        raise ValueError(f"--resume {str(run_dir)!r}: no checkpoint ({path} is missing)")
    with path.open("rb") as f:
        return pickle.load(f)


def _truncate_history(out: Path, step: int) -> None:
    """Drop curve rows and evaluations logged after the checkpoint at ``step`` (a run that was
    killed logged past its last checkpoint; the resumed run repeats those steps)."""
    curves = out / "curves.jsonl"
    if curves.exists():
        rows = [r for r in read_curves(curves) if r["step"] <= step]
        curves.write_text("".join(json.dumps(r) + "\n" for r in rows))
    evals = out / "eval.json"
    if evals.exists():
        kept = [e for e in json.loads(evals.read_text()) if e["step"] <= step]
        evals.write_text(json.dumps(kept, indent=1))


def _card_imitation(cfg: TrainConfig, meta: dict[str, Any], steps: int) -> list[str]:
    """The model card's lines on the imitation warm start."""
    imit = meta["imitation"]
    lines: list[str] = []
    rounds = imit.get("dagger") or []
    loss = cfg.imitation.get("loss", "mse")
    lines += [
        f"Warm start: imitation of `{imit['teacher']}` `{json.dumps(imit['teacher_kwargs'])}`"
        f" on {int(imit['steps']):,} teacher-labelled steps"
        + (f" ({len(rounds)} DAgger rounds)" if rounds else "")
        + (f", the last {cfg.imitation.get('fall_window')} steps before each fall weighted "
           f"{cfg.imitation['fall_weight']:g}" if cfg.imitation.get("fall_weight", 1) != 1
           else "")
        + (f", fitted with input noise {json.dumps(cfg.imitation['input_noise'])}"
           if cfg.imitation.get("input_noise") else "")
        + f" ({imit['wall_time']:.0f} s; actor loss ({loss}) "
        f"{imit['actor_mse_first']:.3g} -> {imit['actor_mse_last']:.3g}), then "
        + (f"{steps:,} {cfg.algo.upper()} steps." if steps else
           f"no {cfg.algo.upper()} update (the warm-started policy, `--timesteps 0`)."),
        "",
    ]
    cont = meta.get("imitation_from")
    if cont:
        lines += [
            f"The warm start went on from the kept state `{cont['file']}` (its first fit and "
            f"{cont['rounds']} DAgger rounds, not rerun here; the wall time includes them).",
            "",
        ]
    if rounds:
        lines += [
            "Student on its own rollouts, per DAgger round (success / falls):",
            "",
            "    " + ", ".join(
                f"{r['round']}: {r.get('student_success_rate', float('nan')):.2f} / "
                f"{r.get('student_fall_rate', float('nan')):.2f}" for r in rounds),
            "",
        ]
    return lines


def _card_evaluation(cfg: TrainConfig, final_eval: dict[str, Any]) -> list[str]:
    """The model card's table of the last evaluation."""
    return [
        f"Last evaluation ({final_eval['episodes_run']} episodes, seeds from "
        f"{cfg.eval_seed}, deterministic actor):",
        "",
        "| success | fall | return | max penetration [m] | path [m] | time to goal [s] |",
        "|---|---|---|---|---|---|",
        "| " + " | ".join(
            "n/a" if final_eval[k] is None or not np.isfinite(final_eval[k])
            else f"{final_eval[k]:.3g}"
            for k in ("success_rate", "fall_rate", "return", "max_penetration",
                      "path_length", "time_to_goal")
        ) + " |",
        "",
    ]


def _model_card(out: Path, cfg: TrainConfig, meta: dict[str, Any], steps: int, wall: float,
                final_eval: dict[str, Any] | None) -> str:
    imit = meta.get("imitation")
    algo = cfg.algo.upper()
    if imit:
        how = "DAgger" if imit.get("dagger") else "imitation"
        how = f"{how} of `{imit['teacher']}`" + (f" + {algo}" if steps else f", no {algo} steps")
    else:
        how = algo
    lines = [
        f"# {out.name}: {how} on {cfg.env_id}",
        "",
        "| | |",
        "|---|---|",
        f"| env steps | {steps:,} |",
        f"| wall time | {wall / 60:.1f} min ({wall:.0f} s) |",
        f"| seed | {cfg.seed} |",
        f"| parallel envs | {cfg.n_envs} ({cfg.vec_env}, {cfg.n_workers} workers) |",
        f"| raven_gym / SB3 / torch | {meta['versions']['raven_gym']} / "
        f"{meta['versions']['stable_baselines3']} / {meta['versions']['torch']} |",
        f"| MuJoCo / numpy | {meta['versions'].get('mujoco', 'n/a')} / "
        f"{meta['versions'].get('numpy', 'n/a')} |",
        "",
        "Command (every segment, in order):",
        "",
        *[f"    {c}" for c in meta["commands"]],
        "",
        f"Env kwargs: `{json.dumps(cfg.env_kwargs)}`",
        "",
    ]
    if imit:
        lines += _card_imitation(cfg, meta, steps)
    init = meta.get("init_from")
    if init:
        then = ("the warm start above began from them" if cfg.imitation
                else f"then {steps:,} {cfg.algo.upper()} steps here")
        lines += [
            f"Initialised from `{init['dir']}` (its policy and normaliser, "
            f"{int(init['steps']):,} steps there); {then}.",
            "",
        ]
    lines += describe_advances(cfg, meta.get("curriculum", []))
    if final_eval is not None:
        lines += _card_evaluation(cfg, final_eval)
    lines += [
        "Load:",
        "",
        "    from raven_gym.training import load_policy",
        f"    policy = load_policy({str(out)!r})",
        "    action = policy.predict(obs['actor'], deterministic=True)",
        "",
        "Curves: `curves.png`, `eval_curves.png` (the evaluation metrics against env steps and "
        "wall time), `train.rrd` (`rerun train.rrd`); config: `config.json`.",
        "",
    ]
    return "\n".join(lines)


def build_raw_venv(cfg: TrainConfig, seed: int, stage: int = 0) -> VecEnv:
    """The ``n_envs`` seeded training envs of ``cfg`` in curriculum stage ``stage``, with the
    optional reward scale; no normaliser."""
    raw = make_vec_env(
        cfg.env_id, env_objects(cfg.env_kwargs_of(stage)), cfg.n_envs, cfg.vec_env,
        cfg.n_workers, seed=seed,
    )
    if cfg.reward_scale != 1.0:
        raw = VecRewardScale(raw, cfg.reward_scale)
    return raw


class CriticWarmupCallback(BaseCallback):
    """While the step count is at most ``steps``, every policy parameter outside the critic
    (``mlp_extractor.value_net`` and ``value_net``) is frozen before each update, so PPO's
    updates fit only the value function; from then on all of them learn. Logged as
    ``train/critic_warmup`` (1 while frozen)."""

    CRITIC_PREFIXES = ("mlp_extractor.value_net.", "value_net.")

    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps = int(steps)

    def _on_rollout_end(self) -> None:
        if self.steps <= 0:
            return
        frozen = int(self.model.num_timesteps) <= self.steps
        for name, p in self.model.policy.named_parameters():
            if not name.startswith(self.CRITIC_PREFIXES):
                p.requires_grad_(not frozen)
        self.logger.record("train/critic_warmup", int(frozen))

    def _on_step(self) -> bool:
        return True


def build_venv(
    cfg: TrainConfig, seed: int, normalizer: Path | None = None, stage: int = 0
) -> VecNormalize:
    """The training VecEnv of ``cfg`` in curriculum stage ``stage``: ``n_envs`` seeded envs,
    optional reward scale, and the VecNormalize (new, or loaded from ``normalizer`` to
    continue its statistics)."""
    raw = build_raw_venv(cfg, seed, stage)
    if normalizer is not None:
        venv = VecNormalize.load(str(normalizer), raw)
        venv.training = True
    else:
        venv = VecNormalize(
            raw,
            norm_obs=cfg.normalize_obs,
            norm_reward=cfg.normalize_reward,
            clip_obs=cfg.clip_obs,
            clip_reward=cfg.clip_reward,
            gamma=float(cfg.algo_kwargs.get("gamma", 0.99)),
        )
    if cfg.normalize_obs_slots:
        share_slot_statistics(venv, obstacle_slots(cfg))
    return venv


def obstacle_slots(cfg: TrainConfig) -> list[list[int]]:
    """The per-obstacle actor index groups of ``cfg.env_id`` at its obstacle count
    (:func:`~raven_gym.envs.observations.obstacle_items`)."""

    return obstacle_items(env_actor_fields(cfg.env_id, env_objects(cfg.env_kwargs)))


def resolve_policy_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    """``cfg.policy_kwargs`` with ``actor_exclude``'s observation field names
    (:func:`~raven_gym.envs.observations.actor_fields`, e.g. ``"previous_command"``) turned
    into the actor-vector indices of ``cfg.env_id`` at its obstacle count, and
    ``actor_items`` ``"obstacles"`` into the per-obstacle index groups
    (:func:`~raven_gym.envs.observations.obstacle_items`)."""

    kwargs = dict(cfg.policy_kwargs)
    names = kwargs.get("actor_exclude")
    items = kwargs.get("actor_items")
    if isinstance(items, str) and items != "obstacles":
        raise ValueError(
            f"policy_kwargs.actor_items must be 'obstacles' or a list of index lists, "
            f"got {items!r}")
    named = bool(names) and any(isinstance(n, str) for n in names)
    if not (named or isinstance(items, str)):
        return kwargs
    fields = env_actor_fields(cfg.env_id, env_objects(cfg.env_kwargs))  # one probe env
    if named:
        try:
            kwargs["actor_exclude"] = indices_of(list(names), fields)
        except ValueError as exc:
            raise ValueError(f"policy_kwargs.actor_exclude: {exc}") from None
    if isinstance(items, str):
        # entries the actor does not read leave the item groups too (e.g. the world-frame
        # centres, for an actor that sees the obstacles in the body frame only)
        dropped = set(kwargs.get("actor_exclude") or ())
        groups = [[i for i in g if i not in dropped] for g in obstacle_items(fields)]
        if not all(groups):
            raise ValueError("policy_kwargs.actor_exclude removes every entry of the "
                             "obstacles of actor_items 'obstacles'")
        kwargs["actor_items"] = groups
    return kwargs


def build_model(cfg: TrainConfig, venv: VecEnv) -> Any:
    """A new ``cfg.algo`` model with :class:`AsymmetricActorCriticPolicy` on ``venv``."""
    try:
        return get_algo(cfg.algo)(
            AsymmetricActorCriticPolicy,
            venv,
            policy_kwargs=resolve_policy_kwargs(cfg),
            seed=cfg.seed,
            device="cpu",
            verbose=0,
            **cfg.algo_kwargs,
        )
    except TypeError as exc:
        raise ValueError(f"algo_kwargs / policy_kwargs: {exc}") from None


def _imitate(cfg: TrainConfig, model: Any, venv: VecNormalize, env_kwargs: dict[str, Any],
             logger: Logger, state_path: Path) -> dict[str, Any]:
    """The imitation warm start of ``cfg.imitation`` (logged at env step 0), saving its state
    to ``state_path`` after every fit and continuing a state found there."""

    gamma = float(cfg.algo_kwargs.get("gamma", 0.99))
    stats = run_imitation(model, venv, cfg.env_id, env_kwargs, cfg.imitation, gamma, cfg.seed,
                          progress=lambda line: print(line, flush=True), state_path=state_path)
    for k, v in stats.items():
        if isinstance(v, float):
            logger.record(f"imitation/{k}", v)
    logger.dump(0)
    return {"teacher": cfg.imitation["teacher"],
            "teacher_kwargs": dict(cfg.imitation["teacher_kwargs"]), **stats}


def _write_config(out: Path, cfg: TrainConfig, meta: dict[str, Any]) -> None:
    """``config.json``: the resolved config and the run's metadata (rewritten as it grows)."""
    (out / CONFIG_FILE).write_text(
        json.dumps({**cfg.to_dict(), "meta": meta}, indent=2, default=str)
    )


def _check_init_from(cfg: TrainConfig) -> Path:
    """The run directory ``cfg.init_from``, checked (model, normaliser, env id); ValueError
    naming what is wrong."""
    src = Path(cfg.init_from)
    for f in (src / MODEL_FILE, src / NORMALIZER_FILE):
        if not f.is_file():
            raise ValueError(f"init_from {cfg.init_from!r}: {f} does not exist")
    saved = src / CONFIG_FILE
    if saved.is_file():
        env_id = json.loads(saved.read_text()).get("env_id")
        if env_id is not None and env_id != cfg.env_id:
            raise ValueError(
                f"init_from {cfg.init_from!r} was trained on {env_id}, not {cfg.env_id}"
            )
    return src


def _check_imitation_from(cfg: TrainConfig, path: str | Path,
                          resume: bool) -> tuple[Path, int]:
    """The imitation state file ``path`` for a fresh run of ``cfg``, checked (readable state,
    a config with imitation, not a resume) before anything is written, and its DAgger round
    count; ValueError naming what is wrong."""

    if resume:
        raise ValueError("imitation_from starts a fresh run; a resumed run goes on with its "
                         "own imitation state")
    if not cfg.imitation:
        raise ValueError(f"imitation_from {str(path)!r}: the config has no imitation warm "
                         "start to continue")
    source = Path(path)
    if not source.is_file():
        raise ValueError(f"imitation_from {str(path)!r}: no such file")
    return source, len(read_imitation_state(source)["rounds"])


def _init_from(model: Any, algo_cls: Any, path: Path, source: str) -> dict[str, Any]:
    """Copy the policy parameters of the model at ``path`` into ``model`` (spaces checked)."""
    other = algo_cls.load(path, device="cpu")
    for name in ("observation_space", "action_space"):
        mine, theirs = getattr(model, name), getattr(other, name)
        if mine != theirs:
            raise ValueError(
                f"init_from {source!r}: {name} {theirs} differs from this run's {mine}"
            )
    try:
        model.policy.load_state_dict(other.policy.state_dict())
    except RuntimeError as exc:  # another architecture
        raise ValueError(f"init_from {source!r}: the policy does not fit: {exc}") from None
    return {"dir": source, "steps": int(other.num_timesteps)}


def train(
    cfg: TrainConfig,
    out_dir: str | Path,
    *,
    resume: bool = False,
    command: str | None = None,
    progress_bar: bool = True,
    imitation_from: str | Path | None = None,
    keep_imitation_state: bool = False,
) -> Any:
    """Train ``cfg`` into ``out_dir`` (``resume``: continue the run saved there up to
    ``cfg.total_timesteps`` env steps in total). Returns the trained model.

    ``imitation_from``: the imitation state of another run (its ``imitation_data.pkl``, or the
    ``imitation_state.pkl`` of a run killed during its warm start), continued here instead of
    starting the warm start afresh: the same env, spec, γ and seed, with ``dagger_rounds`` at
    least the saved run's (so a finished DAgger run goes on with more rounds and ends where one
    run with that many rounds would). ``keep_imitation_state``: keep the state after the last
    round as ``imitation_data.pkl`` (the aggregated dataset: ~360 bytes per step for
    ``DirectNav-v0``) instead of deleting it; a resumed run keeps it when the first segment
    asked to."""
    out = Path(out_dir)
    command = command if command is not None else " ".join([sys.executable, *sys.argv])
    ckpt = out / CHECKPOINT_DIR
    imitation_state = out / IMITATION_STATE_FILE
    source = None if imitation_from is None else _check_imitation_from(cfg, imitation_from,
                                                                        resume)
    # a run killed during its warm start has no checkpoint yet, only the imitation's state
    imitating = bool(cfg.imitation) and (
        not resume or (imitation_state.exists() and not (ckpt / STATE_FILE).exists())
    )
    state, meta = _open_run(out, cfg, resume=resume, imitating=imitating, command=command,
                            source=source, keep_imitation_state=keep_imitation_state)
    th.set_num_threads(cfg.torch_threads)
    start_step = int(state["num_timesteps"]) if state else 0
    init = None if resume or cfg.init_from is None else _check_init_from(cfg)
    curriculum = CurriculumState.start(cfg, start_step, (state or {}).get("curriculum"))
    venv = _open_venv(cfg, curriculum.stage, start_step, ckpt if state else init, init)
    writer = CurveWriter(out)
    text_log = HumanOutputFormat(str(out / "train.log"))
    logger = Logger(folder=str(out), output_formats=[writer, text_log])
    for line in start_lines(cfg, imitating=imitating, start_step=start_step):
        print(line, flush=True)
        text_log.file.write(line + "\n")
    text_log.file.flush()
    try:
        model = _open_model(cfg, venv, state, init, ckpt, out, meta)
        model.set_logger(logger)
        clock = _WallClock(float(state["wall_time"]) if state else 0.0)

        def checkpoint() -> None:
            save_run(model, venv, ckpt, clock(), curriculum)
            plot_run(writer.curves_path, out, f"{cfg.algo} {cfg.env_id}")

        if imitating:
            meta["imitation"] = _imitate(cfg, model, venv, env_objects(cfg.env_kwargs), logger,
                                         imitation_state)
            clock.restart(float(meta["imitation"]["wall_time"]))  # every segment of it
            _write_config(out, cfg, meta)
            checkpoint()  # the warm-started policy at step 0, before any PPO update
            if meta.get("keep_imitation_state"):
                imitation_state.replace(out / IMITATION_KEPT_FILE)
            else:
                imitation_state.unlink(missing_ok=True)
        final = _learn(cfg, model, venv, out, curriculum, resumed=bool(state),
                       progress_bar=progress_bar, checkpoint=checkpoint, clock=clock)
        logger.dump(int(model.num_timesteps))
        model.save(out / MODEL_FILE)
        venv.save(str(out / NORMALIZER_FILE))
        total_wall = clock()
        save_run(model, venv, ckpt, total_wall, curriculum)
        plot_run(writer.curves_path, out, f"{cfg.algo} {cfg.env_id}")
        meta["curriculum"] = curriculum.advances
        (out / "README.md").write_text(
            _model_card(out, cfg, meta, int(model.num_timesteps), total_wall, final)
        )
        return model
    finally:
        logger.close()
        venv.close()


def start_lines(cfg: TrainConfig, *, imitating: bool, start_step: int = 0) -> list[str]:
    """What a run is about to do, for the first lines of its log: an imitation warm start
    (teacher, its arguments and step counts) only when ``cfg.imitation`` asks for one, then
    PPO (or the configured algorithm) from ``start_step`` to ``cfg.total_timesteps``."""
    algo = cfg.algo.upper()
    lines = []
    if imitating:
        spec = cfg.imitation
        rounds = int(spec.get("dagger_rounds", 0))
        dagger = (f" + {rounds} DAgger rounds of {int(spec['dagger_steps']):,} steps"
                  if rounds else "")
        lines.append(
            f"imitation warm start first (TrainConfig.imitation): teacher {spec['teacher']!r} "
            f"{json.dumps(spec.get('teacher_kwargs', {}))}, {int(spec['steps']):,} "
            f"teacher-labelled steps{dagger}, {int(spec['epochs'])} epochs")
    elif start_step == 0 and cfg.init_from is not None:
        lines.append(f"{algo} from the first step, starting from the policy and normaliser of "
                     f"{cfg.init_from} (init_from; no imitation warm start)")
    elif start_step == 0:
        lines.append(f"{algo} from the first step (no imitation warm start)")
    if cfg.total_timesteps > start_step:
        lines.append(f"{algo}: env steps {start_step:,} -> {cfg.total_timesteps:,} on "
                     f"{cfg.env_id}, {cfg.n_envs} envs")
    else:
        lines.append(f"no {algo} steps (total_timesteps {cfg.total_timesteps:,})")
    return lines


class _WallClock:
    """Wall time of a run across its segments: ``wall0`` seconds before this process, plus the
    time since the last (re)start."""

    def __init__(self, wall0: float) -> None:
        self.restart(wall0)

    def restart(self, wall0: float) -> None:
        self.wall0, self.t0 = wall0, time.perf_counter()

    def __call__(self) -> float:
        return self.wall0 + time.perf_counter() - self.t0


def _open_run(out: Path, cfg: TrainConfig, *, resume: bool, imitating: bool, command: str,
              source: tuple[Path, int] | None, keep_imitation_state: bool
              ) -> tuple[dict[str, Any] | None, dict[str, Any]]:
    """The output directory of a fresh run (refusing an existing one) or of a resumed one;
    returns the checkpoint's state (``None``: none to continue) and the run's ``meta``, whose
    config is written."""
    ckpt = out / CHECKPOINT_DIR
    imitation_state = out / IMITATION_STATE_FILE
    if resume:
        state = None if imitating else read_state(out)
        meta = json.loads((out / CONFIG_FILE).read_text()).get("meta", {})
        meta["commands"] = [*meta.get("commands", []), command]
        _truncate_history(out, int(state["num_timesteps"]) if state else 0)
        if state:
            imitation_state.unlink(missing_ok=True)  # left by a kill just after the checkpoint
    else:
        if (out / MODEL_FILE).exists() or ckpt.exists() or imitation_state.exists():
            raise ValueError(
                f"--out {str(out)!r} already holds a run; use --resume {str(out)!r} or a new --out"
            )
        out.mkdir(parents=True, exist_ok=True)
        for stale in ("curves.jsonl", "eval.json", "train.rrd"):
            (out / stale).unlink(missing_ok=True)
        state = None
        meta = {"commands": [command]}
        if source is not None:
            shutil.copyfile(source[0], imitation_state)
            meta["imitation_from"] = {"file": str(source[0]), "rounds": source[1]}
        if keep_imitation_state:
            meta["keep_imitation_state"] = True
    meta["versions"] = package_versions()
    _write_config(out, cfg, meta)
    return state, meta


def _open_venv(cfg: TrainConfig, stage: int, start_step: int, normalizer_dir: Path | None,
               init: Path | None) -> VecEnv:
    """The training envs of curriculum stage ``stage`` (resumed segments start new episodes
    with seeds that continue after the earlier ones), normalised with the statistics saved in
    ``normalizer_dir`` if any."""
    normalizer = None if normalizer_dir is None else normalizer_dir / NORMALIZER_FILE
    try:
        return build_venv(cfg, cfg.seed + start_step, normalizer, stage)
    except AssertionError as exc:  # SB3's space check of a loaded VecNormalize
        if init is None:
            raise
        raise ValueError(
            f"init_from {cfg.init_from!r}: its observation_space does not fit this run's: {exc}"
        ) from None


def _open_model(cfg: TrainConfig, venv: VecEnv, state: dict[str, Any] | None,
                init: Path | None, ckpt: Path, out: Path, meta: dict[str, Any]) -> Any:
    """The checkpoint's model (with its RNG states) or a fresh one (copied from ``init``)."""
    algo_cls = get_algo(cfg.algo)
    if state:
        model = algo_cls.load(ckpt / MODEL_FILE, env=venv, device="cpu")
        _set_rng_state(state)
        return model
    model = build_model(cfg, venv)
    if init is not None:
        meta["init_from"] = _init_from(model, algo_cls, init / MODEL_FILE, cfg.init_from)
        if cfg.init_log_std is not None:
            with th.no_grad():
                model.policy.log_std.fill_(float(cfg.init_log_std))
        _write_config(out, cfg, meta)
    return model


def _learn(cfg: TrainConfig, model: Any, venv: VecEnv, out: Path,
           curriculum: CurriculumState, *,
           resumed: bool, progress_bar: bool, checkpoint: Any, clock: Any = None
           ) -> dict[str, Any]:
    """PPO up to ``cfg.total_timesteps`` with the run's callbacks; returns the final
    evaluation (``clock``: the run's wall time, recorded with each evaluation)."""
    seeds = [cfg.eval_seed + i for i in range(cfg.eval_episodes)]
    evaluator = EvalCallback(out / "eval.json", cfg.env_id, env_objects(cfg.env_kwargs), seeds,
                             cfg.eval_every, venv, clock)
    callbacks = CallbackList([
        CriticWarmupCallback(cfg.critic_warmup),
        TorchThreadsCallback(cfg.torch_threads, cfg.update_threads),
        EpisodeMetricsCallback(),
        WorkerRestartCallback(),
        evaluator,
        CurriculumCallback(cfg, venv, curriculum,
                           lambda stage, seed: build_raw_venv(cfg, seed, stage)),
        CheckpointCallback(cfg.checkpoint_every, checkpoint),
    ])
    remaining = cfg.total_timesteps - int(model.num_timesteps)
    if remaining > 0:
        model.learn(
            total_timesteps=remaining,
            callback=callbacks,
            reset_num_timesteps=not resumed,
            progress_bar=progress_bar,
            log_interval=1,
        )
    th.set_num_threads(cfg.torch_threads)
    if getattr(evaluator, "model", None) is None:  # no PPO step was run
        evaluator.init_callback(model)
    return evaluator.run()


__all__ = [
    "IMITATION_KEPT_FILE",
    "IMITATION_STATE_FILE",
    "CriticWarmupCallback",
    "CurriculumCallback",
    "VecRewardScale",
    "WorkerRestartCallback",
    "build_model",
    "build_raw_venv",
    "build_venv",
    "env_objects",
    "read_state",
    "save_run",
    "start_lines",
    "train",
]
