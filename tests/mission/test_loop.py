"""Behaviour of the global-local re-planning loop (issue: the mission)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from uuvplan.env.currents import UniformCurrent
from uuvplan.mission import Mission, MissionResult, run_mission
from uuvplan.scenario import build_world


def _assert_consistent(result: MissionResult) -> None:
    """Invariants every mission result must satisfy."""
    assert result.visits[0].station == result.stations["start"]
    if result.success:
        assert result.reached_goal and result.residual_time >= 0 and not result.collisions
        assert result.visits[-1].station == result.stations["goal"]
    visited = result.visited_stations
    assert len(visited) == len(set(visited)), "a station was visited twice"
    times = np.asarray(result.trajectory)[:, 0]
    assert np.all(np.diff(times) >= -1e-9), "trajectory times go backwards"
    assert abs(result.residual_time - (result.budget - times[-1])) < 1e-6


def test_default_small_mission_reaches_goal_and_round_trips(tmp_path, small_scenario, fast):
    result = run_mission(small_scenario(), seed=3, options=fast)
    _assert_consistent(result)
    assert result.success, result.message
    assert len(result.global_plans) >= 1 and result.local_plans
    path = tmp_path / "m.json"
    result.save(path)
    again = MissionResult.load(path)
    assert again.to_dict() == result.to_dict()
    json.loads(path.read_text())


def test_same_seed_same_result(small_scenario, fast):
    a = run_mission(small_scenario(), seed=11, options=fast).to_dict()
    b = run_mission(small_scenario(), seed=11, options=fast).to_dict()
    for d in (a, b):
        d.pop("wall_time")
        d.pop("planning_cpu_time")
        for g in d["global_plans"]:
            g.pop("cpu_time")
        for p in d["local_plans"]:
            p.pop("cpu_time")
    assert a == b


@dataclasses.dataclass(frozen=True, eq=False)
class _UnderestimatedCurrentWorld:
    """A world whose true current opposes the vehicle while it believes in still water."""

    inner: object

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def snapshot(self, t, vehicle_xyz=None):
        snap = self.inner.snapshot(t, vehicle_xyz)
        return dataclasses.replace(snap, current=UniformCurrent(0.0, 0.0))


def test_late_leg_triggers_replan_that_fits_remaining_time(small_scenario, fast):
    scenario = small_scenario(current={"kind": "uniform", "u": -0.9, "v": 0.0})
    world = _UnderestimatedCurrentWorld(build_world(scenario, np.random.default_rng(5)))
    result = run_mission(scenario, seed=5, options=fast, world=world)
    _assert_consistent(result)
    late = [g for g in result.global_plans if g.reason.startswith("late-leg")]
    assert late, "a leg against an unexpected current must trigger a global re-plan"
    for g in late:
        assert g.route_time <= g.available_time + 1e-6 or g.reason == "safety"


@dataclasses.dataclass(frozen=True, eq=False)
class _DyingWorld:
    """A world in which one chosen station leaves the network at ``t_death``."""

    inner: object
    station: int
    t_death: float

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def snapshot(self, t, vehicle_xyz=None):
        snap = self.inner.snapshot(t, vehicle_xyz)
        if t >= self.t_death:
            alive = np.array(snap.alive)
            alive[self.station] = False
            snap = dataclasses.replace(snap, alive=alive)
        return snap


def test_dead_station_disappears_from_next_route(small_scenario, fast):
    scenario = small_scenario()
    world0 = build_world(scenario, np.random.default_rng(2))
    first = Mission(scenario, seed=2, options=fast, world=world0)
    first.step()
    initial_route = first.global_plans[0].route
    candidates = [s for s in initial_route[2:-1]]
    assert candidates, "the initial route should visit intermediate stations"
    victim = candidates[0]
    world = _DyingWorld(build_world(scenario, np.random.default_rng(2)), victim, 1.0)
    result = run_mission(scenario, seed=2, options=fast, world=world)
    _assert_consistent(result)
    assert victim not in result.visited_stations
    for g in result.global_plans[1:]:
        assert victim not in g.route
    assert any(g.reason.startswith(("station-died", "late-leg", "drift")) for g in result.global_plans[1:])


def test_tight_budget_never_claims_false_success(small_scenario, fast):
    for budget in (300.0, 900.0, 1500.0):
        scenario = small_scenario(mission={"time_budget": budget})
        result = run_mission(scenario, seed=1, options=fast)
        _assert_consistent(result)
        if result.success:
            assert result.residual_time >= 0
        else:
            assert result.message


def test_concurrent_base_layer_gives_a_valid_mission(small_scenario, fast):
    opts = fast.replace(concurrent=True)
    result = run_mission(small_scenario(), seed=4, options=opts)
    _assert_consistent(result)
    assert result.reached_goal
