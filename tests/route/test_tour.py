"""The iterated tour improvement of large instances (:mod:`uuvplan.route.tour`)."""

from __future__ import annotations

import numpy as np
import pytest

from uuvplan.errors import UuvplanError
from uuvplan.route import RouteProblem, plan_route
from uuvplan.route.de_planner import DELSParams
from uuvplan.route.ils import _positions
from uuvplan.route.local_search import neighbour_lists
from uuvplan.route.moves import _time, _tsp_opt
from uuvplan.route.tour import _double_bridge, _tour_ils


def test_double_bridge_swaps_two_adjacent_segments() -> None:
    r = np.arange(10, dtype=np.int64)
    _double_bridge(r, 10, np.empty(11, np.int64), 2, 4, 7)
    assert r.tolist() == [0, 1, 4, 5, 6, 2, 3, 7, 8, 9]


def _random_tour(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 1000, (n, 2))
    tt = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    order = rng.permutation(np.arange(1, n))
    route = np.array([0, *order, 0], dtype=np.int64)
    return tt, route, pos


@pytest.mark.parametrize("closed", [False, True])
def test_tour_ils_shortens_a_local_optimum_and_keeps_its_stations(closed: bool) -> None:
    n = 300
    tt, route, _ = _random_tour(n, 5)
    if not closed:
        route = route[:-1]  # an open path: start 0, goal its last station
    nr = route.size
    cap = nr + 4
    r = np.concatenate([route, np.full(4, -1)]).astype(np.int64)
    inr = np.zeros(n, dtype=np.bool_)
    inr[route] = True
    nb = neighbour_lists(tt)
    pos = _positions(n, nb)
    fwd, bwd, buf = np.zeros(cap + 1), np.zeros(cap + 1), np.empty(cap + 1, np.int64)
    _tsp_opt(r, nr, tt, fwd, bwd, buf, nb, inr, pos)
    t_local = _time(r, nr, tt)
    state = np.array([7], dtype=np.uint64)
    t = _tour_ils(r, nr, tt, fwd, bwd, buf, np.empty(cap, np.int64), nb, inr, pos, state, 500, 30)
    got = r[:nr]
    assert got[0] == route[0] and got[-1] == route[-1]
    assert sorted(got.tolist()) == sorted(route.tolist())
    assert t == pytest.approx(_time(r, nr, tt), rel=1e-12)
    # a 2-opt / or-opt optimum of a random start is several per cent from the best tour:
    # 500 double bridges find a clearly shorter one
    assert t < 0.99 * t_local


def test_tour_ils_without_kicks_changes_nothing() -> None:
    tt, route, _ = _random_tour(200, 1)
    nr = route.size
    r = route.copy()
    state = np.array([3], dtype=np.uint64)
    nb = neighbour_lists(tt)
    t = _tour_ils(
        r,
        nr,
        tt,
        np.zeros(nr + 1),
        np.zeros(nr + 1),
        np.empty(nr + 1, np.int64),
        np.empty(nr, np.int64),
        nb,
        np.ones(200, np.bool_),
        _positions(200, nb),
        state,
        0,
        30,
    )
    assert r.tolist() == route.tolist() and state[0] == 3
    assert t == pytest.approx(_time(route, nr, tt))


def _problem(n: int, seed: int) -> RouteProblem:
    rng = np.random.default_rng(seed)
    pos = np.column_stack([rng.uniform(0, 1000, (n, 2)), np.zeros(n)])
    return RouteProblem.from_positions(pos, rng.integers(1, 10, n).astype(float), 1.0, 0, 0, 6000.0)


def test_tour_improvement_keeps_routes_valid_and_is_deterministic() -> None:
    p = _problem(220, 3)
    params = DELSParams(kicks=60, tour_start=300, tour_kicks=3)
    a = plan_route(p, "de-ls", np.random.default_rng(4), params)
    b = plan_route(p, "de-ls", np.random.default_rng(4), params)
    assert a.feasible and p.check_route(a.route) is None and a.time <= p.budget
    assert a.route == b.route


def test_tour_improvement_is_off_on_small_instances() -> None:
    # up to GRANULAR_MIN stations the search has no granular neighbourhood: the tour
    # settings do not change a route
    p = _problem(60, 2)
    a = plan_route(p, "de-ls", np.random.default_rng(1), DELSParams(kicks=50))
    b = plan_route(
        p,
        "de-ls",
        np.random.default_rng(1),
        DELSParams(kicks=50, tour_start=0, tour_kicks=5, tour_seg=3),
    )
    assert a.route == b.route


@pytest.mark.parametrize("bad", [{"tour_seg": 0}, {"tour_start": -1}, {"tour_kicks": 1.5}])
def test_tour_settings_are_checked(bad: dict[str, float]) -> None:
    with pytest.raises(UuvplanError):
        DELSParams(**bad)  # type: ignore[arg-type]
