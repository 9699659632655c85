"""eval.py: usage errors (in-process parser), output-path checks before the run, learned-method
errors, subprocess smoke runs (recording checked by rerun's own verifier, PNG without rerun,
JSON contents) and clean SIGINT/SIGTERM stops; the recorder's entity layout."""

from __future__ import annotations

import importlib.util
import json
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import raven_gym
from raven_gym.viz.rerun_viz import EpisodeRecorder, circle_strip

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("eval_cli", ROOT / "eval.py")
eval_cli = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(eval_cli)


def _rerun(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "rerun", *args], capture_output=True, text=True, timeout=300
    )


def _usage_error(capsys, argv: list[str], *, main: bool = False) -> str:
    with pytest.raises(SystemExit) as exc:
        (eval_cli.main if main else eval_cli.parse_args)(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "usage: eval.py" in err and "Traceback" not in err
    return err


# ------------------------------------------------------------------------ usage errors
@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["--radius", "nan"], "--radius"),
        (["--radius", "-1"], "--radius"),
        (["--radius", "0"], "--radius"),
        (["--delay", "inf"], "--delay"),
        (["--delay", "0", "-0.1"], "--delay"),
        (["--delay", "0.06", "0.06"], "--delay"),
        (["--sigma-pos", "nan"], "--sigma-pos"),
        (["--sigma-psi", "-inf"], "--sigma-psi"),
        (["--sigma-obs", "-0.01"], "--sigma-obs"),
        (["--episodes", "0"], "--episodes"),
        (["--episodes", "2.5"], "--episodes"),
        (["--seed", "-1"], "--seed"),
        (["--record", "-1"], "--record"),
        (["--scenario", "nowhere"], "--scenario"),
        (["--method", "ppo"], "--method"),
        (["--method", "mpc", "mpc"], "--method"),
        (["--confidence", "1.5"], "--confidence"),
        (["--heuristic-gain", "nan"], "--heuristic-gain"),
        (["--heuristic-cap", "0.9"], "--heuristic-cap"),
        (["--heuristic-delay", "-0.01"], "--heuristic-delay"),
        (["--reference", "rl"], "--reference"),
        (["--lookahead", "-1"], "--lookahead"),
        (["--mpc-lookahead", "-2"], "--mpc-lookahead"),
        (["--command-decimation", "0"], "--command-decimation"),
        (["--model", "models/x"], "--model"),  # no learned method listed
        (["--method", "rl", "raven", "--model", "d"], "--model"),  # ambiguous
    ],
)
def test_bad_arguments_are_usage_errors(capsys, argv: list[str], option: str) -> None:
    assert option in _usage_error(capsys, argv)


def test_mpc_command_columns(capsys) -> None:
    """One ``mpc_command`` column per radius, with the lookahead and the command rate; a
    lookahead beyond the MPC horizon is a usage error naming it."""
    a, p = eval_cli.parse_args(["--method", "mpc_command", "--radius", "1.0", "1.1",
                                "--lookahead", "4", "--command-decimation", "5"])
    methods = eval_cli.make_methods(p, a)
    assert [m.params() for _, m in methods] == [
        {"method": "mpc_command", "radius": r, "lookahead": 4, "decimation": 5,
         "anchored": True}
        for r in (1.0, 1.1)
    ]
    assert methods[0][1].env_kwargs() == {"decimation": 5}
    a, p = eval_cli.parse_args(["--method", "mpc_command", "--lookahead", "20"])
    with pytest.raises(SystemExit):
        eval_cli.make_methods(p, a)
    assert "--lookahead" in capsys.readouterr().err


def test_heuristic_assumes_the_given_delay_or_the_envs() -> None:
    """``--heuristic-delay`` fixes the delay the heuristic assumes (as RAVEN's imitation
    teachers do); without it the env's actual delay (0.06 s here) is used. Oracle: the formula
    r = r_base + k · |v| · (delay + lag) for an obstacle straight ahead."""
    env = gym.make("RavenMeta-v0", delay=0.06, r_min=0.5, r_max=2.0)
    try:
        _, info = env.reset(seed=0)
        for argv, delay in ((["--heuristic-delay", "0.1"], 0.1), ([], 0.06)):
            a, p = eval_cli.parse_args(["--method", "heuristic", "--heuristic-gain", "0.5",
                                        "--heuristic-base", "0.9", *argv])
            (_, h), = eval_cli.make_methods(p, a)
            h.reset(env, info)
            r = h.radii(np.array([0.8, 0.0]), np.array([[2.0, 0.0]]))
            assert r[0] == pytest.approx(0.9 + 0.5 * 0.8 * (delay + 0.15), abs=1e-9)
    finally:
        env.close()


def test_heuristic_keep_gaps_flags_reach_the_method() -> None:
    """``--heuristic-keep-gaps 1.0`` keeps a 2.01 m gap ahead of a fast robot open by the
    margin (``--heuristic-gap-margin``); without the flag the same heuristic closes it."""
    env = gym.make("RavenMeta-v0", r_min=0.5, r_max=2.0)
    gap = np.array([[2.0, -1.005], [2.0, 1.005]])
    try:
        _, info = env.reset(seed=0)
        for argv, bound in ((["--heuristic-keep-gaps", "1.0"], 2.01 - 0.02),
                            (["--heuristic-keep-gaps", "1.0", "--heuristic-gap-margin", "0.05"],
                             2.01 - 0.05)):
            a, p = eval_cli.parse_args(["--method", "heuristic", "--heuristic-gain", "1.0",
                                        *argv])
            (_, h), = eval_cli.make_methods(p, a)
            h.reset(env, info)
            assert h.radii(np.array([1.0, 0.0]), gap).sum() == pytest.approx(bound)
        a, p = eval_cli.parse_args(["--method", "heuristic", "--heuristic-gain", "1.0"])
        (_, h), = eval_cli.make_methods(p, a)
        h.reset(env, info)
        assert h.radii(np.array([1.0, 0.0]), gap).sum() > 2.01
    finally:
        env.close()


def test_output_paths_are_checked_before_the_run(capsys, tmp_path: Path) -> None:
    a_file = tmp_path / "file"
    a_file.write_text("x")
    png = tmp_path / "ok.png"
    # A --json under a regular file cannot be created: fails now, and nothing was written.
    err = _usage_error(capsys, ["--png", str(png), "--json", str(a_file / "r.json")])
    assert "--json" in err and not png.exists()
    assert "--png" in _usage_error(capsys, ["--png", str(tmp_path)])  # a directory
    assert "--out" in _usage_error(capsys, ["--out", str(tmp_path / "r.txt")])  # not .rrd
    err = _usage_error(capsys, ["--json", str(tmp_path / "a.json"), "--png", str(tmp_path / "a")])
    assert "--png" in err
    same = str(tmp_path / "same.png")
    assert "same file" in _usage_error(capsys, ["--png", same, "--png", same, "--json", same])
    # Probing leaves no file behind; an existing file is left as it was.
    eval_cli.parse_args(["--json", str(tmp_path / "new" / "r.json"), "--png", str(png)])
    assert not (tmp_path / "new" / "r.json").exists() and not png.exists()
    eval_cli.parse_args(["--json", str(a_file.with_suffix(".json"))])
    assert a_file.read_text() == "x"


def test_default_model_directories_follow_the_backend() -> None:
    from raven_gym.evaluation.methods import default_model_dir

    assert default_model_dir("raven") == "models/raven_meta_base"
    assert default_model_dir("raven", "legged") == "models/raven_meta_legged"
    assert default_model_dir("rl", "legged") == "models/direct_nav_legged"
    with pytest.raises(ValueError, match="method must be one of"):
        default_model_dir("mpc")
    p = eval_cli.build_parser()
    a = p.parse_args(["--method", "raven", "rl", "--locomotion", "legged"])
    dirs = eval_cli._model_dirs(p, a)
    assert dirs["raven"].as_posix().endswith("models/raven_meta_legged")
    assert dirs["rl"].as_posix().endswith("models/direct_nav_legged")


def test_missing_model_says_how_to_train_one(capsys, tmp_path: Path) -> None:
    err = _usage_error(capsys, ["--method", "rl", "--model", str(tmp_path / "none")], main=True)
    assert "--method rl" in err and "python train.py --algo ppo --env DirectNav-v0" in err
    err = _usage_error(
        capsys, ["--method", "mpc", "raven", "--model", f"raven={tmp_path / 'none'}"], main=True
    )
    assert "python train.py --algo ppo --env RavenMeta-v0" in err


@pytest.mark.skipif(
    importlib.util.find_spec("raven_gym.training") is not None,
    reason="the trainer is installed; loading real models is tested with it",
)
def test_learned_method_without_the_trainer_is_a_clear_error(capsys, tmp_path: Path) -> None:
    err = _usage_error(capsys, ["--method", "raven", "--model", str(tmp_path)], main=True)
    assert "raven_gym.training" in err


def test_bad_environment_setting_is_a_usage_error(capsys) -> None:
    err = _usage_error(capsys, ["--locomotion", "nope", "--episodes", "1"], main=True)
    assert "locomotion" in err and "nope" in err


def test_plural() -> None:
    assert eval_cli.plural(1, "episode") == "1 episode"
    assert eval_cli.plural(0, "episode") == "0 episodes"


# --------------------------------------------------------------------- subprocess runs
def _eval(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(ROOT / "eval.py"), *args],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=cwd,
    )


@pytest.mark.slow
def test_eval_script_smoke(tmp_path: Path) -> None:
    rrd, png, js = tmp_path / "e.rrd", tmp_path / "e.png", tmp_path / "out" / "e.json"
    proc = _eval(
        "--method", "mpc", "heuristic", "--episodes", "1", "--delay", "0.06",
        "--scenario", "paper", "--render", "rerun", "--out", str(rrd), "--png", str(png),
        "--json", str(js), "--record", "1", "--seed", "3", cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout
    assert "1 episode per column (seed 3)" in out and "1 episodes" not in out
    assert "Average Path Length (m)" in out and "MPC 1.0 m @ 0.06 s" in out
    assert "Heuristic @ 0.06 s − MPC 1.0 m @ 0.06 s" in out  # paired-difference table
    assert f"results: {js}" in out
    assert _rerun("rrd", "verify", str(rrd)).returncode == 0
    printed = _rerun("rrd", "print", str(rrd)).stdout
    for entity in ("/heuristic/delay_0.06/ep_003/inflation", "/mpc_1.0/delay_0.06/ep_003/command"):
        assert entity in printed, entity
    assert png.stat().st_size > 20_000
    data = json.loads(js.read_text())
    assert data["seeds"] == [3] and data["status"] == "complete"
    assert data["raven_gym_version"] == raven_gym.__version__
    assert data["methods"]["Heuristic"]["gain"] == 1.0
    assert data["methods"]["MPC 1.0 m"]["radius"] == 1.0
    cols = {c["label"]: c for c in data["columns"]}
    mpc = cols["MPC 1.0 m @ 0.06 s"]
    assert mpc["env_kwargs"]["delay"] == 0.06 and mpc["env_kwargs"]["scenario"] == "paper"
    assert [e["seed"] for e in mpc["episodes"]] == [3]
    assert mpc["episodes"][0]["success"] is True  # the paper scenario is solved by the baseline
    assert mpc["summary"]["n_episodes"] == 1
    assert cols["Heuristic @ 0.06 s"]["paired_reference"] == "MPC 1.0 m @ 0.06 s"


@pytest.mark.slow
def test_png_without_rerun(tmp_path: Path) -> None:
    png = tmp_path / "p.png"
    proc = _eval("--episodes", "1", "--delay", "0", "--scenario", "paper", "--png", str(png),
                 cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert png.stat().st_size > 20_000
    assert not list(tmp_path.rglob("*.rrd"))  # no recording was asked for
    assert "rerun recording" not in proc.stdout


def _interrupted_run(tmp_path: Path, sig: int) -> tuple[subprocess.CompletedProcess, Path, Path]:
    rrd, js = tmp_path / "i.rrd", tmp_path / "i.json"
    proc = subprocess.Popen(
        [sys.executable, str(ROOT / "eval.py"), "--episodes", "30", "--delay", "0",
         "--scenario", "paper", "--render", "rerun", "--out", str(rrd), "--json", str(js),
         "--record", "30"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
    )  # fmt: skip
    err: list[str] = []

    def read() -> None:
        while chunk := proc.stderr.read(64):
            err.append(chunk)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    deadline = time.monotonic() + 300
    while not re.search(r"\b[1-9]\d*/30\b", "".join(err)):  # one episode finished
        assert proc.poll() is None and time.monotonic() < deadline, "".join(err)[-2000:]
        time.sleep(0.05)
    time.sleep(0.3)  # now part-way through the next episode
    proc.send_signal(sig)
    out, _ = proc.communicate(timeout=120)
    reader.join(timeout=10)
    done = subprocess.CompletedProcess(proc.args, proc.returncode, out, "".join(err))
    return done, rrd, js


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupt_finishes_cleanly(tmp_path: Path, sig: int) -> None:
    proc, rrd, js = _interrupted_run(tmp_path, sig)
    assert proc.returncode == 128 + sig, (proc.stdout, proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr
    assert f"interrupted by {signal.Signals(sig).name}" in proc.stdout
    n = int(re.search(r"\| (\d+) / (\d+) +\|", proc.stdout).group(2))
    assert 1 <= n < 30
    assert _rerun("rrd", "verify", str(rrd)).returncode == 0
    data = json.loads(js.read_text())
    assert data["status"].startswith("interrupted") and data["finished_episodes"] == n
    assert len(data["columns"][0]["episodes"]) == n


# ---------------------------------------------------------------------------- recorder
def test_circle_strip_is_a_closed_circle() -> None:
    pts = circle_strip(np.array([1.0, -2.0]), 0.7, n=90)
    assert pts.shape == (91, 3)
    np.testing.assert_allclose(np.hypot(pts[:, 0] - 1.0, pts[:, 1] + 2.0), 0.7, atol=1e-12)
    np.testing.assert_allclose(pts[0], pts[-1], atol=1e-12)


@pytest.mark.parametrize("env_id", ["RavenMeta-v0", "DirectNav-v0"])
def test_recorder_layout(tmp_path: Path, env_id: str) -> None:
    out = tmp_path / "rec.rrd"
    env = gym.make(env_id, scenario="paper", delay=0.0)
    rec = EpisodeRecorder(out, every=1)
    env.reset(seed=0)
    rec.begin_episode(env.unwrapped, "test/ep")
    for _ in range(5):
        *_, info = env.step(np.full(env.action_space.shape, 0.3, dtype=np.float32))
        rec.log_step(env.unwrapped, info)
    rec.end_episode(env.unwrapped.current_metrics())
    rec.close()
    rec.close()  # idempotent
    assert _rerun("rrd", "verify", str(out)).returncode == 0
    printed = _rerun("rrd", "print", str(out)).stdout
    common = [
        "/test/ep/scene/bodies/Trunk",
        "/test/ep/scene/bodies/left_foot_link",
        "/test/ep/keep_out",
        "/test/ep/physical",
        "/test/ep/trajectory",
        "/test/ep/command",
        "/test/ep/goal",
        "/metrics/test/ep/min_clearance",
        "/metrics/test/ep/command/vx",
        "/test/ep/summary",
    ]
    meta = [
        "/test/ep/inflation",
        "/test/ep/path",
        "/test/ep/graph_edges",
        "/test/ep/mpc_horizon",
        "/metrics/test/ep/radius/0",
    ]
    for entity in common:
        assert entity in printed, entity
    for entity in meta:
        assert (entity in printed) == (env_id == "RavenMeta-v0"), entity
    env.close()
