"""Matplotlib figures of evaluation results (written to files through matplotlib's object API,
so no display and no global backend setting are needed).

* :func:`plot_scenario` — one scene (start, goal, keep-out circles r_pen, physical obstacles)
  with each method's true trajectory on the same seeded episode, and the planning ("inflation")
  circles of adaptive methods drawn at several instants, light to dark from early to late —
  the paper's example figure.
* :func:`plot_episode_grid` — several such panels (e.g. one per delay and episode).
* :func:`plot_tradeoff` — mean path length against mean max penetration, with 95 % t intervals
  on both axes: the fixed-radius sweep as a curve (one point per radius) and every other
  method as a point. A method below and left of the curve is shorter *and* safer than any
  fixed radius.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch

from raven_gym.evaluation.runner import EpisodeResult, EpisodeTrace
from raven_gym.evaluation.stats import t_interval
from raven_gym.metrics import EpisodeMetrics

_PALETTE = ("tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:olive", "tab:cyan",
            "tab:pink", "black", "darkgoldenrod", "navy")


def method_colors(labels: Sequence[str]) -> dict[str, str]:
    """A stable colour per method label (in order)."""
    return {lab: _PALETTE[i % len(_PALETTE)] for i, lab in enumerate(labels)}


def _outcome(m: EpisodeMetrics | None) -> str:
    if m is None:
        return "?"
    return "success" if m.success else ("fall" if m.fell else "timeout")


def _pose_arrow(ax, pose: np.ndarray, color: str) -> None:
    ax.plot(pose[0], pose[1], "o", color=color, ms=6, zorder=5)
    ax.arrow(
        pose[0],
        pose[1],
        0.45 * np.cos(pose[2]),
        0.45 * np.sin(pose[2]),
        color=color,
        width=0.02,
        head_width=0.12,
        length_includes_head=True,
        zorder=5,
    )


def draw_episode(
    ax,
    traces: Mapping[str, EpisodeTrace],
    *,
    circles: Sequence[str] | None = None,
    n_circles: int = 6,
    colors: Mapping[str, str] | None = None,
    legend: bool = True,
) -> None:
    """Draw one scene and every method's trajectory into ``ax``.

    Args:
        traces: method label -> trace of the same episode (same scene; the first one's scene
            is drawn).
        circles: labels whose planning circles are drawn over time; default: every trace whose
            radii change during the episode.
        n_circles: instants (evenly spaced over the episode) at which circles are drawn.
        colors: label -> colour (default :func:`method_colors`).
    """
    if not traces:
        raise ValueError("traces must hold at least one trace")
    colors = dict(colors or method_colors(list(traces)))
    first = next(iter(traces.values()))
    tracks = first.obstacle_tracks
    for c in first.centers:
        ax.add_patch(Circle(c, first.r_pen, color="tab:red", alpha=0.08, lw=0))
        ax.add_patch(Circle(c, first.r_pen, color="tab:red", fill=False, lw=1.0, ls="--",
                            alpha=0.4 if tracks is not None else 1.0))
        ax.add_patch(Circle(c, first.r_phys, color="pink", alpha=0.9, lw=0))
        ax.plot(*c, "r.", ms=4)
    if tracks is not None:  # moving obstacles: each track, and where it ended
        for j in range(tracks.shape[1]):
            ax.plot(tracks[:, j, 0], tracks[:, j, 1], color="tab:red", lw=1.0, ls=":")
            ax.add_patch(Circle(tracks[-1, j], first.r_pen, color="tab:red", fill=False,
                                lw=1.0, ls="--"))
    if circles is None:
        circles = [lab for lab, tr in traces.items() if tr.radii_vary]
    handles = [
        Line2D([], [], marker="o", color="black", ls="", label="start"),
        Line2D([], [], marker="o", color="tab:green", ls="", label="goal"),
        Line2D([], [], color="tab:red", ls="--", label=f"keep-out r_pen = {first.r_pen:g} m"),
        Patch(color="pink", label=f"physical obstacle r = {first.r_phys:g} m"),
    ]
    if tracks is not None:
        handles.append(Line2D([], [], color="tab:red", ls=":", lw=1.0,
                              label="obstacle tracks (filled: start; dashed: end of the "
                                    "first method's episode)"))
    for lab, tr in traces.items():
        col = colors[lab]
        xy = tr.poses[:, :2]
        m = tr.metrics
        text = f"{lab}: {_outcome(m)}"
        if m is not None:
            text += f", L = {m.path_length:.2f} m, pen. {m.max_penetration:.3f} m"
        ax.plot(xy[:, 0], xy[:, 1], color=col, lw=1.8, zorder=4)
        handles.append(Line2D([], [], color=col, lw=1.8, label=text))
        if lab in circles and tr.radii is not None and len(tr.radii):
            steps = np.unique(np.linspace(0, len(tr.radii) - 1, max(1, n_circles)).astype(int))
            for n, s in enumerate(steps):
                alpha = 0.15 + 0.75 * (n + 1) / len(steps)
                where = (tr.centers if tr.obstacle_tracks is None
                         else tr.obstacle_tracks[min(s + 1, len(tr.obstacle_tracks) - 1)])
                for c, r in zip(where, tr.radii[s]):
                    ax.add_patch(Circle(c, r, color=col, fill=False, lw=0.9, alpha=alpha))
                p = tr.poses[min(s + 1, len(tr.poses) - 1)]
                ax.plot(p[0], p[1], "o", color=col, ms=3.5, alpha=alpha, zorder=4)
            handles.append(
                Line2D(
                    [], [], color=col, lw=0.9, label=f"{lab} planning radii (light → dark: time)"
                )
            )
    _pose_arrow(ax, first.start, "black")
    _pose_arrow(ax, first.goal, "tab:green")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.grid(alpha=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if legend:
        ax.legend(handles=handles, fontsize=6.5, loc="best", framealpha=0.85)


def _save(fig, png: str | Path) -> Path:
    out = Path(png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    return out


def plot_scenario(
    traces: Mapping[str, EpisodeTrace],
    png: str | Path,
    *,
    title: str = "",
    circles: Sequence[str] | None = None,
    n_circles: int = 6,
) -> Path:
    """One scene with every method's trajectory (see :func:`draw_episode`); returns the path."""
    fig = Figure(figsize=(7.0, 5.5))
    ax = fig.subplots()
    draw_episode(ax, traces, circles=circles, n_circles=n_circles)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return _save(fig, png)


def plot_episode_grid(
    panels: Mapping[str, Mapping[str, EpisodeTrace]],
    png: str | Path,
    *,
    ncols: int = 2,
    n_circles: int = 6,
    circles: Sequence[str] | None = None,
) -> Path:
    """Panels of :func:`draw_episode` (panel title -> {method label -> trace}), ``ncols`` per
    row, with one colour per method across all panels; ``circles`` as in
    :func:`draw_episode` (default: every method whose radii vary); returns the path."""
    if not panels:
        raise ValueError("panels must hold at least one panel")
    labels: list[str] = []
    for traces in panels.values():
        labels += [lab for lab in traces if lab not in labels]
    colors = method_colors(labels)
    ncols = max(1, min(ncols, len(panels)))
    nrows = -(-len(panels) // ncols)
    fig = Figure(figsize=(6.0 * ncols, 4.8 * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False)
    for ax in axes.ravel()[len(panels) :]:
        ax.axis("off")
    for ax, (title, traces) in zip(axes.ravel(), panels.items()):
        draw_episode(ax, traces, n_circles=n_circles, colors=colors, circles=circles)
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return _save(fig, png)


def _metrics(items: Sequence[EpisodeMetrics | EpisodeResult]) -> list[EpisodeMetrics]:
    return [x.metrics if isinstance(x, EpisodeResult) else x for x in items]


def _point(items: Sequence[EpisodeMetrics | EpisodeResult]):
    ms = _metrics(items)
    if not ms:
        raise ValueError("every sweep point and method needs at least one episode")
    pen = t_interval([m.max_penetration for m in ms])
    length = t_interval([m.path_length for m in ms])
    return pen, length


def _err(iv) -> list[list[float]]:
    if np.isnan(iv.low):
        return [[0.0], [0.0]]
    return [[iv.estimate - iv.low], [iv.high - iv.estimate]]


def _view_box(
    curve: Sequence[tuple[float, float]], methods: Sequence[tuple[float, float]]
) -> tuple[float, float, float, float] | None:
    """(x0, x1, y0, y1) of the trade-off plot: the fixed-radius curve's points and every method
    point within one curve-extent of them, padded by 10 %; ``None`` (automatic limits) without
    a curve. Points outside are drawn on the border by :func:`plot_tradeoff`."""
    if len(curve) < 2:
        return None
    xs = [p[0] for p in curve]
    ys = [p[1] for p in curve]
    w = max(max(xs) - min(xs), 1e-3)
    h = max(max(ys) - min(ys), 1e-2)
    near = [(x, y) for x, y in methods
            if min(xs) - w <= x <= max(xs) + w and min(ys) - h <= y <= max(ys) + h]
    xs += [p[0] for p in near]
    ys += [p[1] for p in near]
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    px, py = 0.1 * max(x1 - x0, 1e-3), 0.1 * max(y1 - y0, 1e-2)
    return x0 - px, x1 + px, y0 - py, y1 + py


def plot_tradeoff(
    sweep: Mapping[float, Sequence[EpisodeMetrics | EpisodeResult]],
    points: Mapping[str, Sequence[EpisodeMetrics | EpisodeResult]],
    png: str | Path,
    *,
    title: str = "",
) -> Path:
    """Mean path length [m] against mean max penetration [m] (95 % t intervals on both axes).

    Args:
        sweep: fixed radius [m] -> that radius's episodes (the curve, sorted by radius).
        points: method label -> its episodes (one point each), on the same seeds.
        png: output file.
    """
    fig = Figure(figsize=(6.5, 4.8))
    ax = fig.subplots()
    if sweep:
        radii = sorted(sweep)
        stats = [_point(sweep[r]) for r in radii]
        xs = [p.estimate for p, _ in stats]
        ys = [length.estimate for _, length in stats]
        ax.plot(xs, ys, "-", color="0.45", lw=1.2, zorder=2, label="fixed radius (MPC)")
        for r, (pen, length) in zip(radii, stats):
            ax.errorbar(
                pen.estimate, length.estimate, xerr=_err(pen), yerr=_err(length),
                fmt="s", color="0.35", ms=4, capsize=2, lw=0.8, zorder=3,
            )  # fmt: skip
            ax.annotate(
                f"{r:g} m", (pen.estimate, length.estimate), textcoords="offset points",
                xytext=(4, 4), fontsize=7, color="0.3",
            )  # fmt: skip
    colors = method_colors(list(points))
    markers = ("o", "D", "^", "v", "P", "X", "s", "*", "h", "p")
    means = {lab: _point(items) for lab, items in points.items()}
    box = _view_box(
        [(p.estimate, length.estimate) for p, length in stats] if sweep else [],
        [(p.estimate, length.estimate) for p, length in means.values()],
    )
    for i, (lab, (pen, length)) in enumerate(means.items()):
        x, y = pen.estimate, length.estimate
        if box is not None and not (box[0] <= x <= box[1] and box[2] <= y <= box[3]):
            # Far outside the curve's region: a marker on the border and the values, so that
            # the region where the methods differ stays readable.
            cx, cy = min(max(x, box[0]), box[1]), min(max(y, box[2]), box[3])
            ax.plot(cx, cy, markers[i % len(markers)], color=colors[lab], ms=7, zorder=4,
                    label=f"{lab} (off the plot)", clip_on=False)
            ax.annotate(
                f"{lab}: {x:.3f} m, {y:.2f} m", (cx, cy), textcoords="offset points",
                xytext=(-6, -12), ha="right", fontsize=7, color=colors[lab],
            )  # fmt: skip
            continue
        ax.errorbar(
            x, y, xerr=_err(pen), yerr=_err(length),
            fmt=markers[i % len(markers)], color=colors[lab], ms=7, capsize=3, label=lab,
            zorder=4,
        )  # fmt: skip
    if box is not None:
        ax.set_xlim(box[0], box[1])
        ax.set_ylim(box[2], box[3])
    ax.set_xlabel("mean max penetration depth [m]")
    ax.set_ylabel("mean path length [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return _save(fig, png)


__all__ = [
    "draw_episode",
    "method_colors",
    "plot_episode_grid",
    "plot_scenario",
    "plot_tradeoff",
]
