"""Exact reference solver: MILP of the s-t orienteering problem (HiGHS via scipy).

Model (arc variables ``x_ij``, station variables ``y_i``, all binary)::

    max  sum_i rho_i y_i
    s.t. out(start) = 1, in(goal) = 1        (no arc into start / out of goal,
                                              unless start == goal: closed tour)
         in(i) = out(i) = y_i                 every other station
         sum_ij T_ij x_ij <= T_M              budget
         x_ij + x_ji <= y_i                   2-cycles (stations other than start/goal)
         sum_{i,j in S} x_ij <= sum_{i in S} y_i - y_k   (GSEC, k in S)

Subtour elimination constraints (GSEC) are added iteratively: solve, find
the cycles that do not contain the start, add their cuts, solve again, until
the solution is one route.  When the time limit interrupts, the start's path
component of the last solution is a feasible route (dropping subtours keeps
the budget), and the solver's dual bound of the last (relaxed) model is a
valid upper bound, so ``RouteResult.bound`` and ``gap`` are honest.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import coo_matrix

from uuvplan.errors import UuvplanError
from uuvplan.route.problem import RouteProblem, RouteResult

__all__ = ["ExactParams", "plan_exact"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ExactParams:
    """Settings of the exact solver.

    Parameters
    ----------
    time_limit : float
        Wall-clock limit [s] for all MILP solves together.
    mip_rel_gap : float
        Relative optimality gap at which HiGHS may stop.
    """

    time_limit: float = 60.0
    mip_rel_gap: float = 1e-7
    mtz: bool = True

    def __post_init__(self) -> None:
        if not self.time_limit > 0:
            raise UuvplanError(f"time_limit must be > 0 s, got {self.time_limit!r}")


def plan_exact(problem: RouteProblem, rng: np.random.Generator | None = None,
               params: ExactParams | None = None, warm_start: RouteResult | None = None
               ) -> RouteResult:
    """Solve ``problem`` to optimality (or to the time limit); ``rng`` is unused."""
    t0 = time.perf_counter()
    p = params if params is not None else ExactParams()
    if not isinstance(p, ExactParams):
        raise UuvplanError(f"params for 'exact' must be ExactParams, got {type(p).__name__}")
    s, g, tm = problem.start, problem.goal, problem.budget
    _, t_min = problem.shortest_path()
    if not t_min <= tm:
        need = "the goal is unreachable" if math.isinf(t_min) else f"at least {t_min:.6g} s"
        return RouteResult([], 0.0, t_min, math.inf, False, method="exact",
                           wall_time=time.perf_counter() - t0,
                           message=f"infeasible: start {s} -> goal {g} needs {need}, "
                           f"the budget is {tm:.6g} s; raise the budget or move the goal")
    lower_bound = None
    best_route = [s, g]
    if warm_start is not None and warm_start.feasible and problem.check_route(warm_start.route) is None:
        best_route = list(warm_start.route)
        lower_bound = problem.route_value(best_route)
    closed = s == g
    tt = problem.travel_time
    vals = problem.effective_values
    allowed = [s] + ([] if closed else [g]) + problem.candidates.tolist()
    # shortest times from the start and to the goal (Floyd-Warshall on allowed
    # stations): prune stations and arcs that no route within T_M can use, and
    # tighten the arrival-time (MTZ) constraints below
    sub = tt[np.ix_(allowed, allowed)].copy()
    for k in range(len(allowed)):
        sub = np.minimum(sub, sub[:, k : k + 1] + sub[k : k + 1, :])
    ds = dict(zip(allowed, sub[0].tolist(), strict=True))
    dg = dict(zip(allowed, sub[:, 0 if closed else 1].tolist(), strict=True))
    ds[s] = 0.0
    dg[g] = 0.0
    nodes = [v for v in allowed if v in (s, g) or ds[v] + dg[v] <= tm]
    idx = {v: k for k, v in enumerate(nodes)}
    nv = len(nodes)
    arcs = []
    for i in nodes:
        for j in nodes:
            if i == j or (not closed and (j == s or i == g)):
                continue
            if not ds[i] + tt[i, j] + (0.0 if (closed and j == s) else dg[j]) <= tm:
                continue  # also drops inf legs
            arcs.append((i, j))
    na = len(arcs)
    nx = na + nv
    c = np.zeros(nx)
    for v in nodes:
        c[na + idx[v]] = -vals[v]
    rows: list[int] = []
    cols: list[int] = []
    data: list[float] = []
    lo: list[float] = []
    hi: list[float] = []

    def add(entries: list[tuple[int, float]], lb: float, ub: float) -> None:
        r = len(lo)
        for col, a in entries:
            rows.append(r)
            cols.append(col)
            data.append(a)
        lo.append(lb)
        hi.append(ub)

    out_arcs: dict[int, list[int]] = {v: [] for v in nodes}
    in_arcs: dict[int, list[int]] = {v: [] for v in nodes}
    for a, (i, j) in enumerate(arcs):
        out_arcs[i].append(a)
        in_arcs[j].append(a)
    ys = na + idx[s]
    add([(a, 1.0) for a in out_arcs[s]], 1, 1)
    add([(a, 1.0) for a in in_arcs[g]], 1, 1)
    add([(ys, 1.0)], 1, 1)
    if not closed:
        add([(na + idx[g], 1.0)], 1, 1)
    for v in nodes:
        if v in (s, g):
            continue
        yv = na + idx[v]
        add([(a, 1.0) for a in out_arcs[v]] + [(yv, -1.0)], 0, 0)
        add([(a, 1.0) for a in in_arcs[v]] + [(yv, -1.0)], 0, 0)
    add([(a, float(tt[i, j])) for a, (i, j) in enumerate(arcs)], -np.inf, tm)
    arc_id = {ij: a for a, ij in enumerate(arcs)}
    for a, (i, j) in enumerate(arcs):
        if i < j and (j, i) in arc_id and i not in (s, g) and j not in (s, g):
            add([(a, 1.0), (arc_id[(j, i)], 1.0), (na + idx[i], -1.0)], -np.inf, 0)

    # time-based MTZ: arrival times a_v in [0, T_M]; a_j >= a_i + T_ij - M (1 - x_ij)
    # forbids subtours in one solve (cuts below then only guard zero-time legs)
    if p.mtz:
        na_t = nx
        nx += nv
        c = np.concatenate([c, np.zeros(nv)])
        for a, (i, j) in enumerate(arcs):
            if closed and j == s:
                continue
            big = (tm - dg[i]) + float(tt[i, j])  # a_j may be 0 when j is unused
            add([(na_t + idx[j], 1.0), (na_t + idx[i], -1.0), (a, -big)], float(tt[i, j]) - big,
                np.inf)
        for v in nodes:
            if v == s:
                continue
            add([(na_t + idx[v], 1.0), (na + idx[v], -ds[v])], 0.0, np.inf)
            add([(na_t + idx[v], 1.0), (na + idx[v], -(tm - dg[v]))], -np.inf, 0.0)
    if lower_bound is not None:
        add([(na + idx[v], float(vals[v])) for v in nodes], lower_bound, np.inf)
    integrality = np.ones(nx)
    if p.mtz:
        integrality[nx - nv:] = 0
    ub = np.ones(nx)
    if p.mtz:
        ub[nx - nv:] = tm
        ub[nx - nv + idx[s]] = 0.0  # the start is left at t = 0
    bounds = Bounds(np.zeros(nx), ub)
    iterations = 0
    bound = math.inf
    message = ""
    while True:
        left = p.time_limit - (time.perf_counter() - t0)
        if left <= 0:
            message = "time limit reached"
            break
        iterations += 1
        A = coo_matrix((data, (rows, cols)), shape=(len(lo), nx)).tocsr()
        res = milp(c, constraints=LinearConstraint(A, lo, hi), integrality=integrality,
                   bounds=bounds, options={"time_limit": left, "mip_rel_gap": p.mip_rel_gap})
        if res.x is None:
            if res.status == 2 and closed:  # no station fits: the empty tour is optimal
                bound = problem.route_value(best_route)
            else:
                message = f"HiGHS: {res.message}"
            break
        bound = -float(res.mip_dual_bound) if res.mip_dual_bound is not None else -float(res.fun)
        sel = [arcs[a] for a in range(na) if res.x[a] > 0.5]
        succ = {i: j for i, j in sel}
        # the start's component
        route = [s]
        while route[-1] in succ and (len(route) == 1 or route[-1] != s) and len(route) <= nv + 1:
            route.append(succ[route[-1]])
        if problem.check_route(route) is None and problem.route_value(route) >= problem.route_value(best_route):
            best_route = route
        on_route = set(route)
        cycles = []
        seen = set(on_route)
        for i in list(succ):
            if i in seen:
                continue
            cyc = [i]
            seen.add(i)
            while succ.get(cyc[-1]) is not None and succ[cyc[-1]] not in seen:
                cyc.append(succ[cyc[-1]])
                seen.add(cyc[-1])
            cycles.append(cyc)
        if not cycles:
            if res.status != 0:
                message = f"HiGHS: {res.message}"
            break
        if res.status != 0:  # time limit inside a solve with subtours left
            message = f"HiGHS: {res.message}"
            break
        for cyc in cycles:
            S = set(cyc)
            inner = [a for a, (i, j) in enumerate(arcs) if i in S and j in S]
            for k in cyc:
                add([(a, 1.0) for a in inner] + [(na + idx[v], -1.0) for v in cyc if v != k],
                    -np.inf, 0)
    value = problem.route_value(best_route)
    if not math.isfinite(bound):
        bound = problem.max_value
    bound = max(bound, value)
    gap = 0.0 if bound <= 0 else max(0.0, (bound - value) / bound)
    optimal = gap <= max(p.mip_rel_gap, 1e-9) and not message
    if optimal:  # within HiGHS's tolerance: report the proven optimum as such
        bound, gap = value, 0.0
    t_r = problem.route_time(best_route)
    return RouteResult(
        route=best_route, value=value, time=t_r, cost=float(problem.cost_of(value, t_r)),
        feasible=True, method="exact", bound=bound, gap=gap,
        n_evaluations=iterations, wall_time=time.perf_counter() - t0,
        message=("optimal" if optimal else f"not proven optimal ({message or 'gap left'})")
        + f" after {iterations} MILP solve(s)",
    )
