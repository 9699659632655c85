"""Distil the shipped T1 walking policy from the reference joystick policy with DAgger.

    python scripts/distill_walking.py --teacher /path/to/t1_joystick_policy.onnx \
        --minutes 25 --out raven_gym/robot/policies/t1_walk

Needs torch and onnxruntime (dev extra); the package itself needs neither.

Steps:

1. **Command calibration** (the improvement over the teacher): for target commands on each
   axis, a damped fixed-point iteration finds the teacher command c' whose achieved mean body
   velocity equals the target (c'_{n+1} = clip(c'_n + 0.8 (c - v(c'_n)))), on all three axes at
   once (so the yaw and lateral drift of straight walking are cancelled too). The labelling map
   is g(c) = c + dx(vx) + dy(vy) + dw(wz), each d piecewise linear in its axis with d(0) = 0.
2. **DAgger**: episodes of 20 s on a flat floor, random command sequences like the MPC's
   (piecewise constant targets and linear ramps inside vx in [-0.5, 1], |vy| <= 0.5,
   |wz| <= 1, 10 % zero, slew-limited by the backend at (1, 1, 2) /s), random pushes every
   5-10 s (0.1-1.0 m/s), observation noise U(-n, n) * s per episode scale s ~ U(0, 1)
   (joint angle 0.03, joint velocity 1.5, gravity 0.05, linear velocity 0.1, gyro 0.2). At
   every tick the teacher labels the clean observation with the command replaced by g(c);
   the executed action is the student's with probability beta_i (0 at iteration 0, rising to 1),
   else the teacher's. The student is re-fitted on the aggregated data after each iteration.
3. **Student**: MLP 85 -> hidden (SiLU) -> 23 (tanh) with its input normalisation (mean and
   std of the first iteration's observations), MSE on the actions, Adam. Exported as numpy
   weights (``.npz``) and as a TorchScript module (``.pt``) carrying the same parameters
   (``obs_mean``, ``obs_std``, ``layers.{i}.weight``, ``layers.{i}.bias``).

4. **Refinement** (``--refine N``): N rounds of iterative learning on the labelling map: the
   student's own residual at each calibration target is added to g (gain 0.8), then one DAgger
   round (student acting) is labelled with the new map and the student fine-tuned on it.

Checkpoints (student + normalisation + calibration) go to ``--checkpoint`` after every
iteration; ``--resume`` continues from there (the aggregated data is collected afresh).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import torch
from torch import nn

from raven_gym.config import LocomotionConfig
from raven_gym.robot.legged import interface as jf
from raven_gym.robot.legged.backend import LeggedLocomotion
from raven_gym.robot.legged.policy import INTERFACE, MlpPolicy, load_policy

# The reference policy (MuJoCo Playground's T1 joystick policy, ONNX), not part of the package.
REFERENCE = os.environ.get(
    "RAVEN_REFERENCE_POLICY",
    str(Path(__file__).resolve().parents[2] / "shared" / "reference" / "t1_joystick_policy.onnx"),
)
CMD_LOW = np.array([-0.5, -0.5, -1.0])
CMD_HIGH = np.array([1.0, 0.5, 1.0])
# Teacher commands allowed by the calibration: its training range (vx, wz +-1, vy +-0.8) plus a
# margin it was measured to walk with (vx 1.25 -> 0.97 m/s, vy 0.75 -> 0.48 m/s, no falls).
TEACHER_LOW = np.array([-0.8, -0.85, -1.1])
TEACHER_HIGH = np.array([1.3, 0.85, 1.1])
CALIB_TARGETS = {
    0: (-0.5, -0.25, 0.25, 0.5, 0.75, 1.0),
    1: (-0.5, -0.3, 0.3, 0.5),
    2: (-1.0, -0.5, 0.5, 1.0),
}
NOISE = np.zeros(jf.OBS_DIM)
NOISE[jf.OBS_LINVEL] = 0.1
NOISE[jf.OBS_GYRO] = 0.2
NOISE[jf.OBS_GRAVITY] = 0.05
NOISE[jf.OBS_JOINT_POS] = 0.03
NOISE[jf.OBS_JOINT_VEL] = 1.5
NOISE[12:14] = 0.0  # head entries stay 0
NOISE[35:37] = 0.0


# ---------------------------------------------------------------------------------------------
# calibration
# ---------------------------------------------------------------------------------------------


def mean_velocity(loco: LeggedLocomotion, cmd, seconds: float = 8.0, warm: float = 2.0):
    loco.reset(np.zeros(3), np.random.default_rng(0))
    loco.set_command(np.asarray(cmd, dtype=float))
    n, w = round(seconds / loco.ctrl_dt), round(warm / loco.ctrl_dt)
    acc = np.zeros(3)
    p0 = None
    for k in range(n):
        loco.step()
        if k == w - 1:
            p0 = loco.base_pose()
        if k >= w:
            acc += loco.base_velocity()
    return acc / (n - w), bool(loco.fallen), p0


class Calibration:
    """g(c) = c + sum_axis d_axis(c_axis), piecewise linear, d(0) = 0."""

    def __init__(self, table: dict[int, list[tuple[float, list[float]]]] | None = None):
        self.table = table or {0: [], 1: [], 2: []}

    def __call__(self, c: np.ndarray) -> np.ndarray:
        out = np.array(c, dtype=float)
        for axis in (0, 1, 2):
            pts = sorted([(0.0, [0.0, 0.0, 0.0]), *self.table.get(axis, [])])
            xs = np.array([p[0] for p in pts])
            if len(xs) < 2:
                continue
            ds = np.array([p[1] for p in pts])
            x = float(np.clip(c[axis], xs[0], xs[-1]))
            out += np.array([np.interp(x, xs, ds[:, j]) for j in range(3)])
        return np.clip(out, TEACHER_LOW, TEACHER_HIGH)

    def to_json(self):
        return {str(k): v for k, v in self.table.items()}

    @classmethod
    def from_json(cls, d):
        return cls({int(k): [tuple(p) for p in v] for k, v in d.items()})


def calibrate(teacher, iterations: int = 3) -> Calibration:
    loco = LeggedLocomotion(LocomotionConfig(accel_max=(100.0, 100.0, 100.0)), 0, policy=teacher)
    table: dict[int, list] = {0: [], 1: [], 2: []}
    for axis, targets in CALIB_TARGETS.items():
        for t in targets:
            target = np.zeros(3)
            target[axis] = t
            cp = target.copy()
            best = (np.inf, cp.copy())
            for it in range(iterations + 1):
                v, fell, _ = mean_velocity(loco, cp)
                err = target - v
                score = np.inf if fell else float(np.abs(err).sum())
                if score < best[0]:
                    best = (score, cp.copy())
                print(f"  calib axis {axis} target {t:+.2f} it {it} cmd {np.round(cp, 3)} "
                      f"v {np.round(v, 3)} fell {fell}", flush=True)
                if it < iterations:
                    cp = np.clip(cp + 0.8 * err, TEACHER_LOW, TEACHER_HIGH)
            table[axis].append((float(t), [float(x) for x in best[1] - target]))
    return Calibration(table)


def refine_calibration(student_np, calib: Calibration, gain: float = 0.8) -> dict:
    """One iterative-learning step on the labelling map from the student's own residuals.

    For each calibration target c, the student (fed c) achieves v_s(c); the map's offset at c
    moves by gain (c - v_s(c)) on all three axes, so the next labels ask the teacher for what
    the student still lacks (its imitation bias, e.g. a yaw drift the teacher does not have).
    """
    loco = LeggedLocomotion(LocomotionConfig(accel_max=(100.0, 100.0, 100.0)), 0,
                            policy=student_np)
    worst = 0.0
    for axis, entries in calib.table.items():
        for j, (t, d) in enumerate(entries):
            target = np.zeros(3)
            target[axis] = t
            v, fell, _ = mean_velocity(loco, target)
            err = np.zeros(3) if fell else target - v
            worst = max(worst, float(np.abs(err).max()))
            new = np.clip(target + np.array(d) + gain * err, TEACHER_LOW, TEACHER_HIGH) - target
            entries[j] = (t, [float(x) for x in new])
            print(f"  refine axis {axis} target {t:+.2f} student v {np.round(v, 3)} "
                  f"fell {fell}", flush=True)
    return {"worst_residual": worst}


# ---------------------------------------------------------------------------------------------
# student
# ---------------------------------------------------------------------------------------------


class Student(nn.Module):
    """obs (B, 85) -> actions (B, 23); parameter names read by the package's loader."""

    def __init__(self, hidden: tuple[int, ...], mean: np.ndarray, std: np.ndarray):
        super().__init__()
        self.interface = INTERFACE
        self.register_buffer("obs_mean", torch.as_tensor(mean, dtype=torch.float32))
        self.register_buffer("obs_std", torch.as_tensor(std, dtype=torch.float32))
        sizes = [jf.OBS_DIM, *hidden, jf.ACTION_DIM]
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in itertools.pairwise(sizes))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        h = (obs - self.obs_mean) / self.obs_std
        n = len(self.layers)
        i = 0
        for layer in self.layers:
            h = layer(h)
            if i < n - 1:
                h = torch.nn.functional.silu(h)
            i += 1
        return torch.tanh(h)

    def numpy_weights(self) -> dict[str, np.ndarray]:
        out = {"interface": np.array(INTERFACE),
               "obs_mean": self.obs_mean.numpy().copy(), "obs_std": self.obs_std.numpy().copy()}
        for i, layer in enumerate(self.layers):
            out[f"w{i}"] = layer.weight.detach().numpy().copy()
            out[f"b{i}"] = layer.bias.detach().numpy().copy()
        return out

    def numpy_policy(self) -> MlpPolicy:
        w = self.numpy_weights()
        n = len(self.layers)
        return MlpPolicy(w["obs_mean"], w["obs_std"], [w[f"w{i}"] for i in range(n)],
                         [w[f"b{i}"] for i in range(n)])


def export(student: Student, out: Path, meta: dict) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    w = student.numpy_weights()
    np.savez_compressed(out.with_suffix(".npz"), **w)
    module = torch.jit.script(student)
    module.save(str(out.with_suffix(".pt")))
    out.with_suffix(".json").write_text(json.dumps(meta, indent=1))


def fit(student: Student, obs: np.ndarray, act: np.ndarray, epochs: float, lr: float,
        batch: int = 1024, seed: int = 0) -> float:
    opt = torch.optim.Adam(student.parameters(), lr=lr)
    x = torch.from_numpy(obs)
    y = torch.from_numpy(act)
    n = len(x)
    steps = max(1, int(epochs * n / batch))
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, steps, eta_min=lr * 0.1)
    g = torch.Generator().manual_seed(seed)
    total = 0.0
    for s in range(steps):
        idx = torch.randint(0, n, (batch,), generator=g)
        loss = torch.mean((student(x[idx]) - y[idx]) ** 2)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        if s >= steps - 50:
            total += loss.item()
    return total / min(50, steps)


# ---------------------------------------------------------------------------------------------
# data collection
# ---------------------------------------------------------------------------------------------


class CommandSequence:
    """Piecewise-constant targets and linear ramps, 1-5 s segments, 10 % zero."""

    def __init__(self, rng: np.random.Generator, dt: float):
        self.rng, self.dt = rng, dt
        self.cmd = np.zeros(3)
        self._new_segment()

    def _target(self) -> np.ndarray:
        r = self.rng
        u = r.random()
        if u < 0.1:
            return np.zeros(3)
        t = r.uniform(CMD_LOW, CMD_HIGH)
        if u < 0.4:  # one or two axes only (straight walking, pure turns, side steps)
            t[r.random(3) < 0.5] = 0.0
        return t

    def _new_segment(self) -> None:
        r = self.rng
        self.left = int(r.uniform(1.0, 5.0) / self.dt)
        self.target = self._target()
        self.ramp = r.random() < 0.4
        self.rate = (self.target - self.cmd) / self.left

    def __call__(self) -> np.ndarray:
        if self.left <= 0:
            self._new_segment()
        self.left -= 1
        if self.ramp:
            self.cmd = self.cmd + self.rate
        else:
            self.cmd = self.target.copy()
        return self.cmd.copy()


class Mixer:
    """The acting policy: student w.p. beta (per tick), else teacher; records labels."""

    def __init__(self, teacher, student_np, calib: Calibration, rng, beta: float):
        self.teacher, self.student, self.calib = teacher, student_np, calib
        self.rng, self.beta = rng, beta
        self.noise_scale = 0.0
        self.obs: list[np.ndarray] = []
        self.labels: list[np.ndarray] = []

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if not self.obs and not self.labels and np.all(obs == 0.0):
            return np.zeros(jf.ACTION_DIM)  # the backend's construction-time interface probe
        noisy = obs + self.noise_scale * NOISE * self.rng.uniform(-1.0, 1.0, jf.OBS_DIM)
        teacher_obs = obs.copy()
        teacher_obs[jf.OBS_COMMAND] = self.calib(obs[jf.OBS_COMMAND])
        label = self.teacher(teacher_obs)
        self.obs.append(noisy.astype(np.float32))
        self.labels.append(label.astype(np.float32))
        if self.student is not None and self.rng.random() < self.beta:
            return self.student(noisy)
        return label


def collect(loco: LeggedLocomotion, mixer: Mixer, ticks: int, rng) -> dict:
    n = 0
    falls = episodes = 0
    while n < ticks:
        loco.reset(np.zeros(3), np.random.default_rng(0))
        mixer.noise_scale = float(rng.uniform(0.0, 1.0))
        seq = CommandSequence(rng, loco.ctrl_dt)
        next_push = int(rng.uniform(5.0, 10.0) / loco.ctrl_dt)
        episodes += 1
        for k in range(1000):
            loco.set_command(seq())
            if k == next_push:
                ang = rng.uniform(0, 2 * math.pi)
                mag = rng.uniform(0.1, 1.0)
                loco.data.qvel[0] += mag * math.cos(ang)
                loco.data.qvel[1] += mag * math.sin(ang)
                next_push += int(rng.uniform(5.0, 10.0) / loco.ctrl_dt)
            loco.step()
            n += 1
            if loco.fallen:
                falls += 1
                break
    return {"episodes": episodes, "falls": falls}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--teacher", default=REFERENCE,
                    help="reference ONNX (default: $RAVEN_REFERENCE_POLICY or "
                    "../shared/reference/t1_joystick_policy.onnx beside the checkout)")
    ap.add_argument("--out", default="raven_gym/robot/policies/t1_walk")
    ap.add_argument("--checkpoint", default="runs/distill/checkpoint.pt")
    ap.add_argument("--minutes", type=float, default=25.0, help="wall-time budget")
    ap.add_argument("--iterations", type=int, default=10)
    ap.add_argument("--ticks", type=int, default=60_000, help="ticks collected per iteration")
    ap.add_argument("--hidden", default="256,256,128")
    ap.add_argument("--max-samples", type=int, default=700_000)
    ap.add_argument("--no-calibration", action="store_true")
    ap.add_argument("--refine", type=int, default=0,
                    help="iterations of labelling-map refinement from the student's residuals "
                    "after DAgger (each: measure, collect --ticks, fine-tune)")
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    t_start = time.perf_counter()
    budget = 60.0 * args.minutes
    rng = np.random.default_rng(args.seed)
    teacher = load_policy(args.teacher)
    hidden = tuple(int(h) for h in args.hidden.split(","))
    ckpt_path = Path(args.checkpoint)
    ckpt_path.parent.mkdir(parents=True, exist_ok=True)
    log: dict = {"args": {k: v for k, v in vars(args).items() if k != "teacher"},
                 "iterations": []}

    start_it = 0
    student = None
    if args.resume and ckpt_path.exists():
        ck = torch.load(ckpt_path, weights_only=False)
        calib = Calibration.from_json(ck["calibration"])
        student = Student(hidden, ck["obs_mean"], ck["obs_std"])
        student.load_state_dict(ck["state_dict"])
        start_it = ck["iteration"] + 1
        log = ck["log"]
        # wall time of the run that wrote the checkpoint (its last iteration's elapsed time)
        log["wall_seconds"] = log["iterations"][-1]["elapsed_s"] if log["iterations"] else 0.0
        log["resume_args"] = {k: v for k, v in vars(args).items() if k != "teacher"}
        print(f"resumed at iteration {start_it}", flush=True)
    elif args.no_calibration:
        calib = Calibration()
    else:
        t0 = time.perf_counter()
        calib = calibrate(teacher)
        log["calibration_seconds"] = time.perf_counter() - t0
    log["calibration"] = calib.to_json()
    print("calibration", json.dumps(calib.to_json()), flush=True)

    cfg = LocomotionConfig()
    all_obs: list[np.ndarray] = []
    all_act: list[np.ndarray] = []
    for it in range(start_it, args.iterations):
        t_it = time.perf_counter()
        beta = 0.0 if student is None else min(1.0, 0.3 + 0.15 * it)
        mixer = Mixer(teacher, None if student is None else student.numpy_policy(), calib,
                      rng, beta)
        loco = LeggedLocomotion(cfg, 0, policy=mixer)
        stats = collect(loco, mixer, args.ticks, rng)
        all_obs.append(np.array(mixer.obs, dtype=np.float32))
        all_act.append(np.array(mixer.labels, dtype=np.float32))
        obs = np.concatenate(all_obs)[-args.max_samples :]
        act = np.concatenate(all_act)[-args.max_samples :]
        if student is None:
            mean = obs.mean(0)
            std = obs.std(0)
            std[std < 1e-3] = 1.0  # constant entries (head joints)
            student = Student(hidden, mean, std)
        t_fit = time.perf_counter()
        last = it == args.iterations - 1 or time.perf_counter() - t_start > budget * 0.85
        loss = fit(student, obs, act, epochs=10.0 if last else 2.0, lr=1e-3 if it < 3 else 5e-4,
                   seed=args.seed + it)
        entry = {"iteration": it, "beta": beta, "samples": len(obs), **stats, "loss": loss,
                 "collect_s": t_fit - t_it, "fit_s": time.perf_counter() - t_fit,
                 "elapsed_s": time.perf_counter() - t_start}
        log["iterations"].append(entry)
        print(json.dumps(entry), flush=True)
        torch.save({"iteration": it, "state_dict": student.state_dict(),
                    "obs_mean": student.obs_mean.numpy(), "obs_std": student.obs_std.numpy(),
                    "calibration": calib.to_json(), "log": log}, ckpt_path)
        export(student, Path(args.out), {"log": log})
        if last:
            break
    refine_obs: list[np.ndarray] = []
    refine_act: list[np.ndarray] = []
    for r in range(args.refine):
        t_it = time.perf_counter()
        stats = refine_calibration(student.numpy_policy(), calib)
        mixer = Mixer(teacher, student.numpy_policy(), calib, rng, 1.0)
        loco = LeggedLocomotion(cfg, 0, policy=mixer)
        stats.update(collect(loco, mixer, args.ticks, rng))
        refine_obs.append(np.array(mixer.obs, dtype=np.float32))
        refine_act.append(np.array(mixer.labels, dtype=np.float32))
        t_fit = time.perf_counter()
        loss = fit(student, np.concatenate(refine_obs), np.concatenate(refine_act),
                   epochs=3.0, lr=3e-4, seed=args.seed + 100 + r)
        entry = {"refine": r, **stats, "loss": loss, "collect_s": t_fit - t_it,
                 "fit_s": time.perf_counter() - t_fit,
                 "elapsed_s": time.perf_counter() - t_start}
        log["calibration"] = calib.to_json()
        log.setdefault("refine", []).append(entry)
        print(json.dumps(entry), flush=True)
        torch.save({"iteration": args.iterations - 1, "state_dict": student.state_dict(),
                    "obs_mean": student.obs_mean.numpy(), "obs_std": student.obs_std.numpy(),
                    "calibration": calib.to_json(), "log": log},
                   ckpt_path.with_name(ckpt_path.stem + "_refined.pt"))
        export(student, Path(args.out), {"log": log})
    log["wall_seconds"] += time.perf_counter() - t_start
    export(student, Path(args.out), {"log": log})
    print(f"done in {log['wall_seconds']:.0f} s -> {args.out}.npz / .pt", flush=True)


if __name__ == "__main__":
    main()
