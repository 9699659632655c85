"""Regenerate the result tables (Table I: docs/table1.md; Table II: docs/robust.md).

    python docs/make_results.py                          # base backend, 200 episodes per column
    python docs/make_results.py --locomotion base legged # every backend, one after the other
    python docs/make_results.py --quick                  # a few episodes, seconds (smoke test)
    python docs/make_results.py --reuse                  # rerun only what changed (a model)
    python docs/make_results.py --profile robust         # Table II and the transfer table
    python docs/make_results.py --motion constant_velocity pursuit   # Table III (moving)

Without flags each backend gets the settings of its shipped table (:data:`SHIPPED`); a flag
replaces one of them (``--no-shipped``: ``Table1Config``'s defaults instead).

Per backend B it tunes the best fixed radius and the heuristic's gain on the tuning seeds,
evaluates MPC 1.0 m, the best fixed radius, the heuristic and, when ``models/direct_nav_B`` and
``models/raven_meta_B`` exist, RL and RAVEN on the evaluation seeds at every delay without and
with the training-default noise, runs the fixed-radius curve, checks the goals and writes
``docs/results/B/`` (``table1.md``, raw per-episode JSON, figures). See
:mod:`raven_gym.results.table1` for the protocol and the selection rule.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import pickle
import shlex
import signal
import sys
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:  # run from anywhere: the checkout's package first
    sys.path.insert(0, str(ROOT))

from raven_gym.results import table1 as t1  # noqa: E402
from raven_gym.results import table2 as t2  # noqa: E402
from raven_gym.results.goals import BARS  # noqa: E402
from raven_gym.results.table1_report import make_table1  # noqa: E402
from raven_gym.results.table2_report import make_table2  # noqa: E402

#: The settings of the shipped tables, per backend (what a flag given on the command line
#: replaces), read from :data:`SETTINGS_FILE`, so that ``python docs/make_results.py
#: --locomotion base legged`` regenerates both.
SETTINGS_FILE = ROOT / "docs" / "results" / "table1_settings.json"


def shipped_settings(path: Path = SETTINGS_FILE) -> dict[str, dict[str, object]]:
    """Backend -> the :class:`Table1Config` fields of its shipped table (lists as tuples)."""
    data = json.loads(Path(path).read_text())
    return {loco: {k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()}
            for loco, fields in data.items() if not loco.startswith("_")}


SHIPPED = shipped_settings()

#: --quick: the whole pipeline on a few episodes and a coarse sweep.
QUICK = {
    "episodes": 2,
    "tuning_episodes": 2,
    "sweep_radii": (1.0, 1.2),
    "curve_radii": (1.0, 1.2),
    "heuristic_gains": (1.0, 2.0),
    "delays": (0.0, 0.06),
    "curve_delays": (0.06,),
    "chunk": 1,
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description="Regenerate Table I (docs/results/<backend>/) for every backend given."
    )
    p.add_argument("--locomotion", nargs="+", default=["base"], help="backends (default base)")
    p.add_argument("--episodes", type=int, default=None, help="episodes per column (200)")
    p.add_argument("--tuning-episodes", type=int, default=None,
                   help="per candidate (the shipped tables: base 100, legged 50)")
    p.add_argument("--eval-seed", type=int, default=None,
                   help=f"first evaluation seed ({t1.EVAL_SEED}; robust {t2.ROBUST_EVAL_SEED})")
    p.add_argument("--tuning-seed", type=int, default=None,
                   help=f"first tuning seed ({t1.TUNING_SEED}; robust {t2.ROBUST_TUNING_SEED})")
    p.add_argument("--delays", type=float, nargs="+", default=None, help="[s] (0 0.06 0.12)")
    p.add_argument("--sweep-radii", type=float, nargs="+", default=None,
                   help="[m] (base 0.9..1.4, legged 1.0..1.2)")
    p.add_argument("--curve-radii", type=float, nargs="+", default=None,
                   help="[m] (the shipped tables': see SHIPPED)")
    p.add_argument("--curve-delays", type=float, nargs="+", default=None, help="[s] (0.06 0.12)")
    p.add_argument("--heuristic-gains", type=float, nargs="+", default=None)
    p.add_argument("--heuristic-turn-lever", type=float, default=None,
                   help="the heuristic's yaw-rate lever c [m] (1.0; 0 = speed only)")
    p.add_argument("--heuristic-reach", type=float, default=None,
                   help="the heuristic inflates obstacles ahead within this distance [m] "
                        "(2, as RAVEN's teacher; 0: every obstacle ahead)")
    p.add_argument("--heuristic-reach-ramp", type=float, default=None,
                   help="width [m] of the linear fade around the reach (1; 0: a step)")
    p.add_argument("--heuristic-keep-gaps", type=float, default=None,
                   help="the heuristic keeps the gap topology of this fixed radius [m] "
                        "(1.0, as RAVEN's teacher; 0: off)")
    p.add_argument("--no-shipped", action="store_true",
                   help="start from Table1Config's defaults instead of the shipped tables' "
                        "settings (SHIPPED)")
    p.add_argument("--pen-ratio", type=float, default=None,
                   help=f"selection bar ρ ({BARS.pen_ratio:g})")
    p.add_argument("--models", default=str(ROOT / "models"), help="folder of the model dirs")
    p.add_argument("--out", default=str(ROOT / "docs" / "results"), help="output folder")
    p.add_argument("--cache-dir", default=str(ROOT / "runs"),
                   help="where the raw results are pickled before the artifacts are written "
                        "(runs/; table1_<backend>.pkl)")
    p.add_argument("--reuse", action="store_true",
                   help="take every column this run shares with the raw JSON already in --out "
                        "(e.g. the committed results) and the cached result of the last run "
                        "(--cache-dir, table1_<backend>.pkl): same method, model "
                        "fingerprint, settings and seeds; only the rest runs; with --profile "
                        "robust: the columns of --cache-dir/table2_<backend>_jobs.pkl, which "
                        "every run extends after each phase)")
    p.add_argument("--workers", type=int, default=None,
                   help=f"worker processes ({t1.Table1Config.workers})")
    p.add_argument("--chunk", type=int, default=None, help="episodes per task (10)")
    p.add_argument("--ray", action="store_true",
                   help="run every phase's episodes on a Ray pool (the optional extra), local "
                        "or the cluster of --ray-address / RAY_ADDRESS, with --workers "
                        "processes (default: one per cluster CPU); results equal the local "
                        "pool's bit for bit")
    p.add_argument("--ray-address", default=None, metavar="HOST:PORT",
                   help="the Ray cluster to join (implies --ray)")
    p.add_argument("--quick", action="store_true", help="a few episodes: a smoke test")
    g = p.add_argument_group("the robust profile (Table II and transfer)")
    g.add_argument("--profile", default="paper", choices=("paper", "robust"),
                   help="robust: Table II under the robust profile into "
                        "docs/results/<backend>/robust/ instead of Table I (paper)")
    g.add_argument("--transfer", default=None,
                   help="with --profile robust: the backend the first backend's methods and "
                        "models transfer to (default legged; 'none' to skip)")
    g.add_argument("--transfer-episodes", type=int, default=None,
                   help="episodes per transfer column (200)")
    g = p.add_argument_group("moving obstacles (Table III)")
    g.add_argument("--motion", nargs="+", default=None,
                   choices=("constant_velocity", "pursuit"),
                   help="Table III on these obstacle motions into "
                        "docs/results/<backend>/motion/ instead of Table I")
    g.add_argument("--max-obstacle-speed", type=float, default=None,
                   help="with --motion: the largest obstacle speed [m/s] (0.5)")
    g.add_argument("--motion-delay", type=float, default=None,
                   help="with --motion: the command delay [s] (0.06)")
    return p


def _parsed(argv: Sequence[str] | None):
    """The parser, the parsed ``argv``, the command line as run, and the models folder."""
    p = build_parser()
    a = p.parse_args(argv)
    command = shlex.join(["python", "docs/make_results.py", *(sys.argv[1:] if argv is None
                                                               else argv)])  # fmt: skip
    return p, a, command, Path(a.models)


#: --quick with --motion: the whole pipeline on a few episodes.
QUICK_MOTION = {"episodes": 2, "tuning_episodes": 2, "sweep_radii": (1.0, 1.2), "chunk": 1}


def motion_configs(argv: Sequence[str] | None = None):
    """One ``MotionConfig`` per backend given on the command line ``argv`` (``--motion``)."""
    from raven_gym.results.table3 import MotionConfig

    p, a, command, models = _parsed(argv)
    out = []
    for loco in a.locomotion:
        base: dict[str, object] = dict(QUICK_MOTION) if a.quick else {}
        for name in ("episodes", "tuning_episodes", "chunk", "eval_seed", "tuning_seed",
                     "workers", "max_obstacle_speed"):
            if getattr(a, name) is not None:
                base[name] = getattr(a, name)
        if a.motion_delay is not None:
            base["delay"] = a.motion_delay
        if a.sweep_radii is not None:
            base["sweep_radii"] = tuple(a.sweep_radii)
        try:
            out.append(MotionConfig(
                locomotion=loco, out=Path(a.out) / loco / "motion", motions=tuple(a.motion),
                models={"rl": models / f"direct_nav_{loco}",
                        "raven": models / f"raven_meta_{loco}"},
                moving_models={"raven": models / f"raven_meta_motion_{loco}"},
                command=command, **base))
        except ValueError as exc:
            p.error(str(exc))
    return out


def configs(argv: Sequence[str] | None = None) -> list[t1.Table1Config]:
    """One ``Table1Config`` per backend given on the command line ``argv``."""
    return _configs(argv)[0]


def _configs(argv: Sequence[str] | None) -> tuple[list[t1.Table1Config], argparse.Namespace]:
    """The configs and the parsed arguments (parsed once)."""
    p = build_parser()
    a = p.parse_args(argv)
    given: dict[str, object] = {}
    for name in ("episodes", "tuning_episodes", "delays", "sweep_radii", "curve_radii",
                 "curve_delays", "heuristic_gains", "heuristic_turn_lever", "chunk",
                 "eval_seed", "tuning_seed", "pen_ratio", "workers"):  # fmt: skip
        v = getattr(a, name)
        if v is not None:
            given[name] = tuple(v) if isinstance(v, list) else v
    if a.heuristic_reach is not None:
        given["heuristic_reach"] = a.heuristic_reach if a.heuristic_reach > 0 else None
        if given["heuristic_reach"] is None:
            given["heuristic_reach_ramp"] = 0.0
    if a.heuristic_reach_ramp is not None:
        given["heuristic_reach_ramp"] = a.heuristic_reach_ramp
    if a.heuristic_keep_gaps is not None:
        given["heuristic_keep_gaps"] = a.heuristic_keep_gaps if a.heuristic_keep_gaps > 0 else None
    if "sweep_radii" in given and "curve_radii" not in given:
        given["curve_radii"] = given["sweep_radii"]
    command = shlex.join(["python", "docs/make_results.py", *(sys.argv[1:] if argv is None
                                                               else argv)])  # fmt: skip
    out = []
    for loco in a.locomotion:
        if a.quick:
            base = dict(QUICK)
        elif a.no_shipped:
            base = {}
        else:
            base = dict(SHIPPED.get(loco, {}))
        base.update(given)
        models = {
            "rl": Path(a.models) / f"direct_nav_{loco}",
            "raven": Path(a.models) / f"raven_meta_{loco}",
        }
        try:
            cfg = t1.Table1Config(
                locomotion=loco,
                out=Path(a.out) / loco,
                models=models,
                command=command,
                **base,
            )
        except ValueError as exc:
            p.error(str(exc))
        out.append(cfg)
    return out, a


def _terminate(signum: int, frame: object) -> None:
    raise SystemExit(128 + signum)  # unwinds, so the worker processes are terminated


def _known_columns(cfg: t1.Table1Config, cache: Path) -> dict:
    """``--reuse``: the columns of the raw JSON already in ``cfg.out`` (e.g. the committed
    ``docs/results/<backend>``, so a fresh clone reruns only what changed), overridden by those
    of the cached last run ``cache`` when it exists."""
    from raven_gym._versions import package_versions

    known = t1.episodes_from_results(cfg.out)
    if known:
        print(f"--reuse: {len(known)} columns in {cfg.out}", flush=True)
        header = json.loads((cfg.out / "goals.json").read_text()) if (
            cfg.out / "goals.json").is_file() else {}
        if header.get("versions", package_versions()) != package_versions():
            print(f"--reuse: {cfg.out} was written with other library versions "
                  f"({header.get('versions')}); its episodes are taken as they are", flush=True)
    if cache.is_file():
        cached = t1.episodes_by_job(pickle.loads(cache.read_bytes()))
        print(f"--reuse: {len(cached)} columns in {cache}", flush=True)
        known.update(cached)
    if not known:
        print(f"--reuse: no earlier result in {cfg.out} or {cache}; everything runs", flush=True)
    return known


#: --quick with --profile robust: the whole pipeline on a few episodes.
QUICK_ROBUST = {
    "episodes": 2,
    "tuning_episodes": 2,
    "sweep_radii": (1.0, 1.2),
    "heuristic_gains": (0.5,),
    "lookaheads": (1,),
    "transfer_episodes": 1,
    "chunk": 1,
}


def robust_configs(argv: Sequence[str] | None = None) -> list[t2.RobustConfig]:
    """One ``RobustConfig`` per backend given on the command line ``argv`` (with
    ``--profile robust``); the first backend transfers to ``--transfer`` (legged)."""
    p, a, command, models = _parsed(argv)
    out = []
    for i, loco in enumerate(a.locomotion):
        base: dict[str, object] = dict(QUICK_ROBUST) if a.quick else {}
        for name in ("episodes", "tuning_episodes", "chunk", "transfer_episodes", "eval_seed",
                     "tuning_seed", "pen_ratio", "workers"):
            if getattr(a, name) is not None:
                base[name] = getattr(a, name)
        if a.sweep_radii is not None:
            base["sweep_radii"] = tuple(a.sweep_radii)
        if a.heuristic_gains is not None:
            base["heuristic_gains"] = tuple(a.heuristic_gains)
        transfer = (a.transfer or "legged") if i == 0 else None
        if transfer in ("none", loco):
            transfer = None
        tmodels = {}
        if transfer is not None:
            for kind, stem, label in (("rl", "direct_nav", "RL"), ("raven", "raven_meta", "RAVEN")):
                for src in (loco, transfer):
                    tmodels[f"{label} ({src}-trained)"] = (kind, models / f"{stem}_{src}")
        try:
            cfg = t2.RobustConfig(
                locomotion=loco, out=Path(a.out) / loco / "robust",
                models={"rl": models / f"direct_nav_{loco}",
                        "raven": models / f"raven_meta_{loco}"},
                transfer_locomotion=transfer, transfer_models=tmodels,
                command=command, **base)
        except ValueError as exc:
            p.error(str(exc))
        out.append(cfg)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    signal.signal(signal.SIGTERM, _terminate)
    a = build_parser().parse_args(argv)
    if not (a.ray or a.ray_address):
        return _main(argv)
    from raven_gym.evaluation.distributed import ray_pool
    from raven_gym.results.jobs import shared_pool

    with contextlib.ExitStack() as stack:
        try:
            pool = stack.enter_context(ray_pool(a.ray_address, a.workers))
        except (ImportError, ValueError) as exc:
            raise SystemExit(f"make_results.py: {exc}") from None
        stack.enter_context(shared_pool(pool))
        return _main(argv)


def _main(argv: Sequence[str] | None) -> int:
    if "--motion" in (argv if argv is not None else sys.argv[1:]):
        from raven_gym.results.table3 import make_table3

        for cfg in motion_configs(argv):
            print(f"== {cfg.locomotion} backend, moving obstacles -> {cfg.out}", flush=True)
            make_table3(cfg, log=lambda s: print(s, flush=True))
        return 0
    if "robust" in (argv if argv is not None else sys.argv[1:]):
        a = build_parser().parse_args(argv)
        if a.profile == "robust":
            for cfg in robust_configs(argv):
                print(f"== {cfg.locomotion} backend, robust profile -> {cfg.out}", flush=True)
                cache = Path(a.cache_dir) / f"table2_{cfg.locomotion}.pkl"
                jobs = Path(a.cache_dir) / f"table2_{cfg.locomotion}_jobs.pkl"
                make_table2(cfg, log=lambda s: print(s, flush=True), cache=cache,
                              job_cache=jobs, reuse=a.reuse)
            return 0
    cfgs, args = _configs(argv)
    cache_dir = Path(args.cache_dir)
    for cfg in cfgs:
        print(f"== {cfg.locomotion} backend -> {cfg.out}", flush=True)
        cache = cache_dir / f"table1_{cfg.locomotion}.pkl"
        reuse = _known_columns(cfg, cache) if args.reuse else None
        make_table1(cfg, log=lambda s: print(s, flush=True), cache=cache, reuse=reuse)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
