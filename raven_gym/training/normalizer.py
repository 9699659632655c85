"""Observation statistics shared by the obstacle slots.

SB3's ``VecNormalize`` keeps a running mean and variance per observation entry, so obstacle
slot 0's world x is normalised with other statistics than slot 2's (on the shipped
``DirectNav-v0`` data their stds were 1.26 and 1.91 m). A set actor (``actor_items``) then sees
the same obstacle differently depending on the slot it sits in, and its permutation invariance
holds for the normalised input only. :class:`SlotSharedRunningMeanStd` pools the statistics
over the slots instead: entry j of every slot (e.g. the world x of each obstacle) is normalised
with the mean and variance of all slots' entry j together, so permuting the raw slots permutes
the normalised ones and a set actor is invariant (equivariant) end to end.

The pooled statistics are exact, not an approximation: after every update each slot's entry j
holds the mean and variance of the union of all slots' samples of entry j (equal counts per
slot, so the pooled mean is the mean of the slot means and the pooled variance the mean of
the slot variances plus the variance of the slot means). Entries outside the slots keep their
own statistics, as in ``VecNormalize``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.running_mean_std import RunningMeanStd


class SlotSharedRunningMeanStd(RunningMeanStd):
    """A ``RunningMeanStd`` whose ``slots`` (K index groups of equal length F, entry j of
    every group the same quantity of another slot) share their statistics entry by entry."""

    def __init__(self, shape: tuple[int, ...], slots: Sequence[Sequence[int]],
                 epsilon: float = 1e-4) -> None:
        super().__init__(epsilon=epsilon, shape=shape)
        self.slots = check_slots(slots, int(np.prod(shape)))

    def copy(self) -> SlotSharedRunningMeanStd:
        new = SlotSharedRunningMeanStd(self.mean.shape, self.slots)
        new.mean, new.var, new.count = self.mean.copy(), self.var.copy(), float(self.count)
        return new

    def update_from_moments(self, batch_mean: np.ndarray, batch_var: np.ndarray,
                            batch_count: float) -> None:
        super().update_from_moments(batch_mean, batch_var, batch_count)
        self.pool()

    def pool(self) -> None:
        """Replace every slot entry's mean and variance by the pooled ones of its column."""
        idx = self.slots
        m = self.mean[idx]                                   # (K, F)
        second = (self.var[idx] + m * m).mean(axis=0)        # pooled E[x^2] per column
        pooled = m.mean(axis=0)
        self.mean[idx] = pooled
        self.var[idx] = np.maximum(second - pooled * pooled, 0.0)


def check_slots(slots: Any, dim: int) -> np.ndarray:
    """``slots`` as a (K, F) int array; ValueError naming what is wrong."""
    try:
        arr = np.asarray(slots, dtype=np.int64)
    except (TypeError, ValueError):
        raise ValueError(f"slots must be K lists of F indices, got {slots!r}") from None
    if arr.ndim != 2 or arr.shape[0] < 2 or arr.shape[1] < 1:
        raise ValueError(f"slots must be at least 2 groups of equal, non-zero length, got "
                         f"shape {arr.shape}")
    if arr.min() < 0 or arr.max() >= dim or len(np.unique(arr)) != arr.size:
        raise ValueError(f"slots must be distinct indices in [0, {dim}), got {arr.tolist()}")
    return arr


def observation_slots(actor_slots: Sequence[Sequence[int]], actor_dim: int,
                      key: str) -> list[list[int]]:
    """The slot groups of observation ``key``: the actor's own, and for the critic
    (``[actor, clean actor]``, then a profile's draw if any, which no slot holds) slot i's noisy
    entries followed by its clean ones."""
    if key == "actor":
        return [list(g) for g in actor_slots]
    if key == "critic":
        return [list(g) + [actor_dim + i for i in g] for g in actor_slots]
    raise ValueError(f"observation key must be 'actor' or 'critic', got {key!r}")


def share_slot_statistics(venv: Any, actor_slots: Sequence[Sequence[int]]) -> None:
    """Make ``venv``'s (a ``VecNormalize`` of the Dict observation) actor and critic statistics
    slot-shared. Statistics already gathered are pooled at once (so a normaliser loaded from a
    run without sharing can go on shared); already shared ones are left as they are."""
    if not getattr(venv, "norm_obs", False):
        return
    dims = {k: int(np.prod(venv.observation_space[k].shape)) for k in ("actor", "critic")}
    if dims["critic"] < 2 * dims["actor"]:  # a profile's draw may follow: its own statistics
        raise ValueError("the critic observation must be [actor, clean actor, (profile draw)], "
                         f"got dims {dims}")
    for key in ("actor", "critic"):
        old = venv.obs_rms[key]
        slots = observation_slots(actor_slots, dims["actor"], key)
        if isinstance(old, SlotSharedRunningMeanStd):
            if np.array_equal(old.slots, np.asarray(slots)):
                continue
            raise ValueError(f"the {key} normaliser shares other slots ({old.slots.tolist()}) "
                             f"than this run's ({slots})")
        new = SlotSharedRunningMeanStd(old.mean.shape, slots)
        new.mean, new.var, new.count = old.mean.copy(), old.var.copy(), old.count
        new.pool()
        venv.obs_rms[key] = new
