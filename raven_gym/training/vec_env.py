"""Vectorised environments for training: ``dummy`` (one process), ``subproc`` (SB3's
``SubprocVecEnv``, one process per env), ``sharded`` (``n_workers`` processes each stepping
several envs in a ``DummyVecEnv``, which amortises the inter-process round trip over the envs
of a worker) and ``ray`` (the same shards as Ray actors, on this machine or a cluster:
:mod:`raven_gym.training.ray_vec_env`)."""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import CloudpickleWrapper

from raven_gym.training.ray_vec_env import RayVecEnv
from raven_gym.training.shards import concat_obs, local_indices, shard_slices

VEC_ENV_KINDS = ("dummy", "subproc", "sharded", "ray")


class EnvFactory:
    """A picklable factory of ``Monitor(gym.make(env_id, **env_kwargs))`` that sets the
    process's torch threads first. Pickled by reference to this class, so unpickling it in a
    fresh worker process imports ``raven_gym`` (which registers the ids) before it is called."""

    def __init__(self, env_id: str, env_kwargs: dict[str, Any], torch_threads: int = 1) -> None:
        self.env_id, self.env_kwargs, self.torch_threads = env_id, env_kwargs, torch_threads

    def __call__(self) -> gym.Env:
        torch.set_num_threads(self.torch_threads)
        return Monitor(gym.make(self.env_id, **self.env_kwargs))


def make_env_fn(env_id: str, env_kwargs: dict[str, Any], torch_threads: int = 1) -> Callable:
    """A picklable factory of ``Monitor(gym.make(env_id, **env_kwargs))``
    (:class:`EnvFactory`)."""
    return EnvFactory(env_id, env_kwargs, torch_threads)


def _shard_worker(remote: Any, parent_remote: Any, fns: CloudpickleWrapper) -> None:
    parent_remote.close()
    venv = DummyVecEnv(fns.var)
    try:
        while True:
            cmd, data = remote.recv()
            if cmd == "step":
                obs, rew, done, infos = venv.step(data)
                remote.send((obs, rew, done, infos))
            elif cmd == "reset":
                obs = venv.reset()
                remote.send((obs, venv.reset_infos))
            elif cmd == "seed":
                remote.send(venv.seed(data))
            elif cmd == "set_options":
                venv.set_options(data)
                remote.send(None)
            elif cmd == "get_attr":
                remote.send(venv.get_attr(data[0], data[1]))
            elif cmd == "set_attr":
                venv.set_attr(data[0], data[1], data[2])
                remote.send(None)
            elif cmd == "env_method":
                name, args, kwargs, idx = data
                remote.send(venv.env_method(name, *args, indices=idx, **kwargs))
            elif cmd == "env_is_wrapped":
                remote.send(venv.env_is_wrapped(data[0], data[1]))
            elif cmd == "spaces":
                remote.send((venv.observation_space, venv.action_space))
            elif cmd == "close":
                venv.close()
                remote.send(None)
                break
    except (EOFError, KeyboardInterrupt):
        pass


class ShardedVecEnv(VecEnv):
    """``len(env_fns)`` envs split over ``n_workers`` processes (contiguous shards).

    Env ``i`` lives in worker ``i // ceil(n / n_workers)`` (roughly); observations, rewards,
    dones and infos are concatenated in env order, so the VecEnv behaves exactly like a
    ``DummyVecEnv`` of the same factories (same seeds -> same transitions).
    """

    def __init__(
        self, env_fns: Sequence[Callable[[], gym.Env]], n_workers: int, start_method: str = "spawn"
    ) -> None:
        n = len(env_fns)
        self._slices = shard_slices(n, n_workers)
        ctx = mp.get_context(start_method)
        self._remotes, self._procs = [], []
        for s in self._slices:
            remote, work_remote = ctx.Pipe()
            proc = ctx.Process(
                target=_shard_worker,
                args=(work_remote, remote, CloudpickleWrapper(list(env_fns[s]))),
                daemon=True,
            )
            proc.start()
            work_remote.close()
            self._remotes.append(remote)
            self._procs.append(proc)
        self._remotes[0].send(("spaces", None))
        obs_space, act_space = self._remotes[0].recv()
        self._closed = False
        super().__init__(n, obs_space, act_space)

    # -- helpers
    def _call(self, cmd: str, per_shard: Sequence[Any]) -> list[Any]:
        for remote, data in zip(self._remotes, per_shard):
            remote.send((cmd, data))
        return [remote.recv() for remote in self._remotes]

    def _local(self, indices: Any) -> list[tuple[int, list[int]]]:
        """(shard, local indices) pairs of the global ``indices``."""
        return local_indices(self._slices, list(self._get_indices(indices)))

    # -- VecEnv API
    def step_async(self, actions: np.ndarray) -> None:
        for remote, s in zip(self._remotes, self._slices):
            remote.send(("step", actions[s]))

    def step_wait(self) -> Any:
        results = [remote.recv() for remote in self._remotes]
        obs = concat_obs([r[0] for r in results])
        rews = np.concatenate([r[1] for r in results])
        dones = np.concatenate([r[2] for r in results])
        infos = [info for r in results for info in r[3]]
        return obs, rews, dones, infos

    def reset(self) -> Any:
        results = self._call("reset", [None] * len(self._remotes))
        self.reset_infos = [info for r in results for info in r[1]]
        return concat_obs([r[0] for r in results])

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        if seed is None:
            seed = int(np.random.default_rng().integers(0, 2**31 - 1))
        res = self._call("seed", [seed + s.start for s in self._slices])
        return [x for r in res for x in r]

    def set_options(self, options: list[dict] | dict | None = None) -> None:
        if isinstance(options, list):
            self._call("set_options", [options[s] for s in self._slices])
        else:
            self._call("set_options", [options] * len(self._remotes))

    def close(self) -> None:
        if self._closed:
            return
        for remote in self._remotes:
            try:
                remote.send(("close", None))
                remote.recv()
            except (BrokenPipeError, EOFError):
                pass
        for proc in self._procs:
            proc.join(timeout=5)
        self._closed = True

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        out: list[Any] = []
        for w, local in self._local(indices):
            self._remotes[w].send(("get_attr", (attr_name, local)))
            out += self._remotes[w].recv()
        return out

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        for w, local in self._local(indices):
            self._remotes[w].send(("set_attr", (attr_name, value, local)))
            self._remotes[w].recv()

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list:
        out: list[Any] = []
        for w, local in self._local(indices):
            self._remotes[w].send(("env_method", (method_name, args, kwargs, local)))
            out += self._remotes[w].recv()
        return out

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: Any = None) -> list[bool]:
        out: list[bool] = []
        for w, local in self._local(indices):
            self._remotes[w].send(("env_is_wrapped", (wrapper_class, local)))
            out += self._remotes[w].recv()
        return out

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs


def make_vec_env(
    env_id: str,
    env_kwargs: dict[str, Any],
    n_envs: int,
    kind: str = "sharded",
    n_workers: int = 2,
    seed: int | None = None,
) -> VecEnv:
    """``n_envs`` copies of ``env_id`` (each in a ``Monitor``), seeded ``seed + i``. ``ray``
    joins the Ray that :func:`raven_gym.cluster.connect` gives (the running one, else
    ``RAY_ADDRESS``, else a local instance)."""
    if kind not in VEC_ENV_KINDS:
        raise ValueError(f"vec_env must be one of {VEC_ENV_KINDS}, got {kind!r}")
    if not isinstance(n_envs, int) or n_envs < 1:
        raise ValueError(f"n_envs must be a positive int, got {n_envs!r}")
    fns = [make_env_fn(env_id, env_kwargs) for _ in range(n_envs)]
    if kind == "dummy" or (kind == "sharded" and min(n_workers, n_envs) == 1):
        venv: VecEnv = DummyVecEnv(fns)
    elif kind == "subproc":
        venv = SubprocVecEnv(fns, start_method="spawn")
    elif kind == "ray":
        venv = RayVecEnv(fns, min(n_workers, n_envs))
    else:
        venv = ShardedVecEnv(fns, min(n_workers, n_envs))
    if seed is not None:
        venv.seed(seed)
    return venv


__all__ = ["VEC_ENV_KINDS", "EnvFactory", "ShardedVecEnv", "make_env_fn", "make_vec_env"]
