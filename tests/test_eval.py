"""Smoke test of the real eval.py in a subprocess, with the recording checked by rerun's own
tools, and a direct test of the recorder's entity layout."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import raven_gym  # noqa: F401
from raven_gym.viz.rerun_viz import EpisodeRecorder, circle_strip

ROOT = Path(__file__).resolve().parents[1]


def _rerun(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "rerun", *args], capture_output=True, text=True, timeout=300
    )


def test_circle_strip_is_a_closed_circle() -> None:
    pts = circle_strip(np.array([1.0, -2.0]), 0.7, n=90)
    assert pts.shape == (91, 3)
    np.testing.assert_allclose(np.hypot(pts[:, 0] - 1.0, pts[:, 1] + 2.0), 0.7, atol=1e-12)
    np.testing.assert_allclose(pts[0], pts[-1], atol=1e-12)


def test_recorder_layout(tmp_path: Path) -> None:
    out = tmp_path / "rec.rrd"
    env = gym.make("RavenMeta-v0", scenario="paper", delay=0.0)
    rec = EpisodeRecorder(out, every=1)
    env.reset(seed=0)
    rec.begin_episode(env.unwrapped, "test/ep")
    for _ in range(5):
        *_, info = env.step(np.zeros(3, dtype=np.float32))
        rec.log_step(env.unwrapped, info)
    rec.end_episode(env.unwrapped.current_metrics())
    rec.close()
    assert _rerun("rrd", "verify", str(out)).returncode == 0
    printed = _rerun("rrd", "print", str(out)).stdout
    for entity in (
        "/test/ep/scene/bodies/Trunk",
        "/test/ep/scene/bodies/left_foot_link",
        "/test/ep/keep_out",
        "/test/ep/physical",
        "/test/ep/inflation",
        "/test/ep/path",
        "/test/ep/graph_edges",
        "/test/ep/mpc_horizon",
        "/test/ep/trajectory",
        "/test/ep/goal",
        "/metrics/test/ep/min_clearance",
        "/metrics/test/ep/radius/0",
        "/test/ep/summary",
    ):
        assert entity in printed, entity


@pytest.mark.slow
def test_eval_script_smoke(tmp_path: Path) -> None:
    rrd, png, js = tmp_path / "e.rrd", tmp_path / "e.png", tmp_path / "e.json"
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "eval.py"),
            "--method",
            "mpc",
            "--episodes",
            "1",
            "--delay",
            "0",
            "0.06",
            "--scenario",
            "paper",
            "--render",
            "rerun",
            "--out",
            str(rrd),
            "--png",
            str(png),
            "--json",
            str(js),
            "--record",
            "1",
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Average Path Length (m)" in proc.stdout
    assert "MPC @ 0 s" in proc.stdout and "MPC @ 0.06 s" in proc.stdout
    assert _rerun("rrd", "verify", str(rrd)).returncode == 0
    assert png.stat().st_size > 10_000
    data = json.loads(js.read_text())
    for col in ("MPC @ 0 s", "MPC @ 0.06 s"):
        s = data["summaries"][col]
        assert s["n_episodes"] == 1
        assert s["success_rate"] == 1.0  # the paper scenario is solved by the baseline


def test_eval_rejects_bad_arguments() -> None:
    proc = subprocess.run(
        [sys.executable, str(ROOT / "eval.py"), "--episodes", "0"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode != 0 and "--episodes" in proc.stderr
    proc = subprocess.run(
        [sys.executable, str(ROOT / "eval.py"), "--method", "ppo"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode != 0 and "method" in proc.stderr
