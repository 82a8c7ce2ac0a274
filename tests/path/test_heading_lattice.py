"""The heading-state lattice against the exact reachable set of a track-frame vehicle in a
uniform current stronger than its sway limit.

In the ``track`` frame the sway is the cross-track component of the current, so in a uniform
current of speed ``c > sway_max`` the flyable headings are the two cones within
``asin(sway_max / c)`` of the current's direction and against it, and a turn from one cone
into the other passes through forbidden headings.  A vehicle flying downstream therefore
reaches exactly the points inside the downstream cone: an analytic reference that owes
nothing to the planners.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uuvplan.env.currents import UniformCurrent
from uuvplan.errors import InfeasibleProblemError
from uuvplan.mission.safety import flyable
from uuvplan.path import LegProblem, plan_path
from uuvplan.path.graph_planner import GraphParams
from uuvplan.path.heading_lattice import heading_lattice_path
from uuvplan.path.problem import Entry, VehicleLimits

C = 0.8  # m/s eastward, above the 0.5 m/s sway limit
HALF_CONE = math.degrees(math.asin(0.5 / C))  # 38.7 deg
BOUNDS = (-6000.0, -6000.0, 6000.0, 6000.0)


def _leg(goal, entry_heading=None):
    entry = None if entry_heading is None else Entry(entry_heading, entry_heading, 0.0, 4.0)
    return LegProblem([0.0, 0.0, 0.0], [goal[0], goal[1], 0.0], current=UniformCurrent(C, 0.0),
                      bounds=BOUNDS, limits=VehicleLimits(), speed=2.82, entry=entry)


@pytest.mark.parametrize("angle_deg", [0.0, 20.0, -30.0, 180.0, 160.0])
def test_inside_a_cone_is_reached_within_the_limits(angle_deg):
    a = math.radians(angle_deg)
    path = heading_lattice_path(_leg((2500.0 * math.cos(a), 2500.0 * math.sin(a))))
    assert flyable(path), path.penalties
    assert np.allclose(path.points[-1][:2], (2500.0 * math.cos(a), 2500.0 * math.sin(a)))


@pytest.mark.parametrize("angle_deg", [HALF_CONE + 8.0, 90.0, -90.0, 180.0 - HALF_CONE - 8.0])
def test_outside_both_cones_no_path_is_claimed(angle_deg):
    a = math.radians(angle_deg)
    with pytest.raises(InfeasibleProblemError):
        heading_lattice_path(_leg((2500.0 * math.cos(a), 2500.0 * math.sin(a))))


def test_the_positional_lattice_turns_through_forbidden_headings_there():
    # What the heading state is for: the positional hard-limit lattice "finds" a route to a
    # point straight across the current by zigzagging between the cones, and no such route
    # is flyable.
    problem = _leg((0.0, 2500.0))
    route = plan_path(problem, method="graph", params=GraphParams(hard_limits=True, smooth=True,
                                                                  spacing=50.0))
    assert not flyable(route)


def test_a_departure_locked_in_the_downstream_cone_cannot_turn_upstream():
    # Flying east (downstream), a station upstream inside the other cone is out of reach: the
    # turn round would cross the forbidden headings.  From rest (no flown heading) it is not.
    goal = (-2500.0, -400.0)
    with pytest.raises(InfeasibleProblemError):
        heading_lattice_path(_leg(goal, entry_heading=0.0))
    assert flyable(heading_lattice_path(_leg(goal)))
