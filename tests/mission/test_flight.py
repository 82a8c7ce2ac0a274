"""The flight recorder: flown violations from the one kinematic model, swept contacts."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from uuvplan.env.currents import UniformCurrent
from uuvplan.env.landmask import LandMask
from uuvplan.env.obstacles import StaticCircles
from uuvplan.mission.flight import FlightRecorder
from uuvplan.path import VehicleLimits
from uuvplan.path.kinematics import segment_motion


def _fly(rec: FlightRecorder, pts: np.ndarray, current, t0: float = 0.0) -> None:
    m = segment_motion(pts, t0, 2.82, current, rec.limits, tol=1e-6)
    rec.record(pts, m.times, m, 0, leg=0)


def test_cross_current_stretch_is_one_sway_violation():
    rec = FlightRecorder(VehicleLimits(), 2.82)
    pts = np.column_stack([np.linspace(0, 1000, 101), np.zeros(101), np.zeros(101)])
    _fly(rec, pts, UniformCurrent(0.0, 0.7))
    assert len(rec.violations) == 1
    v = rec.violations[0]
    assert v.quantity == "sway" and v.segments == 100 and abs(v.value - 0.7) < 1e-9
    assert len(rec.series["sway"]) == 100


def test_kink_at_a_plan_junction_is_counted():
    rec = FlightRecorder(VehicleLimits(), 2.82)
    east = np.column_stack([np.linspace(0, 100, 11), np.zeros(11), np.zeros(11)])
    _fly(rec, east, UniformCurrent(0, 0))
    assert not rec.violations
    # The next plan leaves northwards from the last point: a 90 deg turn over ~3.7 s.
    north = np.column_stack([np.full(11, 100.0), np.linspace(0, 100, 11), np.zeros(11)])
    _fly(rec, north, UniformCurrent(0, 0), t0=100 / 2.7)
    assert [v.quantity for v in rec.violations] == ["yaw_rate"]
    assert abs(math.degrees(rec.violations[0].value) - 90 * 2.7 / 10) < 1e-6


def test_obstacle_crossed_between_clear_samples_is_a_contact():
    land = LandMask(np.ones((10, 10), dtype=bool), (-1000.0, -1000.0, 2000.0, 1000.0))
    world = SimpleNamespace(land=land, obstacles=StaticCircles([500.0], [0.0], [20.0]),
                            seabed_contact=lambda p: np.zeros(len(p) - 1, dtype=bool))  # no seabed
    rec = FlightRecorder(VehicleLimits(), 2.82)
    # Two samples 1 km apart, both far from the 20 m disc that sits on the segment.
    pts = np.array([[0.0, 0.0, 0.0], [1000.0, 0.0, 0.0]])
    contacts = rec.contacts(world, pts, np.array([0.0, 370.0]))
    assert [c.kind for c in contacts] == ["obstacle"]
    assert contacts[0].depth > 19.0


def test_leg_outcomes_drive_the_replan_reason():
    from uuvplan.mission.loop import REPLAN_REASON
    from uuvplan.mission.result import LegOutcome, LegRecord

    assert REPLAN_REASON[LegOutcome.NO_FLYABLE_PATH] == "no-flyable-path"
    assert REPLAN_REASON[LegOutcome.ABORT_FOR_GOAL] == "safety"
    assert LegOutcome("target-blocked") is LegOutcome.TARGET_BLOCKED
    leg = LegRecord(0, 0, 3, 0.0, 10.0, 9.0, 10.0, 0, False, LegOutcome.NO_FLYABLE_PATH.value)
    assert LegOutcome(leg.outcome) in REPLAN_REASON


def test_every_station_death_reaches_the_trace(small_scenario, fast):
    from uuvplan.export.trace import station_table
    from uuvplan.mission import Mission, MissionResult

    m = Mission(small_scenario(network={"n_stations": 8, "start": 1, "goal": 8, "mean_lifetime": 2000.0}), 2,
                options=fast)
    result = m.run()
    truth = np.asarray(m.world.network.death_times, dtype=float)
    table = station_table(MissionResult.from_dict(result.to_dict()))
    died = truth <= result.mission_time
    assert died.any()  # the scenario is chosen so that stations die during the mission
    assert np.allclose(table.death_time[died], truth[died]) and np.all(np.isnan(table.death_time[~died]))
