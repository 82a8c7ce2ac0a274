"""A station an obstacle covers: the graph planner's "no route" is the right answer, not a failure.

The README's graph mission (seed 7, ``--local graph``) once ended GOAL REACHED WITH 1 PLANNER
FAILURE: at t = 4,281 s a moving obstacle's predicted circle covered the next station, the graph
lattice (rightly) had no node near it, and the raised "no water route" was recorded as a planner
failure before the leg's watch left the station as target-blocked.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from uuvplan.env.currents import UniformCurrent
from uuvplan.env.obstacles.static import StaticCircles
from uuvplan.mission.inner_layer import InnerLayer
from uuvplan.mission.options import MissionOptions
from uuvplan.mission.state import EventLog, VehicleState
from uuvplan.mission.vehicle import VehicleSpec
from uuvplan.path.problem import VehicleLimits

STATION = np.array([1500.0, 0.0, 0.0])
GOAL = np.array([3000.0, 1000.0, 0.0])


def _world(centre: np.ndarray) -> SimpleNamespace:
    return SimpleNamespace(current=UniformCurrent(0.1, 0.0), land=None,
                           obstacles=StaticCircles([centre[0]], [centre[1]], [300.0]),
                           depth_limit=None, positions=np.vstack([np.zeros(3), STATION, GOAL]))


def _failures(covered: np.ndarray, target: int) -> list[dict]:
    events = EventLog()
    layer = InnerLayer(MissionOptions(local_method="graph"), VehicleSpec(2.82, VehicleLimits()),
                       np.random.SeedSequence(3), events, lambda seconds: None)
    state = VehicleState(t=0.0, remaining_time=1e5, position=np.zeros(3), station=0)
    layer.plan(state, 0, target, 2, _world(covered), "plan", "leg", None, None)
    return [e for e in events if e.get("event") == "planner-failed"]


def test_no_route_to_a_covered_station_is_no_planner_failure():
    assert _failures(STATION, 1) == []


def test_no_route_to_the_covered_goal_is_still_a_failure():
    # The goal is always flown: a missing route there is the planner's failure, said as such.
    failed = _failures(GOAL, 2)
    assert len(failed) == 1 and "no water route" in failed[0]["message"]
