"""The strict mission.json reader refuses a trace that contradicts itself (issue 23, item 12).

It recomputes what it can: the value from the visits and the station values, the goal from the
last visit, the residual time from the trajectory's end, and (where the world is rebuilt) the
land the trajectory crosses.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from uuvplan.errors import DataFormatError
from uuvplan.mission.result import MissionResult

from .conftest import make_result


@pytest.fixture(scope="module")
def good() -> dict:
    d = make_result().to_dict()
    MissionResult.from_dict(copy.deepcopy(d))  # the unchanged trace reads
    return d


def _bad(d: dict, match: str) -> None:
    with pytest.raises(DataFormatError, match=match) as info:
        MissionResult.from_dict(d, "m.json")
    assert "\n" not in str(info.value) and str(info.value).startswith("m.json: ")


def test_total_value_is_recomputed_from_the_visits(good):
    d = copy.deepcopy(good)
    d["total_value"] = 1e6
    _bad(d, r"total_value: is 1e\+06 but the visits collect 10")


def test_a_visit_is_worth_its_stations_value(good):
    d = copy.deepcopy(good)
    d["visits"][1]["value"] = 50.0
    d["total_value"] = sum(v["value"] for v in d["visits"])  # consistent sum, wrong visit
    _bad(d, r"visits\[1\]\.value: is 50 but station 1 is worth 5")


def test_a_duplicate_visit_is_refused(good):
    d = copy.deepcopy(good)
    dup = copy.deepcopy(d["visits"][2])
    d["visits"].insert(3, dup)
    d["total_value"] = sum(v["value"] for v in d["visits"])
    _bad(d, r"visits\[3\]\.station: station 2 is visited again \(first at visits\[2\]\)")


def test_visits_in_time_order(good):
    d = copy.deepcopy(good)
    d["visits"][2]["t"], d["visits"][3]["t"] = d["visits"][3]["t"], d["visits"][2]["t"]
    _bad(d, r"visits\[3\]\.t: visit times must not decrease")


def test_reached_goal_needs_the_goal_last(good):
    d = copy.deepcopy(good)
    d["visits"] = d["visits"][:-1]
    d["total_value"] = sum(v["value"] for v in d["visits"])
    _bad(d, "reached_goal: is true but the last visit is station 4, not the goal 5")


def test_residual_time_cannot_exceed_what_the_trajectory_leaves(good):
    d = copy.deepcopy(good)
    d["residual_time"] = d["budget"] - 10.0
    _bad(d, "residual_time: is .* but the trajectory ends at")


def test_success_with_a_planner_failure_is_refused(good):
    d = copy.deepcopy(good)
    d["events"].append({"t": 100.0, "event": "planner-failed", "layer": "route", "message": "boom"})
    _bad(d, "success: is true but the trace records 1 planner-failed events")
    d["success"] = False
    r = MissionResult.from_dict(d)
    assert r.verdict == "GOAL REACHED WITH 1 PLANNER FAILURE"


def test_a_planner_failure_is_never_a_plain_success_in_the_verdict(good):
    import dataclasses

    r = MissionResult.from_dict(copy.deepcopy(good))
    raised = dataclasses.replace(r, events=[*r.events, {"t": 5.0, "event": "planner-failed", "leg": 0,
                                                        "message": "TypeError"}])
    assert raised.planner_failures == 1
    assert raised.verdict != "SUCCESS" and "PLANNER FAILURE" in raised.verdict
    assert not raised.summary().startswith("SUCCESS")


@pytest.mark.parametrize(("version", "said"), [
    ("3", "schema_version must be an integer (1, 2, 3), got the string '3'"),
    (3.0, "schema_version must be an integer (1, 2, 3), got 3.0"),
    (True, "schema_version must be an integer (1, 2, 3), got true/false"),
    (9, "schema_version 9 is not supported (readable: 1, 2, 3)"),
])
def test_schema_version_messages(good, version, said):
    d = copy.deepcopy(good)
    d["schema_version"] = version
    with pytest.raises(DataFormatError) as info:
        MissionResult.from_dict(d, "m.json")
    assert said in str(info.value)


def test_a_trajectory_moved_onto_land_is_refused_by_the_rebuilt_world():
    """The trace loads (the reader does not build worlds), but every tool that rebuilds its
    world (report, export over a seabed) refuses it: it crosses land with no contact recorded."""
    from uuvplan.mission.rebuild import scenario_text, world_of
    from uuvplan.scenario import build_world, default_scenario, world_rng

    scenario = default_scenario().replace(area={"nx": 200, "ny": 200},
                                          obstacles={"static_count": 0, "moving_count": 0})
    world = build_world(scenario, world_rng(1))
    r = make_result()
    xs = np.linspace(50.0, 9950.0, 400)
    ys = np.linspace(50.0, 9950.0, 400)
    gx, gy = np.meshgrid(xs, ys)
    dry = ~np.asarray(world.land.is_water(gx.ravel(), gy.ravel()), dtype=bool)
    assert dry.any(), "the default coast has land"
    lx, ly = float(gx.ravel()[dry][0]), float(gy.ravel()[dry][0])
    wet = np.flatnonzero(~dry)
    wx, wy = float(gx.ravel()[wet[0]]), float(gy.ravel()[wet[0]])
    import dataclasses

    honest = dataclasses.replace(r, scenario=scenario_text(scenario), seed=1,
                                 trajectory=[[0.0, wx, wy, 10.0], [1.0, wx, wy, 10.0]])
    world_of(honest)  # in water: rebuilt without complaint
    traj = [[0.0, wx, wy, 10.0], [100.0, lx, ly, 10.0], [200.0, wx, wy, 10.0]]
    tampered = dataclasses.replace(honest, trajectory=traj)
    with pytest.raises(DataFormatError, match=r"trajectory\[\d\]: .* crosses land .* no land contact and says success"):
        world_of(tampered)


# -- property-based: whatever is read back agrees with itself ------------------------------------
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_MUTATIONS = st.lists(st.one_of(
    st.tuples(st.just("total_value"), st.floats(-1e7, 1e7, allow_nan=False)),
    st.tuples(st.just("visit_value"), st.integers(0, 10), st.floats(-10, 1e6, allow_nan=False)),
    st.tuples(st.just("visit_station"), st.integers(0, 10), st.integers(0, 5)),
    st.tuples(st.just("visit_t"), st.integers(0, 10), st.floats(0, 2e4, allow_nan=False)),
    st.tuples(st.just("duplicate"), st.integers(0, 10)),
    st.tuples(st.just("drop"), st.integers(0, 10)),
    st.tuples(st.just("residual"), st.floats(-1e4, 2e4, allow_nan=False)),
    st.tuples(st.just("reached_goal"), st.booleans()),
    st.tuples(st.just("planner_failed"), st.booleans()),
), min_size=1, max_size=4)


def _mutate(d: dict, muts: list) -> dict:
    d = copy.deepcopy(d)
    visits = d["visits"]
    for m in muts:
        kind, *args = m
        k = args[0] % len(visits) if args and visits and kind.startswith(("visit", "duplicate", "drop")) else None
        if kind == "total_value":
            d["total_value"] = args[0]
        elif kind == "visit_value" and k is not None:
            visits[k]["value"] = args[1]
        elif kind == "visit_station" and k is not None:
            visits[k]["station"] = args[1]
        elif kind == "visit_t" and k is not None:
            visits[k]["t"] = args[1]
        elif kind == "duplicate" and k is not None:
            visits.insert(k + 1, copy.deepcopy(visits[k]))
        elif kind == "drop" and k is not None:
            visits.pop(k)
        elif kind == "residual":
            d["residual_time"] = args[0]
        elif kind == "reached_goal":
            d["reached_goal"] = args[0]
        elif kind == "planner_failed" and args[0]:
            d["events"].append({"t": 1.0, "event": "planner-failed", "layer": "route", "message": "x"})
    return d


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(_MUTATIONS)
def test_a_mutated_trace_is_refused_or_consistent(good, muts):
    d = _mutate(good, muts)
    try:
        r = MissionResult.from_dict(d, "m.json")
    except DataFormatError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("m.json: ")
        return
    values = r.network.values
    stations = [v.station for v in r.visits]
    assert len(stations) == len(set(stations))
    assert all(abs(v.value - float(values[v.station])) <= 1e-9 * max(1.0, abs(v.value)) for v in r.visits)
    assert abs(r.total_value - sum(v.value for v in r.visits)) <= 1e-6 * max(1.0, abs(r.total_value))
    assert all(a.t <= b.t for a, b in zip(r.visits, r.visits[1:], strict=False))
    if r.reached_goal:
        assert r.visits and r.visits[-1].station == r.network.goal
    assert r.residual_time <= r.budget - r.trajectory[-1][0] + 1e-6 * r.budget
    if r.success:
        assert r.planner_failures == 0 and r.verdict == "SUCCESS"
