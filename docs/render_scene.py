#!/usr/bin/env python
"""Render the README's picture of the T1 among the obstacles (paper scenario, MPC baseline).

    python docs/render_scene.py docs/t1_scene.png

MuJoCo renders off-screen through EGL here unless ``MUJOCO_GL`` is already set (``osmesa`` is
the software fallback on machines without a GPU driver).
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is imported

import gymnasium as gym
from matplotlib.image import imsave

import raven_gym  # noqa: F401
from raven_gym.evaluation import FixedRadiusMpc


def main(out: str) -> None:
    method = FixedRadiusMpc(1.0)
    env = gym.make(
        method.env_id, scenario="paper", delay=0.0, sigma_pos=0.0, sigma_psi=0.0,
        sigma_obs=0.0, render_mode="rgb_array", render_width=800, render_height=450,
        **method.env_kwargs(),
    )  # fmt: skip
    obs, info = env.reset(seed=0)
    method.reset(env, info)
    for _ in range(150):  # 3 s into the episode: walking between the first two obstacles
        obs, *_ = env.step(method.act(obs, env))
    imsave(out, env.render())
    env.close()


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "docs/t1_scene.png")
