"""SB3 callbacks of a training run: episode metrics, torch threads per phase, periodic
evaluation on fixed seeds (``eval.json``) and checkpoints."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

from raven_gym.training.deploy import ActorPolicy


def _mean(xs: list[float]) -> float:
    return float(np.mean(xs)) if xs else float("nan")


class EpisodeMetricsCallback(BaseCallback):
    """Records the means of the episodes that ended during a rollout: ``rollout/success_rate``,
    ``fall_rate``, ``max_penetration`` [m], ``min_clearance`` [m], ``path_length`` [m],
    ``time_to_goal`` [s] (successful episodes only) and ``episodes``."""

    def _on_rollout_start(self) -> None:
        self._eps: list[Any] = []

    def _on_step(self) -> bool:
        for done, info in zip(self.locals["dones"], self.locals["infos"]):
            if done and "episode_metrics" in info:
                self._eps.append(info["episode_metrics"])
        return True

    def _on_rollout_end(self) -> None:
        eps = self._eps
        if not eps:
            return
        rec = self.logger.record
        rec("rollout/episodes", len(eps))
        rec("rollout/success_rate", _mean([float(m.success) for m in eps]))
        rec("rollout/fall_rate", _mean([float(m.fell) for m in eps]))
        rec("rollout/max_penetration", _mean([m.max_penetration for m in eps]))
        clear = [m.min_clearance for m in eps if math.isfinite(m.min_clearance)]
        if clear:
            rec("rollout/min_clearance", _mean(clear))
        rec("rollout/path_length", _mean([m.path_length for m in eps]))
        ttg = [m.time_to_completion for m in eps if m.time_to_completion is not None]
        if ttg:
            rec("rollout/time_to_goal", _mean(ttg))


class WorkerRestartCallback(BaseCallback):
    """Says in the run's log when the training VecEnv replaced a lost worker (``vec_env="ray"``:
    :attr:`RayVecEnv.restarts <raven_gym.training.ray_vec_env.RayVecEnv.restarts>`): a line
    per replacement in ``train.log`` and ``train/worker_restarts`` (the count so far)."""

    def __init__(self) -> None:
        super().__init__()
        self.seen = 0

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        restarts = getattr(self.training_env.unwrapped, "restarts", None)
        if restarts is None:
            return
        for r in restarts[self.seen:]:
            self.logger.log(
                f"worker lost: shard {r['shard']} (envs {r['envs'][0]}-{r['envs'][-1]}) "
                f"died ({r['error']}) at VecEnv step {r['step_count']}; replaced, its envs "
                f"re-seeded from {r['seed']} (their episodes ended as truncated)")
        self.seen = len(restarts)
        self.logger.record("train/worker_restarts", self.seen)


class TorchThreadsCallback(BaseCallback):
    """``rollout_threads`` torch threads while collecting (the env workers need the cores),
    ``update_threads`` during the gradient updates (the workers are idle then). Does nothing
    when the two are equal: resizing torch's thread pool twice per iteration costs time."""

    def __init__(self, rollout_threads: int, update_threads: int) -> None:
        super().__init__()
        self.rollout_threads = rollout_threads
        self.update_threads = update_threads

    def _on_rollout_start(self) -> None:
        if self.rollout_threads != self.update_threads:
            th.set_num_threads(self.rollout_threads)

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        if self.rollout_threads != self.update_threads:
            th.set_num_threads(self.update_threads)


def evaluate(
    policy: ActorPolicy,
    env_id: str,
    env_kwargs: dict[str, Any],
    seeds: list[int],
) -> dict[str, Any]:
    """Deterministic episodes of ``policy`` (actor observation only), one per seed.

    Returns the means (``success_rate``, ``fall_rate``, ``return``, ``max_penetration``,
    ``min_clearance``, ``path_length``, ``time_to_goal`` over successes) and ``episodes``, the
    per-episode records (seed, return, length and the env's ``EpisodeMetrics`` fields).
    """
    env = gym.make(env_id, **env_kwargs)
    episodes = []
    try:
        for seed in seeds:
            obs, _ = env.reset(seed=int(seed))
            ret, n, done = 0.0, 0, False
            info: dict[str, Any] = {}
            while not done:
                actor = obs["actor"] if isinstance(obs, dict) else obs
                obs, r, term, trunc, info = env.step(policy.predict(actor, deterministic=True))
                ret += float(r)
                n += 1
                done = term or trunc
            m = info["episode_metrics"].as_dict()
            episodes.append({"seed": int(seed), "return": ret, "length": n, **m})
    finally:
        env.close()

    def col(k: str) -> list[float]:
        return [float(e[k]) for e in episodes if e[k] is not None and math.isfinite(e[k])]

    return {
        "episodes_run": len(episodes),
        "success_rate": _mean([float(e["success"]) for e in episodes]),
        "fall_rate": _mean([float(e["fell"]) for e in episodes]),
        "return": _mean(col("return")),
        "max_penetration": _mean(col("max_penetration")),
        "min_clearance": _mean(col("min_clearance")),
        "path_length": _mean(col("path_length")),
        "time_to_goal": _mean(col("time_to_completion")),
        "episodes": episodes,
    }


def _json_safe(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_json_safe(v) for v in x]
    return x


class _PeriodicCallback(BaseCallback):
    """Calls :meth:`_fire` at the first step at or past each multiple of ``every`` env steps
    (counted from the model's step count when training starts); never for ``every <= 0``."""

    def __init__(self, every: int) -> None:
        super().__init__()
        self.every = every
        self._next: int | None = None

    def _fire(self) -> None:
        raise NotImplementedError

    def _init_callback(self) -> None:
        if self.every > 0:
            self._next = (self.model.num_timesteps // self.every + 1) * self.every

    def _on_step(self) -> bool:
        if self._next is not None and self.num_timesteps >= self._next:
            self._fire()
            self._next = (self.num_timesteps // self.every + 1) * self.every
        return True


class EvalCallback(_PeriodicCallback):
    """Every ``every`` env steps (and at the end via :meth:`run`): :func:`evaluate` on seeds
    ``eval_seed + i``; appends to ``eval.json`` (a list of ``{"step", ...}``) and logs
    ``eval/*``. ``clock`` (optional): the run's wall time [s] so far across its segments,
    recorded with each evaluation as ``wall_time`` (``eval/wall_time``)."""

    def __init__(
        self,
        out_path: Path,
        env_id: str,
        env_kwargs: dict[str, Any],
        seeds: list[int],
        every: int,
        normalizer: Any,
        clock: Any = None,
    ) -> None:
        super().__init__(every)
        self.out_path = Path(out_path)
        self.env_id = env_id
        self.env_kwargs = env_kwargs
        self.seeds = seeds
        self.normalizer = normalizer
        self.clock = clock

    def _fire(self) -> None:
        self.run()

    def run(self) -> dict[str, Any]:
        policy = ActorPolicy.from_model(self.model, self.normalizer)
        res = evaluate(policy, self.env_id, self.env_kwargs, self.seeds)
        res = {"step": int(self.model.num_timesteps), **res}
        keys = ["success_rate", "fall_rate", "return", "max_penetration", "path_length"]
        if self.clock is not None:
            res["wall_time"] = float(self.clock())
            keys.append("wall_time")
        for k in keys:
            self.model.logger.record(f"eval/{k}", res[k])
        history = json.loads(self.out_path.read_text()) if self.out_path.exists() else []
        history = [h for h in history if h["step"] != res["step"]] + [res]
        self.out_path.write_text(json.dumps(_json_safe(history), indent=1))
        return res


class CheckpointCallback(_PeriodicCallback):
    """Every ``every`` env steps: ``save_fn()`` (model, normaliser, RNG state, step count)."""

    def __init__(self, every: int, save_fn: Any) -> None:
        super().__init__(every)
        self.save_fn = save_fn

    def _fire(self) -> None:
        self.save_fn()


__all__ = [
    "CheckpointCallback",
    "EpisodeMetricsCallback",
    "EvalCallback",
    "TorchThreadsCallback",
    "evaluate",
]
