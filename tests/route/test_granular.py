"""The granular neighbourhood of the route local search (large instances)."""

from __future__ import annotations

import dataclasses
import itertools
import re

import numpy as np
import pytest

from uuvplan.errors import UuvplanError
from uuvplan.route import RouteProblem, RouteResult, moves, plan_route
from uuvplan.route.de_planner import DELSParams, MemeticSearch, _repair
from uuvplan.route.ils import _perturb, _positions
from uuvplan.route.local_search import FULL_FIRST_MAX, GRANULAR_MIN, neighbour_lists
from uuvplan.route.moves import _tsp_opt


def test_neighbour_lists_are_the_k_nearest_in_order() -> None:
    rng = np.random.default_rng(4)
    pos = rng.uniform(0, 1000, (300, 2))
    tt = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    tt[3, 7] *= 0.5  # asymmetric: nearness is the shorter direction
    nb = neighbour_lists(tt, k=10, full_up_to=0)
    assert nb.shape == (300, 10)
    for i in range(300):  # an independent reference: sort each row by hand
        d = [(min(tt[i, j], tt[j, i]), j) for j in range(300) if j != i]
        assert nb[i].tolist() == [j for _, j in sorted(d)[:10]]
    assert neighbour_lists(tt[:50, :50]).shape == (50, 0)  # small instances: full scans


def _circle(n: int) -> tuple[np.ndarray, np.ndarray]:
    ang = 2 * np.pi * np.arange(n) / n
    pos = np.column_stack([np.cos(ang), np.sin(ang)]) * 1000.0
    return pos, np.linalg.norm(pos[:, None] - pos[None], axis=-1)


@pytest.mark.parametrize("closed", [False, True])
def test_granular_two_opt_or_opt_untangle_a_convex_tour(closed: bool) -> None:
    # points on a circle: the shortest path through all of them in a fixed start / end order
    # is the circle order (convex position), a closed form to check against
    n = 200
    _, tt = _circle(n)
    order = list(range(1, n)) if closed else list(range(1, n - 1))
    rng = np.random.default_rng(2)
    for _ in range(8):  # reverse and move a few pieces: crossings the moves must undo
        i, j = sorted(rng.choice(len(order), 2, replace=False))
        order[i:j + 1] = order[i:j + 1][::-1]
    route = np.array([0, *order, 0] if closed else [0, *order, n - 1], dtype=np.int64)
    nr = route.size
    r = np.concatenate([route, np.full(4, -1)])
    inr = np.zeros(n, dtype=np.bool_)
    inr[route] = True
    fwd, bwd = np.zeros(nr + 5), np.zeros(nr + 5)
    _tsp_opt(r, nr, tt, fwd, bwd, np.empty(nr + 5, np.int64), neighbour_lists(tt), inr,
             np.zeros(n, np.int64))
    got = r[:nr]
    assert got[0] == 0 and got[-1] == route[-1] and sorted(got) == sorted(route)
    ref = [0, *range(1, n), 0] if closed else list(range(n))
    t = float(tt[got[:-1], got[1:]].sum())
    assert t == pytest.approx(float(tt[ref[:-1], ref[1:]].sum()), rel=1e-9)


def _greedy(p: RouteProblem) -> float:
    """Greedy by value per detour, an independent lower bound of what a search should reach."""
    route, t = [p.start, p.goal], p.travel_time[p.start, p.goal]
    left = set(p.candidates.tolist())
    while True:
        best = None
        for c in left:
            for k in range(len(route) - 1):
                a, b = route[k], route[k + 1]
                d = p.travel_time[a, c] + p.travel_time[c, b] - p.travel_time[a, b]
                if t + d <= p.budget and (best is None or p.values[c] / max(d, 1e-9) > best[0]):
                    best = (p.values[c] / max(d, 1e-9), c, k, d)
        if best is None:
            return p.route_value(route)
        _, c, k, d = best
        route.insert(k + 1, c)
        left.discard(c)
        t += d


@pytest.mark.parametrize("closed", [False, True])
def test_large_instance_route_is_valid_and_beats_greedy(closed: bool) -> None:
    rng = np.random.default_rng(9)
    n = 180  # over FULL_FIRST_MAX: the granular search of a first plan
    pos = rng.uniform(0, 10_000, (n, 2))
    vals = rng.integers(1, 10, n).astype(float)
    p = RouteProblem.from_positions(pos, vals, 2.82, 0, 0 if closed else n - 1, 7_000.0)
    r = plan_route(p, "de-ls", np.random.default_rng(1), DELSParams(kicks=20, stall=10))
    assert r.feasible and p.check_route(r.route) is None
    assert r.value >= _greedy(p)
    again = plan_route(p, "de-ls", np.random.default_rng(1), DELSParams(kicks=20, stall=10))
    assert again.route == r.route  # the same seed, the same route


def test_first_plans_scan_everything_up_to_full_first_max() -> None:
    """A first plan runs the full-scan search up to FULL_FIRST_MAX stations, a re-plan
    the granular one from GRANULAR_MIN on (its searches must stay cheap)."""
    for n, first_full in ((GRANULAR_MIN, True), (GRANULAR_MIN + 1, True),
                          (FULL_FIRST_MAX, True), (FULL_FIRST_MAX + 1, False)):
        rng = np.random.default_rng(n)
        pos = rng.uniform(0, 10_000, (n, 2))
        p = RouteProblem.from_positions(pos, np.ones(n), 2.82, 0, n - 1, 9_000.0)
        params = DELSParams(kicks=5, stall=5)
        first = MemeticSearch(p, np.random.default_rng(1), params)
        assert (first.nb.shape[1] == 0) == first_full, n
        plan = plan_route(p, "de-ls", np.random.default_rng(1), params)
        replan = MemeticSearch(p, np.random.default_rng(1), params, warm_start=plan)
        assert (replan.nb.shape[1] == 0) == (n <= GRANULAR_MIN), n


def test_large_replan_repairs_the_previous_plan() -> None:
    rng = np.random.default_rng(5)
    n = 200
    pos = rng.uniform(0, 10_000, (n, 2))
    vals = rng.integers(1, 10, n).astype(float)
    p = RouteProblem.from_positions(pos, vals, 2.82, 0, n - 1, 9_000.0)
    first = plan_route(p, "de-ls", np.random.default_rng(1), DELSParams(kicks=20, stall=10))
    nxt, lost = first.route[1], first.route[3]
    # the first leg flown, one station of the plan dead, a tighter battery
    q = RouteProblem(p.positions, p.values, p.travel_time, nxt, n - 1,
                     p.budget - p.travel_time[0, nxt] - 300.0, excluded={lost}, visited={0, nxt})
    fixed = _repair(q, first.route)
    assert q.check_route(fixed) is None
    assert fixed[0] == nxt and lost not in fixed
    old = [s for s in first.route if s in fixed]
    assert fixed[1:-1] == old[1:-1]  # the old order, some stations dropped
    again = plan_route(q, "de-ls", np.random.default_rng(2), DELSParams(kicks=20, stall=10),
                       warm_start=first)
    assert q.check_route(again.route) is None and again.value >= q.route_value(fixed)


def _order(tt: np.ndarray, route: list[int], pos: np.ndarray) -> tuple[list[int], float]:
    nr = len(route)
    r = np.concatenate([np.asarray(route, dtype=np.int64), np.full(4, -1)])
    inr = np.zeros(tt.shape[0], dtype=np.bool_)
    inr[route] = True
    fwd, bwd = np.zeros(nr + 5), np.zeros(nr + 5)
    _tsp_opt(r, nr, tt, fwd, bwd, np.empty(nr + 5, np.int64), neighbour_lists(tt), inr, pos)
    got = r[:nr].tolist()
    return got, float(tt[got[:-1], got[1:]].sum())


@pytest.mark.parametrize("closed", [False, True])
def test_dont_look_bits_untangle_a_convex_tour(closed: bool) -> None:
    # the circle of test_granular_two_opt_or_opt_untangle_a_convex_tour, with the don't-look
    # memory (a position array of 5 n): the same closed-form optimum
    n = 200
    _, tt = _circle(n)
    order = list(range(1, n)) if closed else list(range(1, n - 1))
    rng = np.random.default_rng(3)
    for _ in range(8):
        i, j = sorted(rng.choice(len(order), 2, replace=False))
        order[i:j + 1] = order[i:j + 1][::-1]
    route = [0, *order, 0] if closed else [0, *order, n - 1]
    got, t = _order(tt, route, _positions(n, neighbour_lists(tt)))
    assert got[0] == 0 and got[-1] == route[-1] and sorted(got) == sorted(route)
    ref = [0, *range(1, n), 0] if closed else list(range(n))
    assert t == pytest.approx(float(tt[ref[:-1], ref[1:]].sum()), rel=1e-9)


def test_dont_look_bits_rescan_only_what_changed() -> None:
    # random points: the memory route ends as good as the full granular scans (within a
    # percent: the bits skip a few moves), and a second call on the unchanged route, or on
    # one with a station moved, gives a valid route no longer than its input
    rng = np.random.default_rng(11)
    n = 300
    pos = rng.uniform(0, 10_000, (n, 2))
    tt = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    route = [0, *rng.permutation(np.arange(1, n - 1)).tolist(), n - 1]
    nb = neighbour_lists(tt)
    _, t_full = _order(tt, route, np.zeros(n, np.int64))
    memory = _positions(n, nb)
    dl, t_dl = _order(tt, route, memory)
    assert sorted(dl) == sorted(route) and dl[0] == 0 and dl[-1] == n - 1
    assert t_dl <= 1.01 * t_full
    again, t_again = _order(tt, dl, memory)
    assert again == dl and t_again == pytest.approx(t_dl)
    moved = [*dl[:10], dl[200], *dl[10:200], *dl[201:]]
    t_moved = float(tt[moved[:-1], moved[1:]].sum())
    fixed, t_fixed = _order(tt, moved, memory)
    assert sorted(fixed) == sorted(moved) and t_fixed <= t_moved + 1e-9
    assert t_fixed <= t_dl * 1.001


def test_large_settings_are_checked() -> None:
    with pytest.raises(UuvplanError, match="large_scale"):
        DELSParams(large_scale=1.5)
    with pytest.raises(UuvplanError, match="large_starts"):
        DELSParams(large_starts=0)


def test_large_search_reaches_a_distant_valuable_cluster() -> None:
    # 300 stations of value 1 around the depot and, 6 km away, a cluster of 60 of value 3: a
    # route there loses many near stations, and no single far station pays for the trip, but
    # the whole cluster does (260 and more, against at most about 220 without it); the granular
    # add cannot reach a cluster the route does not touch, so only a kick can open it
    rng = np.random.default_rng(0)
    near = rng.uniform(-1500, 1500, (300, 2))
    far = rng.normal(0, 100, (60, 2)) + np.array([6000.0, 0.0])
    xy = np.vstack([[0, 0], near, far])
    val = np.concatenate([[0], np.ones(300), np.full(60, 3.0)])
    p = RouteProblem.from_positions(np.column_stack([xy, np.zeros(len(xy))]), val, 1.0, 0, 0,
                                    20_000.0)
    res = plan_route(p, "de-ls", np.random.default_rng(1))
    assert res.feasible and p.check_route(res.route) is None
    # the route reaches the cluster and takes (nearly) all of it: with the tour improvement
    # seed 1 takes 59 of the 60 for value 265 (all 60 for 264 without it), other seeds 59-60
    assert sum(s > 300 for s in res.route) >= 55
    assert res.value >= 260 and res.value > _greedy(p)


def _reference_drop(route: list[int], tt: np.ndarray, val: np.ndarray, budget: float,
                    keep: set[int]) -> list[int]:
    """EA4OP's drop written plainly: remove the least value per saved time, re-sum the route."""
    r = list(route)
    while sum(tt[a, b] for a, b in itertools.pairwise(r)) > budget:
        best, bi = np.inf, -1
        for i in range(1, len(r) - 1):
            s = r[i]
            saving = tt[r[i - 1], s] + tt[s, r[i + 1]] - tt[r[i - 1], r[i + 1]]
            if s in keep or not saving > 0:
                continue
            if val[s] / saving < best:
                best, bi = val[s] / saving, i
        if bi < 0:
            break
        del r[bi]
    return r


def test_drop_removes_what_the_plain_drop_removes() -> None:
    # the compiled drop keeps the ratios per position and the time by savings; its removals
    # and returned time must be those of re-summing the route after every removal
    for k in range(40):
        rng = np.random.default_rng(k)
        n = int(rng.integers(8, 80))
        xy = rng.uniform(0, 100, (n, 2))
        tt = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1)) * rng.uniform(0.9, 1.2, (n, n))
        np.fill_diagonal(tt, 0.0)
        val = rng.integers(0, 20, n).astype(float)
        inner = [int(x) for x in rng.permutation(np.arange(1, n))]
        route = [0, *inner, 0]
        length = sum(tt[a, b] for a, b in itertools.pairwise(route))
        budget = float(length * rng.uniform(0.2, 1.1))
        keep = {int(x) for x in rng.choice(inner, int(rng.integers(0, 4)), replace=False)}
        want = _reference_drop(route, tt, val, budget, keep)
        r = np.full(n + 2, -1, dtype=np.int64)
        r[: len(route)] = route
        inr = np.zeros(n, dtype=np.bool_)
        inr[route] = True
        keep_mask = np.zeros(n, dtype=np.bool_)
        keep_mask[list(keep)] = True
        nr, t = moves._drop(r, len(route), inr, tt, val, budget, length, keep_mask)
        assert r[:nr].tolist() == want
        assert t == sum(tt[a, b] for a, b in itertools.pairwise(want))  # summed in order, as _time
        assert set(np.flatnonzero(inr).tolist()) == set(want)


def _random_network(seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` stations uniform in a 10 km square, values 1-49, the depot (station 0) worth 0."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 10_000, (n, 2))
    val = rng.integers(1, 50, n).astype(float)
    val[0] = 0.0
    return xy, val


def _network_problem(xy: np.ndarray, val: np.ndarray, budget: float) -> RouteProblem:
    return RouteProblem.from_positions(np.column_stack([xy, np.zeros(len(xy))]), val, 1.0, 0, 0,
                                       budget)


def _kicks(result: RouteResult) -> int:
    """The kicks a ``de-ls`` result's message counts."""
    m = re.search(r"(\d+) kicks from \d+ starts", result.message)
    assert m is not None
    return int(m.group(1))


def test_kicks_with_a_guide_leave_valid_routes() -> None:
    # on a granular instance a kick with a guide is a crossover: it removes stations the
    # guide lacks and inserts guide stations at random; every trial it returns within the
    # budget must be a route whose time, mask and stations agree with a plain re-count
    n = 220
    xy, val = _random_network(3, n)
    p = _network_problem(xy, val, 30_000.0)
    tt = np.asarray(p.travel_time, dtype=float)
    nb = neighbour_lists(tt)
    assert nb.shape[1] > 0  # granular, so the guide kicks are crossovers
    # two different routes (the full search finds the same one from every seed here): the
    # second from a short search without the coarse starts
    routes = [plan_route(p, "de-ls", np.random.default_rng(1)).route,
              plan_route(p, "de-ls", np.random.default_rng(2),
                         DELSParams(kicks=20, stall=10, coarse_starts=0)).route]
    assert routes[0] != routes[1]
    allowed = np.arange(1, n, dtype=np.int64)
    ok = np.zeros(n, dtype=np.bool_)
    ok[allowed] = True
    cap = 2 * n + 2
    guide = np.full(cap, -1, dtype=np.int64)
    guide[: len(routes[1])] = routes[1]
    state = np.array([12345], dtype=np.uint64)
    fwd, bwd = np.zeros(cap + 1), np.zeros(cap + 1)
    buf = np.empty(cap + 1, dtype=np.int64)
    tabu, keep = np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_)
    taken_from_guide = 0
    for _ in range(200):
        r = np.full(cap, -1, dtype=np.int64)
        r[: len(routes[0])] = routes[0]
        inr = np.zeros(n, dtype=np.bool_)
        inr[routes[0]] = True
        nr, t = _perturb(r, len(routes[0]), inr, allowed, ok, tt, nb, _positions(n, nb), val,
                         p.budget, fwd, bwd, buf, tabu, keep, state, 0.1, 30, guide,
                         len(routes[1]))
        assert not keep.any()  # the kick hands its scratch mask back clean
        if not t <= p.budget:
            continue  # a failed kick: the search discards it
        route = r[:nr].tolist()
        assert route[0] == 0 and route[-1] == 0 and len(set(route[:-1])) == nr - 1
        assert set(np.flatnonzero(inr).tolist()) == set(route)
        assert t == pytest.approx(sum(tt[a, b] for a, b in itertools.pairwise(route)), rel=1e-9)
        assert p.check_route(route) is None
        taken_from_guide += bool(set(route) - set(routes[0]) & set(routes[1]))
    assert taken_from_guide > 0


def test_large_kicks_sets_the_kick_budget_of_large_first_plans_only() -> None:
    xy, val = _random_network(8, 260)
    p = _network_problem(xy, val, 30_000.0)

    def kicks(problem: RouteProblem, **kw: int) -> int:
        r = plan_route(problem, "de-ls", np.random.default_rng(3),
                       DELSParams(kicks=80, stall=10_000, coarse_starts=0, **kw))
        assert r.feasible and problem.check_route(r.route) is None
        return _kicks(r)

    # the budget per start is scaled by (128 / n) ** large_scale either way: 40 kicks are half
    assert kicks(p, large_kicks=40) * 2 == pytest.approx(kicks(p), abs=5)
    small = _network_problem(xy[:60], val[:60], 10_000.0)
    assert kicks(small, large_kicks=40) == kicks(small)  # a small instance: `kicks` alone
    with pytest.raises(UuvplanError, match="large_kicks"):
        DELSParams(large_kicks=0)


def test_tour_cover_keeps_the_plain_search_where_the_routes_hold_few_stations() -> None:
    # the routes hold about 13 % of the stations on the tight budget and 87 % on the loose
    # one: the tour-heavy settings run only on the loose budget, and on the tight one the
    # route is the plain search's, station for station
    xy, val = _random_network(11, 240)
    heavy = DELSParams(kicks=40, coarse_starts=2, large_starts=2, large_kicks=20, tour_kicks=5,
                       tour_cover=2 / 3)
    plain = dataclasses.replace(heavy, large_kicks=None, tour_kicks=0, tour_cover=0.0)
    for budget, tour_heavy in ((15_000.0, False), (95_000.0, True)):
        p = _network_problem(xy, val, budget)
        a = plan_route(p, "de-ls", np.random.default_rng(2), heavy)
        b = plan_route(p, "de-ls", np.random.default_rng(2), plain)
        assert a.feasible and p.check_route(a.route) is None
        kicks_a, kicks_b = _kicks(a), _kicks(b)
        if tour_heavy:
            assert kicks_a < kicks_b  # half the kicks per start
        else:
            assert a.route == b.route and kicks_a == kicks_b
    with pytest.raises(UuvplanError, match="tour_cover"):
        DELSParams(tour_cover=1.5)
