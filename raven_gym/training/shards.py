"""What the sharded VecEnvs share (``sharded`` processes, ``ray`` actors): contiguous shards of
the envs, the global indices of each, and the concatenation of their observations."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np


def shard_slices(n_envs: int, n_workers: int) -> list[slice]:
    """``n_workers`` contiguous, near-equal slices of ``range(n_envs)``; ``ValueError`` unless
    ``1 <= n_workers <= n_envs``."""
    if not 1 <= n_workers <= n_envs:
        raise ValueError(f"n_workers must be in [1, n_envs={n_envs}], got {n_workers!r}")
    bounds = np.linspace(0, n_envs, n_workers + 1).round().astype(int)
    return [slice(int(a), int(b)) for a, b in itertools.pairwise(bounds)]


def local_indices(slices: list[slice], wanted: list[int]) -> list[tuple[int, list[int]]]:
    """``(shard, local indices)`` pairs of the global indices ``wanted``, shards in order."""
    out = []
    for w, s in enumerate(slices):
        local = [i - s.start for i in wanted if s.start <= i < s.stop]
        if local:
            out.append((w, local))
    return out


def concat_obs(parts: list[Any]) -> Any:
    """The shards' observations (arrays, or dicts of arrays) joined in env order."""
    if isinstance(parts[0], dict):
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    return np.concatenate(parts)


__all__ = ["concat_obs", "local_indices", "shard_slices"]
