#!/usr/bin/env python
"""Evaluate navigation methods on the same seeded episodes and print the paper's Table I with
95 % confidence intervals and paired differences against a reference method.

Examples::

    python eval.py                                          # MPC 1.0 m, delays 0 and 0.06 s
    python eval.py --method mpc heuristic --radius 1.0 1.2 --episodes 200 --delay 0 0.06 0.12
    python eval.py --method mpc rl raven --scenario paper --render rerun --png runs/paper.png
    python eval.py --method raven --model models/raven_meta_base --json runs/raven.json

Every method and delay runs the same seeded episodes (episode i is reset with ``--seed + i``),
so columns compare pair by pair. Methods: ``mpc`` (DAVG + cf-MPC with a fixed planning radius,
one column per ``--radius``), ``mpc_command`` (the same planner and MPC sending their
command through ``DirectNav-v0``, held ``--command-decimation`` ticks, optionally the plan's
input ``--lookahead`` MPC steps ahead), ``heuristic`` (radii of obstacles ahead grow with
(speed + c · |yaw rate|) × (delay + lag)), ``rl`` (a trained ``DirectNav-v0`` policy) and
``raven`` (a trained ``RavenMeta-v0`` meta-policy), the last two loaded from ``--model``
directories written by ``train.py``.

Outputs: the tables on stdout; ``--render rerun`` / ``--out FILE.rrd`` a rerun recording of the
first ``--record`` episodes of every column (never a viewer; open it with ``rerun FILE.rrd``);
``--png FILE`` a top-down figure of those episodes, all methods overlaid per delay; ``--json
FILE`` every per-episode result with the seeds, settings and method parameters. Output paths are
checked before anything runs. Ctrl-C (SIGINT) or SIGTERM stops after the current step: the
tables, the recording and the files then hold the finished episodes, and the exit status is
128 + the signal number; a second signal stops at once.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import importlib.util
import json
import math
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent
METHODS = ("mpc", "heuristic", "mpc_command", "rl", "raven")
LEARNED = {"rl": "DirectNav-v0", "raven": "RavenMeta-v0"}


def plural(n: int, word: str) -> str:
    """``"1 episode"``, ``"2 episodes"``."""
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


# ---------------------------------------------------------------------------- argument types
def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def non_negative(text: str) -> float:
    value = _number(text)
    if value < 0.0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def positive(text: str) -> float:
    value = _number(text)
    if value <= 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def _integer(minimum: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {text!r}")
        return value

    parse.__name__ = f"integer >= {minimum}"
    return parse


def confidence(text: str) -> float:
    value = _number(text)
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"must be in (0, 1), got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    from raven_gym.config import OBSTACLE_MOTIONS, PROFILE_NAMES
    from raven_gym.envs.motion import MOTION_SCENARIO_KINDS
    from raven_gym.envs.scenarios import NAMED_SCENARIOS

    p = argparse.ArgumentParser(
        prog="eval.py",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    g = p.add_argument_group("methods")
    g.add_argument("--method", nargs="+", default=["mpc"], choices=METHODS, help="methods")
    g.add_argument(
        "--radius", nargs="+", type=positive, default=[1.0], help="mpc planning radii [m]"
    )
    g.add_argument(
        "--model",
        nargs="+",
        default=None,
        metavar="DIR|METHOD=DIR",
        help="model directories of rl/raven (default: models/direct_nav_<backend> and "
        "models/raven_meta_<backend>, backend from --locomotion, base if not given); with "
        "both methods use rl=DIR raven=DIR",
    )
    _heuristic_and_mpc_arguments(g)
    g = p.add_argument_group("episodes")
    g.add_argument("--episodes", type=_integer(1), default=10, help="episodes per column")
    g.add_argument("--seed", type=_integer(0), default=0, help="episode i uses seed + i")
    g.add_argument(
        "--delay", nargs="+", type=non_negative, default=None,
        help="command delays [s] (default 0 0.06)"
    )
    g.add_argument("--sigma-pos", type=non_negative, default=None,
                   help="position noise std [m] (0)")
    g.add_argument("--sigma-psi", type=non_negative, default=None,
                   help="heading noise std [rad] (0)")
    g.add_argument("--sigma-obs", type=non_negative, default=None,
                   help="obstacle noise std [m] (0)")
    g.add_argument(
        "--profile", default="paper", choices=PROFILE_NAMES,
        help="robust: delay, noise, locomotion response and scenario kind drawn per episode "
        "(RobustProfile; then --delay and --sigma-* are not allowed); paper (default): the "
        "fixed --delay and noise"
    )
    g.add_argument(
        "--scenario", default="random",
        choices=("random", *NAMED_SCENARIOS, *MOTION_SCENARIO_KINDS),
        help="scenario (crossing, head_on, pursuer: moving obstacles, need --obstacle-motion)"
    )
    g.add_argument(
        "--obstacle-motion", default="static", choices=OBSTACLE_MOTIONS,
        help="how the obstacles move (static: the paper)"
    )
    g.add_argument("--max-obstacle-speed", type=positive, default=None,
                   help="largest obstacle speed [m/s] (0.5) with moving obstacles")
    g.add_argument(
        "--locomotion", default=None, help="locomotion backend (env argument; default: env's)"
    )
    g = p.add_argument_group("outputs")
    g.add_argument("--render", default="none", choices=("none", "rerun"), help="recording")
    g.add_argument(
        "--out", default=None, help="rerun recording .rrd (implies --render rerun) "
        "[default with --render rerun: runs/eval.rrd]"
    )  # fmt: skip
    g.add_argument("--png", default=None, help="top-down trajectory figure (.png)")
    g.add_argument("--record", type=_integer(0), default=2, help="recorded episodes per column")
    g.add_argument("--json", default=None, help="raw per-episode results (.json)")
    g.add_argument("--confidence", type=confidence, default=0.95, help="interval confidence")
    g = p.add_argument_group("parallel (optional extra: pip install -e \".[ray]\")")
    g.add_argument("--ray", action="store_true",
                   help="episodes as Ray tasks (chunks of 10 seeds), on a local Ray or the "
                   "cluster of --ray-address / RAY_ADDRESS; results in seed order, equal to "
                   "a serial run; the recorded episodes (--record) run here")
    g.add_argument("--ray-address", default=None, metavar="HOST:PORT",
                   help="the Ray cluster to join (implies --ray)")
    g.add_argument("--workers", type=_integer(1), default=None,
                   help="Ray pool processes (default: one per CPU of the cluster)")
    return p


def _heuristic_and_mpc_arguments(g: Any) -> None:
    """The ``--heuristic-*`` options (their defaults are :class:`InflationHeuristic`'s; ``None``,
    "off", is 0 on the command line) and the MPC variants' options."""
    from raven_gym.baselines import InflationHeuristic

    h = {f.name: f.default for f in dataclasses.fields(InflationHeuristic)}
    h0 = {k: 0.0 if v is None else v for k, v in h.items()}
    g.add_argument("--heuristic-base", type=positive, default=h["r_base"],
                   help="heuristic r_base [m]")
    g.add_argument("--heuristic-gain", type=non_negative, default=h["gain"],
                   help="heuristic gain k")
    g.add_argument("--heuristic-lag", type=non_negative, default=h["lag"],
                   help="heuristic lag [s]")
    g.add_argument("--heuristic-cap", type=positive, default=h["r_cap"], help="heuristic r_cap [m]")
    g.add_argument("--heuristic-delay", type=non_negative, default=h["delay"],
                   help="heuristic: the command delay [s] to assume (default: the env's "
                        "actual delay; RAVEN's imitation teachers assume a fixed one)")
    g.add_argument("--heuristic-turn-lever", type=non_negative, default=h["turn_lever"],
                   help="heuristic yaw-rate lever c [m] (0: speed only)")
    g.add_argument("--heuristic-reach", type=non_negative, default=h0["reach"],
                   help="heuristic: inflate only obstacles ahead within this distance [m] "
                        "(0: every obstacle ahead)")
    g.add_argument("--heuristic-reach-ramp", type=non_negative, default=h["reach_ramp"],
                   help="heuristic: width [m] of a linear fade of the growth around the reach "
                        "(0: a step)")
    g.add_argument("--heuristic-keep-gaps", type=non_negative, default=h0["keep_gaps"],
                   help="heuristic: keep the gap topology of this fixed radius r_0 [m]: a gap "
                        "between two obstacles that r_0 leaves open stays open, one it closes "
                        "stays closed (0: off)")
    g.add_argument("--heuristic-gap-margin", type=non_negative, default=h["gap_margin"],
                   help="heuristic: clearance [m] kept on either side of a gap's threshold")
    g.add_argument("--mpc-lookahead", type=_integer(0), default=0,
                   help="mpc: send the plan's input this many MPC steps ahead "
                        "(MpcConfig.command_lookahead; 0: the first move, the paper's MPC)")
    g.add_argument("--no-prediction", action="store_true",
                   help="mpc: plan as if moving obstacles stood still (the ablation of the "
                        "constant-velocity prediction; MpcConfig.predict_obstacles)")
    g.add_argument("--lookahead", type=_integer(0), default=0,
                   help="mpc_command: send the plan's input this many MPC steps ahead (0: the "
                        "first move)")
    g.add_argument("--command-decimation", type=_integer(1), default=1,
                   help="mpc_command: control ticks each command is held (DirectNav-v0's "
                        "decimation)")
    g.add_argument(
        "--reference",
        choices=METHODS,
        default=None,
        help="method the paired differences are taken against (default: the first --method; "
        "for mpc its first --radius)",
    )


def _check_output(parser: argparse.ArgumentParser, option: str, path: str, suffix: str) -> Path:
    """Fail now (usage error naming ``option``) unless ``path`` can be written later: not a
    directory, the right suffix, and a parent folder that exists or can be made and in which a
    file can be created (probed by creating it; a file that did not exist is removed again)."""
    out = Path(path)
    if out.suffix.lower() != suffix:
        parser.error(f"{option} must name a {suffix} file, got {path!r}")
    if out.is_dir():
        parser.error(f"{option} {path!r} is a directory; give a file name")
    existed = out.exists()
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with open(out, "a"):
            pass
    except OSError as exc:
        parser.error(f"{option} {path!r} cannot be written: {exc.strerror or exc}")
    if not existed:
        out.unlink()
    return out


def parse_args(argv: Sequence[str] | None = None) -> tuple[argparse.Namespace, Any]:
    """Parse and check the command line; returns (arguments, parser). Every check that needs
    no environment happens here (usage errors exit with status 2)."""
    p = build_parser()
    a = p.parse_args(argv)
    sigmas = (("--sigma-pos", a.sigma_pos), ("--sigma-psi", a.sigma_psi),
              ("--sigma-obs", a.sigma_obs))
    if a.profile != "paper":
        given = [o for o, v in (("--delay", a.delay), *sigmas) if v is not None]
        if given:
            p.error(f"--profile {a.profile} draws the delay and the noise per episode; "
                    f"{', '.join(given)} cannot be given with it")
        a.delay = [a.profile]
    elif a.delay is None:
        a.delay = [0.0, 0.06]
    a.sigma_pos, a.sigma_psi, a.sigma_obs = (0.0 if v is None else v for _, v in sigmas)
    for option, values in (("--method", a.method), ("--delay", a.delay), ("--radius", a.radius)):
        twice = sorted({str(v) for v in values if values.count(v) > 1})
        if twice:
            p.error(f"{option} lists {', '.join(twice)} more than once")
    if a.heuristic_cap < a.heuristic_base:
        p.error(
            f"--heuristic-cap ({a.heuristic_cap}) must be >= --heuristic-base ({a.heuristic_base})"
        )
    if a.reference is not None and a.reference not in a.method:
        p.error(f"--reference {a.reference} is not among --method {' '.join(a.method)}")
    a.models = _model_dirs(p, a)
    a.record_rrd = a.render == "rerun" or a.out is not None
    if a.record_rrd and a.out is None:
        a.out = "runs/eval.rrd"
    needs = [("--png", "matplotlib")] if a.png is not None else []
    if a.record_rrd:
        needs += [("--render rerun", "rerun"), ("--render rerun", "rerun_loader_mjcf")]
    for option, module in needs:
        if importlib.util.find_spec(module) is None:
            p.error(f"{option} needs {module}, which is not installed: pip install -e '.[viz]'")
    outputs = [("--out", a.out, ".rrd"), ("--png", a.png, ".png"), ("--json", a.json, ".json")]
    outputs = [(o, v, s) for o, v, s in outputs if v is not None]
    seen: dict[Path, str] = {}
    for option, value, suffix in outputs:
        resolved = Path(value).resolve()
        if resolved in seen:
            p.error(f"{option} and {seen[resolved]} name the same file {value!r}")
        seen[resolved] = option
        _check_output(p, option, value, suffix)
    return a, p


def _model_dirs(p: argparse.ArgumentParser, a: argparse.Namespace) -> dict[str, Path]:
    learned = [m for m in a.method if m in LEARNED]
    models: dict[str, Path] = {}
    for item in a.model or []:
        key, sep, value = item.partition("=")
        if sep:
            if key not in LEARNED:
                p.error(f"--model {item!r}: METHOD must be one of {tuple(LEARNED)}")
            models[key] = Path(value)
        elif len(learned) == 1:
            models[learned[0]] = Path(item)
        else:
            p.error(
                f"--model {item!r} is ambiguous with --method {' '.join(a.method)}; use "
                "--model rl=DIR raven=DIR"
            )
    unused = sorted(set(models) - set(learned))
    if unused:
        p.error(f"--model gives a model for {', '.join(unused)}, which --method does not list")
    from raven_gym.evaluation.methods import default_model_dir

    for m in learned:  # relative to the repository root; shown relative when run from there
        rel = default_model_dir(m, a.locomotion)  # models/<env>_<backend>
        models.setdefault(m, Path(rel) if Path.cwd() == ROOT else ROOT / rel)
    return models


def make_methods(p: argparse.ArgumentParser, a: argparse.Namespace) -> list[tuple[str, Any]]:
    """(``--method`` name, method object) in column order (usage error when a learned model
    is missing or cannot be loaded)."""
    from raven_gym.evaluation.methods import (
        FixedRadiusMpc,
        InflationHeuristic,
        LearnedMethodUnavailable,
        LearnedPolicy,
        MpcCommand,
    )

    methods: list[tuple[str, Any]] = []
    for name in a.method:
        if name == "mpc":
            try:
                methods += [(name, FixedRadiusMpc(radius=r, lookahead=a.mpc_lookahead,
                                                  predict=not a.no_prediction))
                            for r in a.radius]
            except ValueError as exc:
                p.error(f"--mpc-lookahead: {exc}")
        elif name == "mpc_command":
            try:
                methods += [(name, MpcCommand(radius=r, lookahead=a.lookahead,
                                              decimation=a.command_decimation))
                            for r in a.radius]
            except ValueError as exc:
                p.error(f"--lookahead: {exc}")
        elif name == "heuristic":
            methods.append(
                (
                    name,
                    InflationHeuristic(
                        r_base=a.heuristic_base,
                        gain=a.heuristic_gain,
                        lag=a.heuristic_lag,
                        r_cap=a.heuristic_cap,
                        delay=a.heuristic_delay,
                        turn_lever=a.heuristic_turn_lever,
                        reach=a.heuristic_reach or None,
                        reach_ramp=a.heuristic_reach_ramp,
                        keep_gaps=a.heuristic_keep_gaps or None,
                        gap_margin=a.heuristic_gap_margin,
                    ),
                )
            )
        else:
            try:
                methods.append((name, LearnedPolicy(a.models[name], LEARNED[name])))
            except (FileNotFoundError, LearnedMethodUnavailable, ValueError) as exc:
                p.error(f"--method {name}: {exc}")
    return methods


class StopFlag:
    """SIGINT/SIGTERM handler: the first signal asks the evaluation to stop after the current
    step (the runner polls the flag); a second one raises ``KeyboardInterrupt`` at once."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def install(self) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._previous[sig] = signal.signal(sig, self._handle)

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()

    def _handle(self, signum: int, frame: Any) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum

    def __call__(self) -> bool:
        return self.signum is not None


def _reference_labels(ev: Any, ref_method: Any) -> dict[str, str]:
    return {c.label: ev.column(ref_method, c.delay).label for c in ev.columns}


def write_json(path: Path, a: argparse.Namespace, ev: Any, refs: dict[str, str], status: str):
    import raven_gym
    from raven_gym.evaluation.stats import column_intervals, paired_differences
    from raven_gym.metrics import summarize

    by_label = {c.label: c for c in ev.columns}
    columns = []
    for c in ev.columns:
        ref = by_label[refs[c.label]]
        columns.append(
            {
                "label": c.label,
                "key": c.key,
                "method": c.method.name,
                "delay": c.delay,
                "env_id": c.method.env_id,
                "env_kwargs": c.env_kwargs,
                "n_finished": len(c.results),
                "summary": summarize(c.metrics),
                "intervals": {
                    k: v.as_dict() for k, v in column_intervals(c.results, a.confidence).items()
                },
                "paired_reference": ref.label,
                "paired_differences": {
                    k: v.as_dict()
                    for k, v in paired_differences(c.results, ref.results, a.confidence).items()
                },
                "episodes": [r.as_dict() for r in c.results],
            }
        )
    args = {k: v for k, v in vars(a).items() if k not in ("models", "record_rrd")}
    data = {
        "raven_gym_version": raven_gym.__version__,
        "command": [Path(sys.argv[0]).name, *sys.argv[1:]],
        "status": status,
        "args": args,
        "models": a.models,
        "seeds": ev.seeds,
        "confidence": a.confidence,
        "finished_episodes": ev.finished_episodes,
        "total_episodes": ev.total_episodes,
        "env_kwargs": ev.env_kwargs,
        "methods": {m.name: {"env_id": m.env_id, **m.params()} for m in ev.methods},
        "columns": columns,
    }
    from raven_gym.evaluation.records import jsonable

    path.write_text(json.dumps(jsonable(data), indent=1, allow_nan=False) + "\n")


def write_png(path: Path, a: argparse.Namespace, ev: Any, traces: dict[str, list]) -> bool:
    from raven_gym.viz.figures import plot_episode_grid

    panels: dict[str, dict[str, Any]] = {}
    for d in ev.delays:
        for i in range(max(1, a.record)):
            panel = {}
            for m in ev.methods:
                col = ev.column(m, d)
                got = traces.get(col.label, [])
                if i < len(got):
                    panel[m.name] = got[i]
            if panel:
                seed = next(iter(panel.values())).seed
                panels[f"{a.scenario} scenario, delay {d:g} s, seed {seed}"] = panel
    if not panels:
        return False
    plot_episode_grid(panels, path, ncols=len(ev.delays))
    return True


def main(argv: Sequence[str] | None = None) -> int:
    """Run eval.py; returns the exit status (0, or 128 + signal number when interrupted)."""
    stop = StopFlag()
    stop.install()  # from the start, so that a signal while envs are built is also clean
    try:
        return _main(argv, stop)
    except KeyboardInterrupt:  # a further signal while the results were being written
        print("\nstopped", file=sys.stderr)
        return 128 + int(stop.signum or signal.SIGINT)
    finally:
        stop.restore()


def _main(argv: Sequence[str] | None, stop: StopFlag) -> int:
    a, parser = parse_args(argv)
    named = make_methods(parser, a)
    ev = _evaluation(parser, a, [m for _, m in named])
    ref_name = a.reference or a.method[0]
    ref_method = next(m for n, m in named if n == ref_name)
    refs = _reference_labels(ev, ref_method)
    tracer, hard_stop = _run(a, ev, stop)
    signum = stop.signum if stop.signum is not None else signal.SIGINT
    status = "complete"
    if ev.interrupted:
        status = f"interrupted by {signal.Signals(signum).name}"
    _print_tables(a, ev, refs, ref_method.name, status, hard_stop)
    if a.json is not None:
        write_json(Path(a.json), a, ev, refs, status)
        print(
            f"\nresults: {a.json} ({plural(ev.finished_episodes, 'episode')}, seeds, settings "
            "and method parameters)"
        )
    if a.record_rrd:
        print(f"rerun recording: {a.out}  (open with: rerun {a.out})")
    if tracer is not None:
        if write_png(Path(a.png), a, ev, tracer.traces):
            print(f"trajectory figure: {a.png}")
        else:
            print(f"trajectory figure: not written ({a.png}): no episode finished")
    return 128 + int(signum) if ev.interrupted else 0


def _evaluation(parser: argparse.ArgumentParser, a: argparse.Namespace, methods: list) -> Any:
    """The evaluation of ``methods`` with every column's env made now (a bad setting is a
    usage error before the first episode)."""
    from raven_gym.evaluation.runner import Evaluation, setting_env_kwargs

    extra = {} if a.locomotion is None else {"locomotion": a.locomotion}
    if a.obstacle_motion != "static":
        extra["obstacle_motion"] = a.obstacle_motion
    if a.max_obstacle_speed is not None:
        extra["max_obstacle_speed"] = a.max_obstacle_speed
    try:
        if a.profile == "paper":
            shared = setting_env_kwargs(a.scenario, (a.sigma_pos, a.sigma_psi, a.sigma_obs),
                                        **extra)
        else:  # the column adds profile=...
            shared = {"scenario": a.scenario, **extra}
        ev = Evaluation(methods, a.delay, episodes=a.episodes, seed=a.seed, env_kwargs=shared)
        ev.make_envs()
    except ValueError as exc:
        parser.error(f"invalid environment setting: {exc}")
    return ev


def _run(a: argparse.Namespace, ev: Any, stop: StopFlag) -> tuple[Any, bool]:
    """Every episode, with the trace observer (``--png``), the recording (``--render``) and
    a progress bar; returns the tracer and whether a second signal stopped it at once. The
    recording is closed and the envs are closed whatever happens."""
    from raven_gym.evaluation.runner import TraceObserver

    observers: list[Any] = []
    tracer = None
    if a.png is not None:
        tracer = TraceObserver(max(1, a.record))
        observers.append(tracer)
    recorder = None
    hard_stop = False
    try:
        if a.record_rrd:
            from raven_gym.viz.rerun_viz import EpisodeRecorder, RecordingObserver

            recorder = EpisodeRecorder(a.out)
            observers.append(RecordingObserver(recorder, a.record))
        try:
            from tqdm import tqdm

            bar = tqdm(total=ev.total_episodes, desc="episodes", unit="ep", file=sys.stderr)
        except ImportError:
            bar = None
        try:
            if a.ray or a.ray_address:
                _run_on_ray(a, ev, observers, stop, bar)
            else:
                ev.run(observers=observers, stop=stop, progress=bar)
        except KeyboardInterrupt:
            ev.interrupted = hard_stop = True
        finally:
            if bar is not None:
                bar.close()
    except KeyboardInterrupt:
        ev.interrupted = hard_stop = True
    finally:
        if recorder is not None:
            recorder.close()
        ev.close()
    return tracer, hard_stop


def _run_on_ray(a: argparse.Namespace, ev: Any, observers: list, stop: StopFlag, bar: Any
                ) -> None:
    """Every column's episodes on a Ray pool, the recorded ones (``--record``, when a
    recording or figure asks for them) here with the observers."""
    from raven_gym.evaluation.distributed import ray_pool, run_evaluation

    local = a.record if observers else 0
    with contextlib.ExitStack() as stack:
        try:
            pool = stack.enter_context(ray_pool(a.ray_address, a.workers))
        except (ImportError, ValueError) as exc:
            raise SystemExit(f"eval.py: {exc}") from None
        run_evaluation(ev, pool, observers=observers, local_episodes=local, progress=bar,
                       stop=stop)


def _print_tables(a: argparse.Namespace, ev: Any, refs: dict[str, str], ref_name: str,
                  status: str, hard_stop: bool) -> None:
    """The settings line, the interruption note, the table and the paired differences."""
    from raven_gym.evaluation.formatting import format_ci_table, format_paired_table

    noise = "no noise"
    if a.profile != "paper":
        noise = f"profile {a.profile} (delay, noise and locomotion drawn per episode)"
    elif a.sigma_pos or a.sigma_psi or a.sigma_obs:
        noise = f"noise σ_pos={a.sigma_pos} m, σ_ψ={a.sigma_psi} rad, σ_obs={a.sigma_obs} m"
    last = a.seed + a.episodes - 1
    seeds = f"seed {a.seed}" if a.episodes == 1 else f"seeds {a.seed}..{last}"
    print(
        f"\nScenario: {a.scenario}, {plural(a.episodes, 'episode')} per column ({seeds}), "
        f"{noise}, {a.confidence:.0%} confidence intervals"
    )
    if ev.interrupted:
        print(
            f"{status}{' (second signal: stopped at once)' if hard_stop else ''}: "
            f"{ev.finished_episodes} of {plural(ev.total_episodes, 'episode')} finished; the "
            "tables show the finished episodes"
        )
    done = {c.label: c.results for c in ev.columns if c.results}
    if not done:
        print("\nNo episode finished.")
        return
    print("\n" + format_ci_table(done, a.confidence))
    paired = format_paired_table(
        done, {k: v for k, v in refs.items() if k in done and v in done}, a.confidence
    )
    if paired:
        print(f"\nPaired differences against {ref_name} (same seeds and delay):\n")
        print(paired)


if __name__ == "__main__":
    raise SystemExit(main())
