"""Rerun recordings of RAVEN episodes (headless: always written to an ``.rrd`` file).

Entity layout of one recorded episode under ``<prefix>`` (e.g. ``mpc/delay_0.06/ep_000``):

    <prefix>/scene/...            the MuJoCo scene (T1 bodies, obstacle cylinders, goal marker)
                                  via ``rerun_loader_mjcf``, body transforms every tick
    <prefix>/keep_out             keep-out circles r_pen (static obstacles: once per episode;
                                  moving ones: again as they move)
    <prefix>/physical             physical obstacle radii (the same)
    <prefix>/inflation            planning radii chosen this tick (``RavenMeta-v0`` methods:
                                  fixed, heuristic or learned radii; they change over time)
    <prefix>/command              the velocity command sent this tick, as a world-frame arrow
                                  from the robot (any method: MPC output or an RL policy's action)
    <prefix>/graph_edges          visibility-graph edges of this tick's plan
    <prefix>/path                 planned path
    <prefix>/mpc_horizon          MPC predicted positions
    <prefix>/trajectory           true positions so far
    <prefix>/start, /goal         start and goal poses (arrows)
    metrics/<prefix>/<name>       scalar time series (clearance, penetration, command/vx|vy|wz,
                                  radius/<j>, reward terms)

Time lines: ``sim_time`` (seconds since the episode's reset) and ``tick``.
"""

from __future__ import annotations

import math
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import rerun as rr
from rerun_loader_mjcf import MJCFLogger

_Z = 0.01  # height of the 2-D overlays above the floor [m]


def circle_strip(center: np.ndarray, radius: float, n: int = 64, z: float = _Z) -> np.ndarray:
    """(n + 1, 3) closed polyline of a circle in the plane z."""
    t = np.linspace(0.0, 2.0 * math.pi, n + 1)
    return np.column_stack(
        [center[0] + radius * np.cos(t), center[1] + radius * np.sin(t), np.full(n + 1, z)]
    )


def _lift(xy: np.ndarray, z: float = _Z) -> np.ndarray:
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    return np.column_stack([xy, np.full(xy.shape[0], z)])


class EpisodeRecorder:
    """Writes RAVEN episodes to one ``.rrd`` recording.

    Usage::

        rec = EpisodeRecorder("out.rrd")
        obs, info = env.reset(seed=0)
        rec.begin_episode(env.unwrapped, "mpc/ep_000")
        while not done:
            obs, r, term, trunc, info = env.step(action)
            rec.log_step(env.unwrapped, info)
        rec.end_episode(info.get("episode_metrics"))
        rec.close()

    Args:
        path: destination ``.rrd`` file (parent folders are created).
        application_id: rerun application id.
        every: log the 3-D bodies and overlays every ``every`` ticks (scalars every tick).
    """

    def __init__(self, path: str | FsPath, application_id: str = "raven_gym", every: int = 2):
        self.path = FsPath(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # A fixed recording id keeps the file content a function of the episodes only.
        self.rec = rr.RecordingStream(application_id, recording_id="raven_gym")
        self.rec.save(str(self.path))
        self.every = max(1, int(every))
        self._prefix = ""
        self._mjcf: MJCFLogger | None = None
        self._traj: list[np.ndarray] = []
        self._tick = 0
        self.rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    # ------------------------------------------------------------------ episode
    def begin_episode(self, env: Any, prefix: str) -> None:
        """Log the static scene of the episode that ``env`` (unwrapped) has just reset."""
        self._prefix = prefix.strip("/")
        self._traj = [env.pose[:2].copy()]
        self._tick = 0
        self._set_time(0.0)
        self._mjcf = MJCFLogger(env.robot.model, entity_path_prefix=f"{self._prefix}/scene")
        self._mjcf.log_model(recording=self.rec)
        self._mjcf.log_data(env.robot.data, recording=self.rec)
        centers = env.obstacle_centers
        if centers.shape[0]:
            self._log_obstacles(env, centers)
        sc = env.scenario
        for name, pose, color in (
            ("start", sc.start, [40, 90, 230]),
            ("goal", sc.goal, [40, 180, 60]),
        ):
            self.rec.log(
                f"{self._prefix}/{name}",
                rr.Arrows3D(
                    origins=[[pose[0], pose[1], _Z]],
                    vectors=[[0.5 * math.cos(pose[2]), 0.5 * math.sin(pose[2]), 0.0]],
                    colors=[color],
                    radii=0.02,
                ),
            )

    def _log_obstacles(self, env: Any, centers: np.ndarray) -> None:
        """Keep-out circles, physical cylinders and centres at ``centers`` (at the current
        time: moving obstacles are logged again as they move)."""
        r_pen = env.task.r_pen
        phys = env.locomotion_config.obstacle_radius
        self.rec.log(
            f"{self._prefix}/keep_out",
            rr.LineStrips3D(
                [circle_strip(c, r_pen) for c in centers], colors=[230, 60, 60], radii=0.01
            ),
        )
        self.rec.log(
            f"{self._prefix}/physical",
            rr.LineStrips3D(
                [circle_strip(c, phys) for c in centers], colors=[250, 150, 180], radii=0.01
            ),
        )
        self.rec.log(
            f"{self._prefix}/centers",
            rr.Points3D(_lift(centers), colors=[220, 30, 30], radii=0.05),
        )

    def log_step(self, env: Any, info: dict[str, Any]) -> None:
        """Log one environment step (call after ``env.step``)."""
        self._tick += 1
        t = float(info["time"])
        self._set_time(t)
        pose = info["pose"]
        self._traj.append(np.asarray(pose[:2], dtype=np.float64).copy())
        p = self._prefix
        m = f"metrics/{p}"
        self.rec.log(f"{m}/min_clearance", rr.Scalars(float(info["min_clearance"])))
        self.rec.log(f"{m}/penetration_depth", rr.Scalars(float(info["penetration_depth"])))
        cmd = np.asarray(info["command"], dtype=np.float64)
        for i, name in enumerate(("vx", "vy", "wz")):
            self.rec.log(f"{m}/command/{name}", rr.Scalars(float(cmd[i])))
        radii = info.get("radii")
        if radii is not None:
            for j, r in enumerate(np.asarray(radii)):
                self.rec.log(f"{m}/radius/{j}", rr.Scalars(float(r)))
        terms = {k: v for k, v in info.items() if k.startswith("reward_")}
        for k, v in terms.items():
            self.rec.log(f"{m}/reward/{k[7:]}", rr.Scalars(float(v)))
        done = bool(info.get("is_success") or info.get("fell"))
        if self._tick % self.every and not done:
            return
        self._mjcf.log_data(env.robot.data, recording=self.rec)
        moving = info.get("obstacle_positions")
        if moving is not None and len(moving):  # the circles move with the obstacles
            self._log_obstacles(env, np.asarray(moving, dtype=np.float64))
        c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
        self.rec.log(
            f"{p}/command",
            rr.Arrows3D(
                origins=[[float(pose[0]), float(pose[1]), 2 * _Z]],
                vectors=[[c * cmd[0] - s * cmd[1], s * cmd[0] + c * cmd[1], 0.0]],
                colors=[[20, 160, 160]],
                radii=0.02,
            ),
        )
        self.rec.log(
            f"{p}/trajectory",
            rr.LineStrips3D([_lift(np.array(self._traj))], colors=[40, 90, 230], radii=0.015),
        )
        if radii is not None:
            centers = env.obstacle_centers
            self.rec.log(
                f"{p}/inflation",
                rr.LineStrips3D(
                    [circle_strip(c, float(r)) for c, r in zip(centers, radii)],
                    colors=[255, 150, 30],
                    radii=0.012,
                ),
            )
        ctrl = getattr(env, "last_control", None) or {}
        path = ctrl.get("path")
        if path is not None:
            self.rec.log(
                f"{p}/path",
                rr.LineStrips3D([_lift(path.points(0.05))], colors=[230, 30, 30], radii=0.02),
            )
            edges = np.asarray(path.edges, dtype=np.float64).reshape(-1, 2, 2)
            if edges.size:
                self.rec.log(
                    f"{p}/graph_edges",
                    rr.LineStrips3D([_lift(e) for e in edges], colors=[60, 120, 255], radii=0.004),
                )
        mpc = ctrl.get("mpc")
        if mpc is not None:
            self.rec.log(
                f"{p}/mpc_horizon",
                rr.LineStrips3D(
                    [_lift(mpc.states[:, :2], 0.02)], colors=[160, 40, 200], radii=0.015
                ),
            )

    def end_episode(self, metrics: Any = None) -> None:
        """Log the episode's summary metrics as a text document."""
        if metrics is None:
            return
        d = metrics.as_dict() if hasattr(metrics, "as_dict") else dict(metrics)
        lines = "\n".join(f"| {k} | {v} |" for k, v in d.items())
        self.rec.log(
            f"{self._prefix}/summary",
            rr.TextDocument(f"| metric | value |\n|---|---|\n{lines}", media_type="text/markdown"),
        )

    def close(self) -> None:
        """Flush everything to the file and close it (idempotent). Call it on every exit path:
        a recording that is never closed can end truncated."""
        if self.rec is None:
            return
        self.rec.flush()
        self.rec.disconnect()
        self.rec = None

    def _set_time(self, t: float) -> None:
        self.rec.set_time("sim_time", duration=t)
        self.rec.set_time("tick", sequence=self._tick)


class RecordingObserver:
    """Evaluation-runner observer that records the first ``episodes`` episodes of every column
    with an :class:`EpisodeRecorder` under ``<column key>/ep_<seed>``."""

    def __init__(self, recorder: EpisodeRecorder, episodes: int = 1) -> None:
        self.recorder = recorder
        self.episodes = int(episodes)
        self._active = False

    def on_reset(self, column: Any, index: int, seed: int, env: Any, info: dict[str, Any]) -> None:
        self._active = index < self.episodes
        if self._active:
            self.recorder.begin_episode(env.unwrapped, f"{column.key}/ep_{seed:03d}")

    def on_step(self, column: Any, index: int, env: Any, info: dict[str, Any]) -> None:
        if self._active:
            self.recorder.log_step(env.unwrapped, info)

    def on_end(self, column: Any, index: int, env: Any, result: Any) -> None:
        if self._active:
            self.recorder.end_episode(result.metrics)
        self._active = False
