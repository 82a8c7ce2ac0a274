"""Base layer: the global route planner (orienteering / DKTSP, paper Sec. III-A, IV).

``plan_route(problem, method)`` with methods ``"de"`` (paper-faithful DE over
priority vectors), ``"de-ls"`` (memetic DE with route local search) and
``"exact"`` (MILP with HiGHS, optimum or bound and gap).

The exact solver (and with it ``scipy.optimize``) is imported on first use,
so that a DE run starts fast.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from uuvplan.errors import UuvplanError
from uuvplan.route.de_planner import DELSParams, plan_de, plan_de_ls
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

def _plan_exact(*args: Any) -> RouteResult:
    from uuvplan.route.exact import plan_exact

    return plan_exact(*args)


def __getattr__(name: str) -> Any:
    # ExactParams lives with the MILP model; importing it loads scipy.optimize
    if name == "ExactParams":
        from uuvplan.route.exact import ExactParams

        return ExactParams
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


_PLANNERS: dict[str, Callable[..., RouteResult]] = {
    "de": plan_de,
    "de-ls": plan_de_ls,
    "exact": _plan_exact,
}


def route_planners() -> list[str]:
    """Names accepted by :func:`plan_route`."""
    return list(_PLANNERS)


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
    if method not in _PLANNERS:
        raise UuvplanError(f"method {method!r} is unknown; use one of {route_planners()}")
    if method != "exact" and rng is None:
        raise UuvplanError("rng is required for DE route planners: pass numpy.random.default_rng(seed)")
    return _PLANNERS[method](problem, rng, params, warm_start)
