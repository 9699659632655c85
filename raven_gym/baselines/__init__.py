"""The classical controllers raven_gym compares against and learns from.

They act in the registered environments through the :class:`Method` protocol, on the actor
observation alone, and sit below both :mod:`raven_gym.training` (where they are the imitation
teachers) and :mod:`raven_gym.evaluation` (where they are columns of the tables):

* :class:`FixedRadiusMpc` — the paper's MPC baseline: DAVG + cf-MPC with one constant planning
  radius for every obstacle (optionally with a command lead, ``lookahead``);
* :class:`MpcCommand` — the same MPC acting through ``DirectNav-v0``'s velocity commands;
* :class:`InflationHeuristic` — the hand-made delay-aware alternative to learning.
"""

from raven_gym.baselines.heuristic import InflationHeuristic
from raven_gym.baselines.method import (
    R_MAX,
    R_MIN,
    Method,
    actor_observation,
    format_radius,
    radius_range,
)
from raven_gym.baselines.mpc import FREE_FIRST_MOVE_S, FixedRadiusMpc, MpcCommand, lead_config

__all__ = [
    "FREE_FIRST_MOVE_S",
    "R_MAX",
    "R_MIN",
    "FixedRadiusMpc",
    "InflationHeuristic",
    "Method",
    "MpcCommand",
    "actor_observation",
    "format_radius",
    "lead_config",
    "radius_range",
]
