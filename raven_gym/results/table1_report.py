"""Artifacts of a Table I run (:func:`raven_gym.results.table1.run_table1`): raw per-episode
JSON, the Markdown section (tables with 95 % intervals, paired differences, the tuning sweeps,
the goals) and the figures.

Files written to ``config.out``:

* ``tuning.json`` — every tuning candidate's episodes and the two selections;
* ``table_no_noise.json``, ``table_noise.json`` — every column's episodes, intervals and paired
  differences against MPC 1.0 m;
* ``curve.json`` — the fixed-radius curve on the evaluation seeds;
* ``goals.json`` — the goal checks;
* ``table1.md`` — the section itself, linking the figures below;
* ``paper_scenario.png`` — the paper scenario at the tuning delay, every method's trajectory and
  the adaptive methods' planning circles over time (no noise and with noise);
* ``tradeoff_<delay>s.png`` — mean path length against mean max penetration: the fixed-radius
  curve and every method's point;
* ``curves_<rl|raven>.png`` — the learning curves copied from the model directories.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from raven_gym._versions import __version__, package_versions
from raven_gym.evaluation.formatting import format_ci_table, format_paired_table, markdown
from raven_gym.evaluation.records import dump_json
from raven_gym.evaluation.runner import Column, EpisodeResult, TraceObserver, run_column
from raven_gym.evaluation.stats import column_intervals, paired_differences
from raven_gym.metrics import summarize
from raven_gym.planning.gaps import GAP_MARGIN
from raven_gym.results.goals import BARS, REFERENCE, GoalCheck, Summary, check_goals
from raven_gym.results.jobs import Job
from raven_gym.results.table1 import (
    Table1Config,
    Table1Result,
    copy_learning_curves,
    run_table1,
)


def _slug(setting: str) -> str:
    return setting.replace(" ", "_")


def _seed_range(seed: int, n: int) -> str:
    return f"{seed}..{seed + n - 1}"


def _column_record(
    label: str,
    delay: float,
    results: Sequence[EpisodeResult],
    reference: Sequence[EpisodeResult] | None,
    confidence: float,
) -> dict[str, Any]:
    rec: dict[str, Any] = {
        "label": label,
        "delay": delay,
        "n": len(results),
        "summary": summarize([r.metrics for r in results]),
        "intervals": {k: v.as_dict() for k, v in column_intervals(results, confidence).items()},
    }
    if reference is not None:
        rec["paired_reference"] = REFERENCE
        rec["paired_differences"] = {
            k: v.as_dict() for k, v in paired_differences(results, reference, confidence).items()
        }
    rec["episodes"] = [r.as_dict() for r in results]
    return rec


def _header(result: Table1Result) -> dict[str, Any]:
    cfg = result.config
    return {
        "raven_gym_version": __version__,
        "versions": package_versions(),
        "command": cfg.command,
        "locomotion": cfg.locomotion,
        "eval_seeds": _seed_range(cfg.eval_seed, cfg.episodes),
        "tuning_seeds": _seed_range(cfg.tuning_seed, cfg.tuning_episodes),
        "confidence": cfg.confidence,
        "settings": cfg.settings(),
    }


def write_json(result: Table1Result) -> list[Path]:
    cfg = result.config
    out = cfg.out
    files = []
    tuning = {
        **_header(result),
        "setting": {**cfg.settings()["noise"], "delay": cfg.tuning_delay},
        "heuristic": {"turn_lever": cfg.heuristic_turn_lever, "reach": cfg.heuristic_reach,
                      "reach_ramp": cfg.heuristic_reach_ramp,
                      "keep_gaps": cfg.heuristic_keep_gaps},
        "selection_rule": {
            "pen_ratio": cfg.pen_ratio,
            "min_success": BARS.success,
            "max_fall": BARS.fall,
            "objective": "shortest mean path length among admissible candidates",
        },
        "best_radius": {
            "value": result.radius.value,
            "reason": result.radius.reason,
            "admissible": result.radius.admissible,
        },
        "heuristic_gain": {
            "value": result.gain.value,
            "reason": result.gain.reason,
            "admissible": result.gain.admissible,
        },
        "radii": {
            f"{r:g}": _column_record(f"MPC {r:g} m", cfg.tuning_delay, v, None, cfg.confidence)
            for r, v in result.tuning_radii.items()
        },
        "gains": {
            f"{k:g}": _column_record(
                f"Heuristic k={k:g}", cfg.tuning_delay, v, None, cfg.confidence
            )
            for k, v in result.tuning_gains.items()
        },
    }
    files.append(dump_json(out / "tuning.json", tuning))
    for setting in cfg.settings():
        cols = []
        for (s, d), methods in result.table.items():
            if s != setting:
                continue
            ref = methods.get(REFERENCE)
            for label, res in methods.items():
                cols.append(_column_record(label, d, res, ref, cfg.confidence))
        data = {
            **_header(result),
            "setting": setting,
            "methods": [m.as_dict() for m in result.methods],
            "columns": cols,
        }
        files.append(dump_json(out / f"table_{_slug(setting)}.json", data))
    curve = {
        **_header(result),
        "curves": [
            {
                "setting": s,
                "delay": d,
                "radii": {
                    f"{r:g}": _column_record(f"MPC {r:g} m", d, v, None, cfg.confidence)
                    for r, v in sorted(radii.items())
                },
            }
            for (s, d), radii in result.curves.items()
        ],
    }
    files.append(dump_json(out / "curve.json", curve))
    goals = {
        **_header(result),
        "notes": result.notes,
        "goals": [g.__dict__ for g in result.goals],
    }
    files.append(dump_json(out / "goals.json", goals))
    return files


def paper_traces(result: Table1Result) -> dict[str, dict[str, Any]]:
    """Panel title -> {method label -> trace} of the paper scenario at the tuning delay, without
    and with noise (one episode each, seed = the first evaluation seed)."""
    cfg = result.config
    panels: dict[str, dict[str, Any]] = {}
    for setting, kwargs in cfg.settings().items():
        tracer = TraceObserver(1)
        kw = {**kwargs, "scenario": cfg.paper_scenario, "delay": cfg.tuning_delay}
        for spec in result.methods:
            method = spec.build()
            column = Column(method, cfg.tuning_delay, {**kw, **method.env_kwargs()})
            try:
                run_column(column, [cfg.eval_seed], observers=[tracer])
            finally:
                if column.env is not None:
                    column.env.close()
        title = f"{cfg.paper_scenario} scenario, delay {cfg.tuning_delay:g} s, {setting}"
        panels[title] = {
            spec.label: tracer.traces[f"{spec.label} @ {cfg.tuning_delay:g} s"][0]
            for spec in result.methods
        }
    return panels


def write_figures(result: Table1Result) -> dict[str, Path]:
    from raven_gym.viz.figures import plot_episode_grid, plot_tradeoff

    cfg = result.config
    out: dict[str, Path] = {}
    panels = paper_traces(result)
    circles = [m.label for m in result.methods if m.kind == "raven"] or None
    out["paper"] = plot_episode_grid(
        panels, cfg.out / "paper_scenario.png", ncols=len(panels), circles=circles
    )
    for (setting, d), radii in result.curves.items():
        points = result.table.get((setting, d), {})
        png = cfg.out / f"tradeoff_{d:g}s.png"
        out[f"tradeoff {d:g}"] = plot_tradeoff(
            radii,
            points,
            png,
            title=f"{cfg.locomotion} backend, delay {d:g} s, {setting}, "
            f"{cfg.episodes} episodes (seeds {_seed_range(cfg.eval_seed, cfg.episodes)})",
        )
    for kind, path in copy_learning_curves(cfg.models, cfg.out).items():
        out[f"curves {kind}"] = path
    return out


def _sweep_table(
    candidates: Mapping[float, Sequence[EpisodeResult]],
    reference: Summary,
    chosen: float,
    admissible: Sequence[float],
    name: str,
) -> str:
    rows = [[name, "mean path (m)", "mean max pen. (m)", "pen. / MPC 1.0 m", "success", "falls",
             "admissible"]]  # fmt: skip
    for c in sorted(candidates):
        s = Summary.of(candidates[c])
        ratio = s.max_penetration / reference.max_penetration if reference.max_penetration else 0
        mark = "yes" if c in admissible else "no"
        if c == chosen:
            mark += " **(chosen)**"
        rows.append([f"{c:g}", f"{s.path_length:.3f}", f"{s.max_penetration:.4f}",
                     f"{100 * ratio:.0f} %", f"{100 * s.success:.1f} %",
                     f"{100 * s.fall:.1f} %", mark])  # fmt: skip
    return markdown(rows)


def _values(xs: Sequence[float]) -> str:
    return ", ".join(f"{x:g}" for x in xs)


def _goal_lines(goals: Sequence[GoalCheck]) -> list[str]:
    return [f"- {g.line()}" for g in goals]


def _reference_goals(result: Table1Result) -> list[GoalCheck]:
    """RAVEN's goals (rates, penetration/path, the curve) applied to the best fixed radius and
    the heuristic, to show where the bar lies."""
    table = {k: {m: Summary.of(r) for m, r in v.items()} for k, v in result.table.items()}
    curves = {k: {r: Summary.of(x) for r, x in v.items()} for k, v in result.curves.items()}
    out = []
    for spec in result.methods:
        if spec.kind == "heuristic" or (spec.kind == "mpc" and spec.label != REFERENCE):
            checks = check_goals(table, curves, raven=spec.label, rl="")
            out += [
                GoalCheck(g.goal.replace("RAVEN", spec.label), g.setting, g.status, g.detail)
                for g in checks
                if g.goal.startswith("RAVEN")
            ]
    return out


def write_markdown(result: Table1Result, figures: Mapping[str, Path]) -> Path:
    """``table1.md``: the header, the goals and the tuning, Table I per setting with its
    paired differences, the fixed-radius curve and the figures."""
    lines = [*_md_header(result), *_md_goals_and_tuning(result), *_md_tables(result),
             *_md_curve(result, figures), *_md_figures(result, figures)]
    path = result.config.out / "table1.md"
    path.write_text("\n".join(lines).rstrip() + "\n")
    return path


def _md_header(result: Table1Result) -> list[str]:
    cfg = result.config
    n, tn = cfg.episodes, cfg.tuning_episodes
    sig = cfg.noise
    lines = [
        f"# Table I — `{cfg.locomotion}` backend",
        "",
        f"Regenerate: `{cfg.command}`" if cfg.command else "",
        "",
        f"{n} episodes per column, evaluation seeds {_seed_range(cfg.eval_seed, n)} (episode i "
        f"reset with {cfg.eval_seed} + i, the same seeds in every column); tuning seeds "
        f"{_seed_range(cfg.tuning_seed, tn)} ({tn} episodes per candidate). Noise: "
        f"σ_pos = {sig[0]:g} m, σ_ψ = {sig[1]:g} rad, σ_obs = {sig[2]:g} m (the training "
        f"default). {cfg.confidence:.0%} intervals: Wilson for rates, Student t for means; "
        f"paired differences are t intervals of the per-seed differences. Wall time "
        f"{result.wall_s / 60:.1f} min with {cfg.workers} worker processes; "
        + ", ".join(f"{k} {v}" for k, v in package_versions().items()) + ".",
        "",
        f"Parameters: delays {_values(cfg.delays)} s; sweep radii {_values(cfg.sweep_radii)} m; "
        f"heuristic gains {_values(cfg.heuristic_gains)}; curve radii "
        f"{_values(sorted({*cfg.curve_radii, result.radius.value}))} m at "
        f"{_values(cfg.curve_delays)} s; tuning delay {cfg.tuning_delay:g} s; ρ = "
        f"{cfg.pen_ratio:g}.",
        "",
    ]
    return lines


def _md_goals_and_tuning(result: Table1Result) -> list[str]:
    cfg = result.config
    ref = Summary.of(result.tuning_radii[1.0])
    tn = cfg.tuning_episodes
    lines: list[str] = []
    if result.notes:
        lines += [*(f"> {x}" for x in result.notes), ""]
    lines += [
        "## Goals",
        "",
        *_goal_lines(result.goals),
        "",
        "For comparison, RAVEN's goals applied to the non-learned methods:",
        "",
        *_goal_lines(_reference_goals(result)),
        "",
        f"## Tuning (seeds {_seed_range(cfg.tuning_seed, tn)}, delay {cfg.tuning_delay:g} s, "
        "with noise)",
        "",
        f"Rule: among the candidates with mean max penetration ≤ {cfg.pen_ratio:g} × MPC 1.0 m's "
        f"({cfg.pen_ratio:g} × {ref.max_penetration:.4f} m = "
        f"{cfg.pen_ratio * ref.max_penetration:.4f} m), success ≥ {100 * BARS.success:g} % "
        f"and falls ≤ {100 * BARS.fall:g} % (the "
        "bars RAVEN must clear), the one with the shortest mean path. The best fixed radius is "
        "thus the cheapest fixed radius as safe as RAVEN has to be; RAVEN can only beat it by "
        "a shorter path.",
        "",
        f"Best fixed radius: **{result.radius.value:g} m** — {result.radius.reason}.",
        "",
        _sweep_table(
            result.tuning_radii, ref, result.radius.value, result.radius.admissible, "radius (m)"
        ),
        "",
        "Heuristic r_i = clip(1.0 + k·("
        + ("|v|" if cfg.heuristic_turn_lever == 0 else f"|v| + {cfg.heuristic_turn_lever:g} m·|ω|")
        + ")·(delay + 0.15 s), 1.0, 1.5) m for obstacles ahead"
        + ("" if cfg.heuristic_reach is None else f" within {cfg.heuristic_reach:g} m")
        + (f" (faded linearly over ±{cfg.heuristic_reach_ramp / 2:g} m)"
           if cfg.heuristic_reach_ramp > 0 else "")
        + ("" if cfg.heuristic_keep_gaps is None else
           f", keeping open the gaps between obstacles that {cfg.heuristic_keep_gaps:g} m "
           f"leaves open and closed the others (margin {GAP_MARGIN:g} m)")
        + ": "
        f"gain **k = {result.gain.value:g}** — {result.gain.reason}.",
        "",
        _sweep_table(result.tuning_gains, ref, result.gain.value, result.gain.admissible, "gain k"),
        "",
    ]
    return lines


def _md_tables(result: Table1Result) -> list[str]:
    cfg = result.config
    lines: list[str] = []
    for setting in cfg.settings():
        cols: dict[str, list[EpisodeResult]] = {}
        refs: dict[str, str] = {}
        for (s, d), methods in result.table.items():
            if s != setting:
                continue
            for label, res in methods.items():
                cols[f"{label} @ {d:g} s"] = res
                refs[f"{label} @ {d:g} s"] = f"{REFERENCE} @ {d:g} s"
        lines += [
            f"## Table I, {setting} (`table_{_slug(setting)}.json`)",
            "",
            format_ci_table(cols, cfg.confidence),
            "",
            f"Paired differences against {REFERENCE} (same seeds, same delay):",
            "",
            format_paired_table(cols, refs, cfg.confidence),
            "",
        ]
    return lines


def _md_curve(result: Table1Result, figures: Mapping[str, Path]) -> list[str]:
    lines: list[str] = []
    lines += ["## Fixed-radius curve (evaluation seeds, `curve.json`)", ""]
    for (setting, d), radii in result.curves.items():
        rows = [["radius (m)", "mean path (m)", "mean max pen. (m)", "success", "falls"]]
        for r in sorted(radii):
            s = Summary.of(radii[r])
            rows.append([f"{r:g}", f"{s.path_length:.3f}", f"{s.max_penetration:.4f}",
                         f"{100 * s.success:.1f} %", f"{100 * s.fall:.1f} %"])  # fmt: skip
        lines += [f"Delay {d:g} s, {setting}:", "", markdown(rows), ""]
        key = f"tradeoff {d:g}"
        if key in figures:
            lines += [f"![path length vs penetration, {d:g} s]({figures[key].name})", ""]
    return lines


def _md_figures(result: Table1Result, figures: Mapping[str, Path]) -> list[str]:
    cfg = result.config
    lines: list[str] = []
    lines += ["## Figures", ""]
    if "paper" in figures:
        lines += [
            "The paper scenario at the tuning delay (one episode, seed "
            f"{cfg.eval_seed}); planning circles over time, light → dark, of "
            + (
                "RAVEN:"
                if any(m.kind == "raven" for m in result.methods)
                else "the heuristic (no RAVEN model yet):"
            ),
            "",
            f"![paper scenario]({figures['paper'].name})",
            "",
        ]
    for kind, label in (("rl", "RL (DirectNav-v0)"), ("raven", "RAVEN (RavenMeta-v0)")):
        key = f"curves {kind}"
        if key in figures:
            lines += [f"Learning curves, {label}:", "", f"![{label}]({figures[key].name})", ""]
        else:
            lines += [f"Learning curves, {label}: no `curves.png` in the model directory.", ""]
    return lines


def write_all(result: Table1Result, *, log: Callable[[str], None] = print) -> list[Path]:
    """Every artifact of the module docstring; prints the goal checks; returns the paths."""
    out = result.config.out
    out.mkdir(parents=True, exist_ok=True)
    files = write_json(result)
    figures = write_figures(result)
    files += list(figures.values())
    files.append(write_markdown(result, figures))
    log("goals:")
    for g in result.goals:
        log("  " + g.line())
    for f in files:
        log(f"wrote {f}")
    return files


def make_table1(
    config: Table1Config,
    *,
    log: Callable[[str], None] = print,
    cache: Path | None = None,
    reuse: Table1Result | Mapping[Job, list[EpisodeResult]] | None = None,
) -> Table1Result:
    """:func:`~raven_gym.results.table1.run_table1` and then :func:`write_all`: the whole
    Table I of one backend, computed and written to ``config.out`` (``files`` lists what was
    written)."""
    result = run_table1(config, log=log, cache=cache, reuse=reuse)
    log("figures: paper scenario traces")
    result.files = write_all(result, log=log)
    return result


__all__ = [
    "make_table1",
    "paper_traces",
    "write_all",
    "write_figures",
    "write_json",
    "write_markdown",
]
