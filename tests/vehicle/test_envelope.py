"""The measured envelope of the 6-DOF model and the scenario's vehicle.model key."""

import math

import pytest

from uuvplan.errors import ScenarioError
from uuvplan.scenario import Scenario, default_scenario
from uuvplan.vehicle.envelope import (
    SPEED_MARGIN,
    YAW_MARGIN,
    measure_envelope,
    planned_vehicle,
    planner_limits,
)


def test_envelope_of_the_remus100():
    env = measure_envelope()
    # Fossen (2021): 2.5 m/s at 1,525 rpm; the trim (roll from the propeller torque, pitch
    # against the positive buoyancy) costs a little: within 1 %.
    assert env.top_speed == pytest.approx(2.5, rel=0.01)
    # full rudder (15 deg): a turning circle of a few body lengths, speed-independent
    assert 5.0 < env.turn_diameter < 20.0
    assert 10.0 < math.degrees(env.turn_rate) < 40.0
    assert env.max_pitch >= math.radians(30.0)
    lim = planner_limits(env)
    assert lim["speed"] == pytest.approx(SPEED_MARGIN * env.top_speed)
    assert lim["surge_max"] == env.top_speed
    assert lim["yaw_rate_max"] == pytest.approx(math.degrees(env.turn_rate) * YAW_MARGIN)
    assert lim["body_frame"] == "crab"


def _with_vehicle(**vehicle):
    data = default_scenario().to_dict()
    data["vehicle"].update(vehicle)
    return Scenario.from_dict(data)


def test_vehicle_model_remus100_plans_for_the_measured_envelope():
    from uuvplan.mission.vehicle import mission_setup

    kinematic = _with_vehicle()
    assert kinematic.vehicle.model == "kinematic" and planned_vehicle(kinematic.vehicle) is kinematic.vehicle
    remus = _with_vehicle(model="remus100")
    planned = planned_vehicle(remus.vehicle)
    env = measure_envelope()
    assert planned.speed == pytest.approx(SPEED_MARGIN * env.top_speed)
    assert planned.body_frame == "crab"
    assert planned.yaw_rate_max < kinematic.vehicle.yaw_rate_max
    setup = mission_setup(remus, 1)
    assert setup.vehicle.speed == pytest.approx(SPEED_MARGIN * env.top_speed)
    assert setup.vehicle.limits.body_frame == "crab"
    assert setup.vehicle.limits.yaw_rate_max == pytest.approx(math.radians(planned.yaw_rate_max))


def test_a_bad_vehicle_model_names_the_key_and_the_choices():
    with pytest.raises(ScenarioError, match=r"vehicle\.model.*kinematic, remus100"):
        _with_vehicle(model="remus600")


def test_typed_limits_with_the_remus100_warn_that_they_are_ignored():
    with pytest.warns(Warning, match=r"vehicle\.speed.*ignored"):
        _with_vehicle(model="remus100", speed=2.0)
