#!/usr/bin/env python
"""Evaluate navigation methods and print the paper-style table (Table I of the RAVEN paper).

Examples::

    python eval.py --render rerun                         # MPC baseline, delays 0 and 0.06 s
    python eval.py --method mpc --radius 1.2 --episodes 50 --delay 0 0.03 0.06
    python eval.py --scenario paper --render rerun --out runs/paper.rrd --png docs/paper.png

Every method and delay runs the same seeded episodes (episode i uses ``--seed + i``), so the
columns are directly comparable. With ``--render rerun`` the first ``--record`` episodes of each
column are written to a rerun recording (never a viewer; open it with ``rerun FILE.rrd``), and a
top-down trajectory plot is saved as PNG.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from raven_gym.evaluation import FixedRadiusMpc, run_episodes, scenario_env_kwargs
from raven_gym.metrics import EpisodeMetrics, format_table, summarize

METHODS = ("mpc",)


@dataclass
class EvalArgs:
    """Command-line arguments (each field is one ``--flag``)."""

    method: list[str] = field(default_factory=lambda: ["mpc"])  # methods to compare
    radius: float = 1.0  # fixed planning radius of the MPC baseline [m]
    episodes: int = 10  # episodes per (method, delay)
    delay: list[float] = field(default_factory=lambda: [0.0, 0.06])  # command delays [s]
    sigma_pos: float = 0.0  # position noise std [m]
    sigma_psi: float = 0.0  # heading noise std [rad]
    sigma_obs: float = 0.0  # obstacle position noise std [m]
    seed: int = 0  # episode i uses seed + i
    scenario: str = "random"  # "random" or a named scenario ("paper", "gap", "slalom")
    render: str = "none"  # "rerun" writes a recording and a PNG
    out: str = "runs/eval.rrd"  # recording path (with --render rerun)
    png: str = "runs/trajectories.png"  # top-down plot path (with --render rerun)
    record: int = 2  # episodes per column recorded (with --render rerun)
    json: str = ""  # optional path for the raw results as JSON


def parse_args(argv: list[str] | None = None) -> EvalArgs:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--method", nargs="+", default=["mpc"], choices=METHODS)
    p.add_argument("--radius", type=float, default=1.0, help="MPC baseline radius [m]")
    p.add_argument("--episodes", type=int, default=10, help="episodes per method and delay")
    p.add_argument("--delay", nargs="+", type=float, default=[0.0, 0.06], help="delays [s]")
    p.add_argument("--sigma-pos", type=float, default=0.0, help="position noise std [m]")
    p.add_argument("--sigma-psi", type=float, default=0.0, help="heading noise std [rad]")
    p.add_argument("--sigma-obs", type=float, default=0.0, help="obstacle noise std [m]")
    p.add_argument("--seed", type=int, default=0, help="episode i uses seed + i")
    p.add_argument("--scenario", default="random", help="random | paper | gap | slalom")
    p.add_argument("--render", default="none", choices=("none", "rerun"))
    p.add_argument("--out", default="runs/eval.rrd", help="rerun recording (.rrd)")
    p.add_argument("--png", default="runs/trajectories.png", help="top-down trajectory plot")
    p.add_argument("--record", type=int, default=2, help="recorded episodes per column")
    p.add_argument("--json", default="", help="write raw per-episode results here")
    ns = p.parse_args(argv)
    args = EvalArgs(**{k: v for k, v in vars(ns).items()})
    if args.episodes < 1:
        p.error(f"--episodes must be >= 1, got {args.episodes}")
    if any(d < 0 for d in args.delay):
        p.error(f"--delay values must be >= 0, got {args.delay}")
    if args.radius <= 0:
        p.error(f"--radius must be > 0, got {args.radius}")
    return args


def make_method(name: str, args: EvalArgs) -> FixedRadiusMpc:
    if name == "mpc":
        return FixedRadiusMpc(radius=args.radius)
    raise ValueError(f"method must be one of {METHODS}, got {name!r}")  # pragma: no cover


def plot_trajectories(traces: dict[str, list[dict]], png: str) -> None:
    """Top-down plot, one panel per (recorded episode, column): keep-out circles (r_pen),
    physical obstacle radii, the first plan, the true trajectory, start and goal poses."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = list(traces)
    n_rows = max(len(v) for v in traces.values())
    fig, axes = plt.subplots(
        n_rows, len(columns), figsize=(5.0 * len(columns), 3.9 * n_rows), squeeze=False
    )
    for j, col in enumerate(columns):
        for i in range(n_rows):
            ax = axes[i][j]
            if i >= len(traces[col]):
                ax.axis("off")
                continue
            tr = traces[col][i]
            for c in tr["centers"]:
                ax.add_patch(plt.Circle(c, tr["r_pen"], color="tab:red", alpha=0.10))
                ax.add_patch(plt.Circle(c, tr["r_pen"], color="tab:red", fill=False, lw=1.0))
                ax.add_patch(plt.Circle(c, tr["r_phys"], color="pink", alpha=0.9))
                ax.plot(*c, "r.", ms=5)
            if tr.get("path") is not None:
                ax.plot(
                    tr["path"][:, 0],
                    tr["path"][:, 1],
                    "--",
                    color="tab:orange",
                    lw=1.0,
                    label="first plan",
                )
            xy = np.asarray(tr["xy"])
            m = tr["metrics"]
            outcome = "success" if m.success else ("fall" if m.fell else "timeout")
            ax.plot(xy[:, 0], xy[:, 1], color="tab:blue", lw=1.8, label="robot (true)")
            for pose, color in ((tr["start"], "tab:blue"), (tr["goal"], "tab:green")):
                ax.plot(pose[0], pose[1], "o", color=color, ms=6)
                ax.arrow(
                    pose[0],
                    pose[1],
                    0.45 * np.cos(pose[2]),
                    0.45 * np.sin(pose[2]),
                    color=color,
                    width=0.02,
                    head_width=0.12,
                    length_includes_head=True,
                )
            ax.set_aspect("equal")
            ax.set_title(
                f"{col}, seed {tr['episode']}: {outcome}, L = {m.path_length:.2f} m, "
                f"max pen. {m.max_penetration:.3f} m",
                fontsize=8,
            )
            ax.grid(alpha=0.3)
            ax.set_xlabel("x [m]")
            ax.set_ylabel("y [m]")
            ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    Path(png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    recorder = None
    if args.render == "rerun":
        from raven_gym.viz.rerun_viz import EpisodeRecorder

        recorder = EpisodeRecorder(args.out)
    sigmas = (args.sigma_pos, args.sigma_psi, args.sigma_obs)
    summaries: dict[str, dict] = {}
    raw: dict[str, list[dict]] = {}
    traces: dict[str, list[dict]] = {}
    total = len(args.method) * len(args.delay) * args.episodes
    with tqdm(total=total, desc="episodes", unit="ep", file=sys.stderr) as bar:
        for name in args.method:
            method = make_method(name, args)
            for delay in args.delay:
                col = f"{method.name} @ {delay:g} s"
                kwargs = {
                    **scenario_env_kwargs(args.scenario, delay, sigmas),
                    **method.env_kwargs(),
                }
                prefix = f"{name}/delay_{delay:g}"
                traces[col] = []
                current: dict = {}

                def on_reset(env, i, prefix=prefix, current=current):
                    u = env.unwrapped
                    current.clear()
                    current.update(
                        episode=args.seed + i,
                        xy=[u.pose[:2]],
                        centers=u.obstacle_centers,
                        start=u.scenario.start,
                        goal=u.scenario.goal,
                        r_pen=u.task.r_pen,
                        r_phys=u.locomotion_config.obstacle_radius,
                        path=None,
                    )
                    if recorder is not None and i < args.record:
                        recorder.begin_episode(u, f"{prefix}/ep_{args.seed + i:03d}")

                def on_step(env, info, i, current=current):
                    current["xy"].append(info["pose"][:2])
                    ctrl = getattr(env.unwrapped, "last_control", None) or {}
                    if current["path"] is None and ctrl.get("path") is not None:
                        current["path"] = ctrl["path"].points(0.05)
                    if recorder is not None and i < args.record:
                        recorder.log_step(env.unwrapped, info)

                def on_end(env, metrics: EpisodeMetrics, i, col=col, current=current):
                    if i < max(1, args.record):
                        traces[col].append({**current, "metrics": metrics})
                    if recorder is not None and i < args.record:
                        recorder.end_episode(metrics)

                results = run_episodes(
                    method,
                    args.episodes,
                    args.seed,
                    kwargs,
                    on_reset,
                    on_step,
                    on_end,
                    progress=bar,
                )
                summaries[col] = summarize(results)
                raw[col] = [m.as_dict() for m in results]

    noise = (
        "no noise"
        if not any(sigmas)
        else (f"noise σ_pos={args.sigma_pos} m, σ_ψ={args.sigma_psi} rad, σ_obs={args.sigma_obs} m")
    )
    print(
        f"\nScenario: {args.scenario}, {args.episodes} episodes per column (seeds "
        f"{args.seed}..{args.seed + args.episodes - 1}), {noise}\n"
    )
    print(format_table(summaries))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(
            json.dumps(
                {"args": vars(args), "summaries": summaries, "episodes": raw}, indent=2, default=str
            )
        )
    if recorder is not None:
        recorder.close()
        plot_trajectories(traces, args.png)
        print(f"\nrerun recording: {args.out}  (open with: rerun {args.out})")
        print(f"trajectory plot: {args.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
