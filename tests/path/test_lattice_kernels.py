"""The lattices' compiled edge and turn passes against the numpy motion model
(:func:`~uuvplan.path.kinematics.segment_motion`) and the rules written out: the heading
lattice's edge table and turn table, the graph planner's steady edge costs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uuvplan.path import LegProblem
from uuvplan.path.graph_planner import GraphParams
from uuvplan.path.problem import VehicleLimits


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


@pytest.mark.parametrize("hard", [False, True])
def test_the_graph_planners_compiled_edge_costs_are_segment_motions(hard):
    # The steady (frozen) leg's edge weights of the positional lattice against segment_motion
    # on the same edges, with the weight rule written out: duration plus ten times the
    # time-weighted relative excess over the sway and surge limits.
    from uuvplan.env.currents import VortexField
    from uuvplan.path.graph_planner import (
        _edge_geometry,
        _edge_weights,
        _Lattice,
        neighbour_offsets,
    )
    from uuvplan.path.kinematics import segment_motion

    bounds = (-800.0, -1500.0, 3200.0, 1500.0)
    field = VortexField.random(np.random.default_rng(4), bounds, 5, peak_speed=(0.4, 1.0)).at_time(900.0)
    problem = LegProblem([0.0, 0.0, 0.0], [2500.0, -200.0, 0.0], current=field, bounds=bounds,
                         limits=VehicleLimits(), speed=2.0, t0=900.0)
    lat = _Lattice(problem, GraphParams(spacing=80.0, radius=3, n_sub=4), 1.0)
    ia, ic = np.divmod(np.arange(lat.na * lat.nc), lat.nc)
    lim = problem.limits
    kept = refused = 0
    for di, dj in neighbour_offsets(3):
        ja, jc = ia + di, ic + dj
        valid = (ja >= 0) & (ja < lat.na) & (jc >= 0) & (jc < lat.nc)
        src = np.flatnonzero(valid)
        dst = ja[src] * lat.nc + jc[src]
        w, dur = _edge_weights(problem, lat, src, dst, 900.0, 4, hard)
        pts = _edge_geometry(lat, src, dst, 4)
        m = segment_motion(pts, 900.0, problem.speed, field, lim)
        ex = np.maximum(np.abs(m.sway) - lim.sway_max, 0.0) / lim.sway_max
        ex += np.maximum(m.surge - lim.surge_max - 1e-9, 0.0) / lim.surge_max
        want = m.dt.sum(axis=1) + 10.0 * (ex * m.dt).sum(axis=1)
        gone = ~m.feasible.all(axis=1) | (hard & (ex > 0).any(axis=1))
        x0, y0, x1, y1 = bounds
        gone |= ((pts[..., 0] < x0) | (pts[..., 0] > x1) | (pts[..., 1] < y0) | (pts[..., 1] > y1)).any(axis=1)
        assert np.array_equal(np.isinf(w), gone)
        np.testing.assert_allclose(w[~gone], want[~gone], rtol=1e-12)
        np.testing.assert_allclose(dur, m.dt.sum(axis=1), rtol=1e-12)
        kept += int((~gone).sum())
        refused += int(gone.sum())
    assert kept > 1000 and refused > 100
