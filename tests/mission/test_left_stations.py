"""What a mission left, and why (issue 22): ``MissionResult.stations_left``, ``hollow``, and
the independent re-check of every ``no-flyable-path`` event (slow)."""

from __future__ import annotations

import dataclasses
import importlib.util
import sys
from pathlib import Path

import pytest

from uuvplan.mission import options_from_scenario, run_mission
from uuvplan.scenario import default_scenario

REASONS = {"died", "no flyable path", "no way on", "abandoned", "blocked", "no-go zone", "closed by current",
           "out of time"}


@pytest.fixture(scope="module")
def short_mission():
    # Stations die (mean lifetime 40 min) and the battery covers only part of the network.
    from tests.mission.conftest import FAST, _small_scenario

    scenario = _small_scenario(network={"n_stations": 12, "start": 1, "goal": 12, "mean_lifetime": 2400.0},
                               mission={"time_budget": 2400.0, "capture_radius": 50.0, "reserve": 0.0})
    return run_mission(scenario, seed=3, options=FAST)


def test_every_station_not_visited_is_left_with_its_reason(short_mission):
    r = short_mission
    net = r.network
    left = r.stations_left()
    expected = set(range(len(net.values))) - set(r.visited_stations) - {net.start, net.goal}
    assert set(left) == expected and expected
    assert set(left.values()) <= REASONS
    for station, reason in left.items():
        assert (reason == "died") == (net.death_times[station] <= r.mission_time)
    assert r.left_summary() in r.summary()


def test_a_success_with_most_of_its_battery_and_live_stations_left_is_flagged(short_mission):
    r = short_mission
    assert any(reason != "died" for reason in r.stations_left().values())
    flagged = dataclasses.replace(r, residual_time=0.7 * r.budget)
    assert flagged.hollow and "FLAGGED: 70 % of the battery unused" in flagged.summary()
    used_up = dataclasses.replace(r, residual_time=0.1 * r.budget)
    assert not used_up.hollow and "FLAGGED" not in used_up.summary()


def _reachability_benchmark():
    path = Path(__file__).resolve().parents[2] / "benchmarks" / "reachability_benchmark.py"
    spec = importlib.util.spec_from_file_location("reachability_benchmark", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["reachability_benchmark"] = module
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
@pytest.mark.parametrize("name, seed", [("default", 6), ("default", 9), ("strong-current", 1)])
def test_no_station_is_left_that_an_independent_search_reaches(name, seed):
    # Seed 9 is the default world whose east lies in a 0.6-0.8 m/s stream: in the track frame
    # stations there are out of reach for the vehicle, and the mission must not leave any that
    # a larger DE run or a finer heading lattice (the world frozen at that instant) can fly to.
    # Seed 6 once left a station whose drift made a refinement unflyable, on a flyable plan
    # that still led there.  Strong-current seed 1 left station 7 at t = 6,652 s: DE in the
    # time-varying leg settled on a slow path whose arrival a moving obstacle covers; the same
    # DE in the leg frozen at its start finds the fast one (safety.LegSafety._frozen_de).
    import numpy as np

    from uuvplan.scenario import load_scenario

    scenario = default_scenario() if name == "default" else load_scenario(name)
    result = run_mission(scenario, seed=seed, options=options_from_scenario(scenario))
    checks = _reachability_benchmark().check_left(result, np.random.default_rng(0))
    assert [c for c in checks if c["cause"] == "reachable"] == []


@pytest.mark.slow
def test_the_route_keeps_off_a_stream_the_vehicle_cannot_cross():
    # Seed 9 with the land estimate planned into the stream and left three stations for want of
    # a flyable path (five events); the flyable estimate (docs/mission.md) sees the stream.
    scenario = default_scenario()
    result = run_mission(scenario, seed=9, options=options_from_scenario(scenario))
    assert result.success
    assert not [e for e in result.events if e["event"] == "no-flyable-path"]


@pytest.mark.slow
def test_stations_left_closed_by_current_are_out_of_reach_of_an_independent_search():
    # Strong-current seed 9 leaves stations 4 and 5 "closed by current": the flyable estimate
    # found no chain of flyable legs to them and on to the goal.  The reachability benchmark's
    # searches (a larger DE run, a finer heading lattice, after a hold too) in the world
    # frozen at the plan that closed them agree: neither the way there nor on is flyable.
    import numpy as np

    from uuvplan.mission.rebuild import world_of
    from uuvplan.scenario import load_scenario

    scenario = load_scenario("strong-current")
    result = run_mission(scenario, seed=9, options=options_from_scenario(scenario))
    closed = sorted(s for s, why in result.stations_left().items() if why == "closed by current")
    assert closed
    checks = _reachability_benchmark()._check_closed(result, world_of(result), np.random.default_rng(0))
    assert sorted(c["station"] for c in checks) == closed
    assert [c for c in checks if c["cause"] != "closed"] == []


def test_a_station_the_current_closes_is_left_for_that_until_it_opens(short_mission):
    r = short_mission
    left = r.stations_left()
    timed_out = [s for s, why in left.items() if why == "out of time"]
    others = [s for s, why in left.items() if why != "died" and s not in timed_out[:1]]
    if not timed_out or not others:
        pytest.skip("the short mission left no two live stations")
    a, b = others[0], timed_out[0]
    closed = {"t": 10.0, "event": "stations-closed-by-current", "stations": [a, b], "reopened": []}
    opened = {"t": 20.0, "event": "stations-closed-by-current", "stations": [], "reopened": [b]}
    marked = dataclasses.replace(r, events=[*r.events, closed])
    assert marked.stations_left()[a] == marked.stations_left()[b] == "closed by current"
    assert "closed by current" in marked.left_summary()
    again = dataclasses.replace(r, events=[*r.events, closed, opened])
    assert again.stations_left()[a] == "closed by current" and again.stations_left()[b] == "out of time"


def test_closed_stations_are_those_no_chain_of_flyable_legs_reaches():
    # Nodes: stations 0-4, goal 5, the vehicle's node 6.  Stations 1 and 2 join each other
    # but nothing flies into the pair (a pocket): both are closed although each one can be
    # entered from the other; station 3 cannot be left towards the goal; 4 is routed.
    import numpy as np

    from uuvplan.mission.base_layer import BaseLayer
    from uuvplan.mission.state import EventLog
    from uuvplan.route import RouteProblem

    n, goal, start = 6, 5, 6
    closed = np.zeros((n + 1, n + 1), dtype=bool)
    for i in (1, 2):
        closed[[0, 3, 4, 5, 6], i] = True
    closed[3, :] = True
    layer = object.__new__(BaseLayer)
    layer.n, layer.goal, layer.events, layer._reported_closed = n, goal, EventLog(), frozenset()
    problem = RouteProblem(positions=np.zeros((n + 1, 3)), values=np.ones(n + 1), travel_time=np.ones((n + 1, n + 1)),
                           start=start, goal=goal, budget=100.0, excluded=frozenset())
    layer._report_closed(0.0, problem, closed, routed={4})
    assert layer.events[-1]["stations"] == [1, 2, 3] and layer.events[-1]["reopened"] == []
    closed[:] = False
    layer._report_closed(60.0, problem, closed, routed=set())
    assert layer.events[-1]["stations"] == [] and layer.events[-1]["reopened"] == [1, 2, 3]
    layer._report_closed(90.0, problem, closed, routed=set())
    assert len(layer.events) == 2  # nothing changed: no event


def test_a_station_reached_only_through_the_goal_or_back_through_the_vehicle_is_closed():
    # Station 0: vehicle -> 0 closed, but vehicle -> goal -> 0 -> goal open (a route ends at the
    # goal, so that chain is none).  Station 1: 1 -> goal closed, 1 -> vehicle -> goal open
    # (a route never comes back to the vehicle's node).
    import numpy as np

    from uuvplan.mission.base_layer import BaseLayer
    from uuvplan.mission.state import EventLog
    from uuvplan.route import RouteProblem

    n, goal, start = 3, 2, 3
    closed = np.ones((n + 1, n + 1), dtype=bool)
    for a, b in [(start, goal), (goal, 0), (0, goal), (start, 1), (1, start)]:
        closed[a, b] = False
    layer = object.__new__(BaseLayer)
    layer.n, layer.goal, layer.events, layer._reported_closed = n, goal, EventLog(), frozenset()
    problem = RouteProblem(positions=np.zeros((n + 1, 3)), values=np.ones(n + 1), travel_time=np.ones((n + 1, n + 1)),
                           start=start, goal=goal, budget=100.0, excluded=frozenset())
    layer._report_closed(0.0, problem, closed, routed=set())
    assert layer.events[-1]["stations"] == [0, 1]


def test_a_closed_station_blocked_in_between_is_announced_again_when_it_reopens_still_closed():
    import dataclasses

    import numpy as np

    from uuvplan.mission.base_layer import BaseLayer
    from uuvplan.mission.state import EventLog
    from uuvplan.route import RouteProblem

    n, goal, start = 3, 2, 3
    closed = np.zeros((n + 1, n + 1), dtype=bool)
    closed[:, 0] = True  # nothing flies into station 0
    layer = object.__new__(BaseLayer)
    layer.n, layer.goal, layer.events, layer._reported_closed = n, goal, EventLog(), frozenset()
    problem = RouteProblem(positions=np.zeros((n + 1, 3)), values=np.ones(n + 1), travel_time=np.ones((n + 1, n + 1)),
                           start=start, goal=goal, budget=100.0, excluded=frozenset())
    layer._report_closed(0.0, problem, closed, routed=set())
    assert layer.events[-1]["stations"] == [0]
    layer.events.add("target-blocked", 10.0, station=0)  # (what the mission records meanwhile)
    layer._report_closed(20.0, dataclasses.replace(problem, excluded=frozenset({0})), closed, routed=set())
    layer._report_closed(30.0, problem, closed, routed=set())
    assert layer.events[-1]["event"] == "stations-closed-by-current" and layer.events[-1]["stations"] == [0]


@pytest.mark.slow
@pytest.mark.parametrize("run", [12, 17, 28, 45, 47, 49, 52, 74])
def test_no_monte_carlo_run_leaves_a_station_an_independent_search_reaches(run):
    # The runs of `uuvplan experiment montecarlo --n 100 --stations 20-50 --seed 1` that left
    # such a station on 2026-12-24 (the reachability benchmark's --montecarlo): a fold at the
    # start of a departure (12), a small yaw excess the coarse samples had hidden (17, 52: the
    # polish on the final samples), a departure a stopped vehicle leaves by pivoting (45);
    # 28, 47, 49 and 74 went with the frozen-leg DE and the fold's arc.  The check rebuilds
    # each run's world from its trace alone.
    import numpy as np

    from uuvplan.experiments.protocols import experiment_params, fly_montecarlo
    from uuvplan.experiments.specs import run_spec

    params = {**experiment_params(), "stations": [20, 50]}
    result = fly_montecarlo(run_spec(run - 1, 1, params)).result
    checks = _reachability_benchmark().check_left(result, np.random.default_rng([12345, run - 1]))
    assert [c for c in checks if c["cause"] == "reachable"] == []
