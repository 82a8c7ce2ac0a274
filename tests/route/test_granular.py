"""The granular neighbourhood of the route local search (large instances)."""

from __future__ import annotations

import numpy as np

from uuvplan.route import RouteProblem, plan_route
from uuvplan.route.local_search import near_matrix


def test_near_matrix_is_the_symmetric_k_nearest() -> None:
    rng = np.random.default_rng(4)
    pos = rng.uniform(0, 1000, (300, 2))
    tt = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    near = near_matrix(tt, k=10, full_up_to=0)
    ref = np.zeros_like(near)
    for i in range(300):  # an independent reference: sort each row
        ref[i, np.argsort(tt[i], kind="stable")[:11]] = True
    assert np.array_equal(near, ref | ref.T)
    assert near_matrix(tt[:50, :50]).all()  # small instances: every pair


def test_large_instance_route_is_valid_and_beats_greedy() -> None:
    rng = np.random.default_rng(9)
    n = 140
    pos = rng.uniform(0, 10_000, (n, 2))
    vals = rng.integers(1, 10, n).astype(float)
    p = RouteProblem.from_positions(pos, vals, 2.82, 0, n - 1, 7_000.0)
    from uuvplan.route.de_planner import DELSParams

    r = plan_route(p, "de-ls", np.random.default_rng(1), DELSParams(kicks=20, stall=10))
    assert r.feasible and p.check_route(r.route) is None
    # greedy by value per detour, an independent lower bound of what a search should reach
    route, t = [0, n - 1], p.travel_time[0, n - 1]
    left = set(range(1, n - 1))
    while True:
        best = None
        for c in left:
            for k in range(len(route) - 1):
                a, b = route[k], route[k + 1]
                d = p.travel_time[a, c] + p.travel_time[c, b] - p.travel_time[a, b]
                if t + d <= p.budget and (best is None or vals[c] / max(d, 1e-9) > best[0]):
                    best = (vals[c] / max(d, 1e-9), c, k, d)
        if best is None:
            break
        _, c, k, d = best
        route.insert(k + 1, c)
        left.discard(c)
        t += d
    assert r.value >= p.route_value(route)
