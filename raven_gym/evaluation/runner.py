"""Seeded evaluation runner.

Every method and every delay runs the **same** seeded episodes: episode ``i`` of an evaluation
is reset with ``seed + i``, so the scenario (start, goal, obstacles) and every noise draw are
identical across the columns of a table and results can be compared pair by pair.

The horizon is the environment's own: an episode runs until the env reports ``terminated`` or
``truncated``, and its metrics are the ``info["episode_metrics"]`` the env attaches to that
last step.

Usage::

    from raven_gym.evaluation import Evaluation, FixedRadiusMpc, InflationHeuristic

    ev = Evaluation([FixedRadiusMpc(1.0), InflationHeuristic()], delays=[0.0, 0.06],
                    episodes=50, seed=1000, env_kwargs=setting_env_kwargs("random"))
    ev.make_envs()          # builds (and so validates) every column's env before running
    ev.run()                # or ev.run(observers=[...], stop=flag, progress=tqdm_bar)
    for col in ev.columns: col.label, col.metrics
    ev.close()

An *observer* watches episodes without influencing them (recordings, trajectory traces): any
object with ``on_reset(column, index, seed, env, info)``, ``on_step(column, index, env, info)`` and
``on_end(column, index, env, result)`` (all optional).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from raven_gym._validation import require_int, require_non_negative
from raven_gym.baselines import Method
from raven_gym.metrics import EpisodeMetrics


@dataclass(frozen=True)
class EpisodeResult:
    """One finished episode: its reset seed and metrics."""

    seed: int
    metrics: EpisodeMetrics

    def as_dict(self) -> dict[str, Any]:
        return {"seed": self.seed, **self.metrics.as_dict()}


@dataclass
class Column:
    """One (method, delay) column of an evaluation, with the episodes finished so far.

    ``delay`` is the command delay [s], or the name of a robustness profile (``"robust"``)
    whose env draws the delay per episode (``env_kwargs`` then holds ``profile``, no
    ``delay``)."""

    method: Method
    delay: float | str
    env_kwargs: dict[str, Any]
    results: list[EpisodeResult] = field(default_factory=list)
    env: Any = None

    @property
    def label(self) -> str:
        """Table label, e.g. ``"MPC 1 m @ 0.06 s"`` or ``"MPC 1 m @ robust"``."""
        if isinstance(self.delay, str):
            return f"{self.method.name} @ {self.delay}"
        return f"{self.method.name} @ {self.delay:g} s"

    @property
    def key(self) -> str:
        """Path-safe identifier, e.g. ``"mpc_1/delay_0.06"`` or ``"mpc_1/robust"``."""
        if isinstance(self.delay, str):
            return f"{self.method.key}/{self.delay}"
        return f"{self.method.key}/delay_{self.delay:g}"

    @property
    def metrics(self) -> list[EpisodeMetrics]:
        return [r.metrics for r in self.results]

    @property
    def seeds(self) -> list[int]:
        return [r.seed for r in self.results]


def episode_seeds(seed: int, episodes: int) -> list[int]:
    """Reset seeds of an evaluation: episode i uses ``seed + i``."""
    seed = require_int("seed", seed, minimum=0)
    episodes = require_int("episodes", episodes, minimum=1)
    return [seed + i for i in range(episodes)]


def setting_env_kwargs(
    scenario: str = "random",
    sigmas: Sequence[float] = (0.0, 0.0, 0.0),
    **extra: Any,
) -> dict[str, Any]:
    """Environment kwargs of an evaluation setting shared by all columns: the scenario, fixed
    noise levels ``(sigma_pos [m], sigma_psi [rad], sigma_obs [m])`` and any ``extra`` env
    arguments (e.g. ``locomotion="base"``). The delay is set per column."""
    if len(sigmas) != 3:
        raise ValueError(f"sigmas must be (sigma_pos, sigma_psi, sigma_obs), got {sigmas!r}")
    names = ("sigma_pos", "sigma_psi", "sigma_obs")
    out: dict[str, Any] = {"scenario": scenario}
    out.update({n: require_non_negative(n, s) for n, s in zip(names, sigmas)})
    out.update(extra)
    return out


def delay_env_kwargs(delay: float | str) -> dict[str, Any]:
    """The env argument of a column's ``delay``: ``{"delay": seconds}`` or, for a profile
    name, ``{"profile": name}``."""
    return {"profile": delay} if isinstance(delay, str) else {"delay": delay}


def _call(observers: Sequence[Any], hook: str, *args: Any) -> None:
    for obs in observers:
        fn = getattr(obs, hook, None)
        if fn is not None:
            fn(*args)


def run_column(
    column: Column,
    seeds: Sequence[int],
    *,
    observers: Sequence[Any] = (),
    stop: Callable[[], bool] | None = None,
    progress: Any = None,
) -> bool:
    """Run ``column``'s method on the episodes ``seeds`` (appending to ``column.results``).

    ``stop()`` is polled before every step; when it returns True the episode in progress is
    dropped and the function returns False (True when every episode finished). ``progress``
    (e.g. a tqdm bar) gets ``update(1)`` per finished episode.
    """
    env = column.env if column.env is not None else make_column_env(column)
    method = column.method
    for index, seed in enumerate(seeds):
        if stop is not None and stop():
            return False
        obs, info = env.reset(seed=int(seed))
        method.reset(env, info)
        _call(observers, "on_reset", column, index, int(seed), env, info)
        while True:
            if stop is not None and stop():
                return False
            obs, _, terminated, truncated, info = env.step(method.act(obs, env))
            _call(observers, "on_step", column, index, env, info)
            if terminated or truncated:
                break
        metrics = info.get("episode_metrics")
        if metrics is None:
            raise RuntimeError(
                f"{column.label}: the episode with seed {seed} ended without "
                "info['episode_metrics'] (a wrapper truncated it before the env's own horizon)"
            )
        result = EpisodeResult(int(seed), metrics)
        column.results.append(result)
        _call(observers, "on_end", column, index, env, result)
        if progress is not None:
            progress.update(1)
    return True


def make_column_env(column: Column) -> Any:
    """Build (and keep) the env of ``column``; a ``ValueError`` names the column."""
    if column.env is None:
        try:
            column.env = gym.make(column.method.env_id, **column.env_kwargs)
        except ValueError as exc:
            raise ValueError(f"{column.label}: {exc}") from None
    return column.env


class Evaluation:
    """All (method, delay) columns of one evaluation on the same seeded episodes.

    Args:
        methods: the methods (:class:`~raven_gym.evaluation.methods.Method`), in column order.
        delays: command delays [s], each >= 0, or profile names (``"robust"``: the env draws
            the delay, the noise and the rest per episode); every method runs at every one.
        episodes: episodes per column (>= 1).
        seed: episode i uses ``seed + i`` (>= 0).
        env_kwargs: setting shared by all columns (:func:`setting_env_kwargs`); each column adds
            its method's ``env_kwargs()`` and ``delay``.
    """

    def __init__(
        self,
        methods: Sequence[Method],
        delays: Sequence[float],
        *,
        episodes: int,
        seed: int = 0,
        env_kwargs: dict[str, Any] | None = None,
    ) -> None:
        if not methods:
            raise ValueError("methods must name at least one method")
        if not delays:
            raise ValueError("delays must hold at least one delay")
        self.seeds = episode_seeds(seed, episodes)
        self.seed = int(seed)
        self.episodes = len(self.seeds)
        self.delays = [d if isinstance(d, str) else require_non_negative("delay", d)
                       for d in delays]
        self.methods = list(methods)
        self.env_kwargs = dict(env_kwargs or {})
        self.columns = [
            Column(m, d, {**self.env_kwargs, **m.env_kwargs(), **delay_env_kwargs(d)})
            for m in self.methods
            for d in self.delays
        ]
        labels = [c.label for c in self.columns]
        dupes = sorted({x for x in labels if labels.count(x) > 1})
        if dupes:
            raise ValueError(f"methods and delays give duplicate columns: {dupes}")
        self.interrupted = False

    @property
    def total_episodes(self) -> int:
        return self.episodes * len(self.columns)

    @property
    def finished_episodes(self) -> int:
        return sum(len(c.results) for c in self.columns)

    def make_envs(self) -> None:
        """Build every column's env now (so that bad settings fail before any episode runs)."""
        for c in self.columns:
            make_column_env(c)

    def run(
        self,
        *,
        observers: Sequence[Any] = (),
        stop: Callable[[], bool] | None = None,
        progress: Any = None,
    ) -> bool:
        """Run every column (method-major, then delay); False if ``stop()`` ended it early
        (``interrupted`` is then True and the columns hold the finished episodes)."""
        for c in self.columns:
            if not run_column(c, self.seeds, observers=observers, stop=stop, progress=progress):
                self.interrupted = True
                return False
        return True

    def column(self, method: Method | str, delay: float) -> Column:
        """The column of ``method`` (object or name) at ``delay``."""
        for c in self.columns:
            if (c.method is method or c.method.name == method) and c.delay == delay:
                return c
        raise KeyError(f"no column for {method!r} at delay {delay}")

    def close(self) -> None:
        for c in self.columns:
            if c.env is not None:
                c.env.close()
                c.env = None


@dataclass
class EpisodeTrace:
    """What happened in one episode, tick by tick (for figures).

    Attributes:
        seed: reset seed.
        start, goal: (3,) poses (x [m], y [m], psi [rad]).
        centers: (K, 2) obstacle centres [m].
        r_pen: keep-out radius [m]; r_phys: physical obstacle radius [m].
        times: (T+1,) [s]; poses: (T+1, 3) true poses, row 0 the reset state.
        commands: (T, 3) body-frame commands (vx, vy, wz) sent each step.
        radii: (T, K) planning radii each step [m] (``RavenMeta-v0`` methods), else ``None``.
        first_plan: (M, 2) the first planned path, sampled every 5 cm, or ``None``.
        metrics: the episode's metrics.
        obstacle_tracks: (T+1, K, 2) the obstacle centres at every step (moving obstacles),
            else ``None`` (``centers`` is then where they stand; with motion, where they
            started).
    """

    seed: int
    start: np.ndarray
    goal: np.ndarray
    centers: np.ndarray
    r_pen: float
    r_phys: float
    times: np.ndarray
    poses: np.ndarray
    commands: np.ndarray
    radii: np.ndarray | None
    first_plan: np.ndarray | None
    metrics: EpisodeMetrics | None = None
    obstacle_tracks: np.ndarray | None = None

    @property
    def radii_vary(self) -> bool:
        """True when the planning radii changed during the episode (adaptive methods)."""
        return self.radii is not None and len(self.radii) > 0 and bool(np.ptp(self.radii) > 1e-9)


class TraceObserver:
    """Collects :class:`EpisodeTrace` of the first ``episodes`` episodes of every column into
    ``traces[column.label]`` (a list, in episode order)."""

    def __init__(self, episodes: int = 1) -> None:
        self.episodes = require_int("episodes", episodes, minimum=0)
        self.traces: dict[str, list[EpisodeTrace]] = {}
        self._cur: dict[str, Any] | None = None

    def on_reset(
        self, column: Column, index: int, seed: int, env: Any, info: dict[str, Any]
    ) -> None:
        self._cur = None
        if index >= self.episodes:
            return
        u = env.unwrapped
        self._cur = {
            "times": [float(info["time"])],
            "poses": [np.asarray(info["pose"], dtype=np.float64).copy()],
            "commands": [],
            "radii": [],
            "tracks": ([np.asarray(info["obstacle_positions"], dtype=np.float64)]
                       if "obstacle_positions" in info else None),
            "plan": None,
            "scene": (
                u.scenario.start.copy(),
                u.scenario.goal.copy(),
                u.obstacle_centers,
                float(u.task.r_pen),
                float(u.locomotion_config.obstacle_radius),
            ),
        }

    def on_step(self, column: Column, index: int, env: Any, info: dict[str, Any]) -> None:
        cur = self._cur
        if cur is None:
            return
        cur["times"].append(float(info["time"]))
        cur["poses"].append(np.asarray(info["pose"], dtype=np.float64).copy())
        cur["commands"].append(np.asarray(info["command"], dtype=np.float64).copy())
        if "radii" in info:
            cur["radii"].append(np.asarray(info["radii"], dtype=np.float64).copy())
        if cur["tracks"] is not None:
            cur["tracks"].append(np.asarray(info["obstacle_positions"], dtype=np.float64))
        if cur["plan"] is None:
            path = (getattr(env.unwrapped, "last_control", None) or {}).get("path")
            if path is not None:
                cur["plan"] = np.asarray(path.points(0.05), dtype=np.float64)

    def on_end(self, column: Column, index: int, env: Any, result: EpisodeResult) -> None:
        cur = self._cur
        if cur is None:
            return
        start, goal, centers, r_pen, r_phys = cur["scene"]
        k = centers.shape[0]
        trace = EpisodeTrace(
            seed=result.seed,
            start=start,
            goal=goal,
            centers=centers,
            r_pen=r_pen,
            r_phys=r_phys,
            times=np.array(cur["times"]),
            poses=np.array(cur["poses"]).reshape(-1, 3),
            commands=np.array(cur["commands"]).reshape(-1, 3),
            radii=np.array(cur["radii"]).reshape(-1, k) if cur["radii"] else None,
            first_plan=cur["plan"],
            metrics=result.metrics,
            obstacle_tracks=(None if cur["tracks"] is None
                             else np.array(cur["tracks"]).reshape(-1, k, 2)),
        )
        self.traces.setdefault(column.label, []).append(trace)
        self._cur = None


__all__ = [
    "Column",
    "EpisodeResult",
    "EpisodeTrace",
    "Evaluation",
    "TraceObserver",
    "delay_env_kwargs",
    "episode_seeds",
    "make_column_env",
    "run_column",
    "setting_env_kwargs",
]
