"""Inner layer: current-aware local path planning between two stations (paper eq. 11-15, Fig. 6).

Public API
----------
``plan_path(problem, method="de", rng=None, params=None, warm_start=None) -> PathResult``
    Plan one leg; ``method`` is ``"de"`` (B-spline control points by
    Differential Evolution) or ``"graph"`` (Dijkstra reference on a current-aware
    lattice).  ``path_planners()`` lists the names.
``refine_path(previous, problem, rng, params=None) -> PathResult``
    Online re-planning from the vehicle's position, warm-started.
``traverse(points, t0, speed, current, limits=None) -> (times, ok)``
    The motion-in-current model integrated along a polyline
    (:mod:`uuvplan.path.kinematics` documents the physics and the surge throttle).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .de_planner import DEPathParams, de_path
from .evaluate import evaluate_path
from .graph_planner import GraphParams, graph_path
from .kinematics import traverse
from .problem import LegProblem, VehicleLimits
from .refine import needs_refinement, refine_path
from .result import PathResult

__all__ = [
    "DEPathParams",
    "GraphParams",
    "LegProblem",
    "PathResult",
    "VehicleLimits",
    "evaluate_path",
    "needs_refinement",
    "path_planners",
    "plan_path",
    "refine_path",
    "traverse",
]


def _run_de(problem: LegProblem, rng: np.random.Generator | None, params: Any, warm_start: Any) -> PathResult:
    if rng is None:
        from uuvplan.errors import UuvplanError

        raise UuvplanError("rng is required by the 'de' path planner: pass numpy.random.default_rng(seed)")
    if params is not None and not isinstance(params, DEPathParams):
        # A bare DEParams configures the engine only.
        params = DEPathParams(de=params)
    return de_path(problem, rng, params, warm_start)


def _run_graph(problem: LegProblem, rng: np.random.Generator | None, params: Any, warm_start: Any) -> PathResult:
    return graph_path(problem, params if isinstance(params, GraphParams) else None)


def path_planners() -> list[str]:
    """Names accepted by :func:`plan_path` (the ``path`` layer of :mod:`uuvplan.registry`)."""
    from uuvplan.registry import planner_names

    return planner_names("path")


def plan_path(
    problem: LegProblem,
    method: str = "de",
    rng: np.random.Generator | None = None,
    params: Any = None,
    warm_start: PathResult | None = None,
) -> PathResult:
    """Plan a leg with the named local planner.

    Parameters
    ----------
    problem : LegProblem
        The leg (start, goal, departure time, speed, current, land, obstacles, limits).
    method : {"de", "graph"}
        Planner name (see :func:`path_planners`).
    rng : numpy.random.Generator, optional
        Randomness (``de``); pass one for reproducible results.
    params : DEPathParams | DEParams | GraphParams, optional
        Planner settings.
    warm_start : PathResult, optional
        A previous path to start from (``de``).

    Returns
    -------
    PathResult
    """
    from uuvplan.errors import UuvplanError
    from uuvplan.registry import planner_spec

    spec = planner_spec("path", method)
    if spec.needs_rng and rng is None:
        raise UuvplanError(f"rng is required by the {method!r} path planner: pass numpy.random.default_rng(seed)")
    result: PathResult = spec.planner()(problem, rng, params, warm_start)
    return result
