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
