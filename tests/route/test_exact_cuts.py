"""Every row and cut family of the exact solver holds for every route within the budget.

Reference: all routes of small instances enumerated (ordered subsets of the
candidates, kept when their float sum of leg times is within the budget, the
rule of ``RouteProblem.check_route``), each written as its own 0/1 (edge
count 2 for a closed tour's out-and-back leg) incidence vector by this test.
A valid inequality must hold at every such vector; the solver's rows are
built, then grown by its separation routines on many random fractional
points (separation never needs an LP-feasible point), and checked against
all of them.  Cut-off pruning and reduced-cost fixing are valid only for
improving routes: test_exact.py checks those through the brute-force optima.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import uuvplan.route.exact as ex
from uuvplan.route import RouteProblem, plan_route
from uuvplan.route.exact import ExactParams


def instance(seed: int, n: int, sym: bool, closed: bool, frac: float, grid: bool) -> RouteProblem:
    rng = np.random.default_rng(seed)
    if grid:  # Chao-like: a diamond lattice, many equal leg times and values
        pts = [(x, y) for x in range(-2, 3) for y in range(-2, 3) if (x + y) % 2 == 0]
        pos = np.array(rng.permutation(pts)[:n], dtype=float)
        vals = 6.0 * (1 + np.abs(pos).sum(axis=1))
    else:
        pos = rng.uniform(0, 100, (n, 2))
        vals = rng.integers(1, 10, n).astype(float)
    tt = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    if not sym:
        tt = tt * rng.uniform(0.7, 1.5, (n, n))
    goal = 0 if closed else n - 1
    budget = float(tt[0, goal] + frac * tt.sum() / n)
    return RouteProblem(pos, vals, tt, 0, goal, budget)


def feasible_routes(p: RouteProblem) -> list[list[int]]:
    out = []
    cand = p.candidates.tolist()
    for k in range(len(cand) + 1):
        for sub in itertools.permutations(cand, k):
            r = [p.start, *sub, p.goal]
            if p.route_time(r) <= p.budget:
                out.append(r)
    return out


def incidence(m: ex._Model, route: list[int]) -> np.ndarray:
    """The route as a point of the model's variable space (x then y)."""
    local = {v: k for k, v in enumerate(m.nodes)}
    assert all(v in local for v in route), "a feasible route uses a pruned station"
    arc = {ij: a for a, ij in enumerate(m.arcs)}
    v = np.zeros(m.nx)
    legs = list(itertools.pairwise(route))
    if m.closed and len(route) <= 2:
        return v  # the empty tour: z = 0, nothing used
    for i, j in legs:
        a, b = local[i], local[j]
        key = (min(a, b), max(a, b)) if m.symmetric else (a, b)
        assert key in arc, f"a feasible route uses the pruned leg {i}->{j}"
        v[arc[key]] += 1.0
    for s in set(route):
        v[m.na + local[s]] = 1.0
    return v


def grow_cuts(m: ex._Model, rng: np.random.Generator, n_points: int) -> None:
    """Run every separation routine on random fractional points (and on routes' mixtures)."""
    for _ in range(n_points):
        x = rng.uniform(0, 1, m.nx) * (rng.uniform(0, 1, m.nx) < 0.5)
        x[m.na :] = rng.uniform(0, 1, m.nv)
        m.separate(x, True, True)
        m.separate(np.round(x), False)
    for coef, rhs in m.cg:  # the whole budget-rounding family, separated or not
        m.add([(int(a), float(coef[a])) for a in np.flatnonzero(coef)], -np.inf, rhs)
    for a, e in zip(m.pool_arc, m.pool_end, strict=True):  # the pool, violated or not
        m.add([(int(a), 1.0), (int(e), -1.0)], -np.inf, 0)
    for i, j in zip(m.conf_i, m.conf_j, strict=True):
        m.add([(int(i), 1.0), (int(j), 1.0)], -np.inf, 1)


# half in the default suite: every (symmetric, closed) pair, grids at the loose budget and
# random points at the tight one (a wrong-way knapsack hull shows only on the grids)
CASES = [pytest.param(seed, sym, closed, frac, grid,
                      marks=[pytest.mark.slow] if (frac == 0.6) != grid else [])
         for seed, (sym, closed, frac, grid) in enumerate(itertools.product(
             (True, False), (False, True), (0.25, 0.6), (False, True)))]


@pytest.mark.parametrize(("seed", "sym", "closed", "frac", "grid"), CASES)
def test_every_row_holds_at_every_feasible_route(seed: int, sym: bool, closed: bool, frac: float,
                                                 grid: bool) -> None:
    p = instance(seed, 8, sym, closed, frac, grid)
    m = ex._Model(p, ExactParams())
    grow_cuts(m, np.random.default_rng(seed), 25)
    assert m.n_cuts > 0
    A = np.zeros((len(m.lo), m.nx))
    np.add.at(A, (np.array(m.rows), np.array(m.cols)), np.array(m.data))
    lo, hi = np.array(m.lo), np.array(m.hi)
    routes = feasible_routes(p)
    assert len(routes) >= 2
    V = np.array([incidence(m, r) for r in routes])
    act = V @ A.T
    assert np.all(act >= lo - 1e-9) and np.all(act <= hi + 1e-9)
    assert np.all(V >= m.lb - 1e-12) and np.all(V <= m.ub + 1e-12)


def test_budget_rounding_counts_legs() -> None:
    # a row of 6 stations 1 s apart, T_M = 3.5 s: at most 3 legs (floor(3.5 / 1)), so the
    # LP's 3.5 legs are cut off by the k = 1 rounding
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    tt = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    p = RouteProblem(pos, np.ones(6), tt, 0, 3, 3.5)
    m = ex._Model(p, ExactParams())
    legs = [(coef, rhs) for coef, rhs in m.cg if np.all(coef[m.t_arc == 1.0] == 1.0)]
    assert legs and min(rhs for _, rhs in legs) == 3.0


def test_tight_budget_rounding_keeps_a_route_of_exactly_t_m() -> None:
    # T_M exactly three legs: the route of three legs must survive the rounding
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    tt = np.abs(pos[:, None, 0] - pos[None, :, 0])
    p = RouteProblem(pos, np.array([0.0, 1.0, 1.0, 0.0]), tt, 0, 3, 3.0)
    r = plan_route(p, "exact", params=ExactParams(warm_start=False))
    assert r.value == 2.0 and r.route == [0, 1, 2, 3] and r.gap == 0.0


@pytest.mark.parametrize("seed", range(4))
def test_fallback_lp_gives_the_same_optimum(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    p = instance(seed, 8, seed % 2 == 0, seed == 3, 0.4, seed < 2)
    fast = plan_route(p, "exact", params=ExactParams(warm_start=False))
    monkeypatch.setattr(ex, "_USE_HIGHS_OBJECT", False)
    slow = plan_route(p, "exact", params=ExactParams(warm_start=False))
    assert fast.gap == slow.gap == 0.0 and fast.value == slow.value


@pytest.mark.parametrize("seed", range(6))
def test_grid_instances_match_brute_force(seed: int) -> None:
    # many equal values and leg times: the symmetric case that needs branching
    p = instance(seed, 8, True, seed % 3 == 0, 0.3 + 0.1 * (seed % 3), True)
    best = max(p.route_value(r) for r in feasible_routes(p))
    for warm in (True, False):
        r = plan_route(p, "exact", params=ExactParams(warm_start=warm))
        assert p.check_route(r.route) is None and r.value == best and r.gap == 0.0
