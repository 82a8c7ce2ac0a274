"""The flyable re-plan's search in the leg frozen at its start (``LegSafety._frozen_de``).

Strong-current seed 1 left station 7 at t = 6,652 s: DE in the time-varying leg settled on a
slow path (491 s) whose arrival a moving obstacle covers, while a 382 s path that arrives first
exists.  DE in the leg frozen at its start found it in every one of six seeds; the slow test in
``test_left_stations.py`` flies that mission against the independent reachability search.  Here:
the candidate is planned in the frozen leg but judged in the real one, and it wins only there.
"""

from __future__ import annotations

import numpy as np
import pytest

import uuvplan.mission.safety as safety
from uuvplan.env.currents import CurrentField
from uuvplan.mission.options import MissionOptions
from uuvplan.mission.safety import LegSafety, flyable, frozen_leg
from uuvplan.mission.state import EventLog
from uuvplan.path import LegProblem, evaluate_path
from uuvplan.path.evaluate import resample
from uuvplan.path.problem import VehicleLimits


class Drifting(CurrentField):
    """A uniform current whose speed grows with time: frozen at ``t0`` it is not the real one."""

    def velocity(self, t, x, y):
        t, x, y = np.broadcast_arrays(np.asarray(t, dtype=float), np.asarray(x, dtype=float),
                                      np.asarray(y, dtype=float))
        grow = 1.0 + 0.2 * t / 1000.0
        return 0.3 * grow, 0.1 * grow


#: Sharp corners sampled every 10 m: far above the yaw-rate limit.
ZIGZAG = resample(np.array([[0.0, 0.0, 10.0], [1500.0, 900.0, 10.0], [1520.0, -700.0, 10.0],
                            [3000.0, 400.0, 10.0]]), 10.0)


def _problem() -> LegProblem:
    return LegProblem(np.array([0.0, 0.0, 10.0]), np.array([3000.0, 400.0, 10.0]), t0=0.0, speed=2.82,
                      current=Drifting(), limits=VehicleLimits())


def test_the_frozen_candidate_is_judged_in_the_real_leg():
    problem = _problem()
    layer = LegSafety(MissionOptions(), VehicleLimits(), None, EventLog())
    lattice = safety.graph_reference(problem, None)
    plan = layer._frozen_de(problem, lattice, np.random.default_rng(1))
    assert plan is not None and plan.method == "de-frozen"
    again = evaluate_path(problem, plan.points, method="check")
    np.testing.assert_array_equal(plan.times, again.times)  # the real current's times, not the frozen one's
    frozen_times = evaluate_path(frozen_leg(problem), plan.points, method="check").times
    assert not np.array_equal(plan.times, frozen_times)


def test_a_flyable_frozen_plan_is_flown_when_the_real_leg_search_finds_none(monkeypatch):
    problem = _problem()
    events = EventLog()
    layer = LegSafety(MissionOptions(), VehicleLimits(), None, events)
    real_plan = safety.plan_path
    bad = evaluate_path(problem, ZIGZAG, method="de")
    assert not flyable(bad)

    def planner(leg, *args, **kwargs):
        if leg.current is problem.current and kwargs.get("method") == "de":
            # The rugged time-varying landscape: the search returns a plan outside the limits.
            return bad
        return real_plan(leg, *args, **kwargs)

    monkeypatch.setattr(safety, "plan_path", planner)
    # the positional lattice's route is no better here: only the frozen search can mend it
    monkeypatch.setattr(safety, "graph_reference", lambda leg, sweep, params=None: bad)
    best = layer.flyable_path(problem, bad, np.random.default_rng(2), leg=0)
    assert best.method == "de-frozen"
    assert flyable(best) and layer.is_safe(best, problem)
    assert events[-1]["event"] == "unflyable-plan" and events[-1]["resolved"] is True


@pytest.mark.parametrize("local_method", ["graph"])
def test_another_local_planner_gets_no_frozen_de(monkeypatch, local_method):
    called = []
    monkeypatch.setattr(LegSafety, "_frozen_de", lambda self, *a: called.append(a) or None)
    problem = _problem()
    layer = LegSafety(MissionOptions(local_method=local_method), VehicleLimits(), None, EventLog())
    layer.flyable_path(problem, evaluate_path(problem, ZIGZAG, method="graph"), np.random.default_rng(2), leg=0)
    assert called == []


def test_no_frozen_search_where_the_lattice_route_breaks_the_sway_limit_in_the_real_leg(monkeypatch):
    # The current then changes faster than the frozen leg assumes: a plan from it would not
    # hold either (none did in 61 such searches), and the search costs strong-current missions.
    import dataclasses

    called = []
    monkeypatch.setattr(LegSafety, "_frozen_de", lambda self, *a: called.append(a) or None)
    problem = _problem()
    bad = evaluate_path(problem, ZIGZAG, method="de")
    swaying = dataclasses.replace(bad, penalties={**bad.penalties, "sway": 0.01})
    monkeypatch.setattr(safety, "graph_reference", lambda leg, sweep, params=None: swaying)
    layer = LegSafety(MissionOptions(), VehicleLimits(), None, EventLog())
    layer.flyable_path(problem, bad, np.random.default_rng(2), leg=0)
    assert called == []
