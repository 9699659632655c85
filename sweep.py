"""Seed and hyperparameter sweeps of train.py on Ray (the optional extra ``.[ray]``).

Every (grid point, seed) pair is one trial, a Ray task that trains where the cluster puts it and
sends its run directory back: ``OUT/<trial>/`` is what ``train.py --out`` writes (model,
normaliser, config, curves, evaluations, card). ``OUT/summary.md`` and ``summary.json`` list
every trial's last evaluation and each grid point's mean over the seeds. Trials already in OUT
are not run again.

    python sweep.py --env DirectNav-v0 --seeds 0 1 2 --timesteps 200000 --out runs/sweep
    python sweep.py --config my.json --seeds 0 1 \\
        --grid '{"algo_kwargs.learning_rate": [1e-4, 3e-4], "algo_kwargs.n_epochs": [5, 10]}' \\
        --ray-address 10.0.0.1:6379 --trial-cpus 2 --out runs/lr_sweep
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys

from raven_gym.training import ENV_IDS, default_config, load_config
from raven_gym.training.sweep import run_sweep


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", choices=ENV_IDS, default=None,
                   help="environment of the shipped default config (default RavenMeta-v0)")
    p.add_argument("--config", default=None, help="JSON TrainConfig the trials start from")
    p.add_argument("--seeds", type=int, nargs="+", required=True, help="seeds of every point")
    p.add_argument("--grid", default="{}", metavar="JSON",
                   help='dotted config keys to lists of values, e.g. '
                        '\'{"algo_kwargs.learning_rate": [1e-4, 3e-4]}\'')
    p.add_argument("--timesteps", type=int, default=None, help="env steps per trial")
    p.add_argument("--out", required=True, help="directory of the trials' run directories")
    p.add_argument("--ray-address", default=None, metavar="HOST:PORT",
                   help="the Ray cluster (default: RAY_ADDRESS, else a local Ray)")
    p.add_argument("--trial-cpus", type=float, default=1.0,
                   help="CPUs each trial reserves (match the config's n_workers)")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    a = parse_args(argv)
    try:
        grid = json.loads(a.grid)
    except json.JSONDecodeError as exc:
        raise SystemExit(f"sweep.py: --grid must be a JSON object, got {a.grid!r}: {exc}") from None
    if not isinstance(grid, dict):
        raise SystemExit(f"sweep.py: --grid must be a JSON object, got {a.grid!r}")
    base = (load_config(a.config, None if a.env is None else default_config(a.env))
            if a.config else default_config(a.env or "RavenMeta-v0"))
    if a.timesteps is not None:
        base = base.replace(total_timesteps=a.timesteps)
    command = shlex.join(["python", "sweep.py", *(sys.argv[1:] if argv is None else argv)])
    try:
        run_sweep(base, a.seeds, grid, a.out, address=a.ray_address, trial_cpus=a.trial_cpus,
                  command=command, log=lambda s: print(s, flush=True))
    except (ImportError, ValueError) as exc:
        raise SystemExit(f"sweep.py: {exc}") from None
    print(f"summary: {a.out}/summary.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
