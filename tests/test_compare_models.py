"""scripts/compare_models.py's pairing: the path over the seeds both models completed, against
pairs chosen by hand."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from raven_gym.evaluation.runner import EpisodeResult
from raven_gym.metrics import EpisodeMetrics

ROOT = Path(__file__).resolve().parent.parent


def _script():
    spec = importlib.util.spec_from_file_location("compare_models",
                                                  ROOT / "scripts" / "compare_models.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _ep(seed: int, path: float, success: bool) -> EpisodeResult:
    return EpisodeResult(seed, EpisodeMetrics(
        path_length=path, time_to_completion=10.0 if success else None, max_penetration=0.01,
        min_clearance=0.0, success=success, fell=not success, duration=10.0, n_steps=500))


def test_path_over_the_seeds_both_completed():
    m = _script()
    a = [_ep(0, 7.0, True), _ep(1, 2.0, False), _ep(2, 8.0, True), _ep(3, 6.0, True)]
    b = [_ep(0, 6.9, True), _ep(1, 7.5, True), _ep(2, 7.7, True), _ep(3, 1.0, False)]
    assert m.paired("path_length", False, a, b) == ([6.9, 7.5, 7.7, 1.0], [7.0, 2.0, 8.0, 6.0])
    assert m.paired("path_length", True, a, b) == ([6.9, 7.7], [7.0, 8.0])  # seeds 0 and 2
    with pytest.raises(ValueError, match="same seeds"):
        m.paired("path_length", True, a, b[::-1])


def test_motion_flags_make_the_obstacles_move() -> None:
    """--motion/--max-obstacle-speed reach the env: its obstacles move at most that fast."""
    import argparse

    import gymnasium as gym
    import numpy as np

    mod = _script()
    a = argparse.Namespace(locomotion=None, motion="constant_velocity", max_obstacle_speed=0.3,
                           profile="robust_motion", delay=0.06, sigma=0.02)
    delays, shared = mod.settings(a)
    assert delays == ["robust_motion"]
    env = gym.make("RavenMeta-v0", profile="robust_motion", **shared)
    env.reset(seed=3)
    before = np.array(env.unwrapped.obstacle_centers)
    for _ in range(5):
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    moved = np.linalg.norm(np.array(env.unwrapped.obstacle_centers) - before, axis=1)
    seconds = 5 * env.unwrapped.task.decimation * env.unwrapped.ctrl_dt
    assert moved.max() > 0 and moved.max() <= 0.3 * seconds + 1e-9
    a.motion, a.max_obstacle_speed, a.profile = None, None, None
    delays, shared = mod.settings(a)
    assert delays == [0.06] and "obstacle_motion" not in shared
