"""ILOS guidance: crab angle in a steady cross current, acceptance circles, missed waypoints."""

import math

import numpy as np
import pytest

from uuvplan.vehicle import VehicleModel
from uuvplan.vehicle.autopilot import PID, Autopilot
from uuvplan.vehicle.guidance import WaypointGuidance


def _ned(current_east_north):
    """Project-frame (east, north) current as NED (north, east, down)."""
    return np.array([current_east_north[1], current_east_north[0], 0.0])


def test_ilos_in_a_steady_cross_current_crabs_at_asin_c_over_u():
    # A run due north, a 0.5 m/s current from the west: the cross-track error goes to 0 and
    # the heading settles at the crab angle -asin(c_perp / U), U the water speed (into the current).
    wps = np.array([[0.0, 0.0, 20.0], [0.0, 4000.0, 20.0]])
    guide = WaypointGuidance(wps, capture_radius=5.0)
    vm, ap = VehicleModel(), Autopilot()
    x = vm.initial_state(depth=20.0, surge=2.0, rpm=1200.0)
    cur = _ned((0.5, 0.0))
    errors = []
    for i in range(9000):
        t = i * 0.1
        pos = np.array([x[1], x[0], x[2]])
        cmd_g = guide.update(pos, t, 0.1)
        cmd = ap.command(x, cmd_g.heading, cmd_g.depth, 2.0, 0.1, cmd_g.climb)
        x = vm.advance(x, cmd, cur, 0.1)
        errors.append(cmd_g.cross_track)
    assert abs(errors[-1]) < 0.05
    assert max(abs(e) for e in errors[-1000:]) < 0.1
    water_speed = math.hypot(x[6], x[7])
    crab = -math.asin(0.5 / water_speed)
    course_through_water = x[5] + math.atan2(x[7], x[6])
    assert course_through_water == pytest.approx(crab, abs=math.radians(0.5))
    assert x[5] == pytest.approx(crab, abs=math.radians(1.5))


def test_plain_los_keeps_a_steady_offset_that_ilos_removes():
    wps = np.array([[0.0, 0.0, 20.0], [0.0, 4000.0, 20.0]])
    final = {}
    for kappa in (0.0, 0.4):
        guide = WaypointGuidance(wps, kappa=kappa)
        vm, ap = VehicleModel(), Autopilot()
        x = vm.initial_state(depth=20.0, surge=2.0, rpm=1200.0)
        for i in range(6000):
            pos = np.array([x[1], x[0], x[2]])
            g = guide.update(pos, i * 0.1, 0.1)
            x = vm.advance(x, ap.command(x, g.heading, g.depth, 2.0, 0.1), _ned((0.5, 0.0)), 0.1)
        final[kappa] = g.cross_track
    assert abs(final[0.0]) > 2.0  # LOS: the current pushes the vehicle off (to the east, right)
    assert final[0.0] > 0
    assert abs(final[0.4]) < 0.2


def test_acceptance_circle_switches_and_a_slip_counts_as_missed():
    wps = np.array([[0.0, 0.0, 10.0], [0.0, 100.0, 10.0], [100.0, 100.0, 10.0]])
    guide = WaypointGuidance(wps, capture_radius=5.0)
    guide.update(np.array([0.0, 50.0, 10.0]), 0.0, 0.1)
    assert guide.segment == 0
    guide.update(np.array([1.0, 97.0, 10.0]), 0.0, 0.1)  # inside the circle of waypoint 1
    assert guide.segment == 1 and guide.reached[1]
    guide.update(np.array([101.0, 80.0, 10.0]), 0.0, 0.1)  # past the line, 20 m off
    assert guide.done
    assert guide.missed.tolist() == [2]


def test_guidance_depth_runs_linearly_and_speed_follows_the_schedule():
    wps = np.array([[0.0, 0.0, 10.0], [0.0, 100.0, 30.0]])
    guide = WaypointGuidance(wps, times=np.array([0.0, 50.0]))
    g = guide.update(np.array([0.0, 25.0, 10.0]), 10.0, 0.1)
    assert g.depth == pytest.approx(15.0)
    assert g.ground_speed == pytest.approx(75.0 / 40.0)
    assert g.climb == pytest.approx(-math.atan2(20.0, 100.0))


def test_pid_anti_windup_stops_the_integrator_while_saturated():
    pid = PID(kp=1.0, ki=1.0, kd=0.0, limit=0.1)
    for _ in range(100):
        out = pid.update(1.0, 0.0, 0.1)
    assert out == pytest.approx(0.1) and pid.saturated
    assert pid.integral == pytest.approx(0.0)
    # once the error turns, the output leaves the limit at once (no wound-up integral)
    assert pid.update(-0.05, 0.0, 0.1) < 0.1
