"""DE route planners: ``de`` (paper-faithful) and ``de-ls`` (memetic).

``de`` is the paper's base-layer planner (Fig. 5): DE over priority vectors
(one key per candidate station, see :mod:`uuvplan.route.decode`) with the
paper's donor mutation (eq. 17-18) and crossover (eq. 19), each vector
decoded into a feasible route and scored by ``C_R``
(:mod:`uuvplan.route.problem`).

``de-ls`` adds route improvement (:mod:`uuvplan.route.local_search`): after
every generation the best individual and a few random ones are decoded and
improved by 2-opt / or-opt / insert / swap / drop-and-refill; the improved
routes go into an elite archive (the result) and are written back into the
population as keys (Lamarckian) when their decoding is not worse.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from uuvplan.errors import UuvplanError
from uuvplan.optim.de import DEParams, minimize
from uuvplan.route.decode import decode_population, encode_route
from uuvplan.route.local_search import improve_route
from uuvplan.route.problem import RouteProblem, RouteResult

__all__ = ["DELS_DEFAULTS", "DE_DEFAULTS", "plan_de", "plan_de_ls"]

log = logging.getLogger(__name__)

#: Paper settings: 200 generations (Sec. V, Fig. 11).
DE_DEFAULTS = DEParams(pop_size=40, scale=0.7, crossover=0.9, strategy="paper",
                       max_generations=200)
#: Memetic settings: the local search does most of the work, so fewer generations.
# No wall-clock limit by default: a time limit that binds makes the result depend on the
# machine's load, and the same seed must give the same route on any executor.
DELS_DEFAULTS = DEParams(pop_size=20, scale=0.7, crossover=0.3, strategy="paper",
                         max_generations=200, stall_generations=60)


@dataclass(frozen=True)
class _Setup:
    base: NDArray[np.int64]
    cand: NDArray[np.int64]
    values: NDArray[np.float64]
    tt: NDArray[np.float64]
    base_time: float


def _setup(problem: RouteProblem) -> _Setup | RouteResult:
    base, t_min = problem.shortest_path()
    if not t_min <= problem.budget:
        need = "the goal is unreachable" if math.isinf(t_min) else f"at least {t_min:.6g} s"
        return RouteResult(
            route=[], value=0.0, time=t_min, cost=math.inf, feasible=False,
            message=f"infeasible: start {problem.start} -> goal {problem.goal} needs {need}, "
            f"the budget is {problem.budget:.6g} s; raise the budget or move the goal",
        )
    inner = set(base[1:-1])
    cand = np.array([c for c in problem.candidates.tolist() if c not in inner], dtype=np.int64)
    return _Setup(np.asarray(base, dtype=np.int64), cand, problem.effective_values,
                  np.ascontiguousarray(problem.travel_time), t_min)


def _finish(problem: RouteProblem, route: list[int], method: str, **kw: object) -> RouteResult:
    """Build a result; drop stations should rounding ever push the time over budget."""
    route = list(route)
    while problem.route_time(route) > problem.budget and len(route) > 2:
        # remove the station whose removal saves the most time (never start / goal)
        tt = problem.travel_time
        saves = [tt[route[k - 1], route[k]] + tt[route[k], route[k + 1]] - tt[route[k - 1], route[k + 1]]
                 for k in range(1, len(route) - 1)]
        route.pop(1 + int(np.argmax(saves)))
    why = problem.check_route(route)
    if why is not None:  # pragma: no cover - a bug, not a user error
        raise RuntimeError(f"planner produced an invalid route: {why}")
    value, t = problem.route_value(route), problem.route_time(route)
    return RouteResult(route=route, value=value, time=t, cost=float(problem.cost_of(value, t)),
                       feasible=True, method=method, **kw)  # type: ignore[arg-type]


def _initial(setup: _Setup, warm_start: RouteResult | None, pop_size: int,
             rng: np.random.Generator) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None]:
    """Warm-start population (columns mapped by station) and x0 from a previous result."""
    if warm_start is None:
        return None, None
    m = setup.cand.shape[0]
    init = None
    if warm_start.population is not None and len(warm_start.population_stations):
        old = np.atleast_2d(np.asarray(warm_start.population, dtype=float))
        col = {s: k for k, s in enumerate(warm_start.population_stations)}
        rows = min(old.shape[0], pop_size)
        init = rng.random((rows, m))
        for k, s in enumerate(setup.cand.tolist()):
            if s in col:
                init[:, k] = old[:rows, col[s]]
    x0 = encode_route(list(warm_start.route), setup.cand) if warm_start.route else None
    return init, x0


def _run(problem: RouteProblem, rng: np.random.Generator, params: DEParams,
         warm_start: RouteResult | None, method: str, local: bool) -> RouteResult:
    t0 = time.perf_counter()
    setup = _setup(problem)
    if isinstance(setup, RouteResult):
        setup.method = method
        setup.wall_time = time.perf_counter() - t0
        return setup
    if setup.cand.shape[0] == 0:
        res = _finish(problem, setup.base.tolist(), method, message="no candidate station")
        res.wall_time = time.perf_counter() - t0
        return res
    s = setup
    m = s.cand.shape[0]

    def cost(keys: NDArray[np.float64]) -> NDArray[np.float64]:
        _, _, times, vals = decode_population(keys, s.cand, s.tt, s.base, problem.budget, s.values)
        return problem.cost_of(vals, times)

    elite: dict[str, object] = {"route": None, "cost": math.inf}
    seen: set[tuple[int, ...]] = set()
    n_ls = [0]

    def polish(route: list[int]) -> tuple[list[int], float]:
        key = tuple(route)
        if key in seen:
            return route, math.inf
        seen.add(key)
        better, t = improve_route(route, s.cand, s.tt, s.values, problem.budget)
        n_ls[0] += 1
        c = float(problem.cost_of(problem.route_value(better), t))
        if c < elite["cost"]:  # type: ignore[operator]
            elite["route"], elite["cost"] = better, c
        return better, c

    def refine(pop: NDArray[np.float64], costs: NDArray[np.float64], g: np.random.Generator):
        order = np.argsort(costs, kind="stable")
        picks = [int(order[0])] + [int(i) for i in g.choice(pop.shape[0], size=2, replace=False)]
        routes, lengths, _, _ = decode_population(pop[picks], s.cand, s.tt, s.base,
                                                  problem.budget, s.values)
        for q, i in enumerate(picks):
            route = routes[q, : lengths[q]].tolist()
            better, c = polish(route)
            if not math.isfinite(c):
                continue
            keys = encode_route(better, s.cand, pop[i])
            c_keys = float(cost(keys[None, :])[0])
            if c_keys <= costs[i]:
                pop[i], costs[i] = keys, c_keys
        kick(g)
        return pop, costs

    def kick(g: np.random.Generator) -> None:
        # iterated-local-search step on the elite: drop 1-3 random stations, re-optimise
        route = elite["route"]
        if route is None or len(route) <= 3:  # type: ignore[arg-type]
            return
        inner = list(route[1:-1])  # type: ignore[index]
        k = int(g.integers(1, min(3, len(inner)) + 1))
        drop = set(g.choice(inner, size=k, replace=False).tolist())
        polish([route[0], *[v for v in inner if v not in drop], route[-1]])  # type: ignore[index]

    init, x0 = _initial(s, warm_start, params.pop_size, rng)
    res = minimize(cost, np.zeros(m), np.ones(m), params, rng, init_population=init, x0=x0,
                   refine=refine if local else None)
    routes, lengths, _, _ = decode_population(res.x[None, :], s.cand, s.tt, s.base,
                                              problem.budget, s.values)
    best = routes[0, : lengths[0]].tolist()
    if local:
        polished, c = polish(best)
        if elite["route"] is not None and elite["cost"] <= float(problem.route_cost(best)):  # type: ignore[operator]
            best = list(elite["route"])
        elif math.isfinite(c):
            best = polished
    history = res.history.tolist()
    out = _finish(problem, best, method, history=history,
                  n_evaluations=res.n_evaluations, population=res.population.copy(),
                  population_stations=s.cand.tolist(),
                  message=f"DE stopped: {res.stop_reason} after {res.n_generations} generations"
                  + (f", {n_ls[0]} local searches" if local else ""))
    if history and out.cost < history[-1]:
        out.history = [*history, out.cost]
    out.wall_time = time.perf_counter() - t0
    return out


def _params(params: DEParams | None, defaults: DEParams) -> DEParams:
    if params is None:
        return defaults
    if not isinstance(params, DEParams):
        raise UuvplanError(f"params for a DE route planner must be DEParams, got {type(params).__name__}")
    return params


def plan_de(problem: RouteProblem, rng: np.random.Generator, params: DEParams | None = None,
            warm_start: RouteResult | None = None) -> RouteResult:
    """Paper-faithful DE route planner (``de``); see the module docstring."""
    return _run(problem, rng, _params(params, DE_DEFAULTS), warm_start, "de", local=False)


def plan_de_ls(problem: RouteProblem, rng: np.random.Generator, params: DEParams | None = None,
               warm_start: RouteResult | None = None) -> RouteResult:
    """Memetic DE route planner (``de-ls``); see the module docstring."""
    p = _params(params, DELS_DEFAULTS)
    return _run(problem, rng, p, warm_start, "de-ls", local=True)


def with_time_limit(params: DEParams, seconds: float | None) -> DEParams:
    """Copy of ``params`` with a wall-clock limit [s]."""
    return params if seconds is None else replace(params, time_limit=float(seconds))
