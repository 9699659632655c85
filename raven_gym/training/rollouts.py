"""Rollouts of the imitation warm start: a teacher (or the student, in DAgger rounds) acts in
the training env episode after episode and every step is recorded with the teacher's label
(:class:`TeacherData`), serially or in worker processes, bit for bit the same dataset either
way. The fit itself is :mod:`raven_gym.training.imitation`."""

from __future__ import annotations

import concurrent.futures
import copy
import itertools
import multiprocessing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th

from raven_gym.training.config import (
    IMITATION_DEFAULTS,
    TEACHERS,
)

#: Episode j of the teacher rollouts is reset with ``seed + SEED_OFFSET + j`` (disjoint from the
#: training envs' ``seed + i``, the trainer's evaluations ``1000000 + i`` for seeds < 500000,
#: and the Table I seeds 100000+ / 200000+).
SEED_OFFSET = 500_000


def make_teacher(spec: Mapping[str, Any]) -> Any:
    """The teacher method of a checked ``imitation`` spec."""
    cls = TEACHERS[spec["teacher"]]
    try:
        return cls(**dict(spec["teacher_kwargs"]))
    except TypeError as exc:
        raise ValueError(f"imitation.teacher_kwargs: {exc}") from None


@dataclass
class TeacherData:
    """Teacher rollouts: ``obs`` key -> (T, d) float32 raw observations (the training envs'
    ``Dict`` observation), ``actions`` (T, m),
    ``rewards`` (T,), ``starts`` (T,) True at the first step of each episode, per-episode
    metrics (``episode_metrics`` of the last step of each finished episode), ``resets``, the
    number of episodes started (the last one may be cut off by the step budget), and
    ``weights`` (T,), each sample's weight in the regression (:func:`fall_weights`; all ones
    when not given)."""

    obs: dict[str, np.ndarray]
    actions: np.ndarray
    rewards: np.ndarray
    starts: np.ndarray
    episodes: list[Any]
    resets: int
    weights: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.weights is None:
            self.weights = np.ones(len(self.actions), dtype=np.float64)


def fall_weights(starts: np.ndarray, fell_at: Any, window: int, weight: float) -> np.ndarray:
    """Per-sample regression weights (T,): ``weight`` for the last ``window`` samples of every
    episode that ended in a fall, 1 elsewhere. ``starts`` (T,) marks each episode's first
    sample; ``fell_at`` holds the indices of the samples whose step ended in a fall (the
    last sample of such an episode). The window never reaches back into the previous
    episode."""
    starts = np.asarray(starts, dtype=bool)
    w = np.ones(len(starts), dtype=np.float64)
    if window <= 0:
        return w
    first = np.maximum.accumulate(np.where(starts, np.arange(len(starts)), 0))
    for t in np.asarray(fell_at, dtype=int).ravel():
        w[max(int(first[t]), int(t) - window + 1) : int(t) + 1] = weight
    return w


def _run_episode(env: Any, teacher: Any, seed: int, actor: Any,
                 max_steps: int) -> dict[str, Any]:
    """One episode reset with ``seed``: the teacher labels every step and ``actor`` (or the
    teacher, when ``None``) acts, for at most ``max_steps`` steps. Returns the per-step records
    and, when it ended within them, its metrics and whether it ended in a fall."""
    low, high = env.action_space.low, env.action_space.high
    obs_rows: dict[str, list[np.ndarray]] = {}
    actions, rewards = [], []
    out: dict[str, Any] = {"metrics": None, "finished": False, "fell": False}
    obs, info = env.reset(seed=seed)
    teacher.reset(env, info)
    while len(actions) < max_steps:
        action = np.clip(np.asarray(teacher.act(obs, env), dtype=np.float32), low, high)
        for key, value in obs.items():
            obs_rows.setdefault(key, []).append(np.asarray(value, dtype=np.float32))
        actions.append(action)
        executed = action if actor is None else np.clip(actor(obs), low, high)
        obs, reward, terminated, truncated, info = env.step(executed)
        rewards.append(float(reward))
        if terminated or truncated:
            out.update(metrics=info.get("episode_metrics"), finished=True,
                       fell=bool(info.get("fell")))
            break
    out.update(obs=obs_rows, actions=actions, rewards=rewards)
    return out


#: Per worker process of a parallel :func:`collect`: its env and teacher, built once.
_WORKER: dict[str, Any] = {}


def _worker_init(env_id: str, env_kwargs: Mapping[str, Any], spec: Mapping[str, Any],
                 actor: Any) -> None:
    th.set_num_threads(1)
    _WORKER.update(env=gym.make(env_id, **dict(env_kwargs)), teacher=make_teacher(spec),
                   actor=actor)


def _worker_episode(seed: int, max_steps: int) -> dict[str, Any]:
    return _run_episode(_WORKER["env"], _WORKER["teacher"], seed, _WORKER["actor"], max_steps)


def _episodes(env_id: str, env_kwargs: Mapping[str, Any], spec: Mapping[str, Any],
              seeds: Any, actor: Any, steps: int, workers: int) -> Any:
    """The episodes of ``seeds`` (an endless iterator) in order, each cut to the budget left;
    with ``workers`` > 1 run ahead in a ``spawn`` process pool (episodes are independent: a
    reset env and teacher behave like new ones, and the student acts deterministically)."""
    if workers <= 1:
        teacher = make_teacher(spec)
        env = gym.make(env_id, **dict(env_kwargs))
        try:
            left = steps
            while left > 0:
                ep = _run_episode(env, teacher, next(seeds), actor, left)
                left -= len(ep["actions"])
                yield ep
        finally:
            env.close()
        return
    pool = concurrent.futures.ProcessPoolExecutor(
        workers, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_init,
        initargs=(env_id, dict(env_kwargs), dict(spec), actor))
    try:
        pending: list[Any] = []
        left = steps
        while left > 0:
            while len(pending) < 2 * workers:
                # a worker never records more than the whole budget; the main process cuts
                # each episode to what is left once the ones before it are in
                pending.append(pool.submit(_worker_episode, next(seeds), steps))
            ep = pending.pop(0).result()
            if len(ep["actions"]) > left:
                ep = {"obs": {k: v[:left] for k, v in ep["obs"].items()},
                      "actions": ep["actions"][:left], "rewards": ep["rewards"][:left],
                      "metrics": None, "finished": False, "fell": False}
            left -= len(ep["actions"])
            yield ep
    finally:
        for f in pending:
            f.cancel()
        pool.shutdown(wait=True, cancel_futures=True)


def collect(env_id: str, env_kwargs: Mapping[str, Any], spec: Mapping[str, Any],
            seed: int, actor: Callable[[dict[str, np.ndarray]], np.ndarray] | None = None,
            first_episode: int = 0, steps: int | None = None) -> TeacherData:
    """Record ``steps`` (default ``spec["steps"]``) env steps labelled by the teacher (the module
    docstring, step 1). Without ``actor`` the teacher's actions are executed; with ``actor``
    (a DAgger round) ``actor(obs)`` is executed and the teacher only labels the visited
    states. Episode j is reset with ``seed + SEED_OFFSET + first_episode + j``; the last
    episode is cut off at the step budget. ``spec["workers"]`` > 1 runs the episodes in that
    many processes (``actor`` must then be picklable, like :class:`Student`); the result is
    the same, bit for bit (tested)."""
    steps = int(spec["steps"]) if steps is None else int(steps)
    workers = int(spec.get("workers", 1))
    obs_rows: dict[str, list[np.ndarray]] = {}
    actions, rewards, starts, episodes, fell_at = [], [], [], [], []
    seeds = itertools.count(seed + SEED_OFFSET + first_episode)
    resets = 0
    for ep in _episodes(env_id, env_kwargs, spec, seeds, actor, steps, workers):
        resets += 1
        for key, rows in ep["obs"].items():
            obs_rows.setdefault(key, []).extend(rows)
        starts.extend([True] + [False] * (len(ep["actions"]) - 1))
        actions.extend(ep["actions"])
        rewards.extend(ep["rewards"])
        if ep["finished"]:
            episodes.append(ep["metrics"])
            if ep["fell"]:
                fell_at.append(len(actions) - 1)
    starts_arr = np.asarray(starts, dtype=bool)
    return TeacherData(
        obs={k: np.stack(v) for k, v in obs_rows.items()},
        actions=np.stack(actions),
        rewards=np.asarray(rewards, dtype=np.float64),
        starts=starts_arr,
        episodes=episodes,
        resets=resets,
        weights=fall_weights(
            starts_arr, fell_at,
            int(spec.get("fall_window", IMITATION_DEFAULTS["fall_window"])),
            float(spec.get("fall_weight", IMITATION_DEFAULTS["fall_weight"])),
        ),
    )


def concat(a: TeacherData, b: TeacherData) -> TeacherData:
    """The two datasets one after the other (episode boundaries kept)."""
    return TeacherData(
        obs={k: np.concatenate([a.obs[k], b.obs[k]]) for k in a.obs},
        actions=np.concatenate([a.actions, b.actions]),
        rewards=np.concatenate([a.rewards, b.rewards]),
        starts=np.concatenate([a.starts, b.starts]),
        episodes=[*a.episodes, *b.episodes],
        resets=a.resets + b.resets,
        weights=np.concatenate([a.weights, b.weights]),
    )


def episode_stats(episodes: list[Any], prefix: str) -> dict[str, float]:
    """Mean success, fall, max penetration [m] and path [m] of the finished ``episodes``
    (``EpisodeMetrics``; ``None`` entries skipped), keyed ``<prefix>_success_rate`` etc.;
    empty when none finished."""
    done = [m for m in episodes if m is not None]
    if not done:
        return {}
    return {
        f"{prefix}_success_rate": float(np.mean([m.success for m in done])),
        f"{prefix}_fall_rate": float(np.mean([m.fell for m in done])),
        f"{prefix}_max_penetration": float(np.mean([m.max_penetration for m in done])),
        f"{prefix}_path_length": float(np.mean([m.path_length for m in done])),
    }


def summary_line(stats: Mapping[str, float]) -> str:
    """'success 0.97, falls 0.01, max penetration 0.004 m' from :func:`episode_stats`."""
    get = {k.split("_", 1)[1]: v for k, v in stats.items()}
    if not get:
        return "no finished episode"
    return (f"success {get['success_rate']:.3f}, falls {get['fall_rate']:.3f}, "
            f"max penetration {get['max_penetration']:.4f} m")


class Student:
    """The deterministic action of a policy on one raw observation, normalised like the
    training envs' ``VecNormalize`` (``normalizer``; ``None``: raw). Picklable (the policy and
    the normaliser's statistics travel; the normaliser's envs do not), so a parallel
    :func:`collect` can ship it to its workers."""

    def __init__(self, policy: Any, normalizer: Any = None) -> None:
        self.policy = policy
        self.normalizer = normalizer

    def __getstate__(self) -> dict[str, Any]:
        # The action distribution keeps the tensors of the policy's last forward pass; after a
        # training step they carry autograd history, which torch's process pickler refuses
        # ("non-leaf tensor which requires_grad"). They are a cache that the next predict
        # overwrites: ship a shallow copy of the policy (the same parameters) without them.
        state = dict(self.__dict__)
        dist = getattr(self.policy, "action_dist", None)
        if dist is not None:
            dist = copy.copy(dist)
            for name, value in vars(dist).items():
                if isinstance(value, th.distributions.Distribution):
                    setattr(dist, name, None)
                elif isinstance(value, th.Tensor):
                    setattr(dist, name, value.detach())
            policy = copy.copy(self.policy)
            policy.action_dist = dist
            state["policy"] = policy
        return state

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        batch = {k: np.asarray(v, dtype=np.float32)[None] for k, v in obs.items()}
        if self.normalizer is not None:
            batch = self.normalizer.normalize_obs(batch)
        action, _ = self.policy.predict(batch, deterministic=True)
        return np.asarray(action[0], dtype=np.float32)


def student(model: Any, venv: Any) -> Student:
    """The deterministic action of ``model`` on one raw observation (normalised by ``venv``)."""
    return Student(model.policy, venv if getattr(venv, "norm_obs", False) else None)


__all__ = [
    "SEED_OFFSET",
    "Student",
    "TeacherData",
    "collect",
    "concat",
    "episode_stats",
    "fall_weights",
    "make_teacher",
    "student",
    "summary_line",
]
