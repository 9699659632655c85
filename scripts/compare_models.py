"""Two model directories of the same env on the same seeded episodes, paired.

    python scripts/compare_models.py runs/rr_start runs/rr_ppo --profile robust --episodes 200
    python scripts/compare_models.py models/raven_meta_base/start models/raven_meta_base \\
        --delay 0.06 --sigma 0.02 --json runs/compare.json
    python scripts/compare_models.py models/experiments/raven_meta_motion_start \\
        models/experiments/raven_meta_motion_ppo_b --motion constant_velocity \\
        --max-obstacle-speed 0.5 --delay 0.06 --seed 620000

Prints the paper's table with 95 % intervals for both and the paired differences (B − A) on
the same seeds, with a verdict per metric (significantly better / worse / not resolved at
95 %), and writes every episode with ``--json``. The question the issue asks of a model that
PPO improved from a starting point: neither mean path nor mean max penetration significantly
worse, at least one significantly better.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import multiprocessing
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from raven_gym.config import OBSTACLE_MOTIONS, PROFILE_NAMES  # noqa: E402
from raven_gym.evaluation import Evaluation, LearnedPolicy, paired_difference  # noqa: E402
from raven_gym.evaluation.formatting import format_ci_table  # noqa: E402
from raven_gym.evaluation.records import jsonable  # noqa: E402
from raven_gym.evaluation.runner import setting_env_kwargs  # noqa: E402

#: Metric -> (EpisodeMetrics field, whether smaller is better, only the seeds on which both
#: reached the goal). The path of an episode that ended in a fall stops where the robot fell,
#: so one fall more shortens the mean path over all episodes by metres (the paper's mean, kept
#: first); the path over the seeds both completed compares the paths themselves.
METRICS = {"path length [m]": ("path_length", True, False),
           "path length, both reached the goal [m]": ("path_length", True, True),
           "max penetration [m]": ("max_penetration", True, False),
           "success": ("success", False, False),
           "fall": ("fell", True, False)}


def paired(field: str, both_success: bool, ra: list, rb: list) -> tuple[list, list]:
    """The values of ``field`` of B and of A on the same seeds (all, or only those where both
    reached the goal)."""
    if [r.seed for r in ra] != [r.seed for r in rb]:
        raise ValueError("the two columns must hold the same seeds in the same order")
    pairs = [(b.metrics, a.metrics) for a, b in zip(ra, rb)
             if not both_success or (a.metrics.success and b.metrics.success)]
    return ([float(getattr(mb, field)) for mb, _ in pairs],
            [float(getattr(ma, field)) for _, ma in pairs])


def _column(job: tuple) -> tuple[str, list]:
    """One model's column (run in its own process)."""
    model_dir, name, env_id, delays, episodes, seed, shared = job
    ev = Evaluation([LearnedPolicy(model_dir, env_id, name=name)], delays, episodes=episodes,
                    seed=seed, env_kwargs=shared)
    ev.run()
    (column,) = ev.columns
    return column.label, column.results


def settings(a: argparse.Namespace) -> tuple[list, dict]:
    """The delays (one: the value, or the profile's name) and env kwargs of both columns."""
    extra = {} if a.locomotion is None else {"locomotion": a.locomotion}
    if a.motion is not None:
        extra["obstacle_motion"] = a.motion
    if a.max_obstacle_speed is not None:
        extra["max_obstacle_speed"] = a.max_obstacle_speed
    if a.profile not in (None, "paper"):
        return [a.profile], {"scenario": "random", **extra}
    return [a.delay], setting_env_kwargs("random", (a.sigma,) * 3, **extra)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("a", help="model directory A (e.g. the starting point)")
    p.add_argument("b", help="model directory B (e.g. after PPO)")
    p.add_argument("--env", default="RavenMeta-v0", choices=("RavenMeta-v0", "DirectNav-v0"))
    p.add_argument("--profile", default=None, choices=PROFILE_NAMES)
    p.add_argument("--delay", type=float, default=0.06, help="[s] without a profile")
    p.add_argument("--sigma", type=float, default=0.02, help="all three σ without a profile")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--seed", type=int, default=500_000)
    p.add_argument("--locomotion", default=None)
    p.add_argument("--motion", default=None, choices=OBSTACLE_MOTIONS,
                   help="obstacle_motion of the episodes (default: the env's, static)")
    p.add_argument("--max-obstacle-speed", type=float, default=None,
                   help="[m/s] with --motion (default: the env's)")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    if a.max_obstacle_speed is not None and a.motion is None:
        p.error("--max-obstacle-speed needs --motion")
    delays, shared = settings(a)
    jobs = [(d, name, a.env, delays, a.episodes, a.seed, shared)
            for d, name in ((a.a, "A"), (a.b, "B"))]
    with concurrent.futures.ProcessPoolExecutor(
            2, mp_context=multiprocessing.get_context("spawn")) as pool:
        cols = dict(pool.map(_column, jobs))  # one process per model, the same seeds
    print(f"A = {a.a}\nB = {a.b}\n")
    print(format_ci_table(cols))
    (la, ra), (lb, rb) = list(cols.items())
    print(f"\nPaired differences {lb} − {la} ({len(ra)} seeds):")
    out = {"a": a.a, "b": a.b, "seeds": [r.seed for r in ra], "settings": vars(a),
           "differences": {}, "episodes": {la: [r.metrics.as_dict() for r in ra],
                                           lb: [r.metrics.as_dict() for r in rb]}}
    for name, (field, smaller, both_success) in METRICS.items():
        x, y = paired(field, both_success, ra, rb)
        iv = paired_difference(x, y)
        better = (iv.high < 0) if smaller else (iv.low > 0)
        worse = (iv.low > 0) if smaller else (iv.high < 0)
        verdict = "better" if better else "worse" if worse else "not resolved"
        print(f"  {name}: {iv.estimate:+.4f} [{iv.low:+.4f}, {iv.high:+.4f}] -> B {verdict}"
              f" ({len(x)} pairs)")
        out["differences"][name] = {"mean": iv.estimate, "low": iv.low, "high": iv.high,
                                    "verdict": verdict, "pairs": len(x)}
    if a.json:
        Path(a.json).write_text(json.dumps(jsonable(out), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
