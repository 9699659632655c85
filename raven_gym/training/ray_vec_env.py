"""``vec_env="ray"``: the training envs in shards on Ray actors, on this machine or a cluster.

Each of ``n_workers`` actors holds a contiguous shard of the envs in a ``DummyVecEnv`` and steps
them all per call, so one round trip carries the whole shard's transitions (actions out;
observations, rewards, dones and infos back). Shards are spread over the cluster's nodes
(``SPREAD``). Observations, rewards, dones and infos are concatenated in env order, so with the
same factories and seeds the VecEnv gives exactly the transitions of a ``DummyVecEnv``.

A shard whose actor dies (its node lost, the process killed) is replaced by a new actor with the
same factories; its envs are seeded ``seed + first_env_index + RESTART_SEED_STRIDE * k`` on the
``k``-th replacement of that shard and reset, and the step reports each of them as a truncated
episode (``done``, ``info["TimeLimit.truncated"]``, ``info["terminal_observation"]`` the last
observation before the loss, reward 0, ``info["worker_restarted"] = k``). The replacements are
listed in :attr:`RayVecEnv.restarts` (the training run logs them) and printed to stderr.
Attributes set with ``set_attr`` and ``env_method`` calls are not replayed on the new envs.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from raven_gym.cluster import connect, node_id
from raven_gym.training.shards import concat_obs, local_indices, shard_slices

#: Seed offset between the envs of a shard's successive actors (see the module docstring).
RESTART_SEED_STRIDE = 1_000_003
#: Seconds to wait for the shards' actors to start (a cluster without room for them fails).
START_TIMEOUT = 120.0


class _Shard:
    """A Ray actor's state: one shard of the envs in a ``DummyVecEnv``."""

    def __init__(self, env_fns: list[Callable[[], gym.Env]]) -> None:
        self.venv = DummyVecEnv(env_fns)

    def spaces(self) -> tuple[gym.Space, gym.Space, str]:
        return self.venv.observation_space, self.venv.action_space, node_id()

    def step(self, actions: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray, list[dict]]:
        return self.venv.step(actions)

    def reset(self) -> tuple[Any, list[dict]]:
        obs = self.venv.reset()
        return obs, self.venv.reset_infos

    def call(self, name: str, *args: Any, **kwargs: Any) -> Any:
        return getattr(self.venv, name)(*args, **kwargs)


def _take(obs: Any, i: int) -> Any:
    if isinstance(obs, dict):
        return {k: v[i] for k, v in obs.items()}
    return obs[i]


class RayVecEnv(VecEnv):
    """``len(env_fns)`` envs split over ``n_workers`` Ray actors (contiguous shards), on the Ray
    that :func:`raven_gym.cluster.connect` joins (``address``, else ``RAY_ADDRESS``, else a local
    instance). ``actor_cpus``: CPUs each actor reserves for scheduling.

    Attributes:
        nodes: the Ray node id of each shard's actor (updated on replacement).
        restarts: one dict per replaced actor: ``shard``, ``envs`` (global indices),
            ``replacement`` (k), ``seed`` (its first env's), ``error`` and ``step_count``
            (steps this VecEnv had taken).
    """

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]], n_workers: int, *,
                 address: str | None = None, actor_cpus: float = 1.0) -> None:
        n = len(env_fns)
        self._slices = shard_slices(n, n_workers)
        self._ray = connect(address, feature="vec_env='ray'")
        self._fns = list(env_fns)
        self._actor_cls = self._ray.remote(num_cpus=actor_cpus,
                                           scheduling_strategy="SPREAD")(_Shard)
        self._actors = [self._new_actor(s) for s in self._slices]
        spaces = self._get([a.spaces.remote() for a in self._actors], START_TIMEOUT,
                           "start the env shards' actors")
        self.nodes = [sp[2] for sp in spaces]
        self._seed_base: int | None = None
        self._replacements = [0] * len(self._slices)
        self._last_obs: Any = None
        self._steps = 0
        self.restarts: list[dict[str, Any]] = []
        self._closed = False
        self._pending: list[Any] = []
        super().__init__(n, spaces[0][0], spaces[0][1])

    # -- helpers
    def _new_actor(self, s: slice) -> Any:
        return self._actor_cls.remote(self._fns[s])

    def _get(self, refs: Any, timeout: float | None, what: str) -> Any:
        try:
            return self._ray.get(refs, timeout=timeout)
        except self._ray.exceptions.GetTimeoutError:
            raise RuntimeError(
                f"Ray could not {what} within {timeout:.0f} s: the cluster has "
                f"{self._ray.cluster_resources().get('CPU', 0):g} CPUs for "
                f"{len(self._slices)} actors of the shards (lower n_workers, or add nodes)"
            ) from None

    def _call_all(self, name: str, per_shard: Sequence[tuple]) -> list[Any]:
        refs = [a.call.remote(name, *args) for a, args in zip(self._actors, per_shard)]
        return self._ray.get(refs)

    def _per_shard(self, name: str, indices: Any, *args: Any, **kwargs: Any) -> list[Any]:
        """``DummyVecEnv.<name>(*args, indices=local, **kwargs)`` on every shard holding some of
        the global ``indices``; their results in shard order."""
        refs = [self._actors[w].call.remote(name, *args, indices=local, **kwargs)
                for w, local in local_indices(self._slices, list(self._get_indices(indices)))]
        return self._ray.get(refs)

    def _replace(self, w: int, error: BaseException) -> tuple[Any, np.ndarray, np.ndarray,
                                                                list[dict]]:
        """A new actor for shard ``w``, its envs seeded and reset; the step's results for the
        shard: every env a truncated episode ending at its last observation."""
        s = self._slices[w]
        self._replacements[w] += 1
        k = self._replacements[w]
        self._ray.kill(self._actors[w], no_restart=True)
        self._actors[w] = self._new_actor(s)
        seed = None
        if self._seed_base is not None:
            seed = self._seed_base + s.start + RESTART_SEED_STRIDE * k
            self._ray.get(self._actors[w].call.remote("seed", seed))
        obs, _ = self._ray.get(self._actors[w].reset.remote())
        self.nodes[w] = self._ray.get(self._actors[w].spaces.remote())[2]
        record = {"shard": w, "envs": list(range(s.start, s.stop)), "replacement": k,
                  "seed": seed, "error": type(error).__name__, "step_count": self._steps}
        self.restarts.append(record)
        print(f"RayVecEnv: the actor of shard {w} (envs {s.start}-{s.stop - 1}) died "
              f"({type(error).__name__}) after {self._steps} steps; replaced "
              f"(replacement {k}), its envs re-seeded from {seed} and reset",
              file=sys.stderr, flush=True)
        size = s.stop - s.start
        infos = [{"TimeLimit.truncated": True, "worker_restarted": k,
                  "terminal_observation": _take(self._last_obs, s.start + j)}
                 for j in range(size)]
        return obs, np.zeros(size, dtype=np.float32), np.ones(size, dtype=bool), infos

    # -- VecEnv API
    def step_async(self, actions: np.ndarray) -> None:
        self._pending = [a.step.remote(actions[s]) for a, s in zip(self._actors, self._slices)]

    def step_wait(self) -> Any:
        results = []
        for w, ref in enumerate(self._pending):
            try:
                results.append(self._ray.get(ref))
            except self._ray.exceptions.RayActorError as exc:
                results.append(self._replace(w, exc))
        self._pending = []
        self._steps += 1
        obs = concat_obs([r[0] for r in results])
        self._last_obs = obs
        rews = np.concatenate([r[1] for r in results])
        dones = np.concatenate([r[2] for r in results])
        infos = [info for r in results for info in r[3]]
        return obs, rews, dones, infos

    def reset(self) -> Any:
        results = self._ray.get([a.reset.remote() for a in self._actors])
        self.reset_infos = [info for r in results for info in r[1]]
        self._last_obs = concat_obs([r[0] for r in results])
        return self._last_obs

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        if seed is None:
            seed = int(np.random.default_rng().integers(0, 2**31 - 1))
        self._seed_base = int(seed)
        res = self._call_all("seed", [(seed + s.start,) for s in self._slices])
        return [x for r in res for x in r]

    def set_options(self, options: list[dict] | dict | None = None) -> None:
        if isinstance(options, list):
            self._call_all("set_options", [(options[s],) for s in self._slices])
        else:
            self._call_all("set_options", [(options,)] * len(self._actors))

    def close(self) -> None:
        if self._closed:
            return
        for actor in self._actors:
            try:
                self._ray.get(actor.call.remote("close"), timeout=30)
            except Exception:
                pass
            self._ray.kill(actor, no_restart=True)
        self._closed = True

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [x for r in self._per_shard("get_attr", indices, attr_name) for x in r]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        self._per_shard("set_attr", indices, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list:
        results = self._per_shard("env_method", indices, method_name, *args, **kwargs)
        return [x for r in results for x in r]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: Any = None) -> list[bool]:
        return [x for r in self._per_shard("env_is_wrapped", indices, wrapper_class) for x in r]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs

    def actor_handles(self) -> list[Any]:
        """The shards' actor handles (for tests and diagnostics, e.g. ``ray.kill``)."""
        return list(self._actors)


__all__ = ["RESTART_SEED_STRIDE", "RayVecEnv"]
