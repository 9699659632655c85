"""Imitation warm start: fit the actor and the critic to a teacher before reinforcement learning.

A hand-made controller that already does the task reasonably (for ``RavenMeta-v0`` the
delay-aware inflation heuristic, or a fixed planning radius) is a much better starting point for
PPO than a random network: PPO then only has to *improve* a sensible behaviour instead of finding
one, which on two CPU cores is the difference between minutes and days. The warm start runs once,
before the first PPO update of a fresh run (``TrainConfig.imitation``; a resumed run skips it
unless it was killed during it, see "Resuming" below):

1. **Rollouts.** The teacher acts for ``steps`` environment steps in the training env (the full
   task, the training ``env_kwargs``: the same delay and noise distributions as PPO sees), one
   episode after the other, episode ``j`` reset with seed ``seed + SEED_OFFSET + j``. The raw
   observations (both keys), the teacher's actions and the rewards are recorded.
2. **Normaliser.** The ``VecNormalize`` statistics are updated with these observations and, as
   the normaliser does online, with the discounted returns ret_t = γ ret_{t−1} + r_t (reset at
   each episode start), so that PPO starts with statistics of the states it will visit.
3. **Regression.** Over ``epochs`` shuffled passes in minibatches of ``batch_size``, Adam
   (``learning_rate``) minimises

       L = mean ||mode π(o) − a_teacher||² + value_coef · mean (V(o) − G)²

   (the actor term with ``"loss": "mse"``, the default; ``"l1"`` takes ||·||₁ instead and
   ``"nll"`` the negative log-likelihood −log π(a_teacher | o), see :data:`ACTOR_LOSSES`),
   where ``mode π(o)`` is the deterministic action (tanh of the mean for the squashed Gaussian,
   the mean for the clipped one), ``a_teacher`` the teacher's action clipped to the action box and
   G_t = Σ_k γ^k r̃_{t+k} the discounted return of the *normalised* rewards r̃ (what PPO's critic
   regresses on), summed to the end of the episode. The log standard deviation is not changed
   (it keeps ``log_std_init``), so PPO explores around the imitated behaviour.
   With ``fall_weight`` w ≠ 1 the actor term is a weighted mean instead: the last
   ``fall_window`` samples (env steps) of every recorded episode that ended in a fall weigh w,
   the others 1 (:func:`fall_weights`). In DAgger rounds these are the states from which the
   student went on to fall, where its fit matters most and which the aggregated dataset holds
   least of (a falling episode ends early).
   With ``input_noise`` ``{field: σ}`` (actor observation fields by name,
   :func:`~raven_gym.envs.observations.actor_fields`, σ in the field's own units) every
   minibatch's *actor* observation gets fresh Gaussian noise of std σ on those fields before
   the fit sees it (only in the fit: the student acts and the teacher labels on clean
   inputs). A field that predicts the label too well without explaining it, like the previous
   command along the teacher's smooth trajectories (the copycat failure of behaviour cloning),
   then carries only what survives the noise: the robot's rough speed, not the exact command to
   copy.

Teachers are the classical controllers of :mod:`raven_gym.baselines` (:data:`TEACHERS`), built from
``{"teacher": name, "teacher_kwargs": {...}}``: ``"heuristic"`` and ``"mpc"`` (planning radii,
for ``RavenMeta-v0``; clipped to the training env's [r_min, r_max] by their own action map) and
``"mpc_command"`` (the DAVG + cf-MPC controller's velocity command, for ``DirectNav-v0``). They
act on the actor observation only.

**Resuming.** With ``state_path``, :func:`run_imitation` writes its state after the first fit and
after every DAgger round (the aggregated dataset, the policy's parameters, the normaliser's
statistics, the statistics so far and the wall time; :data:`STATE_VERSION`), atomically. Called
again with the same path, env, spec, gamma and seed, it restores that state and goes on with
the next round. ``dagger_rounds`` may be larger than the saved run's: a finished warm start
whose state was kept goes on with more rounds (``train.py --keep-imitation-state`` and
``--imitation-from``), and rounds 1..n are the same whatever the total. Each round's fit
starts a fresh optimiser and its own seeded generator and the
student acts deterministically, so an interrupted and resumed warm start ends with the same
parameters, bit for bit, as one that ran through (tested). ``train.py --resume DIR`` uses it
for a run killed during its warm start.
"""

from __future__ import annotations

import copy
import json
import os
import pickle
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th

from raven_gym.envs.observations import env_actor_fields, indices_of
from raven_gym.training.config import (
    ACTOR_LOSSES,
    IMITATION_DEFAULTS,
    TEACHERS,
    check_imitation,
    teacher_names,
)
from raven_gym.training.rollouts import (
    SEED_OFFSET,
    Student,
    TeacherData,
    collect,
    concat,
    episode_stats,
    fall_weights,
    make_teacher,
    student,
    summary_line,
)
from raven_gym.training.symmetry import TaskSymmetry

#: Format of the resume state written by :func:`run_imitation` (``state_path``).
STATE_VERSION = 1


def discounted(values: np.ndarray, starts: np.ndarray, gamma: float, forward: bool) -> np.ndarray:
    """Per-episode discounted sums of ``values`` (episodes begin where ``starts`` is True).

    ``forward=True``: the normaliser's running return ret_t = γ ret_{t−1} + v_t;
    ``forward=False``: the return to go G_t = v_t + γ G_{t+1}, cut at the episode's end.
    """
    out = np.empty(len(values), dtype=np.float64)
    acc = 0.0
    if forward:
        for t, v in enumerate(values.tolist()):
            acc = v if starts[t] else gamma * acc + v
            out[t] = acc
    else:
        for t in range(len(values) - 1, -1, -1):
            nxt_start = t + 1 >= len(values) or starts[t + 1]
            acc = values[t] + (0.0 if nxt_start else gamma * acc)
            out[t] = acc
    return out


def update_normalizer(venv: Any, data: TeacherData, gamma: float) -> None:
    """Add ``data``'s observations and discounted returns to ``venv``'s running statistics (the
    module docstring, step 2)."""
    if getattr(venv, "norm_obs", False):
        for key in venv.norm_obs_keys:
            venv.obs_rms[key].update(data.obs[key].astype(np.float64))
    if getattr(venv, "norm_reward", False):
        venv.ret_rms.update(discounted(data.rewards, data.starts, gamma, forward=True))


def actor_noise(env_id: str, env_kwargs: Mapping[str, Any],
                spec: Mapping[str, Any]) -> dict[int, float]:
    """``spec["input_noise"]`` as actor-vector index -> std (raw units) for ``env_id`` at the
    obstacle count of ``env_kwargs``; ``{}`` when there is none. ValueError naming an unknown
    field."""
    named = dict(spec.get("input_noise") or {})
    if not named:
        return {}

    fields = env_actor_fields(env_id, env_kwargs)  # one probe env for every name
    out: dict[int, float] = {}
    for name, std in named.items():
        try:
            idx = indices_of([name], fields)
        except ValueError as exc:
            raise ValueError(f"imitation.input_noise: {exc}") from None
        out.update({i: float(std) for i in idx})
    return out


def add_input_noise(obs: th.Tensor, stds: th.Tensor, gen: th.Generator) -> th.Tensor:
    """``obs`` (B, d) plus independent Gaussian noise of std ``stds`` (d,) per column (0: the
    column is returned unchanged), drawn from ``gen``."""
    return obs + th.randn(obs.shape, generator=gen) * stds


def warm_start(model: Any, venv: Any, data: TeacherData, spec: Mapping[str, Any],
               gamma: float, seed: int, *, normalize: bool = True,
               symmetry: Any = None,
               input_noise: Mapping[int, float] | None = None) -> dict[str, float]:
    """Update ``venv``'s normaliser with ``data`` (unless ``normalize=False``: already done) and
    fit ``model.policy`` to it (the module docstring, steps 2-3). With ``symmetry`` (a
    :class:`~raven_gym.training.symmetry.TaskSymmetry`) every minibatch sample is replaced by
    its image under a fresh random symmetry (raw observation, action; the return is invariant)
    before it is normalised. ``input_noise`` (actor-vector index -> std in raw units,
    :func:`actor_noise`) adds fresh Gaussian noise to those entries of every minibatch's
    ``"actor"`` observation (scaled by the normaliser's std when observations are normalised,
    so that σ stays in raw units). Returns the dataset size and the first and last epoch's
    losses."""
    policy = model.policy
    if normalize:
        update_normalizer(venv, data, gamma)
    norm_obs = getattr(venv, "norm_obs", False)
    obs, returns = _regression_data(venv, data, gamma, normalized=norm_obs and symmetry is None)

    # 3. regression of the deterministic action and the value.
    obs_t = {k: _tensor(v) for k, v in obs.items()}
    act_t, ret_t, w_t = _tensor(data.actions), _tensor(returns), _tensor(data.weights)
    # all-ones weights take the plain mean, so unweighted fits stay bit for bit as before
    weighted = bool(np.any(data.weights != 1.0))
    n = len(act_t)
    params = [p for name, p in policy.named_parameters() if name != "log_std"]
    optim = th.optim.Adam(params, lr=float(spec["learning_rate"]))
    gen = th.Generator().manual_seed(int(seed))
    noise_std = _noise_std(venv, input_noise, obs_t["actor"].shape[1],
                           normalized=norm_obs and symmetry is None)
    policy.set_training_mode(True)
    history: list[tuple[float, float]] = []
    for _ in range(int(spec["epochs"])):
        perm = th.randperm(n, generator=gen)
        sums = [0.0, 0.0]
        for lo in range(0, n, int(spec["batch_size"])):
            idx = perm[lo : lo + int(spec["batch_size"])]
            batch, target = _minibatch(venv, obs_t, act_t[idx], idx, gen, symmetry, noise_std,
                                       norm_obs)
            actor_loss = _actor_loss(policy.get_distribution(batch), target,
                                     spec.get("loss", "mse"), w_t[idx] if weighted else None)
            value_loss = ((policy.predict_values(batch).flatten() - ret_t[idx]) ** 2).mean()
            loss = actor_loss + float(spec["value_coef"]) * value_loss
            optim.zero_grad()
            loss.backward()
            optim.step()
            sums[0] += actor_loss.item() * len(idx)
            sums[1] += value_loss.item() * len(idx)
        history.append((sums[0] / n, sums[1] / n))
    policy.set_training_mode(False)
    return {
        "steps": float(n),
        "episodes": float(sum(m is not None for m in data.episodes)),
        "actor_mse_first": history[0][0],
        "actor_mse_last": history[-1][0],
        "value_mse_first": history[0][1],
        "value_mse_last": history[-1][1],
        "return_var": float(np.var(returns)),
    }


def _tensor(x: np.ndarray) -> th.Tensor:
    return th.as_tensor(np.asarray(x, dtype=np.float32))


def _regression_data(venv: Any, data: TeacherData, gamma: float, *, normalized: bool
                     ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The observations (normalised when ``normalized``) and the discounted returns of the
    normalised rewards (what PPO's critic regresses on)."""
    obs = {k: v.copy() for k, v in data.obs.items()}
    if normalized:
        obs = venv.normalize_obs(obs)
    rewards = data.rewards
    if getattr(venv, "norm_reward", False):
        rewards = np.clip(rewards / np.sqrt(venv.ret_rms.var + venv.epsilon),
                          -venv.clip_reward, venv.clip_reward)
    returns = discounted(np.asarray(rewards, dtype=np.float64), data.starts, gamma,
                         forward=False)
    return obs, returns


def _noise_std(venv: Any, input_noise: Mapping[int, float] | None, dim: int, *,
               normalized: bool) -> th.Tensor | None:
    """Per-entry std of the input noise on the actor observation (``None``: none), scaled by
    the normaliser's std when the fit sees normalised observations."""
    if not input_noise:
        return None
    noise_std = th.zeros(dim)
    for i, std in input_noise.items():
        noise_std[int(i)] = float(std)
    if normalized and "actor" in venv.obs_rms:
        noise_std = noise_std / th.as_tensor(
            np.sqrt(venv.obs_rms["actor"].var + venv.epsilon), dtype=th.float32)
    return noise_std


def _minibatch(venv: Any, obs_t: Mapping[str, th.Tensor], target: th.Tensor, idx: th.Tensor,
               gen: th.Generator, symmetry: Any, noise_std: th.Tensor | None,
               norm_obs: bool) -> tuple[dict[str, th.Tensor], th.Tensor]:
    """One minibatch: with ``symmetry`` a fresh random symmetry of every raw sample (then the
    noise, then the normaliser), else the noise on the already normalised observations."""
    batch = {k: v[idx] for k, v in obs_t.items()}
    if symmetry is not None:
        g = symmetry.sample(len(idx), gen)
        batch = {k: symmetry.apply_obs(v, g) for k, v in batch.items()}
        if noise_std is not None:
            batch["actor"] = add_input_noise(batch["actor"], noise_std, gen)
        if norm_obs:
            batch = {k: _tensor(v) for k, v in venv.normalize_obs(
                {k: v.numpy() for k, v in batch.items()}).items()}
        target = symmetry.apply_action(target, g)
    elif noise_std is not None:
        batch["actor"] = add_input_noise(batch["actor"], noise_std, gen)
    return batch, target


def _actor_loss(dist: Any, target: th.Tensor, loss_name: str,
                weights: th.Tensor | None) -> th.Tensor:
    """The actor term (:data:`ACTOR_LOSSES`), a weighted mean with ``weights``."""
    if loss_name == "nll":
        per_sample = -dist.log_prob(target)
    elif loss_name == "l1":
        per_sample = (dist.mode() - target).abs().sum(dim=1)
    else:
        per_sample = ((dist.mode() - target) ** 2).sum(dim=1)
    if weights is not None:
        return (weights * per_sample).sum() / weights.sum()
    return per_sample.mean()


def _normalizer_state(venv: Any) -> dict[str, Any]:
    return {"obs_rms": copy.deepcopy(getattr(venv, "obs_rms", None)),
            "ret_rms": copy.deepcopy(getattr(venv, "ret_rms", None))}


def _restore_normalizer(venv: Any, saved: Mapping[str, Any]) -> None:
    for name in ("obs_rms", "ret_rms"):
        if saved[name] is not None:
            setattr(venv, name, copy.deepcopy(saved[name]))


def _state_key(env_id: str, env_kwargs: Mapping[str, Any], spec: Mapping[str, Any],
               gamma: float, seed: int) -> dict[str, Any]:
    """What a resume state must agree on with the run that continues it (in JSON form, so that
    a config read back from ``config.json`` compares equal: tuples become lists, config
    dataclasses their repr). ``dagger_rounds`` is left out: a state may be continued with more
    rounds than the run that wrote it asked for (rounds 1..n do not depend on the total)."""
    key = {"env_id": env_id, "env_kwargs": dict(env_kwargs), "spec": dict(spec),
           "gamma": float(gamma), "seed": int(seed)}
    return _comparable(json.loads(json.dumps(key, sort_keys=True, default=repr)))


def _comparable(key: dict[str, Any]) -> dict[str, Any]:
    """``key`` without the spec's ``dagger_rounds`` (states written before it was left out of
    :func:`_state_key` still hold it) and ``workers`` (they do not change the result), and
    without an empty ``input_noise`` (states written before that key existed lack it)."""
    spec = {k: v for k, v in key.get("spec", {}).items()
            if k not in ("dagger_rounds", "workers") and not (k == "input_noise" and not v)}
    return {**key, "spec": spec}


def _write_state(path: Path, state: dict[str, Any]) -> None:
    """Pickle ``state`` to ``path`` through a temporary file, so a kill never leaves half."""
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as f:
        pickle.dump(state, f, protocol=pickle.HIGHEST_PROTOCOL)
    os.replace(tmp, path)


def read_state(path: str | Path) -> dict[str, Any]:
    """The resume state at ``path`` (see the module docstring); ValueError when it is not one
    (another format version, or not a state at all)."""
    with Path(path).open("rb") as f:
        state = pickle.load(f)
    if not isinstance(state, dict) or state.get("version") != STATE_VERSION:
        raise ValueError(f"{str(path)!r} is not an imitation state of version {STATE_VERSION}")
    return state


def _symmetry(env_id: str, env_kwargs: Mapping[str, Any]) -> TaskSymmetry:
    """The task's symmetries, read from a probe env."""
    probe = gym.make(env_id, **dict(env_kwargs))
    try:
        return TaskSymmetry.for_env(probe)
    finally:
        probe.close()


def _resume_state(path: Path, key: Mapping[str, Any], n_rounds: int, model: Any, venv: Any
                  ) -> tuple[TeacherData, dict, dict, list, float]:
    """A saved warm start of this run (``key``) restored into ``model`` and ``venv``: its
    dataset, teacher statistics, last fit, rounds and wall time; ``ValueError`` for another
    run's state or one with more rounds than ``n_rounds``."""
    saved = read_state(path)
    theirs = _comparable(saved["key"])
    if theirs != key:
        diff = sorted(k for k in key if theirs.get(k) != key[k])
        raise ValueError(
            f"imitation state {str(path)!r} belongs to another run: {', '.join(diff)} differ"
        )
    rounds = saved["rounds"]
    if len(rounds) > n_rounds:
        raise ValueError(
            f"imitation state {str(path)!r} holds {len(rounds)} DAgger rounds, more than "
            f"dagger_rounds = {n_rounds}; continue it with dagger_rounds >= {len(rounds)}"
        )
    model.policy.load_state_dict(saved["policy"])
    _restore_normalizer(venv, saved["normalizer"])
    return (saved["data"], saved["teacher"], saved["stats"], rounds,
            float(saved["wall_time"]))


def run_imitation(model: Any, venv: Any, env_id: str, env_kwargs: Mapping[str, Any],
                  spec: Mapping[str, Any], gamma: float, seed: int,
                  progress: Callable[[str], None] | None = None,
                  state_path: str | Path | None = None) -> dict[str, Any]:
    """The whole warm start: teacher rollouts and a fit, then ``spec["dagger_rounds"]`` DAgger
    rounds (the student acts for ``dagger_steps`` steps, the teacher labels, the aggregated
    dataset is refitted). Returns the last fit's statistics plus, per round, the student's
    episode success/fall rates and mean max penetration on its own rollouts, and
    ``wall_time`` [s] (all segments when resumed). ``progress`` (e.g. ``print``) receives a
    line after the teacher's rollouts and after each round. With ``state_path`` the state is
    saved after every fit and an existing state there is continued (module docstring,
    "Resuming"); ValueError when it belongs to another env, spec, gamma or seed. The file is
    left in place at the end: the caller removes it once the result is safe."""
    say = progress or (lambda line: None)
    t0 = time.perf_counter()
    path = None if state_path is None else Path(state_path)
    key = _state_key(env_id, env_kwargs, spec, gamma, seed)
    symmetry = _symmetry(env_id, env_kwargs) if spec.get("augment") else None
    noise = actor_noise(env_id, env_kwargs, spec)
    n_rounds = int(spec["dagger_rounds"])
    if path is not None and path.exists():
        data, teacher, stats, rounds, wall0 = _resume_state(path, key, n_rounds, model, venv)
        say(f"imitation: resumed after {len(rounds)}/{n_rounds} DAgger rounds "
            f"({len(data.actions)} steps, {wall0:.0f} s so far)")
    else:
        wall0 = 0.0
        data = collect(env_id, env_kwargs, spec, seed)
        teacher = episode_stats(data.episodes, "teacher")
        stats = warm_start(model, venv, data, spec, gamma, seed, symmetry=symmetry,
                           input_noise=noise)
        rounds = []

    def save() -> None:
        if path is not None:
            _write_state(path, {
                "version": STATE_VERSION, "key": key, "data": data, "teacher": teacher,
                "stats": stats, "rounds": rounds,
                "policy": {k: v.detach().clone() for k, v in model.policy.state_dict().items()},
                "normalizer": _normalizer_state(venv),
                "wall_time": wall0 + time.perf_counter() - t0,
            })

    if not rounds:
        save()
        say(f"imitation: {len(data.actions)} teacher steps, " + summary_line(teacher))
    for r in range(len(rounds), n_rounds):
        new = collect(env_id, env_kwargs, spec, seed, actor=student(model, venv),
                      first_episode=data.resets, steps=int(spec["dagger_steps"]))
        rounds.append({"round": r + 1,
                       "student_episodes": sum(m is not None for m in new.episodes),
                       **episode_stats(new.episodes, "student")})
        update_normalizer(venv, new, gamma)
        data = concat(data, new)
        stats = warm_start(model, venv, data, spec, gamma, seed + r + 1, normalize=False,
                           symmetry=symmetry, input_noise=noise)
        save()
        say(f"imitation: DAgger round {r + 1}/{n_rounds}, student "
            + summary_line(episode_stats(new.episodes, "student")))
    stats = dict(stats)
    stats.update(teacher)
    if rounds:
        stats["dagger"] = rounds
    stats["wall_time"] = wall0 + time.perf_counter() - t0
    return stats


__all__ = [
    "ACTOR_LOSSES",
    "IMITATION_DEFAULTS",
    "SEED_OFFSET",
    "STATE_VERSION",
    "TEACHERS",
    "Student",
    "TeacherData",
    "actor_noise",
    "add_input_noise",
    "check_imitation",
    "collect",
    "concat",
    "discounted",
    "episode_stats",
    "fall_weights",
    "make_teacher",
    "read_state",
    "run_imitation",
    "student",
    "teacher_names",
    "update_normalizer",
    "warm_start",
]
