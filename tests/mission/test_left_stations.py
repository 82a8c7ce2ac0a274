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

REASONS = {"died", "no flyable path", "abandoned", "blocked", "no-go zone", "out of time"}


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
@pytest.mark.parametrize("seed", [6, 9])
def test_no_station_is_left_that_an_independent_search_reaches(seed):
    # Seed 9 is the default world whose east lies in a 0.6-0.8 m/s stream: in the track frame
    # stations there are out of reach for the vehicle, and the mission must not leave any that
    # a larger DE run or a finer heading lattice (the world frozen at that instant) can fly to.
    # Seed 6 once left a station whose drift made a refinement unflyable, on a flyable plan
    # that still led there.
    import numpy as np

    scenario = default_scenario()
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
