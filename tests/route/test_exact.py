"""The branch-and-cut exact solver against brute force and literature optima."""

from __future__ import annotations

import itertools
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from uuvplan.errors import UuvplanError
from uuvplan.route import RouteProblem, plan_route, read_instance
from uuvplan.route.exact import ExactParams

DATA = Path(__file__).resolve().parents[1] / "data" / "op"


def problem(seed: int, n: int, sym: bool, closed: bool, frac: float, integer: bool) -> RouteProblem:
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 100, (n, 2))
    tt = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    if not sym:
        tt = tt * rng.uniform(0.7, 1.5, (n, n))
    vals = rng.integers(1, 10, n).astype(float) if integer else rng.uniform(0.1, 9.0, n)
    goal = 0 if closed else n - 1
    budget = float(tt[0, goal] + frac * tt.sum() / n)
    return RouteProblem(pos, vals, tt, 0, goal, budget)


CASES = [(seed, sym, closed, frac, integer)
         for seed, (sym, closed, frac, integer) in enumerate(itertools.product(
             (True, False), (False, True), (0.3, 0.9), (True, False)))]


@pytest.mark.parametrize(("seed", "sym", "closed", "frac", "integer"), CASES)
def test_matches_brute_force(seed: int, sym: bool, closed: bool, frac: float, integer: bool,
        brute_force: Callable[[RouteProblem], float]) -> None:
    p = problem(seed, 7, sym, closed, frac, integer)
    for warm in (True, False):  # with the de-ls cut-off and from scratch
        # The limit only caps the solve (milliseconds here); it is wide because the de-ls warm
        # start's first call compiles the route kernels, which on a cold cache under load took
        # most of a 30 s limit.
        r = plan_route(p, "exact", params=ExactParams(time_limit=300, warm_start=warm))
        assert r.feasible and p.check_route(r.route) is None
        assert r.value == pytest.approx(brute_force(p), rel=1e-12)
        assert r.gap == 0.0 and r.message.startswith("optimal")


def test_closed_tour_with_nothing_that_fits() -> None:
    p = problem(3, 5, True, True, 0.3, True)
    tight = RouteProblem(p.positions, p.values, p.travel_time, 0, 0, 0.0)
    r = plan_route(tight, "exact")
    assert r.feasible and r.route in ([0, 0], [0]) and r.value == p.values[0] and r.gap == 0.0


@pytest.mark.parametrize(("name", "best_known"), [
    pytest.param("tsiligirides_problem_1_budget_15.txt", 45, marks=pytest.mark.slow),
    pytest.param("tsiligirides_problem_2_budget_15.txt", 120, marks=pytest.mark.slow),
    ("tsiligirides_problem_2_budget_20.txt", 200),
])
def test_proves_literature_optimum(name: str, best_known: float) -> None:
    # best known scores of Tsiligirides (1984) / Chao et al. (1996), proven optimal by
    # Fischetti, Salazar-Gonzalez & Toth (1998)
    p = read_instance(DATA / name).problem
    r = plan_route(p, "exact", params=ExactParams(time_limit=60, warm_start=False))
    assert r.value == best_known and r.gap == 0.0 and p.check_route(r.route) is None


@pytest.mark.parametrize(("name", "optimum", "warms"), [
    ("set_64_1_15.txt", 96, (True, False)),
    # from scratch (no de-ls cut-off) the depth-first search takes minutes here
    pytest.param("set_64_1_50.txt", 900, (True,), marks=pytest.mark.slow),
])
def test_proves_chao_optimum(name: str, optimum: float, warms: tuple[bool, ...]) -> None:
    # Chao, Golden & Wasil (1996) diamond set, optima proven by Fischetti, Salazar-Gonzalez &
    # Toth (1998); T_M = 15 needs branching (the root bound is 103.6), T_M = 50 a few hundred
    # nodes: the tree search, not only the root, must be right
    p = read_instance(DATA / name).problem
    for warm in warms:
        r = plan_route(p, "exact", params=ExactParams(time_limit=120, warm_start=warm))
        assert r.value == optimum and r.gap == 0.0 and p.check_route(r.route) is None
        assert r.message.startswith("optimal")


def test_time_limit_keeps_an_honest_bound() -> None:
    # stopped at once: the route is feasible and the bound is still above the optimum
    p = read_instance(DATA / "set_64_1_15.txt").problem
    r = plan_route(p, "exact", params=ExactParams(time_limit=1e-3, warm_start=False))
    assert r.feasible and p.check_route(r.route) is None
    assert not r.message.startswith("optimal") and r.bound >= 96 and r.gap > 0


def test_bad_params() -> None:
    for bad in ({"time_limit": float("inf")}, {"time_limit": float("nan")}, {"time_limit": 0.0},
                {"lp_rounds": -1}, {"node_rounds": 1.5}, {"mip_rel_gap": 1.0}):
        with pytest.raises(UuvplanError):
            ExactParams(**bad)


def test_model_build_stops_at_the_deadline() -> None:
    from uuvplan.route.exact_model import ModelTimeout, _Model

    p = read_instance(DATA / "set_64_1_15.txt").problem
    with pytest.raises(ModelTimeout):
        _Model(p, ExactParams(), deadline=0.0)  # perf_counter() is past 0 already


def test_warm_start_gets_half_the_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    # the de-ls warm start of a large instance could otherwise outlast --time-limit
    import uuvplan.route.de_planner as dp

    seen: list[float | None] = []
    real = dp.plan_de_ls

    def spy(problem: RouteProblem, rng: np.random.Generator, params: object = None,
            warm_start: object = None) -> object:
        seen.append(getattr(getattr(params, "de", None), "time_limit", None))
        return real(problem, rng, params)  # type: ignore[arg-type]

    monkeypatch.setattr(dp, "plan_de_ls", spy)
    p = read_instance(DATA / "set_64_1_15.txt").problem
    r = plan_route(p, "exact", params=ExactParams(time_limit=7.0))
    assert seen == [3.5]
    assert r.feasible and p.check_route(r.route) is None
