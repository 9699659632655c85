"""The task symmetries used to augment the imitation data (raven_gym.training.symmetry).

Oracle: the environment itself. A mirrored and relabelled scenario, driven by the mirrored
actions, must produce the transformed observations, and the teachers must label the mirrored
scene with the transformed action.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import raven_gym  # noqa: F401
from raven_gym.evaluation.methods import InflationHeuristic, MpcCommand
from raven_gym.training.symmetry import TaskSymmetry

START = np.array([1.2, -1.1, 0.4])
GOAL = np.array([7.6, 1.3, -0.9])
OBSTACLES = np.array([[3.4, -0.2], [5.1, 1.9], [6.0, -1.6]])
CENTER = (4.5, 0.0)  # the default arena centre


def mirrored(pose_or_xy: np.ndarray, my: bool, mx: bool) -> np.ndarray:
    """The world-frame image of a pose (x, y, psi) or of points (..., 2), by hand."""
    out = np.array(pose_or_xy, dtype=float)
    if my:
        out[..., 1] = 2 * CENTER[1] - out[..., 1]
    if mx:
        out[..., 0] = 2 * CENTER[0] - out[..., 0]
    if out.shape == (3,):
        psi = out[2]
        if my:
            psi = -psi
        if mx:
            psi = math.pi - psi
        out[2] = math.atan2(math.sin(psi), math.cos(psi))
    return out


def element(my: bool, mx: bool, perm: list[int]):
    return th.tensor([my]), th.tensor([mx]), th.tensor([perm])


def rollout(env_id: str, start, goal, obstacles, actions, **kwargs):
    env = gym.make(env_id, delay=0.0, sigma_pos=0.0, sigma_psi=0.0, sigma_obs=0.0,
                   max_episode_seconds=10.0, **kwargs)
    obs, _ = env.reset(seed=0, options={"start": start, "goal": goal, "obstacles": obstacles})
    out = [obs]
    for a in actions:
        obs, *_ = env.step(np.asarray(a, dtype=np.float32))
        out.append(obs)
    env.close()
    return out


@pytest.mark.parametrize("env_id,history", [("DirectNav-v0", 0), ("RavenMeta-v0", 0),
                                            ("DirectNav-v0", 3), ("RavenMeta-v0", 2)])
@pytest.mark.parametrize("my,mx,perm", [(True, False, [0, 1, 2]), (False, True, [2, 0, 1]),
                                        (True, True, [1, 2, 0]), (False, False, [2, 1, 0])])
def test_transformed_observations_are_those_of_the_mirrored_scene(env_id, history, my, mx,
                                                                  perm):
    rng = np.random.default_rng(3)
    actions = rng.uniform(-1, 1, size=(6, 3)).astype(np.float32)
    if env_id == "DirectNav-v0":
        actions[:, 0] = np.abs(actions[:, 0])
    # With a pose history, 0.1 s steps so that the past poses lie centimetres apart.
    kwargs = {"pose_history": history, "decimation": 5} if history else {}
    env = gym.make(env_id, **kwargs)
    sym = TaskSymmetry.for_env(env)
    env.close()
    g = element(my, mx, perm)
    mapped_actions = [sym.apply_action(th.tensor(a)[None], g)[0].numpy() for a in actions]
    original = rollout(env_id, START, GOAL, OBSTACLES, actions, **kwargs)
    image = rollout(env_id, mirrored(START, my, mx), mirrored(GOAL, my, mx),
                    mirrored(OBSTACLES, my, mx)[perm], mapped_actions, **kwargs)
    if history:  # the history entries are not all (near) zero, so the check can fail
        assert np.abs(original[-1]["actor"][-3 * history:]).max() > 0.02
    for a, b in zip(original, image):
        for key in ("actor", "critic"):
            got = sym.apply_obs(th.tensor(a[key])[None], g)[0].numpy()
            # RavenMeta: the cf-MPC solves to a tolerance, so the two rollouts drift by ~1e-5;
            # over the 30 ticks of the history case the physics drifts by ~2e-4 (far below
            # the > 2e-2 history entries whose sign a wrong flip would change).
            np.testing.assert_allclose(got, b[key], atol=1e-3 if history else 1e-4,
                                       err_msg=key)


def test_teachers_are_equivariant():
    """The MPC command teacher and the inflation heuristic label the mirrored, relabelled
    scene with the transformed action (the DAVG + cf-MPC and the heuristic are symmetric)."""
    g_list = [(True, False, [1, 0, 2]), (False, True, [0, 2, 1]), (True, True, [2, 1, 0])]
    for env_id, make in (("DirectNav-v0", lambda: MpcCommand(1.05, lookahead=4)),
                         ("RavenMeta-v0", lambda: InflationHeuristic(0.3, turn_lever=1.0))):
        for my, mx, perm in g_list:
            g = element(my, mx, perm)
            labels = []
            for scene in ((START, GOAL, OBSTACLES),
                          (mirrored(START, my, mx), mirrored(GOAL, my, mx),
                           mirrored(OBSTACLES, my, mx)[perm])):
                env = gym.make(env_id, delay=0.0, sigma_pos=0.0, sigma_psi=0.0, sigma_obs=0.0,
                               decimation=5 if env_id == "DirectNav-v0" else 4)
                obs, info = env.reset(seed=0, options=dict(zip(("start", "goal", "obstacles"),
                                                              scene)))
                teacher = make()
                teacher.reset(env, info)
                seq = []
                for _ in range(5):
                    a = teacher.act(obs, env)
                    seq.append(a)
                    obs, *_ = env.step(a)
                labels.append(np.array(seq))
                env.close()
                sym = TaskSymmetry.for_env(env)
            mapped = sym.apply_action(th.tensor(labels[0]), (g[0].repeat(5), g[1].repeat(5),
                                                             g[2].repeat(5, 1)))
            np.testing.assert_allclose(mapped.numpy(), labels[1], atol=1e-3,
                                       err_msg=f"{env_id} {my} {mx} {perm}")


def test_asymmetric_command_limits_are_refused():
    with pytest.raises(ValueError, match="vy"):
        TaskSymmetry(3, False, CENTER, u_min=(-0.5, -0.3, -1.0), u_max=(1.0, 0.5, 1.0))
    with pytest.raises(ValueError, match="wz"):
        TaskSymmetry(3, False, CENTER, u_min=(-0.5, -0.5, -0.5), u_max=(1.0, 0.5, 1.0))
    with pytest.raises(ValueError, match="multiple"):
        TaskSymmetry(3, False, CENTER, (-0.5, -0.5, -1.0), (1.0, 0.5, 1.0)).apply_obs(
            th.zeros(2, 28), element(True, False, [0, 1, 2]))
