"""The departure test before a leg is flown (``InnerLayer.way_on``) against the exact reachable
set of a track-frame vehicle in a uniform current stronger than its sway limit.

In the ``track`` frame a uniform current of speed ``c > sway_max`` leaves two cones of flyable
headings, within ``asin(sway_max / c)`` of the current's direction and against it, and no turn
joins them (tests/path/test_heading_lattice.py).  A vehicle that arrives flying downstream can
therefore go on under way only to points inside the downstream cone; it may also slow to a hold
and turn into the current, which opens the upstream cone.  Points across the current, outside both
cones, stay out of reach: what ``way_on`` must answer, from the arrival its plan predicts, before
the vehicle commits to the leg (strong-current seed 7 went to its first station that way and
collected nothing more).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from uuvplan.env.currents import UniformCurrent
from uuvplan.env.obstacles import NO_OBSTACLES
from uuvplan.mission.inner_layer import InnerLayer, arrival_entry
from uuvplan.mission.options import MissionOptions
from uuvplan.mission.state import EventLog, VehicleState
from uuvplan.mission.vehicle import VehicleSpec
from uuvplan.path import LegProblem, evaluate_path
from uuvplan.path.problem import Entry, VehicleLimits

STATION = np.array([0.0, 0.0, 0.0])
UPSTREAM = np.array([-2500.0, -400.0, 0.0])  # inside the upstream cone, unreachable flying east
DOWNSTREAM = np.array([2500.0, 300.0, 0.0])  # inside the downstream cone
GOAL_ACROSS = np.array([0.0, 3000.0, 0.0])  # straight across: outside both cones
ACROSS_SOUTH = np.array([300.0, -3000.0, 0.0])  # across the other way: outside both cones


def _layer() -> InnerLayer:
    return InnerLayer(MissionOptions(), VehicleSpec(2.82, VehicleLimits()), np.random.SeedSequence(7),
                      EventLog(), lambda seconds: None)


def _world(c: float, *stations: np.ndarray) -> SimpleNamespace:
    return SimpleNamespace(current=UniformCurrent(c, 0.0), land=None, obstacles=NO_OBSTACLES,
                           depth_limit=None, positions=np.vstack([STATION, *stations]))


def _arrival_downstream(c: float):
    """A straight plan arriving at the station flying east, with the current."""
    start = np.array([-1500.0, 0.0, 0.0])
    problem = LegProblem(start, STATION.copy(), current=UniformCurrent(c, 0.0), limits=VehicleLimits(),
                         speed=2.82)
    return evaluate_path(problem, np.linspace(start, STATION, 151), method="straight")


def _state() -> VehicleState:
    return VehicleState(t=0.0, remaining_time=1e5, position=np.array([-1500.0, 0.0, 0.0]), station=None)


def test_the_arrival_entry_is_the_last_segment():
    entry = arrival_entry(_arrival_downstream(0.8))
    assert entry.track_heading == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(
    ("following", "goal", "way_on"),
    [
        (ACROSS_SOUTH, GOAL_ACROSS, False),  # both across the current: no cone leads on
        (UPSTREAM, GOAL_ACROSS, True),  # the other cone, after a hold turns the hull upstream
        (DOWNSTREAM, GOAL_ACROSS, True),  # the next station lies inside the flown cone
        (ACROSS_SOUTH, DOWNSTREAM, True),  # the goal is the last way on
    ],
)
def test_a_way_on_exactly_inside_the_flown_cone(following, goal, way_on):
    world = _world(0.8, following, goal)
    assert _layer().way_on(_state(), 0, _arrival_downstream(0.8), [1, 2], 2, world) is way_on


def test_a_current_within_the_sway_limit_locks_nothing():
    # Below the cone margin every heading is flyable at the station: nothing is planned.
    path = _arrival_downstream(0.3)
    layer = _layer()
    assert layer.way_on(_state(), 0, path, [1, 2], 2, _world(0.3, UPSTREAM, GOAL_ACROSS)) is True
    assert layer.cpu_time == 0.0


def test_the_loop_turns_into_the_current_by_holding(small_scenario, fast):
    # A vehicle flying east with a 0.8 m/s current (sway limit 0.5) cannot turn upstream under
    # way; holding one step turns its hull into the current, and the plan west is flyable.
    from uuvplan.mission import Mission
    from uuvplan.mission.execution import HOLD_STEP
    from uuvplan.mission.safety import flyable

    mission = Mission(small_scenario(current={"kind": "uniform", "u": 0.8, "v": 0.0}), 1, options=fast)
    st = mission.state
    snap = mission.world.snapshot(st.t, st.position)
    positions = np.asarray(snap.positions, dtype=float)
    target = int(np.argmin(np.where(np.arange(len(positions)) == mission.goal, np.inf, positions[:, 0])))
    assert positions[target, 0] < 1400.0
    st.position = positions[target] + np.array([1500.0, 100.0, 0.0])  # downstream of the target
    mission.execution.flight.entry = Entry(0.0, 0.0, 0.0, 10.0)  # flying east, downstream
    path = mission._local_plan(0, target, snap, "plan", "leg", None)
    assert not flyable(path)  # no turn under way joins the cones
    turned, held = mission._turn_into_current(0, target, path, snap)
    assert held and flyable(turned)
    assert st.t == HOLD_STEP and mission.execution.flight.violations == []
    assert [e["reason"] for e in mission.events if e.get("event") == "wait"] == ["turn"]
