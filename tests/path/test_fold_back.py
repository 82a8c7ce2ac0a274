"""A plan that folds back at its start turns round on an arc first (``de_path``).

MC run 12 (seed 1, 20-50 stations) left station 14 at t = 2,782 s: the goal lay ahead of the
vehicle, but the water route went back round a coast, and every DE plan turned 150 deg within
8 m of the start (2.5 rad/s against the 0.30 rad/s limit).  The turn-first arc was tried only
when the goal itself lay behind.  Now a plan that is not feasible and whose departure (four
turn radii out) lies more than 100 deg from the entry gets the arc towards that departure.
"""

from __future__ import annotations

import itertools

import numpy as np

import uuvplan.path.de_planner as dp
from uuvplan.path import LegProblem, evaluate_path
from uuvplan.path.maneuvers import turn_round_radius
from uuvplan.path.problem import Entry, VehicleLimits

NORTH = np.pi / 2


def _problem() -> LegProblem:
    return LegProblem(np.array([0.0, 0.0, 10.0]), np.array([0.0, 2000.0, 10.0]), speed=2.82,
                      limits=VehicleLimits(), entry=Entry(NORTH, NORTH))


def _fold() -> np.ndarray:
    """North 5 m, then straight back south and round to the goal in the north: a hairpin."""
    pts = [[0.0, 0.0], [0.0, 5.0], [3.0, 4.0], [4.0, -100.0], [300.0, -300.0], [300.0, 1800.0], [0.0, 2000.0]]
    out = [np.array(pts[0])]
    for a, b in itertools.pairwise(pts):
        a, b = np.array(a), np.array(b)
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / 5.0)))
        out += [a + (b - a) * k / n for k in range(1, n + 1)]
    xy = np.array(out)
    return np.column_stack([xy, np.full(len(xy), 10.0)])


def test_the_departure_is_read_beyond_the_fold():
    problem = _problem()
    bearing = dp._departure_bearing(problem, _fold())
    assert bearing is not None
    reach = dp.DEPARTURE_RADII * turn_round_radius(problem.limits)
    assert reach > 10.0  # beyond the 5 m stub north
    assert dp._turn_from_entry(problem, bearing) > dp.TURN_FIRST_ANGLE  # it heads south
    assert dp._turn_to_goal(problem) == 0.0  # while the goal lies dead ahead


def test_an_infeasible_fold_gets_the_turn_first_arc_towards_its_departure(monkeypatch):
    problem = _problem()
    folded = evaluate_path(problem, _fold(), method="de")
    assert not folded.feasible
    asked = []

    def turn_first(prob, rng, params, warm, bearing=None):
        asked.append(bearing)
        return evaluate_path(prob, np.array([[0.0, 0.0, 10.0], [0.0, 1000.0, 10.0], [0.0, 2000.0, 10.0]]),
                             method="de")

    monkeypatch.setattr(dp, "_de_path", lambda *args: folded)
    monkeypatch.setattr(dp, "_turn_first", turn_first)
    out = dp.de_path(problem, np.random.default_rng(0))
    assert len(asked) == 1 and asked[0] is not None
    assert abs(abs(asked[0]) - np.pi / 2) < np.radians(60)  # roughly south, not the goal's north
    assert out.feasible  # the better of the two is returned


def test_a_feasible_plan_or_one_from_rest_is_left_alone(monkeypatch):
    problem = _problem()
    calls = []
    monkeypatch.setattr(dp, "_turn_first", lambda *a, **k: calls.append(1))
    straight = evaluate_path(problem, np.array([[0.0, 0.0, 10.0], [0.0, 2000.0, 10.0]]), method="de")
    monkeypatch.setattr(dp, "_de_path", lambda *args: straight)
    assert dp.de_path(problem, np.random.default_rng(0)) is straight
    from dataclasses import replace

    folded_rest = replace(problem, entry=None)
    monkeypatch.setattr(dp, "_de_path", lambda *args: evaluate_path(folded_rest, _fold(), method="de"))
    dp.de_path(folded_rest, np.random.default_rng(0))
    assert calls == []
