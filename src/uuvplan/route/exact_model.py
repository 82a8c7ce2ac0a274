"""The model of the exact branch-and-cut (:mod:`uuvplan.route.exact`): variables, rows and cuts.

:class:`_Model` holds the s-t orienteering MILP of one problem (station and
edge or arc variables, degree, budget and logical rows), the cut families
(generalised subtour elimination, start-goal connectivity, Chvatal-Gomory
roundings of the budget, lifted two-leg knapsack facets) and their
separation on fractional and integer points.  The references are in
:mod:`uuvplan.route.exact`.
"""

from __future__ import annotations

import itertools
import math
import time
from fractions import Fraction
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components, maximum_flow

from uuvplan.route.problem import RouteProblem

if TYPE_CHECKING:
    from uuvplan.route.exact import ExactParams

_FLOW_SCALE = 100_000  # maximum_flow takes int32 capacities: x scaled by this
_VIOL = 1e-4  # a cut must be violated by this much (in units of x) to be added
#: Add the knapsack-hull cuts (tuning note in :mod:`uuvplan.route.exact`).
_HULL = True


class ModelTimeout(Exception):
    """The time limit ran out while the model was being built (large instances)."""


class _Model:
    """The MILP of one problem: variables, fixed rows and the growing pool of cuts.

    ``deadline`` (a :func:`time.perf_counter` value) is checked while the
    model is built; past it, :class:`ModelTimeout` is raised.
    """

    def __init__(self, problem: RouteProblem, p: ExactParams, deadline: float = math.inf) -> None:
        def check_time() -> None:
            if time.perf_counter() > deadline:
                raise ModelTimeout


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
            if k % 64 == 63:  # O(n^3): seconds at a thousand stations
                check_time()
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
        # The usable edges (symmetric: i < j) or arcs, in row-major order, as one mask.
        ii, jj = np.meshgrid(np.arange(nv), np.arange(nv), indexing="ij")
        use = ii != jj
        if sym:
            use &= jj > ii
            with np.errstate(invalid="ignore"):
                via = np.minimum(ds[:, None] + t_sub + dg[None, :], ds[None, :] + t_sub + dg[:, None])
            use &= via <= tm  # also drops inf legs
        else:
            if not closed:
                use &= (jj != 0) & (ii != self.gi)  # nothing into the start or out of the goal
            tail = np.where(closed & (jj == 0), 0.0, dg[None, :])
            with np.errstate(invalid="ignore"):
                use &= ds[:, None] + t_sub + tail <= tm
        ai, aj = np.nonzero(use)
        arcs: list[tuple[int, int]] = list(zip(ai.tolist(), aj.tolist(), strict=True))
        self.arcs = arcs
        check_time()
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
        self.t_arc = np.asarray(t_sub[ai, aj], dtype=float)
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
        end_arc = np.repeat(np.arange(na, dtype=np.int64), 2)
        end_v = np.column_stack([ai, aj]).reshape(-1).astype(np.int64)
        pooled = (self.ub[end_arc] <= 1.0) & (end_v != 0) & (end_v != self.gi)
        self.pool_arc = end_arc[pooled]
        self.pool_end = na + end_v[pooled]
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
        check_time()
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
