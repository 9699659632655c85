"""DAVG visibility-graph planner among circular obstacles.

Layout:

* :mod:`~raven_gym.planning.davg.planner` — :class:`VisibilityGraphPlanner`, the public
  facade: argument checks, shrinking when the start or goal is inside an obstacle, removal of
  duplicate and nested obstacles, status, dispatch to a solver.
* :mod:`~raven_gym.planning.davg.path` — :class:`Path` and its :class:`LineSegment` /
  :class:`ArcSegment` pieces; :mod:`~raven_gym.planning.davg.path_kernels` its compiled
  arc-length projection and sampling.
* :mod:`~raven_gym.planning.davg.circles` — the exact tangent-graph solver (``shape="circle"``).
* :mod:`~raven_gym.planning.davg.polygons` — the polygon vertex-graph solver
  (``shape="polygon"``).
"""

from raven_gym.planning.davg.path import PATH_STATUSES, ArcSegment, LineSegment, Path
from raven_gym.planning.davg.planner import MAX_POLYGON_SIDES, VisibilityGraphPlanner

__all__ = [
    "MAX_POLYGON_SIDES",
    "PATH_STATUSES",
    "ArcSegment",
    "LineSegment",
    "Path",
    "VisibilityGraphPlanner",
]
