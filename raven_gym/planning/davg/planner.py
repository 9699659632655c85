"""DAVG planner facade: argument checks, shrinking, duplicate removal, dispatch to a solver.

The robot is a point; obstacle ``j`` is the open disc of centre ``c_j`` and planning radius
``r_j`` (the inflated keep-out circle chosen by the meta-policy). Two obstacle shapes share one
API:

``shape="circle"`` (default)
    The exact tangent visibility graph of the discs (:mod:`~raven_gym.planning.davg.circles`):
    with ``turn_weight = 0`` the returned path is the true shortest path in the free space.
``shape="polygon"``
    Each disc replaced by its circumscribed regular ``sides``-gon, vertex visibility graph
    (:mod:`~raven_gym.planning.davg.polygons`).

**Cost.** ``J = L + w_turn · Θ`` with ``L`` the path length [m] and ``Θ`` the total heading
change [rad]: the turn from the start heading onto the first segment, the turning along the
path, and the turn from the last segment onto the goal heading (each point turn counts its
absolute wrapped angle).

**Robustness** (never an exception inside :meth:`VisibilityGraphPlanner.plan` for these; see
:attr:`Path.status`):

* ``K = 0`` and ``start == goal`` are ordinary inputs.
* If the start or the goal lies inside an obstacle, that obstacle's planning radius is shrunk
  to ``distance - margin`` (``margin`` = 1e-6 m by default; in polygon mode the apothem is
  shrunk to the polygon gauge ``max_k n_k·(p - c) - margin``) so the point lies just outside;
  the status reports it and :attr:`Path.radii` holds the radii actually used. Points within
  ``margin`` of a boundary (but outside) are shrunk by less than ``margin`` without a status
  change. An obstacle whose shrunk radius would be below ``margin`` (the point is at its
  centre) is dropped (radius 0).
* Duplicate and nested obstacles (two detections of one object, a disc inside another,
  internally tangent discs) are ordinary input: an obstacle that lies inside another one (up
  to ``GEOM_TOL``) does not change the free space and is left out of the graph; of identical
  obstacles the first is kept.
* If no path exists (e.g. the start is enclosed by overlapping obstacles) the straight
  start-goal line is returned with status ``"no_path"``.

**Pruning** (``prune=True``, DAVG's active-obstacle set): plan only among the obstacles that the
straight start-goal segment enters; while the resulting path enters an obstacle outside the set,
add those and replan. The answer (cost) never changes.
"""

from __future__ import annotations

import math
from functools import partial
from typing import Any

import numpy as np

from raven_gym._validation import require_array, require_choice, require_int
from raven_gym.config import PLANNER_SHAPES, PlannerConfig
from raven_gym.planning.davg.circles import drop_contained, graph_edges, solve_circles
from raven_gym.planning.davg.path import Path, build_path, path_status
from raven_gym.planning.davg.polygons import MAX_POLYGON_SIDES, PolygonSolver
from raven_gym.planning.geometry import GEOM_TOL

__all__ = ["MAX_POLYGON_SIDES", "VisibilityGraphPlanner"]


class VisibilityGraphPlanner:
    """DAVG planner: shortest path (length + turning cost) around circular obstacles.

    Args:
        shape: ``"circle"`` (exact tangent graph) or ``"polygon"`` (circumscribed polygons).
        sides: polygon sides, ``3 <= sides <= MAX_POLYGON_SIDES`` (used with
            ``shape="polygon"``; checked for both shapes).
        turn_weight: ``w_turn`` [m/rad] in ``cost = length + w_turn · heading_change``.
        prune: DAVG active-obstacle pruning (same answer, fewer obstacles in the graph).
        margin: [m] how far outside a shrunk obstacle the start/goal ends up (see module doc).

    A planner holds no per-call state: one instance may plan any number of scenes.

    Example:
        >>> planner = VisibilityGraphPlanner(turn_weight=0.0)
        >>> path = planner.plan((0, 0, 0), (4, 0, 0), [[2.0, 0.0]], [1.0])
        >>> round(path.length, 4)  # 2 tangents of sqrt(3) + arc of pi/3
        4.5113
    """

    def __init__(
        self,
        shape: str = "circle",
        sides: int = 6,
        turn_weight: float = 0.3,
        prune: bool = False,
        margin: float = 1e-6,
    ) -> None:
        self.shape = require_choice("shape", shape, PLANNER_SHAPES)
        self.sides = require_int("sides", sides, minimum=3)
        if self.sides > MAX_POLYGON_SIDES:
            raise ValueError(
                f"sides must be an integer in [3, {MAX_POLYGON_SIDES}], got {sides!r}: the "
                f"polygon graph's memory grows as (K·sides)³, and at {MAX_POLYGON_SIDES} sides "
                f"the polygon is already within 0.5 % of the circle (use shape='circle' for "
                f"the exact disc)"
            )
        tw = float(turn_weight) if np.ndim(turn_weight) == 0 else np.nan
        if not np.isfinite(tw) or tw < 0.0:
            raise ValueError(f"turn_weight must be a finite number >= 0, got {turn_weight!r}")
        self.turn_weight = tw
        if not isinstance(prune, (bool, np.bool_)):
            raise ValueError(f"prune must be a bool, got {prune!r}")
        self.prune = bool(prune)
        mg = float(margin) if np.ndim(margin) == 0 else np.nan
        if not np.isfinite(mg) or not 10.0 * GEOM_TOL <= mg <= 0.1:
            raise ValueError(f"margin must be a number in [{10 * GEOM_TOL}, 0.1] m, got {margin!r}")
        self.margin = mg
        self._polygons = PolygonSolver(self.sides)

    @classmethod
    def from_config(cls, config: PlannerConfig) -> VisibilityGraphPlanner:
        """Build a planner from a :class:`~raven_gym.config.PlannerConfig`."""
        if not isinstance(config, PlannerConfig):
            raise ValueError(f"config must be a PlannerConfig, got {config!r}")
        return cls(
            shape=config.shape,
            sides=config.sides,
            turn_weight=config.turn_weight,
            prune=config.prune,
        )

    def __repr__(self) -> str:
        return (
            f"VisibilityGraphPlanner(shape={self.shape!r}, sides={self.sides}, "
            f"turn_weight={self.turn_weight}, prune={self.prune})"
        )

    # -- public -----------------------------------------------------------------------------

    def plan(self, start: Any, goal: Any, centers: Any, radii: Any) -> Path:
        """Plan from ``start`` to ``goal`` around the obstacles.

        Args:
            start, goal: ``(3,)`` poses ``(x [m], y [m], ψ [rad])``.
            centers: ``(K, 2)`` obstacle centres [m] (``K = 0`` allowed).
            radii: ``(K,)`` planning radii [m], ``>= 0`` (0 means no obstacle).

        Returns:
            :class:`Path`. Expected failures are reported in ``Path.status``, never raised.

        Raises:
            ValueError: wrong shapes, non-finite values or negative radii, naming the argument.
        """
        s = require_array("start", start, (3,))
        g = require_array("goal", goal, (3,))
        if np.size(centers) == 0:
            centers = np.zeros((0, 2))
        c = require_array("centers", centers, (None, 2))
        r = require_array("radii", radii, (c.shape[0],), minimum=0.0)
        return self._plan(s, g, c, r)

    def plan_checked(
        self, start: np.ndarray, goal: np.ndarray, centers: np.ndarray, radii: np.ndarray
    ) -> Path:
        """:meth:`plan` for inputs the caller has already checked (the per-tick entry point).

        Args:
            start, goal: ``(3,)`` float64 arrays, finite.
            centers: ``(K, 2)`` float64 array, finite.
            radii: ``(K,)`` float64 array, finite, ``>= 0``.

        Nothing is validated (wrong input gives undefined results, not a ``ValueError``); the
        arrays are only read, never kept or modified. Same result as :meth:`plan`.
        """
        return self._plan(start.copy(), goal.copy(), centers, radii)

    # -- internals --------------------------------------------------------------------------

    def _plan(self, s: np.ndarray, g: np.ndarray, c: np.ndarray, r: np.ndarray) -> Path:
        """Plan on checked arrays; takes ownership of ``s`` and ``g`` (they end up in the
        read-only :class:`Path`)."""
        if self.shape == "circle":
            return self._plan_circles(s, g, c, r)
        return self._plan_polygons(s, g, c, r)

    def _plan_circles(self, s: np.ndarray, g: np.ndarray, c: np.ndarray, r: np.ndarray) -> Path:
        """Circle mode on Python floats (at these sizes numpy's per-call overhead would
        dominate)."""
        sl, gl, cl, rl = s.tolist(), g.tolist(), c.tolist(), r.tolist()
        (sx, sy, _), (gx, gy, _) = sl, gl
        margin = self.margin
        # Shrink: both points at least `margin` outside; drop what gets smaller than `margin`.
        used: list[float] = []
        inside_s = inside_g = False
        for (x, y), ri in zip(cl, rl):
            ds = math.hypot(sx - x, sy - y)
            dg = math.hypot(gx - x, gy - y)
            if ds < ri:
                inside_s = True
            if dg < ri:
                inside_g = True
            u = (ds if ds < dg else dg) - margin
            if ri < u:
                u = ri
            used.append(0.0 if u < margin else u)
        active = drop_contained(cl, used, [k for k, u in enumerate(used) if u > 0.0])
        found, segments, heading, selected = solve_circles(
            sl, gl, cl, used, active, self.turn_weight, self.prune)
        return build_path(path_status(found, inside_s, inside_g), s, g,
                          np.array(used, dtype=np.float64), segments, heading, self.turn_weight,
                          partial(graph_edges, sl, gl, cl, used, selected))

    def _plan_polygons(self, s: np.ndarray, g: np.ndarray, c: np.ndarray, r: np.ndarray) -> Path:
        """Polygon mode (vectorised numpy)."""
        poly = self._polygons
        if c.shape[0]:
            gs = poly.gauge(s[:2], c)
            gg = poly.gauge(g[:2], c)
            inside_s = bool(np.any(gs < r))
            inside_g = bool(np.any(gg < r))
            # Both points at least `margin` outside; drop what gets smaller than `margin`.
            used = np.minimum(r, np.minimum(gs, gg) - self.margin)
            used = np.where(used < self.margin, 0.0, used)
        else:
            used, inside_s, inside_g = r.copy(), False, False
        active = poly.drop_contained(c, used, used > 0.0)
        sol = poly.solve(s, g, c, used, active, self.turn_weight, self.prune)
        return build_path(path_status(sol.found, inside_s, inside_g), s, g, used,
                          sol.segments, sol.heading_change, self.turn_weight, sol.edges)
