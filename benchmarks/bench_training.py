#!/usr/bin/env python
"""Training throughput: environment steps per second including the PPO updates, for
DirectNav-v0 and RavenMeta-v0, with every baseline measured in the same run.

    python benchmarks/bench_training.py [--scale 1.0] [--envs DirectNav-v0 RavenMeta-v0]
    python benchmarks/bench_training.py --compare-dists [--seeds 1 2 3] [--dist-steps 40000]

Rows per environment:
  * env alone: one process, random actions, no learning (the env's own speed);
  * plain SB3: PPO("MultiInputPolicy") with SB3's defaults on 2 SubprocVecEnv workers;
  * raven_gym: the shipped config (asymmetric (512, 256, 128) actor-critic, VecNormalize),
    plus variants of its vectorisation (dummy / subproc / sharded) and update threads.
Each training row runs one warm-up rollout + update, then times ``learn`` over a fixed number
of env steps. Prints a markdown table with env steps/s and control ticks/s (a step of the
shipped RavenMeta-v0 config is 4 ticks, the other rows' 1) and the ratios to plain SB3 and to
the env's one-process speed, in steps and in ticks. The machine is shared: compare ratios,
not absolute numbers.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv

import raven_gym  # noqa: F401
from raven_gym.training import default_config
from raven_gym.training.callbacks import TorchThreadsCallback
from raven_gym.training.runner import build_model, build_venv


def env_alone(env_id: str, steps: int) -> float:
    env = gym.make(env_id)
    env.action_space.seed(0)
    env.reset(seed=0)
    acts = [env.action_space.sample() for _ in range(steps)]
    t0 = time.perf_counter()
    for a in acts:
        *_, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    dt = time.perf_counter() - t0
    env.close()
    return steps / dt


def plain_sb3(env_id: str, steps: int) -> float:
    th.set_num_threads(1)
    venv = sb3_make_vec_env(env_id, n_envs=2, seed=0, vec_env_cls=SubprocVecEnv,
                            vec_env_kwargs={"start_method": "spawn"})
    try:
        model = PPO("MultiInputPolicy", venv, device="cpu", seed=0)
        rollout = model.n_steps * venv.num_envs
        model.learn(rollout)  # warm-up
        n = max(rollout, steps // rollout * rollout)
        t0 = time.perf_counter()
        model.learn(n, reset_num_timesteps=False)
        return n / (time.perf_counter() - t0)
    finally:
        venv.close()


def ticks_per_step(cfg_env_kwargs: dict) -> int:
    """Control ticks per env step of an env made with these kwargs (its ``decimation``)."""
    return int(cfg_env_kwargs.get("decimation", 1))


def ours(env_id: str, steps: int, **changes: object) -> tuple[float, int]:
    cfg = default_config(env_id).replace(**changes)
    tps = ticks_per_step(cfg.env_kwargs)
    th.set_num_threads(cfg.torch_threads)
    venv = build_venv(cfg, seed=0)
    try:
        model = build_model(cfg, venv)
        rollout = model.n_steps * venv.num_envs
        cb = TorchThreadsCallback(cfg.torch_threads, cfg.update_threads)
        model.learn(rollout, callback=cb)
        n = max(rollout, steps // rollout * rollout)
        t0 = time.perf_counter()
        model.learn(n, reset_num_timesteps=False, callback=cb)
        return n / (time.perf_counter() - t0), tps
    finally:
        venv.close()
        th.set_num_threads(1)


CASES = {
    "DirectNav-v0": {
        "steps": 32_768,
        "plain_steps": 12_288,
        "variants": [
            ("raven_gym, shipped config (dummy x16)", {}),
            ("  update threads 2", {"update_threads": 2}),
            ("  sharded 2 workers x 8 envs", {"vec_env": "sharded", "n_workers": 2}),
            ("  subproc, 2 envs", {"vec_env": "subproc", "n_envs": 2}),
        ],
    },
    "RavenMeta-v0": {
        "steps": 8_192,
        "plain_steps": 4_096,
        "variants": [
            ("raven_gym, shipped config (sharded 2 workers x 8 envs)", {}),
            ("  update threads 2", {"update_threads": 2}),
            ("  dummy x8", {"vec_env": "dummy"}),
            ("  subproc, 2 envs", {"vec_env": "subproc", "n_envs": 2}),
        ],
    },
}


def compare_action_dists(seeds: list[int], steps: int) -> None:
    """Learning on the shipped easy task (``DirectNav-v0-easy``; return = 50 x metres closed
    towards the goal) with the squashed and the clipped Gaussian, same seeds and budget;
    deterministic evaluation on 20 fixed episodes."""
    import tempfile

    from stable_baselines3.common.vec_env import DummyVecEnv

    from raven_gym.training import load_policy, shipped_config, train
    from raven_gym.training.callbacks import evaluate
    from raven_gym.training.deploy import ActorPolicy
    from raven_gym.training.runner import env_objects
    from raven_gym.training.vec_env import make_env_fn

    base = shipped_config("DirectNav-v0-easy")
    kw = env_objects(base.env_kwargs)
    eval_seeds = list(range(2000, 2020))
    print("\n### squashed vs clipped Gaussian, DirectNav-v0-easy, "
          f"{steps:,} steps, eval return on 20 fixed episodes\n")
    print("| action dist | seed | initial | trained | wall [s] |")
    print("|---|---:|---:|---:|---:|")
    summary: dict[str, list[float]] = {}
    for dist in ("squashed", "clipped"):
        for seed in seeds:
            cfg = base.replace(
                seed=seed, total_timesteps=steps,
                policy_kwargs={**base.policy_kwargs, "action_dist": dist},
            )
            th.manual_seed(seed)
            fresh = build_model(cfg, DummyVecEnv([make_env_fn(cfg.env_id, kw)]))
            initial = evaluate(ActorPolicy.from_model(fresh), cfg.env_id, kw, eval_seeds)
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                train(cfg, tmp, progress_bar=False)
                wall = time.perf_counter() - t0
                trained = evaluate(load_policy(tmp), cfg.env_id, kw, eval_seeds)
            summary.setdefault(dist, []).append(trained["return"])
            print(f"| {dist} | {seed} | {initial['return']:.1f} | {trained['return']:.1f} "
                  f"| {wall:.0f} |", flush=True)
    for dist, vals in summary.items():
        print(f"| {dist} | mean | | {np.mean(vals):.1f} | |")


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--scale", type=float, default=1.0, help="multiply the timed steps")
    p.add_argument("--envs", nargs="+", default=list(CASES), choices=list(CASES))
    p.add_argument("--no-variants", action="store_true", help="only the shipped config")
    p.add_argument("--compare-dists", action="store_true",
                   help="instead: learning with the squashed vs the clipped Gaussian")
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--dist-steps", type=int, default=40_000)
    args = p.parse_args()
    th.set_num_threads(1)
    if args.compare_dists:
        compare_action_dists(args.seeds, args.dist_steps)
        return
    for env_id in args.envs:
        case = CASES[env_id]
        steps = int(case["steps"] * args.scale)
        alone = env_alone(env_id, max(500, steps // 8))
        plain = plain_sb3(env_id, int(case["plain_steps"] * args.scale))
        # env alone and plain SB3 make the env with its defaults: 1 control tick per step
        rows = [("env alone (1 process, random actions, no learning)", alone, 1),
                ("plain SB3 (MultiInputPolicy, defaults, 2 SubprocVecEnv)", plain, 1)]
        variants = case["variants"][:1] if args.no_variants else case["variants"]
        for name, changes in variants:
            rows.append((name, *ours(env_id, steps, **changes)))
        print(f"\n### {env_id}\n")
        print("| setup | ticks/step | steps/s | ticks/s | steps / plain SB3 | ticks / plain SB3 "
              "| ticks / env alone |")
        print("|---|---:|---:|---:|---:|---:|---:|")
        for name, sps, tps in rows:
            print(f"| {name} | {tps} | {sps:,.0f} | {sps * tps:,.0f} | {sps / plain:.2f} "
                  f"| {sps * tps / plain:.2f} | {sps * tps / alone:.2f} |")
    print()


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
