"""Tests of the base-layer route planner."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uuvplan.cli import main
from uuvplan.errors import DataFormatError, UuvplanError
from uuvplan.optim.de import DEParams
from uuvplan.route import (
    ExactParams,
    RouteProblem,
    RouteResult,
    plan_route,
    read_instance,
    route_planners,
)
from uuvplan.route.de_planner import _setup
from uuvplan.route.decode import decode_population
from uuvplan.route.local_search import improve_route

DATA = Path(__file__).resolve().parents[1] / "data" / "op"
FAST = DEParams(pop_size=12, max_generations=30)


def random_problem(seed: int, n: int = 8, asym: bool = False, budget_frac: float = 0.5,
                   n_excl: int = 0, n_vis: int = 0) -> RouteProblem:
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 100, (n, 3))
    tt = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    if asym:
        tt = tt * rng.uniform(0.7, 1.5, (n, n))
    others = list(range(1, n - 1))
    rng.shuffle(others)
    excl = frozenset(others[:n_excl])
    vis = frozenset(others[n_excl:n_excl + n_vis])
    budget = float(tt[0, n - 1] + budget_frac * tt.sum() / n)
    return RouteProblem(pos, rng.integers(1, 10, n).astype(float), tt, 0, n - 1, budget,
                        excl, vis)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 14), asym=st.booleans(),
       frac=st.floats(0.0, 2.0), n_excl=st.integers(0, 3), n_vis=st.integers(0, 3))
def test_decoded_routes_are_feasible(seed, n, asym, frac, n_excl, n_vis) -> None:
    p = random_problem(seed, n, asym, frac, min(n_excl, max(n - 2, 0)), 0)
    vis = frozenset(list(p.candidates.tolist())[:n_vis])
    p = RouteProblem(p.positions, p.values, p.travel_time, 0, n - 1, p.budget, p.excluded, vis)
    s = _setup(p)
    if isinstance(s, RouteResult):
        assert not s.feasible
        return
    keys = np.random.default_rng(seed).random((16, s.cand.size))
    routes, lengths, times, _ = decode_population(keys, s.cand, s.tt, s.base, p.budget, s.values)
    for r, ln, t in zip(routes, lengths, times, strict=True):
        route = r[:ln].tolist()
        assert p.check_route(route) is None or math.isclose(p.route_time(route), p.budget)
        assert math.isclose(t, p.route_time(route), rel_tol=1e-12, abs_tol=1e-9)
        better, _ = improve_route(route, s.cand, s.tt, s.values, p.budget)
        assert p.check_route(better) is None or math.isclose(p.route_time(better), p.budget)
        assert p.route_value(better) >= p.route_value(route)


@pytest.mark.parametrize("method", ["de", "de-ls"])
@pytest.mark.parametrize("seed", range(4))
def test_planners_feasible_and_match_brute_force(method: str, seed: int,
        brute_force: Callable[[RouteProblem], float]) -> None:
    p = random_problem(seed, n=8, asym=seed % 2 == 1, n_excl=1, n_vis=1)
    r = plan_route(p, method, np.random.default_rng(seed), FAST)
    assert r.feasible and p.check_route(r.route) is None
    assert not set(r.route) & (p.excluded | p.visited)
    opt = brute_force(p)
    assert r.value <= opt
    if method == "de-ls":
        assert r.value == opt


@pytest.mark.parametrize("seed", range(6))
def test_exact_matches_brute_force(seed: int,
        brute_force: Callable[[RouteProblem], float]) -> None:
    p = random_problem(seed, n=7, asym=seed % 2 == 0, budget_frac=0.4 + 0.2 * seed, n_excl=seed % 2)
    r = plan_route(p, "exact", params=ExactParams(time_limit=20))
    assert r.feasible and p.check_route(r.route) is None
    assert r.value == brute_force(p)
    assert r.gap == 0.0 and r.bound == pytest.approx(r.value)


def test_exact_closed_tour_and_without_mtz() -> None:
    inst = read_instance(DATA / "att48-gen1-50.oplib")
    sub = np.arange(10)
    pr = inst.problem
    p = RouteProblem(pr.positions[sub], pr.values[sub], pr.travel_time[np.ix_(sub, sub)], 0, 0,
                     2000.0)
    a = plan_route(p, "exact")
    b = plan_route(p, "exact", params=ExactParams(mtz=False))
    assert a.route[0] == a.route[-1] == 0 and a.value == b.value
    assert a.value == plan_route(p, "de-ls", np.random.default_rng(0), FAST).value


def test_infeasible_start_goal() -> None:
    p = random_problem(0, n=6)
    tight = RouteProblem(p.positions, p.values, p.travel_time, 0, 5, p.travel_time[0, 5] * 0.5)
    for m in route_planners():
        r = plan_route(tight, m, np.random.default_rng(0))
        assert not r.feasible and r.route == []
        assert r.time == pytest.approx(p.travel_time[0, 5])
        assert "infeasible" in r.message and "budget" in r.message


def test_triangle_breaking_shortcut() -> None:
    tt = np.array([[0, 1, 10.0], [1, 0, 1], [10, 1, 0]])
    p = RouteProblem(np.zeros((3, 3)), [0, 5, 0], tt, 0, 2, 3.0)
    r = plan_route(p, "de", np.random.default_rng(0), FAST)
    assert r.route == [0, 1, 2] and r.feasible


def test_warm_start_and_roundtrip() -> None:
    p = random_problem(3, n=12, budget_frac=0.6)
    first = plan_route(p, "de", np.random.default_rng(0), FAST)
    # re-plan after the first station was visited and one station died
    nxt = first.route[1] if len(first.route) > 2 else first.route[0]
    dead = [c for c in p.candidates.tolist() if c not in first.route][:1]
    p2 = RouteProblem(p.positions, p.values, p.travel_time, nxt, p.goal,
                      p.budget - p.route_time(first.route[:2]), dead, {0, nxt} - {p.goal})
    again = plan_route(p2, "de", np.random.default_rng(1), DEParams(pop_size=12, max_generations=0),
                       warm_start=first)
    assert again.feasible and again.value >= first.value - p.values[0] - p.values[nxt]
    back = RouteResult.from_dict(json.loads(json.dumps(again.to_dict())))
    assert back.route == again.route and back.population.shape == again.population.shape
    assert RouteProblem.from_dict(p2.to_dict()).budget == p2.budget


def test_problem_validation() -> None:
    ok = random_problem(0, n=4)
    with pytest.raises(UuvplanError, match="budget"):
        RouteProblem(ok.positions, ok.values, ok.travel_time, 0, 3, -1)
    with pytest.raises(UuvplanError, match="travel_time"):
        RouteProblem(ok.positions, ok.values, ok.travel_time[:3], 0, 3, 1)
    with pytest.raises(UuvplanError, match="goal"):
        RouteProblem(ok.positions, ok.values, ok.travel_time, 0, 9, 1)
    with pytest.raises(UuvplanError, match="excluded"):
        RouteProblem(ok.positions, ok.values, ok.travel_time, 0, 3, 1, frozenset({3}))
    with pytest.raises(UuvplanError, match="method"):
        plan_route(ok, "nope")
    p = RouteProblem.from_positions([[0, 0, 0], [3, 4, 0]], [1, 1], 2.0, 0, 1, 10)
    assert p.travel_time[0, 1] == pytest.approx(2.5)
    assert "exceeds the budget" in RouteProblem.from_positions(
        [[0, 0, 0], [3, 4, 0]], [1, 1], 2.0, 0, 1, 1).check_route([0, 1])


def test_cost_orders_by_value_then_time() -> None:
    p = random_problem(1, n=6)
    c = p.cost_of([5, 6, 6, 6], [10, 99, 10, p.budget * 2])
    assert c[1] < c[0] and c[2] < c[1] and c[3] > c[0]


def test_readers() -> None:
    t = read_instance(DATA / "tsiligirides_problem_2_budget_15.txt")
    assert t.format == "tsiligirides" and t.problem.n == 21 and t.problem.budget == 15
    assert (t.problem.start, t.problem.goal) == (0, 1)
    o = read_instance(DATA / "att48-gen1-50.oplib")
    assert o.format == "oplib" and o.problem.n == 48 and o.problem.start == o.problem.goal == 0
    assert np.all(o.problem.travel_time == np.round(o.problem.travel_time))


@pytest.mark.parametrize(("text", "line"), [
    ("15\t1\n1\t2\t0\n3\tx\t0\n", 3),
    ("15\t1\n1\t2\t0\n", 2),
    ("abc\n1 2 0\n3 4 0\n", 1),
    ("NAME : a\nDIMENSION : 2\nCOST_LIMIT : 5\nEDGE_WEIGHT_TYPE : EUC_3D\nNODE_COORD_SECTION\n"
     "1 0 0\n2 1 1\nNODE_SCORE_SECTION\n1 0\n2 1\nDEPOT_SECTION\n1\n-1\nEOF\n", 4),
    ("NAME : a\nDIMENSION : 2\nCOST_LIMIT : 5\nNODE_COORD_SECTION\n1 0 zero\n", 5),
])
def test_readers_reject_malformed(tmp_path: Path, text: str, line: int) -> None:
    f = tmp_path / ("x.oplib" if "NAME" in text else "x.txt")
    f.write_text(text)
    with pytest.raises(DataFormatError, match=rf":{line}:"):
        read_instance(f)


def test_cli_json(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    rc = main(["op", "solve", str(DATA / "tsiligirides_problem_2_budget_15.txt"), "--method",
               "de-ls", "--seed", "1", "--time-limit", "2", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert {"value", "length", "route", "seconds", "method"} <= set(out)
    assert out["route"][0] == 0 and out["route"][-1] == 1 and out["method"] == "de-ls"
    assert out["length"] <= 15
    bad = tmp_path / "bad.txt"
    bad.write_text("15 1\n0 0 0\n1 one 2\n")
    assert main(["op", "solve", str(bad)]) == 2
    assert ":3:" in capsys.readouterr().err


# --------------------------------------------------------------------------- de-ls quality


def greedy_ratio(p: RouteProblem) -> float:
    """Independent baseline: repeatedly insert the station of best value per added time."""
    route = [p.start, p.goal]
    tt = p.travel_time
    vals = p.effective_values
    free = set(p.candidates.tolist())
    while True:
        best = None
        for c in free:
            for k in range(len(route) - 1):
                d = tt[route[k], c] + tt[c, route[k + 1]] - tt[route[k], route[k + 1]]
                if p.route_time(route) + d <= p.budget:
                    score = vals[c] / max(d, 1e-12)
                    if best is None or score > best[0]:
                        best = (score, c, k)
        if best is None:
            return p.route_value(route)
        route.insert(best[2] + 1, best[1])
        free.discard(best[1])


@pytest.mark.parametrize("seed", range(5))
def test_de_ls_beats_greedy_and_stays_feasible(seed: int) -> None:
    p = random_problem(100 + seed, n=30, asym=seed % 2 == 1, budget_frac=0.3 + 0.1 * seed,
                       n_excl=2, n_vis=2)
    r = plan_route(p, "de-ls", np.random.default_rng(seed))
    assert r.feasible and p.check_route(r.route) is None
    assert r.time <= p.budget and r.time == pytest.approx(p.route_time(r.route))
    assert not set(r.route) & (p.excluded | p.visited)
    assert r.value >= greedy_ratio(p)


@pytest.mark.parametrize("name", ["tsiligirides_problem_2_budget_15.txt",
                                  "tsiligirides_problem_2_budget_20.txt",
                                  "tsiligirides_problem_1_budget_15.txt"])
def test_de_ls_reaches_the_milp_optimum(name: str) -> None:
    p = read_instance(DATA / name).problem
    opt = plan_route(p, "exact", params=ExactParams(time_limit=30))
    assert opt.gap == 0.0
    for seed in (1, 2):
        r = plan_route(p, "de-ls", np.random.default_rng(seed))
        assert p.check_route(r.route) is None
        assert r.value == opt.value


def test_de_ls_closed_tour_reaches_the_milp_optimum() -> None:
    inst = read_instance(DATA / "att48-gen1-50.oplib")
    pr = inst.problem
    sub = np.arange(14)
    gen2 = 1.0 + (7141 * np.arange(14) + 73) % 100  # OPLib gen2 scores, file ids 1..14
    p = RouteProblem(pr.positions[sub], gen2, pr.travel_time[np.ix_(sub, sub)], 0, 0, 2500.0)
    opt = plan_route(p, "exact", params=ExactParams(time_limit=30))
    r = plan_route(p, "de-ls", np.random.default_rng(3))
    assert r.route[0] == r.route[-1] == 0 and p.check_route(r.route) is None
    assert r.value == opt.value


def test_de_ls_is_reproducible_and_takes_params() -> None:
    from uuvplan.route import DELSParams

    p = random_problem(7, n=25, budget_frac=0.4)
    a = plan_route(p, "de-ls", np.random.default_rng(5))
    b = plan_route(p, "de-ls", np.random.default_rng(5))
    assert a.route == b.route
    small = DELSParams(de=FAST, starts=2, kicks=50, stall=20, restart=10)
    c = plan_route(p, "de-ls", np.random.default_rng(5), small)
    d = plan_route(p, "de-ls", np.random.default_rng(5), FAST)  # DE settings only
    assert c.feasible and d.feasible
    for bad in ({"starts": 0}, {"kicks": -1}, {"strength": 0.0}, {"accept": 1.0}):
        with pytest.raises(UuvplanError, match=next(iter(bad))):
            DELSParams(**bad)  # type: ignore[arg-type]
    with pytest.raises(UuvplanError, match="DELSParams"):
        plan_route(p, "de-ls", np.random.default_rng(0), ExactParams())


def test_de_ls_tolerance_portfolio() -> None:
    from uuvplan.route.de_planner import _tolerances

    # small instances: geometric from accept / 20 to 7 accept / 4 (hand-computed for 5 starts:
    # 0.0875 * (1/35) ** (j / 4), j = 4 .. 0)
    small = _tolerances(0.05, 5, large=False)
    want = [0.0875 * 35.0 ** (-j / 4) for j in (4, 3, 2, 1, 0)]
    np.testing.assert_allclose(small, want, rtol=1e-12)
    np.testing.assert_allclose(small[[0, -1]], [0.0025, 0.0875], rtol=1e-12)
    # large instances: the linear spread accept / 4 ... 7 accept / 4
    np.testing.assert_allclose(_tolerances(0.004, 5, large=True),
                               [0.001, 0.0025, 0.004, 0.0055, 0.007], rtol=1e-12)
    np.testing.assert_allclose(_tolerances(0.05, 1, large=False), [0.05])


def test_de_ls_warm_start_keeps_a_valid_plan() -> None:
    p = random_problem(11, n=20, budget_frac=0.5)
    first = plan_route(p, "de-ls", np.random.default_rng(0))
    again = plan_route(p, "de-ls", np.random.default_rng(1), warm_start=first)
    assert again.value >= first.value and p.check_route(again.route) is None


def test_cli_rejects_bad_time_limit(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["op", "solve", str(DATA / "tsiligirides_problem_2_budget_15.txt"), "--time-limit", "0"])
    assert rc == 2 and "--time-limit" in capsys.readouterr().err


def test_the_compiled_route_costs_equal_decoding_then_costing_bit_for_bit() -> None:
    from uuvplan.route.decode import decode_costs, decode_population

    for seed in range(6):
        rng = np.random.default_rng(seed)
        n = int(rng.integers(5, 40))
        pos = rng.uniform(0.0, 5000.0, (n, 3))
        tt = np.hypot(pos[:, None, 0] - pos[None, :, 0], pos[:, None, 1] - pos[None, :, 1])
        tt *= rng.uniform(1.0, 1.5, (n, n))
        values = rng.integers(0, 9, n).astype(float)  # zero values too: the value floor
        budget = float(tt[0, n - 1] * rng.uniform(1.0, 4.0))
        prob = RouteProblem(pos, values, tt, 0, n - 1, budget, visited=frozenset({0}))
        base = np.array([0, n - 1], dtype=np.int64)
        cand = np.arange(1, n - 1, dtype=np.int64)
        keys = rng.random((30, cand.size))
        _, _, times, vals = decode_population(keys, cand, prob.travel_time, base, prob.budget, prob.effective_values)
        got = decode_costs(keys, cand, np.ascontiguousarray(prob.travel_time), base, prob.budget,
                           prob.effective_values, prob.cost_terms())
        assert got.tobytes() == prob.cost_of(vals, times).tobytes()


def test_op_solve_runs_the_one_shot_settings(capsys: pytest.CaptureFixture[str],
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """`op solve` spends the one-shot budget (SOLVE_DEFAULTS: more coarse starts on large
    instances); the mission's base layer keeps DELS_DEFAULTS (its first plan of 1,000
    stations keeps its time)."""
    import dataclasses

    import uuvplan.route as route_pkg
    from uuvplan.mission.planners import route_params
    from uuvplan.route.de_planner import DELS_DEFAULTS, SOLVE_DEFAULTS

    seen: list[object] = []
    real = route_pkg.plan_route

    def spy(problem, method, rng, params=None, warm_start=None):  # type: ignore[no-untyped-def]
        seen.append(params)
        return real(problem, method, rng, params, warm_start)

    monkeypatch.setattr(route_pkg, "plan_route", spy)
    rc = main(["op", "solve", str(DATA / "tsiligirides_problem_2_budget_15.txt"), "--seed", "1"])
    capsys.readouterr()
    assert rc == 0 and seen == [SOLVE_DEFAULTS]
    diff = {f.name for f in dataclasses.fields(SOLVE_DEFAULTS)
            if getattr(SOLVE_DEFAULTS, f.name) != getattr(DELS_DEFAULTS, f.name)}
    assert diff == {"large_starts", "coarse_starts", "large_kicks", "tour_kicks", "tour_cover"}
    assert route_params("de-ls", {}) is None  # the mission: the planner's own DELS_DEFAULTS
