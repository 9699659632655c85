"""The methods the evaluation compares.

Every method satisfies :class:`~raven_gym.baselines.Method`. The classical ones live in
:mod:`raven_gym.baselines` (re-exported here): :class:`FixedRadiusMpc`, the paper's MPC
baseline; :class:`MpcCommand`, the MPC through ``DirectNav-v0``'s commands;
:class:`InflationHeuristic`, the hand-made delay-aware alternative to learning. This module
adds :class:`LearnedPolicy` — a trained policy (RAVEN meta-policy on ``RavenMeta-v0`` or the
end-to-end RL baseline on ``DirectNav-v0``) loaded from a model directory.
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from raven_gym._validation import require_int
from raven_gym.baselines import (
    FixedRadiusMpc,
    InflationHeuristic,
    Method,
    MpcCommand,
    actor_observation,
    format_radius,
)
from raven_gym.config import profile_from

#: Environment ids a learned policy can act in.
LEARNED_ENV_IDS = ("RavenMeta-v0", "DirectNav-v0")

#: Default model directories of the learned methods, relative to the repository root.
DEFAULT_MODEL_DIRS: dict[str, str] = {
    "rl": "models/direct_nav_base",
    "raven": "models/raven_meta_base",
}


def default_model_dir(method: str, locomotion: str | None = None) -> str:
    """The shipped model directory of learned ``method`` (``"rl"`` or ``"raven"``) for a
    locomotion backend, relative to the repository root: ``models/raven_meta_<backend>`` and
    ``models/direct_nav_<backend>`` (``None``: the env's default backend, ``base``)."""
    if method not in DEFAULT_MODEL_DIRS:
        raise ValueError(f"method must be one of {sorted(DEFAULT_MODEL_DIRS)}, got {method!r}")
    base = DEFAULT_MODEL_DIRS[method]
    if locomotion is None or locomotion == "base":
        return base
    return base[: -len("base")] + str(locomotion)


#: Environment arguments of a model's ``config.json`` that fix the observation/action layout
#: the policy was trained with; evaluation settings (delay, noise, scenario) are not copied.
STRUCTURAL_ENV_KWARGS = (
    "num_obstacles",
    "decimation",
    "r_min",
    "r_max",
    "keep_gaps",
    "action_config",
    "u_min",
    "u_max",
    "planner_shape",
    "planner_sides",
    "turn_weight",
    "r_pen",
    "obstacle_radius",
    "pose_history",
    "command_history",
    "observation_config",
)


@runtime_checkable
class PolicyLike(Protocol):
    """A policy object a :class:`LearnedPolicy` acts through (an SB3 model has this shape).

    ``predict(actor_obs, deterministic=True)`` receives the raw actor observation (d,) float32
    of the environment (normalisation, if any, is the policy's own business) and returns the
    action, or an ``(action, state)`` tuple as Stable-Baselines3 does.
    """

    def predict(self, observation: np.ndarray, deterministic: bool = True) -> Any: ...


class ModelNotFoundError(FileNotFoundError):
    """A learned method's model directory does not exist (the message says how to train one)."""


class LearnedMethodUnavailable(RuntimeError):
    """The policy loader (``raven_gym.training``) or its dependencies are not installed."""


def train_command(env_id: str, model_dir: str | Path) -> str:
    """The command line that trains a model for ``env_id`` into ``model_dir``."""
    return f"python train.py --algo ppo --env {env_id} --out {model_dir}"


def load_policy(model_dir: str | Path) -> PolicyLike:
    """Load a trained policy with ``raven_gym.training.load_policy`` (imported lazily, so the
    evaluation works without the training extra until a learned method is asked for)."""
    try:
        training = importlib.import_module("raven_gym.training")
    except ModuleNotFoundError as exc:
        if exc.name is not None and exc.name.startswith("raven_gym.training"):
            raise LearnedMethodUnavailable(
                "learned methods need raven_gym.training (the trainer), which this installation "
                "does not have"
            ) from None
        raise LearnedMethodUnavailable(
            f"learned methods need the training extra ({exc.name} is missing): "
            "pip install -e '.[train]'"
        ) from None
    loader = getattr(training, "load_policy", None)
    if loader is None:
        raise LearnedMethodUnavailable("raven_gym.training has no load_policy(model_dir)")
    return loader(Path(model_dir))


class LearnedPolicy:
    """A trained policy acting in ``env_id`` through ``policy.predict(actor_obs, True)``.

    Args:
        model_dir: the model directory (``model.zip``, normaliser, ``config.json``); the policy
            is loaded from it with ``raven_gym.training.load_policy`` unless ``policy`` is given.
            When it holds a ``config.json`` with ``"env_id"``, that id must equal ``env_id``; its
            ``"env_kwargs"`` entries that fix the observation/action layout
            (:data:`STRUCTURAL_ENV_KWARGS`) are used for the evaluation env.
        env_id: ``"RavenMeta-v0"`` (RAVEN) or ``"DirectNav-v0"`` (end-to-end RL).
        policy: an already loaded :class:`PolicyLike` (then ``model_dir`` may be ``None``).
        name: column label; default ``"RAVEN"`` or ``"RL"`` by ``env_id``.
        torch_threads: when the policy is loaded from ``model_dir``, the process's torch
            intra-op threads are set to this (``torch.set_num_threads``, process-wide);
            ``None`` leaves torch as it is. One thread is the fastest for one observation at a
            time and keeps evaluation processes that share the cores from oversubscribing them:
            two processes on this 2-core machine with torch's default (2 threads each) ran
            their episodes 3.8x slower than with 1 (``benchmarks/bench_eval_threads.py``).

    Raises:
        ModelNotFoundError: ``model_dir`` does not exist (the message has the training command).
        LearnedMethodUnavailable: the loader is not installed.
        ValueError: a bad ``env_id``, or one that disagrees with the model's ``config.json``.
    """

    def __init__(
        self,
        model_dir: str | Path | None,
        env_id: str,
        *,
        policy: PolicyLike | None = None,
        name: str | None = None,
        torch_threads: int | None = 1,
    ) -> None:
        if torch_threads is not None:
            torch_threads = require_int("torch_threads", torch_threads, minimum=1)
        if env_id not in LEARNED_ENV_IDS:
            raise ValueError(f"env_id must be one of {LEARNED_ENV_IDS}, got {env_id!r}")
        self.env_id = env_id
        self.name = name or ("RAVEN" if env_id == "RavenMeta-v0" else "RL")
        self.key = "raven" if env_id == "RavenMeta-v0" else "rl"
        self.model_dir = None if model_dir is None else Path(model_dir)
        self._env_kwargs: dict[str, Any] = {}
        if self.model_dir is not None:
            if not self.model_dir.is_dir():
                raise ModelNotFoundError(
                    f"no {self.name} model at {self.model_dir} (a directory written by train.py); "
                    f"train one with: {train_command(env_id, self.model_dir)}"
                )
            self._read_config(self.model_dir / "config.json")
        if policy is None:
            if self.model_dir is None:
                raise ValueError("LearnedPolicy needs a model_dir or a policy")
            policy = load_policy(self.model_dir)
            if torch_threads is not None:
                import torch

                torch.set_num_threads(torch_threads)
        if not callable(getattr(policy, "predict", None)):
            raise ValueError(
                f"policy must have a predict(obs, deterministic) method, got {policy!r}"
            )
        self.policy = policy
        self._shape: tuple[int, ...] = ()
        self._keep: int | None = None  # actor entries a static-trained policy reads

    def _read_config(self, path: Path) -> None:
        if not path.is_file():
            return
        try:
            config = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise ValueError(f"model config {path} is not readable JSON: {exc}") from None
        trained_id = config.get("env_id")
        if trained_id is not None and trained_id != self.env_id:
            raise ValueError(
                f"the model in {self.model_dir} was trained on {trained_id}, not {self.env_id}"
            )
        kwargs = config.get("env_kwargs") or {}
        self._env_kwargs = {k: kwargs[k] for k in STRUCTURAL_ENV_KWARGS if k in kwargs}
        if "observation_config" not in self._env_kwargs:
            # The layout the model was trained with: its own histories, else those of the
            # profile it was trained under (if any), else none; an evaluation profile must not
            # change them.
            trained = profile_from(kwargs.get("profile"))
            for k in ("pose_history", "command_history"):
                self._env_kwargs.setdefault(k, 0 if trained is None else getattr(trained, k))

    def env_kwargs(self) -> dict[str, Any]:
        return dict(self._env_kwargs)

    def params(self) -> dict[str, Any]:
        return {
            "method": self.key,
            "env_id": self.env_id,
            "model_dir": None if self.model_dir is None else str(self.model_dir),
            "policy": type(self.policy).__name__,
            "deterministic": True,
            "env_kwargs": self.env_kwargs(),
        }

    def reset(self, env: Any, info: Mapping[str, Any]) -> None:
        u = env.unwrapped
        self._shape = tuple(env.action_space.shape)
        expected = int(u.obs_dim)  # the env's actor size (obstacles, meta, pose history)
        space = getattr(self.policy, "observation_space", None)
        shape = getattr(space, "shape", None)
        if shape is None and getattr(self.policy, "obs_dim", None) is not None:
            shape = (int(self.policy.obs_dim),)
        self._keep = None
        if (shape is not None and getattr(u, "moving_obstacles", False)
                and tuple(shape) == (expected - 2 * int(u.num_obstacles),)):
            # a policy trained on static obstacles: it reads the paper's entries (their
            # indices are the same) and not the velocity field appended after them
            self._keep = int(shape[0])
            return
        if shape is not None and tuple(shape) != (expected,):
            raise ValueError(
                f"{self.name} policy expects observations of shape {tuple(shape)}, but "
                f"{self.env_id} with num_obstacles={u.num_obstacles}, pose_history="
                f"{u.pose_history} and obstacle_motion="
                f"{u.scenario_config.obstacle_motion!r} gives ({expected},) (a policy trained "
                f"on moving obstacles needs them: eval.py --obstacle-motion)"
            )

    def act(self, obs: Any, env: Any) -> np.ndarray:
        x = actor_observation(obs)
        if self._keep is not None:
            x = x[: self._keep]
        out = self.policy.predict(x, deterministic=True)
        if isinstance(out, tuple):
            out = out[0]
        return np.asarray(out, dtype=np.float32).reshape(self._shape)


__all__ = [
    "DEFAULT_MODEL_DIRS",
    "LEARNED_ENV_IDS",
    "STRUCTURAL_ENV_KWARGS",
    "FixedRadiusMpc",
    "InflationHeuristic",
    "LearnedMethodUnavailable",
    "LearnedPolicy",
    "Method",
    "ModelNotFoundError",
    "MpcCommand",
    "PolicyLike",
    "actor_observation",
    "default_model_dir",
    "format_radius",
    "load_policy",
    "train_command",
]
