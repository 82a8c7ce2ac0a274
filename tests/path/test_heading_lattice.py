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


def test_the_compiled_edge_table_is_the_motion_model_on_each_edge():
    # Every edge of the lattice, in a strong time-varying vortex field with obstacles and a
    # tight area, against segment_motion (the numpy motion model) on the same pieces and
    # times, with the limit, area and circle tests written out.
    from uuvplan.env.currents import VortexField
    from uuvplan.env.obstacles import StaticCircles
    from uuvplan.path.graph_planner import _Lattice, neighbour_offsets
    from uuvplan.path.heading_lattice import _edge_table
    from uuvplan.path.kinematics import segment_motion

    bounds = (-800.0, -1500.0, 3200.0, 1500.0)
    field = VortexField.random(np.random.default_rng(3), bounds, 6, peak_speed=(0.5, 1.2))
    circles = StaticCircles(np.array([900.0, 2100.0]), np.array([150.0, -300.0]), np.array([120.0, 200.0]))
    problem = LegProblem([0.0, 0.0, 0.0], [2500.0, 300.0, 0.0], current=field, bounds=bounds,
                         limits=VehicleLimits(), speed=2.0, obstacles=circles, t0=500.0)
    lat = _Lattice(problem, GraphParams(spacing=90.0, radius=3, n_sub=2), 1.0)
    ia, ic = np.divmod(np.arange(lat.na * lat.nc), lat.nc)
    lim = problem.limits
    reasons = {"limits": 0, "area": 0, "circles": 0, "kept": 0}
    for di, dj in neighbour_offsets(3):
        ja, jc = ia + di, ic + dj
        valid = (ja >= 0) & (ja < lat.na) & (jc >= 0) & (jc < lat.nc)
        src = np.flatnonzero(valid)
        dst = ja[src] * lat.nc + jc[src]
        t_dep = 500.0 + np.random.default_rng(int(di * 7 + dj) + 100).uniform(0.0, 3000.0, src.size)
        got = _edge_table(problem, lat, src, dst, t_dep, 2)

        p, q = lat.xyz(src), lat.xyz(dst)
        f = np.linspace(0.0, 1.0, 3)
        pts = p[:, None, :] + f[None, :, None] * (q - p)[:, None, :]
        length = np.hypot(q[:, 0] - p[:, 0], q[:, 1] - p[:, 1])
        times = t_dep[:, None] + f[None, :] * (length / problem.speed)[:, None]
        m = segment_motion(pts, 0.0, problem.speed, field, lim, times=times, n_pass=1)
        over = ~m.feasible.all(axis=1) | (np.abs(m.sway) > lim.sway_max).any(axis=1)
        over |= (m.surge > lim.surge_max + 1e-9).any(axis=1)
        x0, y0, x1, y1 = bounds
        out = (np.minimum(p[:, 0], q[:, 0]) < x0) | (np.maximum(p[:, 0], q[:, 0]) > x1)
        out |= (np.minimum(p[:, 1], q[:, 1]) < y0) | (np.maximum(p[:, 1], q[:, 1]) > y1)
        hit = np.zeros(src.size, dtype=bool)
        for cx, cy, r in zip(circles.x, circles.y, circles.radius, strict=True):
            d = q[:, :2] - p[:, :2]
            w = np.array([cx, cy]) - p[:, :2]
            u = np.clip((w * d).sum(axis=1) / (d * d).sum(axis=1), 0.0, 1.0)
            hit |= np.hypot(*(w - u[:, None] * d).T) < r
        refused = over | out | hit
        reasons["limits"] += int(over.sum())
        reasons["area"] += int((out & ~over).sum())
        reasons["circles"] += int((hit & ~over & ~out).sum())
        reasons["kept"] += int((~refused).sum())
        assert np.array_equal(np.isinf(got), refused)
        np.testing.assert_allclose(got[~refused], m.dt.sum(axis=1)[~refused], rtol=1e-12)
    assert min(reasons.values()) > 50, reasons  # every reason was exercised


def test_the_turn_table_allows_a_turn_only_through_flyable_headings():
    from uuvplan.path.heading_lattice import HEADING_BINS, MAX_TURN, _turns_allowed

    rng = np.random.default_rng(11)
    nb = HEADING_BINS
    width = 2.0 * math.pi / nb
    # Cones of flyable headings (some wrapping through bin 0), all-flyable and none-flyable nodes.
    fly = np.zeros((60, nb), dtype=bool)
    for i in range(58):
        for _ in range(int(rng.integers(1, 4))):
            a, n = int(rng.integers(0, nb)), int(rng.integers(1, 30))
            fly[i, (a + np.arange(n)) % nb] = True
    fly[58] = True
    heads = np.sort(rng.uniform(-math.pi, math.pi, 32))
    got = _turns_allowed(fly, heads)
    bins = np.round(np.mod(heads, 2.0 * math.pi) / width).astype(int) % nb
    for a in range(32):
        for b in range(32):
            delta = math.remainder(heads[b] - heads[a], 2.0 * math.pi)
            steps = round(abs(delta) / width)
            swept = [(bins[a] + (s if delta >= 0 else -s)) % nb for s in range(steps + 1)] + [bins[b]]
            want = abs(delta) <= MAX_TURN + 1e-9 and fly[:, swept].all(axis=1)
            assert np.array_equal(got[:, a, b], np.broadcast_to(want, (60,))), (a, b)
    assert got[58].sum() > 32 and not got[59].any()
