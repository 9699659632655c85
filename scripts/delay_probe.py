"""Is the command delay in the robust profile's actor observation? A regressor probe.

Runs MPC 1.0 m (``RavenMeta-v0``, decimation 4 like the shipped RAVEN models) under
``profile="robust"`` for ``--episodes`` episodes, keeps the actor observation of the first
``--steps`` env steps of each and the episode's drawn delay, fits a small MLP (torch) from
three feature sets to the delay on the first 5/6 of the episodes and reports, on the held-out
rest, the error of each episode's median prediction against the drawn delay (and the error of
always guessing the training mean), and R² per step:

* ``pose``: the previous command and action and the pose history (the paper's history-free
  entries are left out: they say where, not how the robot moves);
* ``pose+commands``: the same and the command history (the profile's layout);
* ``commands``: the command history alone (no motion: a control, it should learn nothing).

    python scripts/delay_probe.py                  # 600 episodes, ~10 min on two cores
    python scripts/delay_probe.py --json docs/results/base/robust/delay_probe.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from raven_gym.envs.observations import actor_fields  # noqa: E402
from raven_gym.evaluation.methods import FixedRadiusMpc  # noqa: E402

ENV_KWARGS = {"profile": "robust", "decimation": 4, "r_min": 0.9, "r_max": 1.2}


def collect(episodes: int, steps: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(X (n, d) actor observations, y (n,) drawn delays [s], g (n,) episode index)."""
    env = gym.make("RavenMeta-v0", **ENV_KWARGS)
    method = FixedRadiusMpc(1.0)
    xs, ys, gs = [], [], []
    for e in range(episodes):
        obs, info = env.reset(seed=seed + e)
        method.reset(env, info)
        delay = info["profile"]["command_delay"]
        for _ in range(steps):
            obs, _, term, trunc, info = env.step(method.act(obs, env))
            xs.append(obs["actor"])
            ys.append(delay)
            gs.append(e)
            if term or trunc:
                break
    env.close()
    return np.array(xs, dtype=np.float32), np.array(ys), np.array(gs)


def fit_predict(x_fit: np.ndarray, y_fit: np.ndarray, x_test: np.ndarray, seed: int = 0,
                epochs: int = 400) -> np.ndarray:
    """A (64, 64) SiLU MLP on standardised inputs, full-batch Adam on the squared error."""
    import torch as th

    th.manual_seed(seed)
    mu, sd = x_fit.mean(0), x_fit.std(0) + 1e-6
    xf = th.tensor((x_fit - mu) / sd)
    xt = th.tensor((x_test - mu) / sd)
    yf = th.tensor(y_fit, dtype=th.float32)
    net = th.nn.Sequential(th.nn.Linear(xf.shape[1], 64), th.nn.SiLU(), th.nn.Linear(64, 64),
                           th.nn.SiLU(), th.nn.Linear(64, 1))
    opt = th.optim.Adam(net.parameters(), lr=3e-3, weight_decay=1e-4)
    for _ in range(epochs):
        opt.zero_grad()
        loss = ((net(xf).squeeze(1) - yf) ** 2).mean()
        loss.backward()
        opt.step()
    with th.no_grad():
        return net(xt).squeeze(1).numpy().astype(np.float64)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--episodes", type=int, default=600)
    p.add_argument("--steps", type=int, default=60, help="env steps kept per episode (60)")
    p.add_argument("--seed", type=int, default=700_000)
    p.add_argument("--json", default=None, help="write the figures here")
    a = p.parse_args(argv)
    t0 = time.perf_counter()
    x, y, g = collect(a.episodes, a.steps, a.seed)
    f = actor_fields(3, True, 10, 10)
    r = lambda name: list(range(f[name].start, f[name].stop))  # noqa: E731
    sets = {
        "pose": r("previous_command") + r("previous_action") + r("pose_history"),
        "pose+commands": (r("previous_command") + r("previous_action") + r("pose_history")
                          + r("command_history")),
        "commands": r("command_history"),
    }
    n_fit = a.episodes * 5 // 6
    fit, test = g < n_fit, g >= n_fit
    test_eps = np.unique(g[test])
    truth = np.array([y[g == e][0] for e in test_eps])
    baseline = float(np.mean(np.abs(truth - y[fit].mean())))
    out = {"episodes": a.episodes, "steps": a.steps, "env_kwargs": ENV_KWARGS,
           "held_out_episodes": len(test_eps), "mean_guess_error_s": baseline, "sets": {}}
    print(f"{len(y)} steps from {a.episodes} episodes ({time.perf_counter() - t0:.0f} s); "
          f"held out {len(test_eps)} episodes; guessing the mean errs {baseline:.3f} s")
    for name, cols in sets.items():
        pred = fit_predict(x[fit][:, cols], y[fit], x[test][:, cols])
        med = np.array([np.median(pred[g[test] == e]) for e in test_eps])
        err = float(np.mean(np.abs(med - truth)))
        yt = y[test]
        r2 = float(1 - np.sum((pred - yt) ** 2) / np.sum((yt - yt.mean()) ** 2))
        out["sets"][name] = {"episode_median_error_s": err, "r2_per_step": r2,
                             "inputs": len(cols)}
        print(f"{name:>14}: per-episode median error {err:.3f} s, R² per step {r2:.2f} "
              f"({len(cols)} inputs)")
    out["wall_s"] = time.perf_counter() - t0
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(out, indent=1) + "\n")
        print(f"wrote {a.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
