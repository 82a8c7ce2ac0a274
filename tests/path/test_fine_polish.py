"""The last polish of ``de`` on the final samples (``de_planner._de_path``).

DE samples the spline every ``min(50 m, D / 60)``; the returned path is sampled every 10 m and
checked strictly.  A tight turn at the start or the end can then show a small yaw-rate excess
that the coarse samples smoothed over, and the station was left for it.  Monte Carlo run 17
(seed 1, 20-50 stations) left station 6 at t = 10,838 s so: the mission's own DE plan was
flyable in 3 of 8 seeds before this polish, in 8 of 8 with it (the slow test below).
"""

from __future__ import annotations

import numpy as np
import pytest

from uuvplan.path import LegProblem, evaluate_path
from uuvplan.path.de_planner import MARGINAL, _marginal
from uuvplan.path.problem import VehicleLimits


def _result(penalties: dict[str, float], feasible: bool = False):
    problem = LegProblem(np.array([0.0, 0.0, 0.0]), np.array([1000.0, 0.0, 0.0]), limits=VehicleLimits())
    r = evaluate_path(problem, np.array([[0.0, 0.0, 0.0], [1000.0, 0.0, 0.0]]), method="de")
    r.penalties = {**{k: 0.0 for k in r.penalties}, **penalties}
    r.feasible = feasible
    return r


def test_only_a_small_kinematic_excess_is_marginal():
    assert _marginal(_result({"yaw_rate": 0.001}))
    assert _marginal(_result({"sway": 0.01, "yaw_rate": 0.001}))
    assert not _marginal(_result({"yaw_rate": 2 * MARGINAL["yaw_rate"]}))
    for hard in ("land", "obstacle", "infeasible", "exit"):
        assert not _marginal(_result({"yaw_rate": 0.001, hard: 0.1}))
    assert not _marginal(_result({}, feasible=True))


@pytest.mark.slow
def test_the_left_station_of_monte_carlo_run_17_is_flyable_from_the_mission_s_own_de():
    # The leg as the vehicle knew it then, rebuilt from the run's world (not flown again: today's
    # mission visits the station on another way): where it was, the segment it flew, station 6.
    from uuvplan.experiments.protocols import experiment_params, montecarlo_mission
    from uuvplan.experiments.specs import run_spec
    from uuvplan.mission.options import MissionOptions
    from uuvplan.mission.planners import path_params
    from uuvplan.mission.safety import LegSafety, flyable
    from uuvplan.mission.state import EventLog
    from uuvplan.path import plan_path
    from uuvplan.path.maneuvers import turn_round_radius
    from uuvplan.path.problem import Entry

    params = {**experiment_params(), "stations": [20, 50]}
    mission, _, _ = montecarlo_mission(run_spec(16, 1, params))
    t = 10837.5027720972
    pos = np.array([325.38936496698176, 9990.913237354553, 530.7931004227338])
    snap = mission.world.snapshot(t, pos)
    limits = mission.vehicle.limits
    leg = LegProblem(start=pos, goal=np.asarray(snap.positions, dtype=float)[5].copy(), t0=t,
                     speed=float(mission.vehicle.speed), current=snap.current, land=snap.land,
                     obstacles=snap.obstacles, limits=limits, bounds=tuple(snap.land.bounds),
                     entry=Entry(2.4549441396091956, 2.4549441396091956, 0.0, 31.0432523959862),
                     depth_limit=snap.depth_limit, exit_radius=turn_round_radius(limits))
    safety = LegSafety(MissionOptions(), limits, None, EventLog())
    ok = 0
    for seed in range(8):
        plan = plan_path(leg, method="de", rng=np.random.default_rng(seed), params=path_params("de", {}))
        ok += bool(flyable(plan) and safety.is_safe(plan, leg))
    assert ok >= 7
