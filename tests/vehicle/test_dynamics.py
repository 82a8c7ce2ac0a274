"""The 6-DOF REMUS 100 model: integrator convergence, drift with the current, top speed, turning."""

import math
from dataclasses import replace

import numpy as np
import pytest

from uuvplan.vehicle import REMUS100, VehicleModel
from uuvplan.vehicle.autopilot import Autopilot, rpm_for_speed
from uuvplan.vehicle.dynamics import derivative, pack


def _fly_leg(step: float, seconds: float = 420.0) -> np.ndarray:
    """A closed-loop run over about 1 km: 90 deg of heading change and a 20 m depth change."""
    vm = VehicleModel(step=step)
    ap = Autopilot()
    x = vm.initial_state(depth=10.0, surge=1.5, rpm=900.0)
    cur = np.array([0.3, -0.2, 0.0])
    track = []
    for i in range(int(seconds / 0.1)):
        heading = 0.0 if i < 600 else math.pi / 2
        cmd = ap.command(x, heading, 30.0, 2.4, 0.1)
        x = vm.advance(x, cmd, cur, 0.1)
        track.append(x[:3].copy())
    return np.array(track)


def test_halving_the_step_moves_the_track_by_less_than_a_centimetre():
    a = _fly_leg(0.05)
    b = _fly_leg(0.025)
    travelled = float(np.linalg.norm(np.diff(a[:, :2], axis=0), axis=1).sum())
    assert travelled > 900.0
    assert float(np.abs(a - b).max()) < 0.01


def test_top_speed_is_fossens_2_5_m_s_at_1525_rpm():
    # Fossen (2021) / MSS remus100: 2.5 m/s at 1,525 rpm in still water (tolerance 1 %).
    # [P]'s vehicle is unstable in straight flight at fixed fins (docs/closed_loop.md): the
    # autopilot holds heading and depth, the propeller runs at 1,525 rpm.
    vm = VehicleModel()
    ap = Autopilot()
    x = vm.initial_state(depth=50.0, surge=1.0)
    for _ in range(2000):
        cmd = ap.command(x, 0.3, 50.0, 2.5, 0.1)
        cmd[2] = 1525.0
        x = vm.advance(x, cmd, np.zeros(3), 0.1)
    assert x[6] == pytest.approx(2.5, rel=0.01)
    assert abs(x[7]) < 0.01 and abs(x[8]) < 0.05
    assert rpm_for_speed(REMUS100, 2.5) == pytest.approx(1525.0)


def test_prestero_axial_drag_at_his_cruise_speed():
    # Prestero (2001): X_prop = 3.86 N holds the 1.51 m/s of the 1,500 rpm sea trials against
    # X_uu = -1.62 kg/m; the drag at 1.51 m/s is 3.69 N, within 5 % of his thrust.
    assert -REMUS100.X_uu * 1.51**2 == pytest.approx(3.86, rel=0.05)


def test_without_control_the_vehicle_drifts_with_the_current():
    # Neutral buoyancy, no propeller: the relative velocity decays (quadratic drag) and the
    # ground velocity becomes the current's.
    params = replace(REMUS100.neutral(), K_prop_ref=0.0)
    vm = VehicleModel(params)
    current = np.array([0.6, -0.4, 0.0])
    x = vm.initial_state(depth=50.0, heading=1.0, surge=1.2)
    x[7] = 0.3  # some sway too
    kinetic = []
    mass = params.mass_matrix()
    for _ in range(30):
        x = vm.advance(x, np.zeros(3), current, 40.0)
        nu = x[6:12]
        kinetic.append(0.5 * nu @ mass @ nu)
    assert kinetic[-1] < 0.01 * kinetic[0]
    ground = vm.rate(x, np.zeros(3), current)[:3]
    assert np.allclose(ground, current, atol=0.05)


def test_at_rest_in_the_water_it_moves_exactly_with_the_current():
    params = REMUS100.neutral()
    c = pack(params)
    minv = np.linalg.inv(params.mass_matrix())
    x = np.zeros(16)
    x[2] = 20.0
    current = np.array([1.0, 0.5, 0.0])
    d = derivative(x, np.zeros(3), current, c, minv)
    assert np.allclose(d[:3], current)
    assert np.allclose(d[6:12], 0.0)


def test_full_rudder_turns_to_port_for_positive_rudder_and_circles():
    # Prestero's sign: N_uudr < 0, so a positive rudder angle yaws to port (r < 0).  The
    # steady turning circle at full rudder (15 deg) and 1,500 rpm is measured, not imposed.
    vm = VehicleModel(REMUS100.neutral())
    x = vm.initial_state(depth=50.0, surge=2.4, rpm=1500.0)
    x = vm.advance(x, np.array([REMUS100.fin_max, 0.0, 1500.0]), np.zeros(3), 120.0)
    assert x[11] < 0
    r1 = x[11]
    x = vm.advance(x, np.array([REMUS100.fin_max, 0.0, 1500.0]), np.zeros(3), 30.0)
    assert x[11] == pytest.approx(r1, rel=0.02)  # steady
    diameter = 2 * math.hypot(x[6], x[7]) / abs(x[11])
    # a torpedo AUV turns in a few body lengths: 3-20 L of [P]'s 1.33 m
    assert 3 * REMUS100.length < diameter < 20 * REMUS100.length
