#!/usr/bin/env python
"""Train a policy on RavenMeta-v0 (default) or DirectNav-v0 with the asymmetric actor-critic.

    python train.py --algo ppo                                  # RavenMeta-v0, project defaults
    python train.py --env DirectNav-v0 --timesteps 2000000 --out runs/direct_nav
    python train.py --config my.json --delay 0 0.12 --sigma-pos 0.03
    python train.py --resume runs/direct_nav --timesteps 4000000   # continue to 4M steps
    python train.py --config raven_gym/training/configs/RavenMeta-v0-reach-gaps-set.json \
        --teacher-kwargs '{"r_base": 1.0}' --timesteps 0   # the recipe with another teacher
    python train.py --config dagger32.json --imitation-from runs/dagger24/imitation_data.pkl \
        --timesteps 0 --out runs/dagger32    # 8 more DAgger rounds on a kept warm start

Defaults come from raven_gym/training/configs/<env>.json; --config FILE overrides them (any
subset of the TrainConfig fields), the flags override both. Outputs in --out (see
raven_gym.training.runner): model.zip, vecnormalize.pkl, config.json, eval.json, train.rrd,
curves.png, README.md, checkpoint/.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path
from typing import Any

from raven_gym.cluster import connect
from raven_gym.training import ALGOS, ENV_IDS, TrainConfig, default_config, load_config, merge
from raven_gym.training.imitation import make_teacher
from raven_gym.training.runner import CONFIG_FILE, train
from raven_gym.training.vec_env import VEC_ENV_KINDS


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    p.add_argument("--algo", choices=sorted(ALGOS), default=None, help="algorithm (default ppo)")
    p.add_argument("--env", choices=ENV_IDS, default=None,
                   help="environment (default RavenMeta-v0)")
    p.add_argument("--timesteps", type=int, default=None, help="total env steps")
    p.add_argument("--n-envs", type=int, default=None, help="parallel environments")
    p.add_argument("--vec-env", choices=VEC_ENV_KINDS, default=None, help="vectorisation")
    p.add_argument("--n-workers", type=int, default=None, help="worker processes (sharded)")
    p.add_argument("--seed", type=int, default=None, help="seed (algorithm and envs)")
    p.add_argument("--ray-address", default=None, metavar="HOST:PORT",
                   help="with --vec-env ray: the Ray cluster to join (default: RAY_ADDRESS, "
                        "else a local Ray); allowed with --resume")
    p.add_argument("--config", default=None, help="JSON file overriding the shipped config")
    p.add_argument("--out", default=None,
                   help="output directory (default runs/<env>_<algo>_s<seed>)")
    p.add_argument("--resume", default=None, metavar="DIR",
                   help="continue the run in DIR (optionally with a larger --timesteps); "
                        "other flags may repeat the saved run's values, and a flag that "
                        "would change one is refused, naming the field")
    p.add_argument("--init-from", default=None, metavar="DIR",
                   help="start a fresh run from the policy and normaliser saved in DIR "
                        "(e.g. the same env on another backend)")
    p.add_argument("--keep-imitation-state", action="store_true",
                   help="keep the imitation warm start's dataset and state as "
                        "DIR/imitation_data.pkl, so that a later run can add DAgger rounds")
    p.add_argument("--imitation-from", default=None, metavar="FILE",
                   help="continue the imitation state FILE (another run's imitation_data.pkl) "
                        "instead of starting the warm start afresh: same config, as many or "
                        "more dagger_rounds")
    p.add_argument("--imitation-workers", type=int, default=None, metavar="N",
                   help="processes for the imitation warm start's rollouts (imitation.workers; "
                        "the same dataset as 1, bit for bit; allowed with --resume)")
    p.add_argument("--dagger-rounds", type=int, default=None, metavar="N",
                   help="DAgger rounds after the imitation warm start's first fit "
                        "(imitation.dagger_rounds)")
    p.add_argument("--teacher-kwargs", default=None, metavar="JSON",
                   help="merged into the config's imitation.teacher_kwargs, e.g. "
                        "'{\"r_base\": 1.0}' (the same recipe with another teacher)")
    p.add_argument("--eval-every", type=int, default=None, help="env steps between evaluations")
    p.add_argument("--eval-episodes", type=int, default=None, help="episodes per evaluation")
    p.add_argument("--checkpoint-every", type=int, default=None,
                   help="env steps between checkpoints")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    env = p.add_argument_group("environment (passed to gymnasium.make)")
    env.add_argument("--delay", type=float, nargs="+", default=None, metavar="S",
                     help="command delay [s]: one value, or LO HI sampled per episode")
    env.add_argument("--state-delay", type=float, nargs="+", default=None, metavar="S",
                     help="state-estimate delay [s]: one value or LO HI")
    env.add_argument("--sigma-pos", type=float, default=None, help="position noise sigma [m]")
    env.add_argument("--sigma-psi", type=float, default=None, help="heading noise sigma [rad]")
    env.add_argument("--sigma-obs", type=float, default=None, help="obstacle noise sigma [m]")
    env.add_argument("--num-obstacles", type=int, default=None, help="obstacles K")
    env.add_argument("--locomotion", default=None, help="locomotion backend (base, legged, ...)")
    env.add_argument("--env-kwargs", default=None, metavar="JSON",
                     help='more env keyword arguments as JSON, e.g. \'{"decimation": 2}\'')
    return p.parse_args(argv)


def _range(name: str, values: list[float] | None) -> Any:
    if values is None:
        return None
    if len(values) == 1:
        return values[0]
    if len(values) == 2:
        return (values[0], values[1])
    raise ValueError(f"{name} takes one value or LO HI, got {values}")


def json_object(flag: str, text: str) -> dict[str, Any]:
    """``text`` parsed as a JSON object; ValueError naming ``flag`` otherwise."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{flag} must be a JSON object, got {text!r}: {exc}") from None
    if not isinstance(value, dict):
        raise ValueError(f"{flag} must be a JSON object, got {text!r}")
    return value


def env_overrides(args: argparse.Namespace) -> dict[str, Any]:
    kw: dict[str, Any] = {}
    if args.env_kwargs is not None:
        kw.update(json_object("--env-kwargs", args.env_kwargs))
    for key, value in (
        ("delay", _range("--delay", args.delay)),
        ("state_delay", _range("--state-delay", args.state_delay)),
        ("sigma_pos", args.sigma_pos),
        ("sigma_psi", args.sigma_psi),
        ("sigma_obs", args.sigma_obs),
        ("num_obstacles", args.num_obstacles),
        ("locomotion", args.locomotion),
    ):
        if value is not None:
            kw[key] = value
    return kw


def check_resume_flags(args: argparse.Namespace, saved: TrainConfig, run: Path) -> None:
    """Flags given with ``--resume`` must describe the saved run: each is applied to the saved
    config (``--config`` is loaded as for a fresh run) and the result must equal it, apart from
    ``--timesteps`` and ``--imitation-workers``. ValueError listing every field a flag would
    change, with both values."""
    if args.out is not None and Path(args.out).resolve() != run.resolve():
        raise ValueError(f"--out {args.out!r} contradicts --resume {str(run)!r} (the run "
                         f"continues in its own directory)")
    for flag, value in (("--imitation-from", args.imitation_from),
                        ("--keep-imitation-state", args.keep_imitation_state)):
        if value:
            raise ValueError(f"{flag} starts a warm start; it cannot be given with --resume")
    wanted = build_config(args, base=None if args.config is not None else saved)
    ignore = {"total_timesteps"}  # --ray-address is not in the config: free as well
    theirs = {k: v for k, v in _plain(saved.to_dict()).items() if k not in ignore}
    ours = {k: v for k, v in _plain(wanted.to_dict()).items() if k not in ignore}
    for spec in (theirs, ours):
        if spec.get("imitation"):
            spec["imitation"] = {k: v for k, v in spec["imitation"].items() if k != "workers"}
    changes = _differences(theirs, ours)
    if changes:
        raise ValueError(
            f"--resume {str(run)!r} continues the saved config; the flags given would change "
            f"{'; '.join(changes)} (only --timesteps and --imitation-workers may differ; "
            f"start a new run with --out to change the others)")


def _plain(value: Any) -> Any:
    """JSON round trip: tuples become lists, so that saved and given values compare."""
    return json.loads(json.dumps(value))


def _differences(a: Any, b: Any, path: str = "") -> list[str]:
    """``"field: saved -> given"`` for every leaf where two plain configs differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        out: list[str] = []
        for key in sorted(set(a) | set(b), key=str):
            sub = f"{path}.{key}" if path else str(key)
            out += _differences(a.get(key), b.get(key), sub)
        return out
    return [] if a == b else [f"{path}: {json.dumps(a)} -> {json.dumps(b)}"]


def build_config(args: argparse.Namespace, base: TrainConfig | None = None) -> TrainConfig:
    """The run's config from the command line: ``--config`` (or the shipped default of
    ``--env``) with the other flags applied; ``base`` instead of either (``--resume``: the
    saved config the flags must agree with)."""
    if base is not None:
        cfg = base
        if args.env is not None and cfg.env_id != args.env:
            cfg = cfg.replace(env_id=args.env)
    elif args.config is not None:
        cfg = load_config(args.config, None if args.env is None else default_config(args.env))
        if args.env is not None and cfg.env_id != args.env:
            raise ValueError(f"--env {args.env} contradicts env_id {cfg.env_id!r} in --config")
    else:
        cfg = default_config(args.env or TrainConfig.env_id)
    changes: dict[str, Any] = {}
    for field, value in (
        ("algo", args.algo),
        ("total_timesteps", args.timesteps),
        ("n_envs", args.n_envs),
        ("vec_env", args.vec_env),
        ("n_workers", args.n_workers),
        ("seed", args.seed),
        ("eval_every", args.eval_every),
        ("eval_episodes", args.eval_episodes),
        ("checkpoint_every", args.checkpoint_every),
        ("init_from", args.init_from),
    ):
        if value is not None:
            changes[field] = value
    env_kw = env_overrides(args)
    if env_kw:
        changes["env_kwargs"] = env_kw
    cfg = merge(cfg, changes, source="command line")
    cfg = with_imitation_workers(cfg, args.imitation_workers)
    cfg = with_imitation(cfg, "--dagger-rounds", dagger_rounds=args.dagger_rounds)
    return with_teacher_kwargs(cfg, args.teacher_kwargs)


def with_imitation(cfg: TrainConfig, flag: str, **changes: Any) -> TrainConfig:
    """``cfg`` with the keys ``changes`` of its imitation spec replaced (checked by
    ``TrainConfig``; a ``None`` value, a flag not given, changes nothing); ValueError naming
    ``flag`` without an imitation warm start."""
    changes = {k: v for k, v in changes.items() if v is not None}
    if not changes:
        return cfg
    if not cfg.imitation:
        raise ValueError(f"{flag} needs a config with an imitation warm start")
    return cfg.replace(imitation={**cfg.imitation, **changes})


def with_teacher_kwargs(cfg: TrainConfig, text: str | None) -> TrainConfig:
    """``cfg`` with the JSON object ``text`` merged into ``imitation.teacher_kwargs`` (``None``:
    unchanged); the teacher is built once here, so an unknown or bad argument is a ValueError
    now rather than after the env is made."""
    if text is None:
        return cfg
    extra = json_object("--teacher-kwargs", text)
    kwargs = {**(cfg.imitation or {}).get("teacher_kwargs", {}), **extra}
    cfg = with_imitation(cfg, "--teacher-kwargs", teacher_kwargs=kwargs)
    try:
        make_teacher(cfg.imitation)
    except ValueError as exc:
        raise ValueError(f"--teacher-kwargs {text}: {exc}") from None
    return cfg


def with_imitation_workers(cfg: TrainConfig, workers: int | None) -> TrainConfig:
    """``cfg`` with ``imitation.workers`` set (``None``: unchanged); ValueError without an
    imitation warm start or for a bad count."""
    return with_imitation(cfg, "--imitation-workers", workers=workers)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    command = shlex.join(["python", "train.py", *(sys.argv[1:] if argv is None else argv)])
    if args.resume is not None:
        run = Path(args.resume)
        cfg_path = run / CONFIG_FILE
        if not cfg_path.exists():
            raise SystemExit(f"--resume {args.resume!r}: {cfg_path} does not exist")
        saved = json.loads(cfg_path.read_text())
        saved.pop("meta", None)
        cfg = TrainConfig.from_dict(saved, source=str(cfg_path))
        try:
            check_resume_flags(args, cfg, run)
        except ValueError as exc:
            raise SystemExit(f"train.py: {exc}") from None
        if args.timesteps is not None:
            cfg = cfg.replace(total_timesteps=args.timesteps)
        try:
            cfg = with_imitation_workers(cfg, args.imitation_workers)
        except ValueError as exc:
            raise SystemExit(f"train.py: {exc}") from None
        out = run
    else:
        try:
            cfg = build_config(args)
        except ValueError as exc:
            raise SystemExit(f"train.py: {exc}") from None
        out = Path(args.out or f"runs/{cfg.env_id}_{cfg.algo}_s{cfg.seed}")
    if cfg.vec_env == "ray" or args.ray_address:
        try:
            connect(args.ray_address, feature="--vec-env ray")
        except (ImportError, ValueError) as exc:
            raise SystemExit(f"train.py: {exc}") from None
    train(cfg, out, resume=args.resume is not None, command=command,
          progress_bar=not args.no_progress, imitation_from=args.imitation_from,
          keep_imitation_state=args.keep_imitation_state)
    print(f"saved to {out}")


if __name__ == "__main__":
    main()
