"""Evaluation of navigation methods on seeded episodes.

* :mod:`~raven_gym.evaluation.methods` — the methods compared: the classical ones of
  :mod:`raven_gym.baselines` (fixed-radius MPC, the delay-aware inflation heuristic) and
  learned policies;
* :mod:`~raven_gym.evaluation.runner` — the seeded runner (every method and delay on the same
  episodes, episode i reset with ``seed + i``) and trajectory traces;
* :mod:`~raven_gym.evaluation.stats` — 95 % confidence intervals (Wilson, t, bootstrap) and
  paired differences;
* :mod:`~raven_gym.evaluation.formatting` — the paper-style tables with intervals;
* :mod:`~raven_gym.evaluation.records` — JSON records of results.

The result tables built on this package (Table I, Table II) are :mod:`raven_gym.results`.

``eval.py`` is the command line over this package.
"""

from raven_gym.evaluation.formatting import format_ci_table, format_paired_table
from raven_gym.evaluation.methods import (
    DEFAULT_MODEL_DIRS,
    FixedRadiusMpc,
    InflationHeuristic,
    LearnedMethodUnavailable,
    LearnedPolicy,
    Method,
    ModelNotFoundError,
    PolicyLike,
    actor_observation,
    train_command,
)
from raven_gym.evaluation.runner import (
    Column,
    EpisodeResult,
    EpisodeTrace,
    Evaluation,
    TraceObserver,
    episode_seeds,
    run_column,
    setting_env_kwargs,
)
from raven_gym.evaluation.stats import (
    Interval,
    bootstrap_interval,
    column_intervals,
    paired_difference,
    paired_differences,
    t_interval,
    wilson_interval,
)

__all__ = [
    "DEFAULT_MODEL_DIRS",
    "Column",
    "EpisodeResult",
    "EpisodeTrace",
    "Evaluation",
    "FixedRadiusMpc",
    "InflationHeuristic",
    "Interval",
    "LearnedMethodUnavailable",
    "LearnedPolicy",
    "Method",
    "ModelNotFoundError",
    "PolicyLike",
    "TraceObserver",
    "actor_observation",
    "bootstrap_interval",
    "column_intervals",
    "episode_seeds",
    "format_ci_table",
    "format_paired_table",
    "paired_difference",
    "paired_differences",
    "run_column",
    "setting_env_kwargs",
    "t_interval",
    "train_command",
    "wilson_interval",
]
