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
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components, maximum_flow

from uuvplan.errors import UuvplanError
from uuvplan.route.problem import RouteProblem, RouteResult

__all__ = ["ExactParams", "plan_exact"]

log = logging.getLogger(__name__)

_FLOW_SCALE = 100_000  # maximum_flow takes int32 capacities: x scaled by this
_VIOL = 1e-4  # a cut must be violated by this much (in units of x) to be added
_INT_TOL = 1e-6  # an LP value this close to an integer counts as integral

try:  # scipy >= 1.15 ships HiGHS's own Python object (private module): incremental LPs
    from scipy.optimize._highspy import _core as _highs
except ImportError:  # pragma: no cover - older scipy: every LP is rebuilt (slower, same result)
    _highs = None
_USE_HIGHS_OBJECT = True  # tests switch the fallback on
# Tuning, measured on Chao's set_64 (one core, de-ls warm start): the knapsack-hull cuts lower
# the root bound a little (T_M = 50: 911.1 -> 908.7); strong branching at depth < 8 over 6
# candidates took T_M = 35 from 2,919 nodes / 83 s to 1,268 / 31 s; minimum-cut separation at
# every node made nodes 4x slower for no fewer of them; branching on edges first was far worse;
# pseudocosts from the strong-branching trials below depth 8 helped T_M = 35 (1,268 -> 961
# nodes) but not set_66 (T_M = 85: 15,155 -> 21,589 nodes), so they were left out.
_HULL = True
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
        its value as the cut-off.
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
        self.row_start: list[int] = []  # index in rows/cols/data of each row's first entry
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
        # x_e <= y_i, y_j (the GSEC of two stations) and the incompatible pairs are kept as
        # a pool and added when violated: as rows from the start they made up most of the LP
        # (4,000 of 4,100 rows on a 64-node instance) and slowed every re-solve
        ends = [(a, v) for a, (i, j) in enumerate(arcs) for v in (i, j)
                if self.ub[a] <= 1.0 and v not in (0, self.gi)]
        self.pool_arc = np.array([a for a, _ in ends], dtype=np.int64)
        self.pool_end = np.array([na + v for _, v in ends], dtype=np.int64)
        # incompatible pairs: stations i, j that no route within T_M visits together
        # (s -> i -> j -> g and s -> j -> i -> g, on shortest times, both too long) give
        # y_i + y_j <= 1; they forbid the LP's spreading of fractional visits over a wide area
        # (conflict inequalities)
        d = sub[np.ix_(keep, keep)]
        inner = np.array([v for v in range(nv) if v not in (0, self.gi)], dtype=np.int64)
        far = np.minimum(ds[inner, None] + d[np.ix_(inner, inner)] + dg[None, inner],
                         ds[None, inner] + d[np.ix_(inner, inner)].T + dg[inner, None]) > tm
        ci, cj = np.nonzero(np.triu(far, 1))
        self.conf_i, self.conf_j = na + inner[ci], na + inner[cj]
        if p.mtz and not sym:
            self._add_mtz(ds, dg, tm)
        self.n_cuts = 0
        self.cg = self._cg_family(tm) + (self._hull_family(tm) if _HULL else [])
        self.cg_added: set[int] = set()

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

    def _cg_family(self, tm: float) -> list[tuple[NDArray[np.float64], float]]:
        """Chvatal-Gomory roundings of the budget row, ``sum floor(lam T_e) x_e <= floor(lam T_M)``.

        Valid for every integer ``x >= 0`` and any ``lam > 0`` (Chvatal 1973);
        with ``lam = k / T_min`` (``T_min`` one of the shortest leg times) the
        ``k = 1`` cut bounds the number of legs, ``floor(T_M / T_min)``, which
        the LP's fractional last leg overshoots when the budget binds.  The
        floors are computed exactly (rationals) wherever a float quotient lies
        near an integer, and ``T_M`` is widened by 1e-12 (relative) so that a
        route whose float sum of leg times passes ``check_route`` is never cut.
        """
        # coefficients depend on a leg's time only: computed once per distinct time
        uniq, inv = np.unique(self.t_arc, return_inverse=True)
        pos = uniq[uniq > 0]
        out: list[tuple[NDArray[np.float64], float]] = []
        for t_ref in pos[:3]:
            for k in range(1, 5):
                q = k * uniq / t_ref
                coef = np.floor(q)
                near = np.flatnonzero(np.abs(q - np.round(q)) < 1e-6 * np.maximum(1.0, q))
                fk, fr = Fraction(k), Fraction(float(t_ref))
                for u in near:
                    coef[u] = math.floor(fk * Fraction(float(uniq[u])) / fr)
                rhs = math.floor(fk * Fraction(float(tm)) * (1 + Fraction(1, 10**12)) / fr)
                if coef.any():
                    out.append((coef[inv], float(rhs)))
        return out

    def _hull_family(self, tm: float) -> list[tuple[NDArray[np.float64], float]]:
        """Facets of the two-length leg-count knapsack, lifted to every leg.

        For two leg times ``L1 < L2`` (among the shortest), the routes' counts
        ``(a, b)`` of legs at least ``L1`` and at least ``L2`` long lie in
        ``{a, b >= 0 integer: L1 a + L2 b <= T_M}`` once every leg is charged as
        one of the two it is not shorter than; each facet ``alpha a + beta b <=
        gamma`` of that set's integer hull is then valid with coefficient
        ``max`` of ``alpha`` (legs ``>= L1``) and ``beta`` (legs ``>= L2``) per leg
        and 0 for legs shorter than ``L1``.  The rank-1 roundings of
        ``_cg_family`` are some of these facets; the others (e.g. ``3 a + 4 b <=
        73`` where rounding gives 74, Chao's T_M = 35) are stronger.  Exact
        rational arithmetic, ``T_M`` widened by 1e-12 as there.
        """
        t = self.t_arc
        pos = np.unique(t[t > 0])[:4]
        tmf = Fraction(float(tm)) * (1 + Fraction(1, 10**12))
        out: list[tuple[NDArray[np.float64], float]] = []
        for i1 in range(len(pos)):
            for i2 in range(i1 + 1, len(pos)):
                l1, l2 = Fraction(float(pos[i1])), Fraction(float(pos[i2]))
                bmax = math.floor(tmf / l2)
                if bmax > 1000:  # legs this short against T_M: the hull is all but the knapsack
                    continue
                pts = [(math.floor((tmf - l2 * b) / l1), b) for b in range(bmax + 1)]
                hull: list[tuple[int, int]] = []  # upper-right hull, a falling as b grows
                for q in pts:
                    while len(hull) >= 2:
                        (a0, b0), (a1, b1) = hull[-2], hull[-1]
                        # drop hull[-1] unless it lies strictly outside the chord hull[-2] -> q
                        if (a1 - a0) * (q[1] - b0) - (b1 - b0) * (q[0] - a0) <= 0:
                            hull.pop()
                        else:
                            break
                    hull.append(q)
                for (a0, b0), (a1, b1) in itertools.pairwise(hull):
                    alpha, beta = b1 - b0, a0 - a1
                    if alpha <= 0 or beta < 0:
                        continue
                    gamma = alpha * a0 + beta * b0
                    gg = math.gcd(math.gcd(alpha, beta), gamma)
                    alpha, beta, gamma = alpha // gg, beta // gg, gamma // gg
                    coef = np.where(t >= float(pos[i2]), float(max(alpha, beta)),
                                    np.where(t >= float(pos[i1]), float(alpha), 0.0))
                    out.append((coef, float(gamma)))
        return out

    def separate_cg(self, x: NDArray[np.float64]) -> int:
        """Add the most violated budget rounding (``_cg_family``); returns 0 or 1."""
        best, viol = -1, _VIOL
        xe = x[: self.na]
        for c, (coef, rhs) in enumerate(self.cg):
            v = float(coef @ xe) - rhs
            if v > viol and c not in self.cg_added:
                best, viol = c, v
        if best < 0:
            return 0
        coef, rhs = self.cg[best]
        self.add([(int(a), float(coef[a])) for a in np.flatnonzero(coef)], -np.inf, rhs)
        self.cg_added.add(best)
        self.n_cuts += 1
        return 1

    def add(self, entries: list[tuple[int, float]], lb: float, ub: float) -> None:
        """Append the row ``lb <= sum a_col x_col <= ub``."""
        r = len(self.lo)
        self.row_start.append(len(self.rows))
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

    def separate_pool(self, x: NDArray[np.float64]) -> int:
        """Add the violated rows of the pool (``x_e <= y_i``, incompatible pairs)."""
        bad = np.flatnonzero(x[self.pool_arc] - x[self.pool_end] > _VIOL)
        for k in bad:
            self.add([(int(self.pool_arc[k]), 1.0), (int(self.pool_end[k]), -1.0)], -np.inf, 0)
        keep = np.ones(self.pool_arc.size, dtype=bool)
        keep[bad] = False
        self.pool_arc, self.pool_end = self.pool_arc[keep], self.pool_end[keep]
        badc = np.flatnonzero(x[self.conf_i] + x[self.conf_j] > 1.0 + _VIOL)
        for k in badc:
            self.add([(int(self.conf_i[k]), 1.0), (int(self.conf_j[k]), 1.0)], -np.inf, 1)
        keep = np.ones(self.conf_i.size, dtype=bool)
        keep[badc] = False
        self.conf_i, self.conf_j = self.conf_i[keep], self.conf_j[keep]
        return int(bad.size + badc.size)

    def separate(self, x: NDArray[np.float64], fractional: bool, flows: bool = True) -> int:
        """Add the violated cuts of solution ``x``; returns how many were added.

        ``flows=False`` skips the minimum-cut search (exact GSEC separation of a
        connected support); integer solutions (``fractional=False``) need only
        the connected components (every subtour is one).
        """
        y = x[self.na : self.na + self.nv]
        added = self.separate_pool(x)
        for S in self.components(x):
            ks = [k for k in S if y[k] > 1e-6]
            if ks:
                if fractional:
                    ks = [max(ks, key=lambda k: y[k])]
                self.add_gsec(S, ks)
                added += len(ks)
        added += self._separate_st(x)
        if fractional:
            added += self.separate_cg(x)
        if added or not fractional or not flows:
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

    def add_st_cut(self, S: set[int]) -> None:
        """``x(delta(S)) >= 1`` (arcs into S ``>= 1`` when asymmetric): S holds the goal, not the start."""
        if self.symmetric:
            cut = [a for a, (i, j) in enumerate(self.arcs) if (i in S) != (j in S)]
        else:
            cut = [a for a, (i, j) in enumerate(self.arcs) if j in S and i not in S]
        self.add([(a, 1.0) for a in cut], 1, np.inf)
        self.n_cuts += 1

    def _separate_st(self, x: NDArray[np.float64]) -> int:
        if self.closed:
            return 0
        cap = self._capacity(x, _FLOW_SCALE, self.symmetric)
        cap.data = np.rint(cap.data).astype(np.int32)
        cap.eliminate_zeros()
        res = maximum_flow(cap, 0, self.gi)
        if res.flow_value / _FLOW_SCALE >= 1.0 - _VIOL:
            return 0
        S = self._sink_side(cap, res.flow)
        self.add_st_cut(S)
        return 1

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



# ---------------------------------------------------------------------- LP engines


class _Solved:
    """One LP solve: ``status`` is "optimal", "infeasible" or "stopped" (time limit, error)."""

    def __init__(self, status: str, x: NDArray[np.float64] | None = None, obj: float = math.nan,
                 rc: NDArray[np.float64] | None = None, message: str = "") -> None:
        self.status, self.x, self.obj, self.rc, self.message = status, x, obj, rc, message


class _HighsLP:
    """The LP relaxation held in one HiGHS instance: cuts are appended as rows and
    column bounds changed per node, and every re-solve starts from the last basis
    (dual simplex), which is what makes a branch-and-cut node cost milliseconds.

    ``restrict`` rebuilds the instance over the columns still free after the
    root's reduced-cost fixing (on Chao's 64-node set about nine in ten are
    fixed); fixed columns enter the rows as constants.
    """

    def __init__(self, model: _Model) -> None:
        assert _highs is not None
        self.model = model
        self.restrict(model.lb, model.ub)

    def restrict(self, lb: NDArray[np.float64], ub: NDArray[np.float64]) -> None:
        """Rebuild over the columns with ``lb < ub`` (the others held at ``lb``)."""
        m = self.model
        self.keep = np.flatnonzero(ub > lb).astype(np.int32)
        self.fixval = np.where(ub > lb, 0.0, lb).astype(np.float64)
        self.const = float(m.c @ self.fixval)
        self.colmap = np.full(m.nx, -1, dtype=np.int64)
        self.colmap[self.keep] = np.arange(self.keep.size)
        h = self.h = _highs._Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("presolve", "off")  # presolve would discard the warm basis
        lp = _highs.HighsLp()
        n = int(self.keep.size)
        lp.num_col_ = n
        lp.num_row_ = 0
        lp.col_cost_ = m.c[self.keep].astype(np.float64)
        lp.col_lower_ = lb[self.keep].astype(np.float64)
        lp.col_upper_ = ub[self.keep].astype(np.float64)
        lp.row_lower_ = np.zeros(0)
        lp.row_upper_ = np.zeros(0)
        lp.a_matrix_.format_ = _highs.MatrixFormat.kRowwise
        lp.a_matrix_.num_col_ = n
        lp.a_matrix_.num_row_ = 0
        lp.a_matrix_.start_ = np.zeros(1, dtype=np.int32)
        lp.a_matrix_.index_ = np.zeros(0, dtype=np.int32)
        lp.a_matrix_.value_ = np.zeros(0)
        h.passModel(lp)
        self.n_rows = 0
        self.infeasible_row = False  # a row violated by the fixed columns alone
        self.sync()

    def sync(self) -> None:
        """Append the model's rows added since the last call (projected on the free columns)."""
        m = self.model
        r0, r1 = self.n_rows, len(m.lo)
        if r1 == r0:
            return
        # the model's rows are appended in order: entries [k0, len) belong to rows >= r0
        k0 = m.row_start[r0]
        rows = np.asarray(m.rows[k0:], dtype=np.int64) - r0
        cols = np.asarray(m.cols[k0:], dtype=np.int64)
        data = np.asarray(m.data[k0:], dtype=np.float64)
        const = np.bincount(rows, weights=data * self.fixval[cols], minlength=r1 - r0)
        lo = np.asarray(m.lo[r0:], dtype=np.float64) - const
        hi = np.asarray(m.hi[r0:], dtype=np.float64) - const
        mapped = self.colmap[cols]
        sel = mapped >= 0
        rows, mapped, data = rows[sel], mapped[sel], data[sel]
        nnz = np.bincount(rows, minlength=r1 - r0)
        empty = nnz == 0  # only fixed columns: a constant row, checked here once
        if np.any(empty & ((lo > 1e-7) | (hi < -1e-7))):
            self.infeasible_row = True
        live = np.flatnonzero(~empty)
        renum = np.cumsum(~empty) - 1
        rows = renum[rows]
        starts = np.searchsorted(rows, np.arange(live.size)).astype(np.int32)
        if live.size:
            self.h.addRows(int(live.size), lo[live], hi[live], int(rows.size), starts,
                           mapped.astype(np.int32), data)
        self.n_rows = r1

    def solve(self, lb: NDArray[np.float64], ub: NDArray[np.float64], time_left: float) -> _Solved:
        if self.infeasible_row:
            return _Solved("infeasible")
        h, k = self.h, self.keep
        h.changeColsBounds(int(k.size), np.arange(k.size, dtype=np.int32),
                           lb[k].astype(np.float64), ub[k].astype(np.float64))
        # HiGHS's time limit counts the instance's run time over all solves
        h.setOptionValue("time_limit", float(h.getRunTime() + max(time_left, 1e-3)))
        h.run()
        st = h.getModelStatus()
        if st == _highs.HighsModelStatus.kOptimal:
            sol = h.getSolution()
            x = self.fixval.copy()
            x[k] = np.asarray(sol.col_value)
            rc = np.zeros(self.model.nx)
            rc[k] = np.asarray(sol.col_dual)
            return _Solved("optimal", x, float(h.getInfo().objective_function_value) + self.const, rc)
        if st in (_highs.HighsModelStatus.kInfeasible, _highs.HighsModelStatus.kUnboundedOrInfeasible):
            return _Solved("infeasible")  # every column is bounded: not unbounded
        return _Solved("stopped", message=f"HiGHS: {h.modelStatusToString(st)}")


class _RebuiltLP:
    """Fallback without scipy's HiGHS object: each LP is rebuilt and solved by ``linprog``."""

    def __init__(self, model: _Model) -> None:
        self.model = model

    def sync(self) -> None:
        """Nothing to do: every solve reads all rows."""

    def restrict(self, lb: NDArray[np.float64], ub: NDArray[np.float64]) -> None:
        """Nothing to do: the bounds of every solve hold the fixings."""

    def solve(self, lb: NDArray[np.float64], ub: NDArray[np.float64], time_left: float) -> _Solved:
        from scipy.optimize import linprog

        m = self.model
        A = coo_matrix((m.data, (m.rows, m.cols)), shape=(len(m.lo), m.nx)).tocsr()
        lo, hi = np.asarray(m.lo), np.asarray(m.hi)
        # linprog takes A_ub x <= b_ub: one-sided copies of the two-sided rows
        up, dn = np.isfinite(hi), np.isfinite(lo)
        from scipy.sparse import vstack

        a_ub = vstack([A[up], -A[dn]]).tocsr()
        b_ub = np.concatenate([hi[up], -lo[dn]])
        res = linprog(m.c, A_ub=a_ub, b_ub=b_ub, bounds=np.column_stack([lb, ub]),
                      method="highs", options={"time_limit": max(time_left, 1e-3)})
        if res.status == 0:
            rc = np.asarray(res.lower.marginals) + np.asarray(res.upper.marginals)
            return _Solved("optimal", np.asarray(res.x), float(res.fun), rc)
        if res.status == 2:
            return _Solved("infeasible")
        return _Solved("stopped", message=f"HiGHS: {res.message}")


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
    model = _Model(problem, p)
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

    lp = _make_lp(model)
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
