"""Base layer: the global route planner (orienteering / DKTSP, paper Sec. III-A, IV).

``plan_route(problem, method)`` with methods ``"de"`` (paper-faithful DE over
priority vectors), ``"de-ls"`` (memetic DE with route local search) and
``"exact"`` (MILP with HiGHS, optimum or bound and gap).

The exact solver (and with it ``scipy.optimize``) is imported on first use,
so that a DE run starts fast.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uuvplan.errors import UuvplanError
from uuvplan.route.de_planner import DELSParams
from uuvplan.route.instances import OPInstance, read_instance, read_oplib, read_tsiligirides
from uuvplan.route.problem import RouteProblem, RouteResult

__all__ = [
    "DELSParams",
    "ExactParams",
    "OPInstance",
    "RouteProblem",
    "RouteResult",
    "plan_route",
    "read_instance",
    "read_oplib",
    "read_tsiligirides",
    "route_planners",
]

def __getattr__(name: str) -> Any:
    # ExactParams lives with the MILP model; importing it loads scipy.optimize
    if name == "ExactParams":
        from uuvplan.route.exact import ExactParams

        return ExactParams
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def route_planners() -> list[str]:
    """Names accepted by :func:`plan_route` (the ``route`` layer of :mod:`uuvplan.registry`)."""
    from uuvplan.registry import planner_names

    return planner_names("route")


def plan_route(
    problem: RouteProblem,
    method: str = "de",
    rng: np.random.Generator | None = None,
    params: Any = None,
    warm_start: RouteResult | None = None,
) -> RouteResult:
    """Plan a start -> goal route that maximises value within the time budget.

    Parameters
    ----------
    problem : RouteProblem
        Stations, values, travel times [s], start, goal, budget ``T_M`` [s].
    method : str
        ``"de"``, ``"de-ls"`` or ``"exact"``.
    rng : numpy.random.Generator
        Required by the DE methods (ignored by ``exact``).
    params : DEParams, DELSParams or ExactParams, optional
        Method settings (``None``: the method's defaults).
    warm_start : RouteResult, optional
        A previous result (re-planning): DE methods reuse its population and
        its route.

    Returns
    -------
    RouteResult
        Always feasible when ``feasible`` is true; an infeasible problem
        (start -> goal over budget) gives ``feasible=False``, an empty route,
        ``time`` = the minimum time needed and a message.
    """
    from uuvplan.registry import planner_spec

    spec = planner_spec("route", method)
    if spec.needs_rng and rng is None:
        raise UuvplanError(f"rng is required by the {method!r} route planner: pass numpy.random.default_rng(seed)")
    result: RouteResult = spec.planner()(problem, rng, params, warm_start)
    return result
