"""Training curves: an SB3 ``KVWriter`` that streams every logged scalar to a rerun recording
(``train.rrd``, written with ``save``; no viewer is spawned) and a JSON-lines store
(``curves.jsonl``) from which the recording is rebuilt on resume and the PNG is drawn."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from stable_baselines3.common.logger import KVWriter

TIMELINE = "env_step"


def _scalars(key_values: dict[str, Any]) -> dict[str, float]:
    out = {}
    for k, v in key_values.items():
        if isinstance(v, bool):
            v = float(v)
        if isinstance(v, (int, float)) or hasattr(v, "__float__"):
            try:
                f = float(v)
            except (TypeError, ValueError):
                continue
            if math.isfinite(f):
                out[k] = f
    return out


def read_curves(path: str | Path) -> list[dict[str, Any]]:
    """Rows ``{"step": int, "values": {key: float}}`` of a ``curves.jsonl`` (missing: [])."""
    p = Path(path)
    if not p.exists():
        return []
    return [json.loads(line) for line in p.read_text().splitlines() if line.strip()]


class CurveWriter(KVWriter):
    """Writes each logger dump to ``curves.jsonl`` and to a rerun recording.

    Every scalar ``key`` (e.g. ``train/approx_kl``) becomes the entity ``curves/<key>`` on the
    ``env_step`` sequence timeline. The stored history is re-logged first, so a resumed run
    rewrites one complete recording. Logged live, every dump becomes its own small chunk (a long
    run's file grows to tens of MB); :meth:`close` therefore rewrites ``train.rrd`` from
    ``curves.jsonl`` in one pass, which batches the same scalars into a few large chunks.
    """

    def __init__(self, out_dir: str | Path, application_id: str = "raven_gym_train") -> None:
        import rerun as rr

        self._rr = rr
        self.application_id = application_id
        self.out_dir = Path(out_dir)
        self.curves_path = self.out_dir / "curves.jsonl"
        self.rrd_path = self.out_dir / "train.rrd"
        self.rec = self._replay(self.rrd_path)
        self._file = self.curves_path.open("a")

    def _replay(self, path: Path) -> Any:
        """A recording stream saving to ``path`` with the stored history logged."""
        rec = self._rr.RecordingStream(self.application_id)
        rec.save(str(path))
        for row in read_curves(self.curves_path):
            self._log(row["step"], row["values"], rec)
        return rec

    def _log(self, step: int, values: dict[str, float], rec: Any = None) -> None:
        rec = self.rec if rec is None else rec
        rec.set_time(TIMELINE, sequence=int(step))
        for k, v in values.items():
            rec.log(f"curves/{k}", self._rr.Scalars(v))

    def write(
        self, key_values: dict[str, Any], key_excluded: dict[str, Any], step: int = 0
    ) -> None:
        values = _scalars(key_values)
        if not values:
            return
        self._log(step, values)
        self._file.write(json.dumps({"step": int(step), "values": values}) + "\n")
        self._file.flush()

    def close(self) -> None:
        """Close ``curves.jsonl`` and rewrite ``train.rrd`` compactly from it."""
        if self._file.closed:
            return
        self._file.close()
        self.rec.flush()
        self.rec.disconnect()
        tmp = self.rrd_path.with_name(self.rrd_path.name + ".tmp")
        rec = self._replay(tmp)
        rec.flush()
        rec.disconnect()
        os.replace(tmp, self.rrd_path)


#: (title, logger key) of the curves PNG panels.
PNG_PANELS = (
    ("episode return", "rollout/ep_rew_mean"),
    ("success rate", "rollout/success_rate"),
    ("fall rate", "rollout/fall_rate"),
    ("max penetration [m]", "rollout/max_penetration"),
    ("path length [m]", "rollout/path_length"),
    ("time to goal [s]", "rollout/time_to_goal"),
    ("eval success rate", "eval/success_rate"),
    ("value loss", "train/value_loss"),
    ("entropy loss", "train/entropy_loss"),
    ("approx KL", "train/approx_kl"),
    ("explained variance", "train/explained_variance"),
    ("steps/s", "time/fps"),
)


def _pyplot() -> Any:
    """matplotlib's pyplot on the headless Agg backend, or None when matplotlib is missing."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    return plt


def _style(ax: Any, title: str, xlabel: str) -> None:
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(xlabel, fontsize=8)
    ax.grid(alpha=0.3)
    ax.tick_params(labelsize=8)


def _save(plt: Any, fig: Any, png_path: str | Path) -> None:
    fig.tight_layout()
    fig.savefig(png_path, dpi=80)
    plt.close(fig)


def plot_curves(curves_path: str | Path, png_path: str | Path, title: str = "") -> bool:
    """Draw the :data:`PNG_PANELS` curves; False when matplotlib is missing or no data."""
    rows = read_curves(curves_path)
    if not rows:
        return False
    plt = _pyplot()
    if plt is None:
        return False
    fig, axes = plt.subplots(3, 4, figsize=(16, 9))
    for ax, (name, key) in zip(axes.flat, PNG_PANELS):
        pts = [(r["step"], r["values"][key]) for r in rows if key in r["values"]]
        if pts:
            xs, ys = zip(*pts)
            ax.plot(xs, ys, lw=1.2, marker="." if len(xs) < 30 else None)
        _style(ax, name, "env steps")
    if title:
        fig.suptitle(title)
    _save(plt, fig, png_path)
    return True


#: The figures in a run directory: the training curves, and the evaluation's metrics.
CURVES_FILE = "curves.png"
EVAL_CURVES_FILE = "eval_curves.png"

#: (title, key) of the evaluation metrics drawn by :func:`plot_eval_curves`.
EVAL_PANELS = (
    ("success rate", "eval/success_rate"),
    ("fall rate", "eval/fall_rate"),
    ("path length [m]", "eval/path_length"),
    ("max penetration [m]", "eval/max_penetration"),
)


def eval_points(rows: list[dict[str, Any]]) -> list[dict[str, float]]:
    """One point per evaluation in ``rows`` (a ``curves.jsonl``): ``step``, the
    :data:`EVAL_PANELS` metrics and ``wall_time`` [s] — the run's clock where the evaluation
    recorded it (``eval/wall_time``), else SB3's ``time/time_elapsed`` of the latest rollout
    dump up to that step, summed over the run's segments (it restarts at each resume; the
    imitation warm start's time is then not counted)."""
    points: list[dict[str, float]] = []
    done, last = 0.0, 0.0  # elapsed time of the finished segments; the current one's so far
    for r in rows:
        v = r["values"]
        if "time/time_elapsed" in v:
            t = float(v["time/time_elapsed"])
            if t < last:  # a new segment (a resume)
                done += last
            last = t
        if "eval/success_rate" not in v:
            continue
        p = {"step": float(r["step"]), "wall_time": float(v.get("eval/wall_time", done + last))}
        for _, key in EVAL_PANELS:
            p[key] = float(v[key])
        if points and points[-1]["step"] == p["step"]:
            points[-1] = p  # the final evaluation repeats the last periodic one
        else:
            points.append(p)
    return points


def plot_eval_curves(curves_path: str | Path, png_path: str | Path, title: str = "") -> bool:
    """The evaluation metrics (:data:`EVAL_PANELS`, on the run's fixed evaluation seeds)
    against env steps (top row) and wall time (bottom row); False when matplotlib is missing
    or the run has no evaluation."""
    points = eval_points(read_curves(curves_path))
    if not points:
        return False
    plt = _pyplot()
    if plt is None:
        return False
    fig, axes = plt.subplots(2, 4, figsize=(16, 6.5))
    steps = [p["step"] for p in points]
    minutes = [p["wall_time"] / 60.0 for p in points]
    for j, (name, key) in enumerate(EVAL_PANELS):
        ys = [p[key] for p in points]
        for ax, xs, xlabel in ((axes[0, j], steps, "env steps"),
                               (axes[1, j], minutes, "wall time [min]")):
            ax.plot(xs, ys, lw=1.2, marker=".")
            _style(ax, name, xlabel)
    fig.suptitle(f"{title} — evaluation on fixed seeds".strip(" —"))
    _save(plt, fig, png_path)
    return True


def plot_run(curves_path: str | Path, out: str | Path, title: str = "") -> None:
    """Both figures of a run directory ``out`` from its ``curves.jsonl``: ``curves.png``
    (:func:`plot_curves`) and :data:`EVAL_CURVES_FILE` (:func:`plot_eval_curves`)."""
    plot_curves(curves_path, Path(out) / CURVES_FILE, title)
    plot_eval_curves(curves_path, Path(out) / EVAL_CURVES_FILE, title)


__all__ = [
    "CURVES_FILE",
    "EVAL_CURVES_FILE",
    "EVAL_PANELS",
    "PNG_PANELS",
    "TIMELINE",
    "CurveWriter",
    "eval_points",
    "plot_curves",
    "plot_eval_curves",
    "plot_run",
    "read_curves",
]
