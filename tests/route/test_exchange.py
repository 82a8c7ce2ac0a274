"""The 1-1 exchange (replace) of the full-scan route search and the start race of ``de-ls``.

References independent of the compiled moves: every route is checked by
:meth:`RouteProblem.check_route` and a time summed here; local optimality
against the exchange is checked by enumerating every (route station,
outside station, insertion edge) triple in plain Python.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np
import pytest

from uuvplan.errors import UuvplanError
from uuvplan.route import DELSParams, RouteProblem, plan_route
from uuvplan.route.de_planner import MemeticSearch
from uuvplan.route.moves import _replace

_EPS = 1e-9


def _problem(seed: int, n: int, closed: bool, asym: bool) -> RouteProblem:
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 100, (n, 3))
    tt = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    if asym:
        tt = tt * rng.uniform(0.8, 1.3, (n, n))
    goal = 0 if closed else n - 1
    budget = float(tt[0, goal] + 0.35 * tt.sum() / n)
    return RouteProblem(pos, rng.integers(1, 10, n).astype(float), tt, 0, goal, budget)


def _time(tt: np.ndarray, route: list[int]) -> float:
    return float(sum(tt[a, b] for a, b in itertools.pairwise(route)))


def _value(p: RouteProblem, route: list[int]) -> float:
    inner = route[1:] if route[0] == route[-1] else route
    return float(sum(p.effective_values[s] for s in set(inner)))


def _improving_exchange(p: RouteProblem, route: list[int]) -> tuple[int, int] | None:
    """A 1-1 exchange (route station out, outside station in at any edge) that improves, or None."""
    tt, budget = p.travel_time, p.budget
    t0, v0 = _time(tt, route), _value(p, route)
    outside = [c for c in p.candidates.tolist() if c not in route]
    for i in range(1, len(route) - 1):
        rest = route[:i] + route[i + 1:]
        for c in outside:
            for e in range(len(rest) - 1):
                trial = [*rest[: e + 1], c, *rest[e + 1:]]
                t, v = _time(tt, trial), _value(p, trial)
                if t <= budget and (v > v0 + _EPS or (v > v0 - _EPS and t < t0 - _EPS * (1 + t0))):
                    return route[i], c
    return None


def _run_replace(p: RouteProblem, route: list[int]) -> tuple[list[int], bool]:
    n = p.n
    r = np.full(2 * n + 2, -1, dtype=np.int64)
    r[: len(route)] = route
    inr = np.zeros(n, dtype=np.bool_)
    inr[route] = True
    tt = np.ascontiguousarray(p.travel_time)
    nr, t, changed = _replace(r, len(route), inr, p.candidates.astype(np.int64), tt,
                              np.zeros((n, 0), dtype=np.int64), np.zeros(n, dtype=np.int64),
                              p.effective_values, p.budget, _time(tt, route))
    out = r[:nr].tolist()
    assert t == pytest.approx(_time(tt, out), rel=1e-12, abs=1e-9)
    assert sorted(np.flatnonzero(inr).tolist()) == sorted(set(out))
    return out, bool(changed)


@pytest.mark.parametrize("seed", range(6))
def test_replace_never_worsens_and_ends_at_an_exchange_optimum(seed: int) -> None:
    p = _problem(seed, n=11, closed=seed % 2 == 0, asym=seed % 3 == 1)
    rng = np.random.default_rng(seed)
    inner = [c for c in p.candidates.tolist() if c not in (p.start, p.goal)]
    rng.shuffle(inner)
    route = [p.start, p.goal]
    for c in inner:  # a feasible start: stations appended while they fit
        trial = [*route[:-1], c, route[-1]]
        if _time(p.travel_time, trial) <= p.budget:
            route = trial
    assert p.check_route(route) is None
    for _ in range(50):
        new, changed = _run_replace(p, route)
        assert p.check_route(new) is None  # budget, depots, no repeats
        v0, v1 = _value(p, route), _value(p, new)
        t0, t1 = _time(p.travel_time, route), _time(p.travel_time, new)
        assert v1 >= v0 - _EPS and (v1 > v0 + _EPS or t1 <= t0 + _EPS)  # never worse
        if not changed:
            assert new == route
            break
        assert v1 > v0 + _EPS or t1 < t0 - _EPS * (1 + t0)  # a reported change improves
        route = new
    else:
        pytest.fail("replace did not settle in 50 sweeps")
    assert _improving_exchange(p, route) is None


def test_race_keeps_the_best_distinct_starts(brute_force: Callable[[RouteProblem], float]) -> None:
    p = _problem(3, n=9, closed=False, asym=False)
    params = DELSParams(starts=3, race=8, race_kicks=5, kicks=40)
    m = MemeticSearch(p, np.random.default_rng(2), params)
    while m.de_step():
        pass
    route = m.ils()
    assert p.check_route(route) is None
    assert m.n_starts <= 3
    res = m.result()
    assert res.value == brute_force(p)
    # the same seed gives the same route; the race off (race <= starts) still plans
    again = plan_route(p, "de-ls", np.random.default_rng(2), params)
    assert again.route == res.route
    off = plan_route(p, "de-ls", np.random.default_rng(2), DELSParams(starts=3, race=3))
    assert p.check_route(off.route) is None and off.value == brute_force(p)


def test_race_params_are_checked() -> None:
    for bad in ({"race": -1}, {"race_kicks": -2}, {"race": 1.5}):
        with pytest.raises(UuvplanError, match=next(iter(bad))):
            DELSParams(**bad)  # type: ignore[arg-type]
