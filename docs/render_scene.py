#!/usr/bin/env python
"""Render the README's picture of the T1 among the obstacles (paper scenario, MPC baseline).

    MUJOCO_GL=egl python docs/render_scene.py docs/t1_scene.png
"""

from __future__ import annotations

import sys

import gymnasium as gym
import matplotlib
import numpy as np

import raven_gym  # noqa: F401
from raven_gym.envs.raven_meta import action_from_radius

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main(out: str) -> None:
    env = gym.make("RavenMeta-v0", scenario="paper", delay=0.0, sigma_pos=0.0, sigma_psi=0.0,
                   sigma_obs=0.0, render_mode="rgb_array", render_width=800, render_height=450)
    env.reset(seed=0)
    a = np.full(3, action_from_radius(1.0, 0.8, 1.5), dtype=np.float32)
    for _ in range(150):  # 3 s into the episode: walking between the first two obstacles
        env.step(a)
    plt.imsave(out, env.render())
    env.close()


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "docs/t1_scene.png")
