"""The coarse start of a large instance (uuvplan.route.coarse), against plain references."""

from __future__ import annotations

import numpy as np
import pytest

from uuvplan.route import RouteProblem
from uuvplan.route.coarse import _clusters, _nn_order, coarse_start
from uuvplan.route.de_planner import DELS_DEFAULTS, MemeticSearch, _solve_coarse


def test_clusters_are_farthest_point_centres_and_nearest_labels() -> None:
    rng = np.random.default_rng(3)
    n = 120
    xy = rng.uniform(0, 1000, (n, 2))
    tt = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    tt += rng.uniform(0, 5, (n, n))  # asymmetric: the clustering reads min(T_ij, T_ji)
    np.fill_diagonal(tt, 0.0)
    allowed = np.arange(1, n, dtype=np.int64)  # station 0 (the depot) left out
    label = _clusters(tt, allowed, 10, 4)
    sym = np.minimum(tt, tt.T)[np.ix_(allowed, allowed)]
    # the reference: Gonzalez's centres written plainly, then the nearest centre of each
    centres = [4]
    while len(centres) < 10:
        centres.append(int(np.argmax(sym[:, centres].min(axis=1))))
    assert sorted(set(label.tolist())) == sorted(centres)
    for i in range(allowed.shape[0]):
        assert sym[i, label[i]] == pytest.approx(sym[i, centres].min())


def test_nearest_neighbour_order() -> None:
    xy = np.array([[0.0, 0.0], [5.0, 0.0], [1.0, 0.0], [3.0, 0.0]])
    tt = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    order, total = _nn_order([1, 2, 3], tt, 0)
    assert order == [2, 3, 1] and total == pytest.approx(5.0)


def _search(p: RouteProblem) -> MemeticSearch:
    return MemeticSearch(p, np.random.default_rng(0), DELS_DEFAULTS)


@pytest.mark.parametrize("closed", [False, True])
def test_coarse_start_is_a_valid_route_and_the_same_for_a_seed(closed: bool) -> None:
    rng = np.random.default_rng(11)
    n = 300
    xy = rng.uniform(0, 10_000, (n, 2))
    val = rng.integers(1, 10, n).astype(float)
    p = RouteProblem.from_positions(xy, val, 1.0, 0, 0 if closed else n - 1, 25_000.0)
    ms = _search(p)
    s = ms.setup
    route = coarse_start(p, s.tt, s.values, ms.allowed, ms.nb, np.random.default_rng(2),
                         _solve_coarse)
    assert route is not None
    assert p.check_route(route) is None  # the start and goal at the ends, no repeats, in budget
    assert len(route) > 20 and p.route_value(route) > 0
    again = coarse_start(p, s.tt, s.values, ms.allowed, ms.nb, np.random.default_rng(2),
                         _solve_coarse)
    assert again == route


def test_coarse_start_goes_to_the_valuable_area() -> None:
    # 200 stations of value 1 close to the depot on one side and 200 of value 3 at the same
    # distance on the other; the budget holds about one area: the greedy of value per
    # detour and the coarse instance agree which (independent of any search: 3x the value
    # for the same trip), and the coarse start must take the valuable side
    rng = np.random.default_rng(4)
    west = rng.normal(0, 300, (200, 2)) + np.array([-4000.0, 0.0])
    east = rng.normal(0, 300, (200, 2)) + np.array([4000.0, 0.0])
    xy = np.vstack([[0.0, 0.0], west, east])
    val = np.concatenate([[0.0], np.ones(200), np.full(200, 3.0)])
    p = RouteProblem.from_positions(xy, val, 1.0, 0, 0, 14_000.0)
    ms = _search(p)
    s = ms.setup
    route = coarse_start(p, s.tt, s.values, ms.allowed, ms.nb, np.random.default_rng(0),
                         _solve_coarse)
    assert route is not None and p.check_route(route) is None
    inner = route[1:-1]
    assert sum(i > 200 for i in inner) >= 0.9 * len(inner)
    assert len(inner) >= 50


def test_too_few_stations_for_clusters_give_no_start() -> None:
    rng = np.random.default_rng(1)
    xy = rng.uniform(0, 1000, (20, 2))
    p = RouteProblem.from_positions(xy, np.ones(20), 1.0, 0, 0, 3000.0)
    ms = _search(p)
    s = ms.setup
    assert coarse_start(p, s.tt, s.values, ms.allowed, ms.nb, np.random.default_rng(0),
                        _solve_coarse) is None


def test_large_plan_with_a_detour_base_path_is_valid() -> None:
    # the direct leg start -> goal is far longer than the way through station 7, so the base
    # path holds a station of its own; the coarse starts need not hold it, but every start
    # and the result must be valid routes
    rng = np.random.default_rng(8)
    n = 260
    xy = rng.uniform(0, 10_000, (n, 2))
    p0 = RouteProblem.from_positions(xy, rng.integers(1, 10, n).astype(float), 1.0, 0, n - 1,
                                     30_000.0)
    tt = np.array(p0.travel_time)
    tt[0, n - 1] = 1e6
    p = RouteProblem(p0.positions, p0.values, tt, 0, n - 1, 30_000.0)
    ms = _search(p)
    assert len(ms.setup.base) > 2
    route = coarse_start(p, ms.setup.tt, ms.setup.values, ms.allowed, ms.nb,
                         np.random.default_rng(0), _solve_coarse)
    assert route is not None and p.check_route(route) is None
    res = ms.run()
    assert res.feasible and p.check_route(res.route) is None


def test_a_spent_time_limit_skips_the_coarse_starts(monkeypatch: pytest.MonkeyPatch) -> None:
    # a run whose wall-clock limit is already spent when the searches begin must not start the
    # coarse searches (they have no limit of their own); it still returns a valid route
    import dataclasses

    import uuvplan.route.de_planner as dp

    calls: list[int] = []
    monkeypatch.setattr(dp, "coarse_start", lambda *a, **k: calls.append(1))
    rng = np.random.default_rng(2)
    n = 200
    xy = rng.uniform(0, 10_000, (n, 2))
    p = RouteProblem.from_positions(xy, rng.integers(1, 10, n).astype(float), 1.0, 0, 0, 20_000.0)
    params = dataclasses.replace(DELS_DEFAULTS, de=dataclasses.replace(DELS_DEFAULTS.de,
                                                                       time_limit=1e-9))
    res = dp.plan_de_ls(p, np.random.default_rng(0), params)
    assert calls == [] and res.feasible and p.check_route(res.route) is None
    dp.plan_de_ls(p, np.random.default_rng(0), dataclasses.replace(DELS_DEFAULTS, kicks=5))
    assert len(calls) == DELS_DEFAULTS.coarse_starts
