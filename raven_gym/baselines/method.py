"""The method protocol: what the evaluation and the imitation warm start need from a
controller that acts in a raven_gym environment.

A *method* turns observations into actions of one registered environment:

* ``name``: the column label of the results table (``"MPC 1.0 m"``, ``"RAVEN"``, ...);
* ``key``: a short path-safe identifier (recording entity paths, JSON keys);
* ``env_id``: the environment it acts in (``"RavenMeta-v0"`` or ``"DirectNav-v0"``);
* ``env_kwargs()``: environment arguments the method itself needs (e.g. a wider radius range);
  the evaluation settings (delay, noise, scenario) are added by the runner;
* ``params()``: its parameters as a JSON-serialisable ``dict``;
* ``reset(env, info)`` after every ``env.reset`` and ``act(obs, env) -> action`` every step.

Methods act only on the **actor** part of the observation (the noisy, delayed estimate a robot
has); none reads the clean state.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol

import numpy as np

#: Default radius range of ``RavenMeta-v0`` [m]; a method needing radii outside it widens it.
R_MIN, R_MAX = 0.8, 1.5


class Method(Protocol):
    """What the evaluation runner and the imitation warm start need from a method (see the
    module docstring)."""

    name: str
    key: str
    env_id: str

    def env_kwargs(self) -> dict[str, Any]: ...

    def params(self) -> dict[str, Any]: ...

    def reset(self, env: Any, info: Mapping[str, Any]) -> None: ...

    def act(self, obs: Any, env: Any) -> np.ndarray: ...



def actor_observation(obs: Any) -> np.ndarray:
    """The actor part of an observation: ``obs["actor"]`` of the ``Dict`` observation, or the
    observation itself when the env was made with ``privileged_obs=False``."""
    if isinstance(obs, Mapping):
        return obs["actor"]
    return obs


def format_radius(radius: float) -> str:
    """``1.0`` -> ``"1.0"``, ``1.25`` -> ``"1.25"`` (labels keep one decimal at least)."""
    text = f"{radius:g}"
    return text if any(c in text for c in ".e") else text + ".0"


def radius_range(*radii: float) -> dict[str, float]:
    """``RavenMeta-v0``'s radius range widened to hold ``radii``."""
    return {"r_min": min(R_MIN, *radii), "r_max": max(R_MAX, *radii)}


__all__ = ["R_MAX", "R_MIN", "Method", "actor_observation", "format_radius", "radius_range"]
