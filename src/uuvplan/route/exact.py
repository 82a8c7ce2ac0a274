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

The GSECs are separated lazily; scipy's HiGHS has no cut callback, so the
loop re-solves: (1) the LP relaxation, with GSECs separated on its
fractional solutions (connected components of the support graph, then a
minimum start-k cut per station by scipy's maximum flow) until none is
violated; (2) the MILP with those cuts, where each integer solution's
subtours (connected components without the start) become new cuts, until
the solution is one route.  A lower bound ``LB`` (the warm start's value, by
default a ``de-ls`` route found first) is a cut-off: with integer station
values the MILP is asked for a route of value ``>= LB + 1``, so an
infeasible MILP proves ``LB`` optimal, and the LP phase alone proves it when
its bound is below ``LB + 1`` (``+ gcd`` of the values; with real values
"better" means by more than ``1e-6 (1 + LB)``, the optimality tolerance).  Stations and edges no route within ``T_M``
can use (shortest times from the start and to the goal) are left out.

When the time limit interrupts, the best route found is returned with the
best valid upper bound (the last LP or MILP dual bound), so
``RouteResult.bound`` and ``gap`` are honest.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components, maximum_flow

from uuvplan.errors import UuvplanError
from uuvplan.route.problem import RouteProblem, RouteResult

__all__ = ["ExactParams", "plan_exact"]

log = logging.getLogger(__name__)

_FLOW_SCALE = 100_000  # maximum_flow takes int32 capacities: x scaled by this
_VIOL = 1e-4  # a cut must be violated by this much (in units of x) to be added


@dataclass(frozen=True)
class ExactParams:
    """Settings of the exact solver.

    Parameters
    ----------
    time_limit : float
        Wall-clock limit [s] for all LP and MILP solves together (> 0, finite).
    mip_rel_gap : float
        Relative optimality gap at which HiGHS may stop.
    mtz : bool
        Asymmetric model only: add time-based Miller-Tucker-Zemlin arrival
        constraints (they forbid subtours outright but weaken the LP bound).
    warm_start : bool
        Without a caller's warm start, run ``de-ls`` first (seed 0) and use
        its value as the cut-off.
    lp_rounds : int
        Most LP separation rounds before the MILP phase.
    """

    time_limit: float = 60.0
    mip_rel_gap: float = 1e-7
    mtz: bool = False
    warm_start: bool = True
    lp_rounds: int = 200

    def __post_init__(self) -> None:
        if not (self.time_limit > 0 and math.isfinite(self.time_limit)):
            raise UuvplanError(f"time_limit must be a finite number of seconds > 0, "
                               f"got {self.time_limit!r}")
        if not 0 <= self.mip_rel_gap < 1:
            raise UuvplanError(f"mip_rel_gap must be in [0, 1), got {self.mip_rel_gap!r}")
        if int(self.lp_rounds) != self.lp_rounds or self.lp_rounds < 0:
            raise UuvplanError(f"lp_rounds must be an integer >= 0, got {self.lp_rounds!r}")


class _Model:
    """The MILP of one problem: variables, fixed rows and the growing pool of cuts."""

    def __init__(self, problem: RouteProblem, p: ExactParams) -> None:
        s, g, tm = problem.start, problem.goal, problem.budget
        tt = problem.travel_time
        self.problem, self.params = problem, p
        self.closed = closed = s == g
        vals = problem.effective_values
        allowed = [s] + ([] if closed else [g]) + problem.candidates.tolist()
        # shortest times from the start and to the goal (Floyd-Warshall on the allowed
        # stations) prune stations and edges no route within T_M can use
        sub = tt[np.ix_(allowed, allowed)].copy()
        for k in range(len(allowed)):
            sub = np.minimum(sub, sub[:, k : k + 1] + sub[k : k + 1, :])
        ds = sub[0]
        dg = sub[:, 0 if closed else 1]
        ds[0] = 0.0
        dg[0 if closed else 1] = 0.0
        keep = [k for k in range(len(allowed)) if k < (1 if closed else 2) or ds[k] + dg[k] <= tm]
        self.nodes = [allowed[k] for k in keep]
        ds, dg = ds[keep], dg[keep]
        nv = self.nv = len(self.nodes)
        t_sub = tt[np.ix_(self.nodes, self.nodes)]
        self.symmetric = sym = bool(np.allclose(t_sub, t_sub.T, rtol=1e-12, atol=0.0, equal_nan=True)
                                    and not (p.mtz and not closed))
        self.gi = 0 if closed else 1  # local index of the goal
        arcs: list[tuple[int, int]] = []
        for i in range(nv):
            for j in range(nv):
                if i == j or (sym and j < i):
                    continue
                if not sym and not closed and (j == 0 or i == self.gi):
                    continue  # nothing into the start or out of the goal
                tij = float(t_sub[i, j])
                if sym:
                    if not min(ds[i] + tij + dg[j], ds[j] + tij + dg[i]) <= tm:
                        continue  # also drops inf legs
                elif not ds[i] + tij + (0.0 if (closed and j == 0) else dg[j]) <= tm:
                    continue
                arcs.append((i, j))
        self.arcs = arcs
        na = self.na = len(arcs)
        self.nx = na + nv
        self.c = np.zeros(self.nx)
        self.c[na:] = -vals[self.nodes]
        if closed:
            self.c[na] = 0.0  # the start's value is constant; y_start plays z
            self.value_const = float(vals[s])
        else:
            self.value_const = 0.0
        self.vals_local = vals[self.nodes]
        self.rows: list[int] = []
        self.cols: list[int] = []
        self.data: list[float] = []
        self.lo: list[float] = []
        self.hi: list[float] = []
        self.ub = np.ones(self.nx)
        self.lb = np.zeros(self.nx)
        self.t_arc = np.array([float(t_sub[i, j]) for i, j in arcs])
        self.integrality = np.ones(self.nx)
        ys = na  # y of the start
        inc: list[list[int]] = [[] for _ in range(nv)]
        outa: list[list[int]] = [[] for _ in range(nv)]
        ina: list[list[int]] = [[] for _ in range(nv)]
        for a, (i, j) in enumerate(arcs):
            inc[i].append(a)
            inc[j].append(a)
            outa[i].append(a)
            ina[j].append(a)
        if sym:
            if closed:
                for a in inc[0]:
                    self.ub[a] = 2.0  # start -> i -> start
                self.add([(a, 1.0) for a in inc[0]] + [(ys, -2.0)], 0, 0)
            else:
                self.lb[ys] = self.lb[na + self.gi] = 1.0
                self.add([(a, 1.0) for a in inc[0]], 1, 1)
                self.add([(a, 1.0) for a in inc[self.gi]], 1, 1)
            for v in range(nv):
                if v == 0 or v == self.gi:
                    continue
                self.add([(a, 1.0) for a in inc[v]] + [(na + v, -2.0)], 0, 0)
        else:
            if closed:
                self.add([(a, 1.0) for a in outa[0]] + [(ys, -1.0)], 0, 0)
                self.add([(a, 1.0) for a in ina[0]] + [(ys, -1.0)], 0, 0)
            else:
                self.lb[ys] = self.lb[na + self.gi] = 1.0
                self.add([(a, 1.0) for a in outa[0]], 1, 1)
                self.add([(a, 1.0) for a in ina[self.gi]], 1, 1)
            for v in range(nv):
                if v == 0 or v == self.gi:
                    continue
                self.add([(a, 1.0) for a in outa[v]] + [(na + v, -1.0)], 0, 0)
                self.add([(a, 1.0) for a in ina[v]] + [(na + v, -1.0)], 0, 0)
            arc_id = {ij: a for a, ij in enumerate(arcs)}
            for a, (i, j) in enumerate(arcs):  # 2-cycles
                if i < j and (j, i) in arc_id and i not in (0, self.gi) and j not in (0, self.gi):
                    self.add([(a, 1.0), (arc_id[(j, i)], 1.0), (na + i, -1.0)], -np.inf, 0)
        self.add([(a, float(self.t_arc[a])) for a in range(na)], -np.inf, tm)
        for a, (i, j) in enumerate(arcs):  # x_e <= y_i, y_j (the GSEC of two stations)
            for v in (i, j):
                if self.ub[a] <= 1.0 and v not in (0, self.gi):
                    self.add([(a, 1.0), (na + v, -1.0)], -np.inf, 0)
        # incompatible pairs: stations i, j that no route within T_M visits together
        # (s -> i -> j -> g and s -> j -> i -> g, on shortest times, both too long) give
        # y_i + y_j <= 1; they forbid the LP's spreading of fractional visits over a wide area
        # (conflict inequalities; HiGHS's clique detection strengthens them further)
        d = sub[np.ix_(keep, keep)]
        for i in range(nv):
            if i in (0, self.gi):
                continue
            for j in range(i + 1, nv):
                if j == self.gi:
                    continue
                if min(ds[i] + d[i, j] + dg[j], ds[j] + d[j, i] + dg[i]) > tm:
                    self.add([(na + i, 1.0), (na + j, 1.0)], -np.inf, 1)
        if p.mtz and not sym:
            self._add_mtz(ds, dg, tm)
        self.n_cuts = 0

    def _add_mtz(self, ds: NDArray[np.float64], dg: NDArray[np.float64], tm: float) -> None:
        # arrival times a_v in [0, T_M]: a_j >= a_i + T_ij - M (1 - x_ij)
        nv, na = self.nv, self.na
        at = self.nx
        self.nx += nv
        self.c = np.concatenate([self.c, np.zeros(nv)])
        self.integrality = np.concatenate([self.integrality, np.zeros(nv)])
        self.ub = np.concatenate([self.ub, np.full(nv, tm)])
        self.lb = np.concatenate([self.lb, np.zeros(nv)])
        self.ub[at] = 0.0  # the start is left at t = 0
        for a, (i, j) in enumerate(self.arcs):
            if self.closed and j == 0:
                continue
            big = (tm - dg[i]) + float(self.t_arc[a])
            self.add([(at + j, 1.0), (at + i, -1.0), (a, -big)], float(self.t_arc[a]) - big, np.inf)
        for v in range(1, nv):
            self.add([(at + v, 1.0), (na + v, -ds[v])], 0.0, np.inf)
            self.add([(at + v, 1.0), (na + v, -(tm - dg[v]))], -np.inf, 0.0)

    def add(self, entries: list[tuple[int, float]], lb: float, ub: float) -> None:
        """Append the row ``lb <= sum a_col x_col <= ub``."""
        r = len(self.lo)
        for col, a in entries:
            self.rows.append(r)
            self.cols.append(col)
            self.data.append(a)
        self.lo.append(lb)
        self.hi.append(ub)

    def add_gsec(self, S: set[int], ks: list[int]) -> None:
        """``x(delta(S)) >= 2 y_k`` (arcs out of S ``>= y_k`` when asymmetric) for each k."""
        if self.symmetric:
            cut = [a for a, (i, j) in enumerate(self.arcs) if (i in S) != (j in S)]
            coef = 2.0
        else:
            cut = [a for a, (i, j) in enumerate(self.arcs) if i in S and j not in S]
            coef = 1.0
        for k in ks:
            self.add([(a, 1.0) for a in cut] + [(self.na + k, -coef)], 0, np.inf)
            self.n_cuts += 1

    def solve(self, integral: bool, time_left: float, extra: tuple[NDArray[np.float64], float] | None
              ) -> Any:
        """One HiGHS solve of the current rows (``extra``: one more row ``a x >= b``)."""
        rows, cols, data, lo, hi = self.rows, self.cols, self.data, self.lo, self.hi
        if extra is not None:
            nz = np.flatnonzero(extra[0])
            r = len(lo)
            rows = rows + [r] * nz.size
            cols = cols + nz.tolist()
            data = data + extra[0][nz].tolist()
            lo = [*lo, extra[1]]
            hi = [*hi, np.inf]
        A = coo_matrix((data, (rows, cols)), shape=(len(lo), self.nx)).tocsr()
        opts: dict[str, Any] = {"time_limit": max(time_left, 1e-3)}
        if integral:
            opts["mip_rel_gap"] = self.params.mip_rel_gap
        return milp(self.c, constraints=LinearConstraint(A, lo, hi),
                    integrality=self.integrality if integral else np.zeros(self.nx),
                    bounds=Bounds(self.lb, self.ub), options=opts)

    # ------------------------------------------------------------------ separation

    def _capacity(self, x: NDArray[np.float64], scale: float, both: bool) -> csr_matrix:
        i = np.array([a[0] for a in self.arcs], dtype=np.int64)
        j = np.array([a[1] for a in self.arcs], dtype=np.int64)
        w = x[: self.na] * scale
        keep = w > 0
        i, j, w = i[keep], j[keep], w[keep]
        if both:
            i, j, w = np.concatenate([i, j]), np.concatenate([j, i]), np.concatenate([w, w])
        return coo_matrix((w, (i, j)), shape=(self.nv, self.nv)).tocsr()

    def components(self, x: NDArray[np.float64]) -> list[set[int]]:
        """Connected components of the support graph that hold neither start nor goal."""
        support = self._capacity(np.where(x > 1e-6, 1.0, 0.0), 1.0, True)
        _, label = connected_components(support, directed=False)
        bad = {int(label[0]), int(label[self.gi])}
        out: dict[int, set[int]] = {}
        for v in range(self.nv):
            if int(label[v]) not in bad:
                out.setdefault(int(label[v]), set()).add(v)
        return list(out.values())

    def separate(self, x: NDArray[np.float64], fractional: bool) -> int:
        """Add the violated GSECs of solution ``x``; returns how many were added."""
        y = x[self.na : self.na + self.nv]
        added = 0
        for S in self.components(x):
            ks = [k for k in S if y[k] > 1e-6]
            if ks:
                if fractional:
                    ks = [max(ks, key=lambda k: y[k])]
                self.add_gsec(S, ks)
                added += len(ks)
        if added or not fractional:
            return added
        # connected support: minimum start-k cuts (the goal is tied to the start by an
        # uncuttable arc, so it never lies on k's side)
        cap = self._capacity(x, _FLOW_SCALE, self.symmetric).tolil()
        big = 2**28  # "uncuttable", and still an int32 when summed with a few others
        if not self.closed:
            cap[self.gi, 0] = big
            cap[0, self.gi] = big
        capc = cap.tocsr()
        capc.data = np.rint(capc.data).astype(np.int32)
        capc.eliminate_zeros()
        need = 2.0 if self.symmetric else 1.0
        done: set[int] = set()
        for k in sorted(range(self.nv), key=lambda v: -y[v]):
            if k in (0, self.gi) or y[k] < 1e-3 or k in done:
                continue
            res = maximum_flow(capc, 0, k)
            if res.flow_value / _FLOW_SCALE >= need * y[k] - _VIOL:
                continue
            S = self._sink_side(capc, res.flow)
            if 0 in S or self.gi in S:  # pragma: no cover - the flow said otherwise
                continue
            ks = [v for v in S if v not in done and need * y[v] - _VIOL > res.flow_value / _FLOW_SCALE]
            self.add_gsec(S, ks or [k])
            done |= S
            added += max(1, len(ks))
        return added

    def _sink_side(self, cap: csr_matrix, flow: csr_matrix) -> set[int]:
        """Stations not reachable from the start in the residual graph."""
        resid = (cap - flow).tocsr()
        resid.data = np.where(resid.data > 0, resid.data, 0)
        resid.eliminate_zeros()
        reach = np.zeros(self.nv, dtype=bool)
        reach[0] = True
        stack = [0]
        indptr, indices = resid.indptr, resid.indices
        while stack:
            u = stack.pop()
            for v in indices[indptr[u] : indptr[u + 1]]:
                if not reach[v]:
                    reach[v] = True
                    stack.append(int(v))
        return {v for v in range(self.nv) if not reach[v]}

    def route(self, x: NDArray[np.float64]) -> list[int]:
        """The start's route in an integer solution (station indices of the problem)."""
        nodes = self.nodes
        used = [self.arcs[a] for a in range(self.na) if x[a] > 0.5]
        if not self.symmetric:
            succ = dict(used)
            r = [0]
            while r[-1] in succ and (len(r) == 1 or r[-1] != 0) and len(r) <= self.nv + 1:
                r.append(succ[r[-1]])
            return [nodes[v] for v in r]
        adj: dict[int, list[int]] = {}
        for a, (i, j) in enumerate(self.arcs):
            if x[a] > 0.5:
                m = 2 if x[a] > 1.5 else 1
                adj.setdefault(i, []).extend([j] * m)
                adj.setdefault(j, []).extend([i] * m)
        r = [0]
        prev = -1
        while True:
            nxt = [v for v in adj.get(r[-1], []) if v != prev] or adj.get(r[-1], [])[:1]
            if len(r) > 1 and (r[-1] == self.gi):
                break
            if not nxt or len(r) > self.nv + 1:
                break
            prev = r[-1]
            r.append(nxt[0])
            if self.closed and r[-1] == 0:
                break
        if self.closed and len(r) == 1:
            r = [0, 0]
        return [nodes[v] for v in r]


def _warm(problem: RouteProblem, warm_start: RouteResult | None, p: ExactParams) -> list[int] | None:
    if warm_start is not None and warm_start.feasible and problem.check_route(warm_start.route) is None:
        return list(warm_start.route)
    if not p.warm_start or problem.candidates.size == 0:
        return None
    from uuvplan.route.de_planner import plan_de_ls

    r = plan_de_ls(problem, np.random.default_rng(0))
    return list(r.route) if r.feasible and problem.check_route(r.route) is None else None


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
    model = _Model(problem, p)
    vals = model.vals_local
    # with integer values every route's value is a multiple of their greatest common divisor:
    # a better route is worth at least `step` more (Chao's sets: multiples of 5 or 6)
    integral_values = bool(np.all(vals == np.round(vals)) and np.all(np.abs(vals) < 2**52))
    pos = np.round(vals[vals > 0]).astype(np.int64)
    step = float(np.gcd.reduce(pos)) if integral_values and pos.size else 1.0
    bound = math.inf
    solves = 0
    message = ""

    def left() -> float:
        return p.time_limit - (time.perf_counter() - t0)

    def lb_row(lb_value: float) -> tuple[NDArray[np.float64], float]:
        # value >= the cut-off: -c[y] are the station values
        a = np.zeros(model.nx)
        a[model.na : model.na + model.nv] = -model.c[model.na : model.na + model.nv]
        if integral_values:
            return a, lb_value - model.value_const + step - 1e-6
        # real values: "better" means by more than HiGHS's feasibility tolerance can blur
        return a, lb_value - model.value_const + 1e-6 * (1.0 + abs(lb_value))

    # (1) LP relaxation with fractional separation
    proven = False
    for _ in range(p.lp_rounds):
        if left() <= 0:
            message = "time limit reached"
            break
        res = model.solve(False, left(), None)
        solves += 1
        if res.x is None:
            break
        # every relaxation is a valid upper bound, with or without all its cuts
        bound = min(bound, -float(res.fun) + model.value_const)
        if model.separate(res.x, True) == 0:
            break
    value = problem.route_value(best_route)
    log.debug("exact: LP phase %d solves, %d cuts, bound %.6g, %.3f s", solves, model.n_cuts,
              bound, time.perf_counter() - t0)
    if integral_values and math.isfinite(bound) and bound < value + step - 1e-6:
        proven = True
        bound = value
    # (2) MILP with the cut-off, integer separation
    while not proven and not message:
        if left() <= 0:
            message = "time limit reached"
            break
        value = problem.route_value(best_route)
        res = model.solve(True, left(), lb_row(value))
        solves += 1
        log.debug("exact: MILP status %d, %s, %.3f s", res.status,
                  None if res.x is None else model.vals_local @ res.x[model.na : model.na + model.nv],
                  time.perf_counter() - t0)
        if res.status == 2 or (res.x is None and "infeasible" in str(res.message).lower()):
            proven = True  # nothing better than the cut-off exists
            bound = value
            break
        if res.x is None:
            message = f"HiGHS: {res.message}"
            break
        if res.mip_dual_bound is not None and math.isfinite(res.mip_dual_bound):
            bound = min(bound, max(value, -float(res.mip_dual_bound) + model.value_const))
        if model.separate(res.x, False) == 0:
            route = model.route(res.x)
            if problem.check_route(route) is None and problem.route_value(route) >= value:
                if problem.route_value(route) <= value + 1e-9 * (1.0 + abs(value)):
                    proven = True  # no better route beyond the tolerance of the cut-off row
                    break
                best_route = route
            if res.status != 0:
                message = f"HiGHS: {res.message}"
                break
            continue  # a better route: ask for one better still
        if res.status != 0:  # time limit inside a solve with subtours left
            message = f"HiGHS: {res.message}"
            break
        # keep the start's route of a solution with subtours when it is better
        route = model.route(res.x)
        if problem.check_route(route) is None and problem.route_value(route) > value:
            best_route = route
    value = problem.route_value(best_route)
    if not math.isfinite(bound):
        bound = problem.max_value
    bound = max(bound, value)
    gap = 0.0 if bound <= 0 else max(0.0, (bound - value) / bound)
    optimal = proven or (gap <= max(p.mip_rel_gap, 1e-9) and not message)
    if optimal:
        bound, gap = value, 0.0
    t_r = problem.route_time(best_route)
    log.debug("exact: %d solves, %d cuts, %s", solves, model.n_cuts, "optimal" if optimal else message)
    return RouteResult(
        route=best_route, value=value, time=t_r, cost=float(problem.cost_of(value, t_r)),
        feasible=True, method="exact", bound=bound, gap=gap,
        n_evaluations=solves, wall_time=time.perf_counter() - t0,
        message=("optimal" if optimal else f"not proven optimal ({message or 'gap left'})")
        + f" after {solves} LP/MILP solve(s), {model.n_cuts} cuts",
    )
