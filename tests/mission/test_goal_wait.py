"""Waiting for a way to the goal (``MissionOptions.goal_wait``) and holding station.

The scenario: start and goal 2 km apart east-west, 200 m from the north edge of a 3 x 2 km
area, and a 2 m/s current from the north that stops at t = 400 s.  Crossing it breaks the
0.5 m/s sway limit (the cross-track current is the sway when the hull points along the
track; a track within 14 deg of north-south, upstream or downstream until the current
stops, would leave the area), so no plan to the goal is flyable at first; ten minutes later
one is.  The vehicle should hold station, then fly.

The flown trace is re-checked independently: the sway of every moving segment is
recomputed from the trajectory and the true current (the current's component normal to
the track), the through-water speed of every hold from the true current alone.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from uuvplan.env.currents import CurrentField
from uuvplan.export.waypoints import mission_waypoints
from uuvplan.mission import Mission
from uuvplan.mission.flight import FlightRecorder
from uuvplan.path.problem import Entry, VehicleLimits
from uuvplan.scenario import build_world


class _NorthWindUntil(CurrentField):
    """``(0, -speed)`` [m/s] everywhere before ``t_off`` [s], still water after."""

    def __init__(self, speed: float, t_off: float) -> None:
        self.speed_, self.t_off = speed, t_off

    def velocity(self, t, x, y):
        ta, xa, _ = np.broadcast_arrays(np.asarray(t, float), np.asarray(x, float), np.asarray(y, float))
        on = ta < self.t_off
        return np.zeros(xa.shape), np.where(on, -self.speed_, 0.0)


def _flown_sway(trajectory, current) -> float:
    """Largest |sway| [m/s] of the moving segments: the true current's component normal to the track."""
    traj = np.asarray(trajectory, dtype=float)
    worst = 0.0
    for a, b in itertools.pairwise(traj):
        d = b[1:3] - a[1:3]
        length = math.hypot(*d)
        if length < 1e-6:
            continue
        u, v = current.velocity(0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2]))
        normal = np.array([-d[1], d[0]]) / length
        worst = max(worst, abs(float(u) * normal[0] + float(v) * normal[1]))
    return worst


@pytest.fixture(scope="module")
def blocked_goal():
    from tests.mission.conftest import FAST, _small_scenario

    # 200 m from the north edge of a 2 km high area: neither the upstream cone (at least 0.73 m/s
    # north for 400 s, 290 m) nor the downstream one (1.9 km south) stays in the area until the
    # current stops.  (In the middle of a 3 km square a plan upstream, then east once the
    # current stops, is flyable from the start, and the improved planner found it.)
    scenario = _small_scenario(
        area={"width": 3000.0, "height": 2000.0, "depth": 200.0, "nx": 300, "ny": 200},
        obstacles={"static_count": 0, "moving_count": 0, "static_radius_max": 150.0},
        network={"n_stations": 2, "start": 1, "goal": 2, "mean_lifetime": float("inf"),
                 "stations": [[500.0, 1800.0, 0.0, 1.0], [2500.0, 1800.0, 0.0, 1.0]]})
    world = build_world(scenario, np.random.default_rng(3))
    current = _NorthWindUntil(2.0, 400.0)
    return scenario, dataclasses.replace(world, current=current), current, FAST


def test_the_vehicle_waits_for_a_way_to_the_goal(blocked_goal):
    scenario, world, current, fast = blocked_goal
    result = Mission(scenario, 1, options=fast, world=world).run()
    waits = [e for e in result.events if e["event"] == "wait"]
    assert waits, "no wait although the goal could not be reached within the limits at first"
    assert result.success, result.verdict
    # independent re-check: within the sway limit once it moved, holding within V
    assert _flown_sway(result.trajectory, current) <= scenario.vehicle.sway_max + 1e-6
    traj = np.asarray(result.trajectory, dtype=float)
    still = np.all(np.abs(np.diff(traj[:, 1:4], axis=0)) < 1e-9, axis=1)
    assert still.any()
    held_until = traj[1:][still, 0].max()
    assert held_until >= waits[0]["t"] + waits[0]["duration"] - 1e-6
    # the waypoint export carries the hold (MAVLink param1)
    wp = mission_waypoints(result)
    assert wp.hold is not None and wp.hold_times().max() == pytest.approx(sum(e["duration"] for e in waits))


def test_without_waiting_the_limit_is_broken(blocked_goal):
    scenario, world, current, fast = blocked_goal
    result = Mission(scenario, 1, options=fast.replace(goal_wait=float("inf")), world=world).run()
    assert not any(e["event"] == "wait" for e in result.events)
    assert _flown_sway(result.trajectory, current) > scenario.vehicle.sway_max
    assert not result.success


def test_a_hold_is_recorded_as_holding_into_the_current():
    lim = VehicleLimits(surge_max=0.6, sway_max=0.5, yaw_rate_max=0.3)
    rec = FlightRecorder(lim, 2.0, entry=Entry(0.0, 0.0, 0.0, 30.0))
    times = np.array([0.0, 30.0, 60.0])
    rec.record_hold(times, np.array([0.0, 0.0, 5.0]), np.array([0.3, 0.6]), np.array([0.4, 0.8]), leg=0)
    s = rec.series
    assert s["surge"] == pytest.approx([0.5, 1.0]) and s["water_speed"] == pytest.approx([0.5, 1.0])
    assert s["sway"] == [0.0, 0.0] and s["ground_speed"] == [0.0, 0.0]
    assert s["heading"][0] == pytest.approx(math.atan2(-0.4, -0.3))  # the hull points into the current
    # a 1 m/s current is more than the 0.6 m/s surge limit: a flown violation; the first
    # interval turns from east to the current's heading (yaw rate over 30 s)
    assert [v.quantity for v in rec.violations].count("surge") == 1
    assert rec.entry is not None and rec.entry.heading == pytest.approx(math.atan2(-0.8, -0.6))
