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


def _heap_dijkstra(dst, weight, allowed, start_w, start, goal, arrive_ok):
    """The search as a heap of ``(time, state)`` pairs with lazy deletion (heapq): the
    reference order the compiled search must settle the states in."""
    import heapq

    n, k = weight.shape
    dist = np.full(n * k, np.inf)
    pred = np.full(n * k, -1, dtype=np.int64)
    done = np.zeros(n * k, dtype=bool)
    heap = []
    for b in range(k):
        m = dst[start, b]
        if m >= 0 and np.isfinite(start_w[b]) and start_w[b] < dist[m * k + b]:
            dist[m * k + b] = start_w[b]
            heapq.heappush(heap, (start_w[b], m * k + b))
    while heap:
        d, s = heapq.heappop(heap)
        if done[s]:
            continue
        done[s] = True
        node, a = divmod(s, k)
        if node == goal and arrive_ok[a]:
            return s, pred
        for b in range(k):
            m, w = dst[node, b], weight[node, b]
            if allowed[node, a, b] and m >= 0 and np.isfinite(w) and d + w < dist[m * k + b]:
                dist[m * k + b] = d + w
                pred[m * k + b] = s
                heapq.heappush(heap, (d + w, m * k + b))
    return -1, pred


def test_the_compiled_search_settles_states_as_a_heap_of_time_state_pairs():
    # Small integer weights make many ties: the goal state and every predecessor must be the
    # reference's, tie-breaking included.
    from uuvplan.path.heading_lattice import _dijkstra

    for seed in range(40):
        rng = np.random.default_rng(seed)
        n, k = int(rng.integers(5, 60)), int(rng.integers(2, 9))
        dst = np.where(rng.random((n, k)) < 0.85, rng.integers(0, n, (n, k)), -1).astype(np.int64)
        weight = rng.integers(1, 4, (n, k)).astype(float)
        weight[rng.random((n, k)) < 0.1] = np.inf
        allowed = rng.random((n, k, k)) < 0.7
        start_w = rng.integers(1, 4, k).astype(float)
        arrive_ok = rng.random(k) < 0.6
        goal = int(rng.integers(0, n))
        got = _dijkstra(dst, weight, allowed, start_w, 0, goal, arrive_ok)
        ref = _heap_dijkstra(dst, weight, allowed, start_w, 0, goal, arrive_ok)
        assert int(got[0]) == ref[0]
        assert np.array_equal(got[1], ref[1])

