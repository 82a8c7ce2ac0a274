"""Exact reference solver: branch-and-cut for the s-t orienteering problem (HiGHS via scipy).

Model (station variables ``y_i``; edge variables ``x_e`` when the travel
times are symmetric, arc variables ``x_ij`` otherwise; all binary)::

    max  sum_i rho_i y_i
    s.t. deg(start) = deg(goal) = 1, deg(i) = 2 y_i        symmetric (s != g)
         out(start) = in(goal) = 1, in(i) = out(i) = y_i   asymmetric
         sum T_e x_e <= T_M                                 budget
         x_ij <= y_i, x_ij <= y_j                           (GSEC of |S| = 2)
         x(delta(S)) >= 2 y_k   (>= y_k: arcs out of S)     GSEC, S without start and goal, k in S

after the generalised subtour elimination constraints (GSEC) and the
branch-and-cut of Fischetti, Salazar-Gonzalez & Toth (1998, "Solving the
orienteering problem through branch-and-cut", INFORMS J. Comput. 10) in the
cut form of Gendreau, Laporte & Semet (1998, "A branch-and-cut algorithm
for the undirected selective travelling salesman problem", Networks 32).
A closed tour (start == goal) uses ``deg(start) = 2 z`` with a binary ``z``
(the empty tour is ``z = 0``) and lets an edge at the depot be used twice
(the tour start -> i -> start).

Branch-and-cut (depth-first) over the LP relaxation, held in one HiGHS
instance (scipy's ``scipy.optimize._highspy``; without it every LP is rebuilt
by ``linprog``), with these cut families, all valid for every route within
``T_M`` (tests/route/test_exact_cuts.py checks each against enumeration):

* GSECs: connected components of the support graph at every node, plus a
  minimum start-k cut per station (scipy's maximum flow) at the root;
* start-goal connectivity ``x(delta(S)) >= 1`` for S holding the goal and not
  the start (a path crosses every such cut; the fractional solution of a
  tight budget otherwise splits into a cycle at the start and one at the goal);
* Chvatal-Gomory roundings of the budget row (Chvatal 1973, "Edmonds
  polytopes and a hierarchy of combinatorial problems", Discrete Math. 4),
  e.g. at most ``floor(T_M / T_min)`` legs, and the facets of the integer
  hull of the two-leg-time knapsack, lifted to every leg (``_hull_family``);
* ``x_e <= y_i`` and incompatible pairs ``y_i + y_j <= 1`` (no route within
  ``T_M`` visits both), added from a pool when violated.

A lower bound ``LB`` (the warm start's value, by default a ``de-ls`` route
found first) is the cut-off: with integer station values every better route
is worth at least ``LB + gcd`` of the values, so a node whose LP bound is
below that is pruned, and reduced-cost fixing (Fischetti, Salazar-Gonzalez &
Toth 1998, Sec. 4) at the root removes most edges for good (the LP is then
rebuilt over the free columns; at other nodes it fixes for the subtree).
Branching is on stations (most fractional, weighted by value), chosen by
strong branching in the top levels of the tree (``_SB_DEPTH``): on Chao's
grid-like set_64 many routes of nearly equal value mix in the LP, and
comparing the children's bounds roughly halves the tree.  Stations and
edges no route within ``T_M`` can use (shortest times from the start and to
the goal) are left out.

When the time limit interrupts, the best route found is returned with the
best valid upper bound (the largest bound of an open node), so
``RouteResult.bound`` and ``gap`` are honest.

The model and its cut separation are in :mod:`uuvplan.route.exact_model`,
the LP engines (the persistent HiGHS LP and the ``linprog`` fallback) in
:mod:`uuvplan.route.exact_lp`; this module holds the settings and the
branch-and-cut itself.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from uuvplan.errors import UuvplanError
from uuvplan.route.exact_lp import _highs, _HighsLP, _RebuiltLP, _Solved
from uuvplan.route.exact_model import ModelTimeout, _Model
from uuvplan.route.problem import RouteProblem, RouteResult

__all__ = ["ExactParams", "plan_exact"]

log = logging.getLogger(__name__)

_INT_TOL = 1e-6  # an LP value this close to an integer counts as integral

_USE_HIGHS_OBJECT = True  # tests switch the fallback on
# Tuning, measured on Chao's set_64 (one core, de-ls warm start): the knapsack-hull cuts lower
# the root bound a little (T_M = 50: 911.1 -> 908.7); strong branching at depth < 8 over 6
# candidates took T_M = 35 from 2,919 nodes / 83 s to 1,268 / 31 s; minimum-cut separation at
# every node made nodes 4x slower for no fewer of them; branching on edges first was far worse;
# pseudocosts from the strong-branching trials below depth 8 helped T_M = 35 (1,268 -> 961
# nodes) but not set_66 (T_M = 85: 15,155 -> 21,589 nodes), so they were left out.
_BRANCH = "value"  # "value": most fractional station weighted by its value; "y", "x" (tests)
_SB_DEPTH = 8
_SB_CANDIDATES = 6
_FLOW_DEPTH = 1  # minimum-cut GSEC search above this depth only (below: components, s-t cut)


@dataclass(frozen=True)
class ExactParams:
    """Settings of the exact solver.

    Parameters
    ----------
    time_limit : float
        Wall-clock limit [s] for all LP and MILP solves together (> 0, finite).
    mip_rel_gap : float
        A node whose bound exceeds the incumbent's value by at most this
        fraction is pruned (0: prove exactly; integer values prune below
        one value step anyway).
    mtz : bool
        Asymmetric model only: add time-based Miller-Tucker-Zemlin arrival
        constraints (they forbid subtours outright but weaken the LP bound).
    warm_start : bool
        Without a caller's warm start, run ``de-ls`` first (seed 0) and use
        its value as the cut-off (that run gets at most half of ``time_limit``).
    lp_rounds : int
        Most separation rounds (LP re-solves with new cuts) at the root node.
    node_rounds : int
        Most separation rounds at every other node before it is branched on.
    """

    time_limit: float = 60.0
    mip_rel_gap: float = 1e-7
    mtz: bool = False
    warm_start: bool = True
    lp_rounds: int = 200
    node_rounds: int = 10

    def __post_init__(self) -> None:
        if not (self.time_limit > 0 and math.isfinite(self.time_limit)):
            raise UuvplanError(f"time_limit must be a finite number of seconds > 0, "
                               f"got {self.time_limit!r}")
        if not 0 <= self.mip_rel_gap < 1:
            raise UuvplanError(f"mip_rel_gap must be in [0, 1), got {self.mip_rel_gap!r}")
        for name in ("lp_rounds", "node_rounds"):
            v = getattr(self, name)
            if int(v) != v or v < 0:
                raise UuvplanError(f"{name} must be an integer >= 0, got {v!r}")


def _warm(problem: RouteProblem, warm_start: RouteResult | None, p: ExactParams) -> list[int] | None:
    if warm_start is not None and warm_start.feasible and problem.check_route(warm_start.route) is None:
        return list(warm_start.route)
    if not p.warm_start or problem.candidates.size == 0:
        return None
    from uuvplan.route.de_planner import DELS_DEFAULTS, plan_de_ls, with_time_limit

    # At most half the caller's limit, so the proof keeps the other half (a large instance's
    # de-ls run alone could otherwise outlast --time-limit).
    r = plan_de_ls(problem, np.random.default_rng(0), with_time_limit(DELS_DEFAULTS, 0.5 * p.time_limit))
    return list(r.route) if r.feasible and problem.check_route(r.route) is None else None



def _make_lp(model: _Model) -> _HighsLP | _RebuiltLP:
    return _HighsLP(model) if _highs is not None and _USE_HIGHS_OBJECT else _RebuiltLP(model)


# ---------------------------------------------------------------------- branch-and-cut


def _branch_column(model: _Model, x: NDArray[np.float64], lb: NDArray[np.float64],
                   ub: NDArray[np.float64]) -> int | None:
    """The integer column to branch on, or ``None`` when ``x`` is integral.

    Stations first (most fractional visit, ties to the higher value), then
    edges (most fractional): fixing a visit decides far more of the LP than an
    edge (Fischetti, Salazar-Gonzalez & Toth 1998 branch on ``y`` first).
    """
    na, nv = model.na, model.nv
    y = x[na : na + nv]
    fy = np.abs(y - np.round(y))
    free = (ub[na : na + nv] > lb[na : na + nv]) & (fy > _INT_TOL)
    if free.any() and _BRANCH != "x":
        if _BRANCH == "value":
            sc = np.minimum(fy, 1 - fy) * (1.0 + np.abs(model.vals_local))
        else:
            sc = fy + 1e-9 * model.vals_local / (1.0 + np.abs(model.vals_local).max())
        score = np.where(free, sc, -1.0)
        return na + int(np.argmax(score))
    xe = x[:na]
    fe = np.abs(xe - np.round(xe))
    free = (ub[:na] > lb[:na]) & (fe > _INT_TOL)
    if free.any():
        return int(np.argmax(np.where(free, fe, -1.0)))
    if _BRANCH == "x":
        free = (ub[na : na + nv] > lb[na : na + nv]) & (fy > _INT_TOL)
        if free.any():
            return na + int(np.argmax(np.where(free, fy, -1.0)))
    return None


def _reduced_cost_fix(model: _Model, sol: _Solved, bound: float, thr: float,
                      lb: NDArray[np.float64], ub: NDArray[np.float64]) -> int:
    """Fix integer columns that cannot move off their bound in an improving route.

    Reduced-cost fixing (Fischetti, Salazar-Gonzalez & Toth 1998, Sec. 4): with
    LP bound ``z`` and reduced cost ``d_j`` of a column at its lower bound, any
    solution with ``x_j >= lb_j + 1`` is worth at most ``z - d_j``; when that is
    below the threshold ``thr`` of an improving route, ``x_j = lb_j`` (and the
    mirror case at the upper bound).  Changes ``lb``/``ub`` in place; returns
    how many columns were fixed.
    """
    assert sol.x is not None and sol.rc is not None
    x, rc = sol.x, sol.rc
    slack = bound - thr + 1e-6 * (1.0 + abs(bound))  # duals carry HiGHS's tolerances
    n = model.na + model.nv
    free = (ub[:n] > lb[:n]) & (model.integrality[:n] > 0)
    at_lo = free & (x[:n] <= lb[:n] + 1e-9) & (rc[:n] > slack)
    at_hi = free & (x[:n] >= ub[:n] - 1e-9) & (-rc[:n] > slack)
    ub[:n][at_lo] = lb[:n][at_lo]
    lb[:n][at_hi] = ub[:n][at_hi]
    return int(at_lo.sum() + at_hi.sum())


def _strong_branch(model: _Model, lp: _HighsLP | _RebuiltLP, x: NDArray[np.float64],
                   lb: NDArray[np.float64], ub: NDArray[np.float64], bound: float, thr: float,
                   left: Callable[[], float]) -> tuple[int, float, float, int]:
    """Pick the station to branch on by solving both children's LPs for the best few.

    Strong branching (Applegate, Bixby, Chvatal & Cook 1995): the candidate
    whose worse child bound falls most (product rule) wins.  Returns the
    column, both children's LP bounds (``-inf``: infeasible) and the LP solves.
    """
    na, nv = model.na, model.nv
    y = x[na : na + nv]
    fy = np.abs(y - np.round(y))
    sc = np.where((ub[na : na + nv] > lb[na : na + nv]) & (fy > _INT_TOL),
                  np.minimum(fy, 1 - fy) * (1.0 + np.abs(model.vals_local)), -1.0)
    cand = [int(k) for k in np.argsort(-sc)[:_SB_CANDIDATES] if sc[k] > 0]
    best, best_score, best_b = na + cand[0], -math.inf, (bound, bound)
    n = 0
    for k in cand:
        j = na + k
        bs = []
        for lo, hi in ((lb[j], math.floor(x[j])), (math.ceil(x[j]), ub[j])):
            l2, u2 = lb.copy(), ub.copy()
            l2[j], u2[j] = lo, hi
            sol = lp.solve(l2, u2, left())
            n += 1
            bs.append(-math.inf if sol.status == "infeasible" else
                      (bound if sol.status != "optimal" else min(bound, -sol.obj + model.value_const)))
        gains = [max(bound - b, 1e-6) if b >= thr else max(bound - thr, 1e-6) + 1e6 for b in bs]
        score = gains[0] * gains[1]
        if score > best_score:
            best, best_score, best_b = j, score, (bs[0], bs[1])
    return best, best_b[0], best_b[1], n


def plan_exact(problem: RouteProblem, rng: np.random.Generator | None = None,
               params: ExactParams | None = None, warm_start: RouteResult | None = None
               ) -> RouteResult:
    """Solve ``problem`` to optimality (or to the time limit); ``rng`` is unused.

    Parameters
    ----------
    problem : RouteProblem
        The orienteering problem.
    rng : numpy.random.Generator, optional
        Unused (the warm-start ``de-ls`` run takes a fixed seed).
    params : ExactParams, optional
        Settings.
    warm_start : RouteResult, optional
        A feasible route whose value is the cut-off (otherwise ``de-ls`` is
        run first when ``params.warm_start``).

    Returns
    -------
    RouteResult
        With ``bound`` (a proven upper bound of the value) and ``gap``;
        ``message`` starts with ``"optimal"`` when the route is proven
        optimal.
    """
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
    best_route = [s, g]
    warm = _warm(problem, warm_start, p)
    if warm is not None and problem.route_value(warm) >= problem.route_value(best_route):
        best_route = warm
    try:
        model = _Model(problem, p, deadline=t0 + p.time_limit)
    except ModelTimeout:
        # Too large to even pose within the limit: the warm start, with the trivial bound.
        value = problem.route_value(best_route)
        bound = max(value, float(problem.max_value))
        t_r = problem.route_time(best_route)
        return RouteResult(
            route=best_route, value=value, time=t_r, cost=float(problem.cost_of(value, t_r)),
            feasible=True, method="exact", bound=bound, gap=0.0 if bound <= 0 else (bound - value) / bound,
            n_evaluations=0, wall_time=time.perf_counter() - t0,
            message=f"not proven optimal (time limit reached while building the model of "
            f"{problem.n} stations; raise --time-limit)",
        )
    vals = model.vals_local
    # with integer values every route's value is a multiple of their greatest common divisor:
    # a better route is worth at least `step` more (Chao's sets: multiples of 5 or 6)
    integral_values = bool(np.all(vals == np.round(vals)) and np.all(np.abs(vals) < 2**52))
    pos = np.round(vals[vals > 0]).astype(np.int64)
    step = float(np.gcd.reduce(pos)) if integral_values and pos.size else 1.0
    value = problem.route_value(best_route)

    def left() -> float:
        return p.time_limit - (time.perf_counter() - t0)

    def threshold() -> float:
        # a node whose bound is below this holds no route better than the incumbent
        by_gap = p.mip_rel_gap * abs(value)
        if integral_values:
            return value + max(step - 1e-6, by_gap)
        # real values: "better" means by more than HiGHS's tolerances can blur
        return value + max(1e-6 * (1.0 + abs(value)), by_gap)

    # Building the LP of a large instance takes seconds: not once the limit is spent.
    lp = _make_lp(model) if left() > 0 else None
    glb, gub = model.lb.copy(), model.ub.copy()  # global bounds, tightened by root fixing
    # depth-first: with the warm start usually optimal already, the order hardly changes the
    # tree (every node above the cut-off must be explored) and keeps the LP basis warm
    stack: list[tuple[float, list[tuple[int, float, float]], int]] = [(math.inf, [], 0)]
    solves = nodes = fixed = 0
    root_bound = math.inf
    unresolved = -math.inf  # bound of a node left undecided (not proven; keeps the bound honest)
    message = ""
    while stack:
        if left() <= 0:
            message = "time limit reached"
            break
        assert lp is not None
        parent_bound, changes, depth = stack.pop()
        if parent_bound < threshold():
            continue
        lb, ub = glb.copy(), gub.copy()
        for j, lo, hi in changes:
            lb[j], ub[j] = max(lb[j], lo), min(ub[j], hi)
        if np.any(lb > ub):
            continue
        nodes += 1
        root = nodes == 1
        rounds = p.lp_rounds if root else p.node_rounds
        node_bound = parent_bound
        sol: _Solved | None = None
        outcome = "branch"
        for r in range(rounds + 1):
            sol = lp.solve(lb, ub, left())
            solves += 1
            if sol.status == "infeasible":
                outcome = "pruned"
                break
            if sol.status != "optimal":
                message = sol.message or "LP stopped"
                outcome = "stopped"
                break
            # every relaxation is a valid bound of the node, with or without all its cuts
            node_bound = min(node_bound, -sol.obj + model.value_const)
            if root:
                root_bound = node_bound
            if node_bound < threshold():
                outcome = "pruned"
                break
            assert sol.x is not None
            if r == rounds or model.separate(sol.x, True, root or depth < _FLOW_DEPTH) == 0:
                break
            lp.sync()
        if outcome == "stopped":
            stack.append((node_bound, changes, depth))
            break
        if root:
            log.debug("exact: root bound %.6g after %d LP solves, %d cuts, %.3f s", root_bound,
                      solves, model.n_cuts, time.perf_counter() - t0)
        if outcome == "pruned":
            continue
        assert sol is not None and sol.x is not None
        if sol.rc is not None:
            if root:
                fixed += _reduced_cost_fix(model, sol, node_bound, threshold(), glb, gub)
                lp.restrict(glb, gub)
                log.debug("exact: root fixing leaves %d of %d columns free", int(np.sum(gub > glb)),
                          model.nx)
            else:
                nlb, nub = lb.copy(), ub.copy()
                if _reduced_cost_fix(model, sol, node_bound, threshold(), nlb, nub):
                    ch = np.flatnonzero((nlb != lb) | (nub != ub))
                    changes = changes + [(int(j), float(nlb[j]), float(nub[j])) for j in ch]
                    lb, ub = nlb, nub
        col = _branch_column(model, sol.x, lb, ub)
        if col is None:
            if model.separate(sol.x, False) > 0:  # the round limit stopped separation early
                lp.sync()
                stack.append((node_bound, changes, depth))
                continue
            route = model.route(sol.x)
            if problem.check_route(route) is None:
                if problem.route_value(route) > value:
                    best_route, value = route, problem.route_value(route)
            else:  # pragma: no cover - an integral LP optimum without subtours is a route
                log.warning("exact: integral LP solution %s is not a route", route)
                unresolved = max(unresolved, node_bound)
            continue
        b_dn = b_up = node_bound
        if depth < _SB_DEPTH and col >= model.na:  # a station to branch on: compare the best few
            col, b_dn, b_up, sb = _strong_branch(model, lp, sol.x, lb, ub, node_bound,
                                                 threshold(), left)
            solves += sb
        xc = float(sol.x[col])
        stack.append((b_dn, [*changes, (col, -math.inf, math.floor(xc))], depth + 1))
        stack.append((b_up, [*changes, (col, math.ceil(xc), math.inf)], depth + 1))
    value = problem.route_value(best_route)
    if message:
        open_bounds = [b for b, _, _ in stack if b >= threshold()]
        bound = max([value, unresolved, *open_bounds])
        if not math.isfinite(bound):
            bound = max(value, min(root_bound, float(problem.max_value)))
    else:
        bound = max(value, unresolved)
    gap = 0.0 if bound <= 0 else max(0.0, (bound - value) / bound)
    optimal = not message and unresolved < threshold()
    if optimal:
        bound, gap = value, 0.0
    t_r = problem.route_time(best_route)
    log.debug("exact: %d nodes, %d LP solves, %d cuts, %d columns fixed, %s", nodes, solves,
              model.n_cuts, fixed, "optimal" if optimal else message)
    return RouteResult(
        route=best_route, value=value, time=t_r, cost=float(problem.cost_of(value, t_r)),
        feasible=True, method="exact", bound=bound, gap=gap,
        n_evaluations=solves, wall_time=time.perf_counter() - t0,
        message=("optimal" if optimal else f"not proven optimal ({message or 'gap left'})")
        + f" after {nodes} nodes, {solves} LP solves, {model.n_cuts} cuts",
    )
