"""Table-driven tests of the mission's pure pieces: leg-time model, re-plan triggers,
safety checks and the typed outcomes.  Expected values are worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uuvplan.env.obstacles import NO_OBSTACLES, ObstacleField, ObstacleUnion, StaticCircles
from uuvplan.mission.legtime import (
    MAX_LEG_TIME_FACTOR,
    corrected,
    goal_ratio_from,
    home_check_due,
    learned_factor,
)
from uuvplan.mission.options import MissionOptions
from uuvplan.mission.result import LegOutcome
from uuvplan.mission.safety import flyable, limit_excess, near_contact, on_land
from uuvplan.mission.state import EventKind, EventLog, FollowOutcome
from uuvplan.mission.triggers import (
    PathReview,
    RouteReview,
    goal_in_danger,
    leg_replan_reason,
    refine_reason,
    route_replan_reason,
)

OPTIONS = MissionOptions()


# ---------------------------------------------------------------------- leg-time model
@pytest.mark.parametrize(
    ("ratios", "quantile", "learn", "expected"),
    [
        ([], 0.75, True, 1.0),  # nothing flown yet
        ([2.0], 0.75, True, 1.5),  # quantile of [1, 1, 2] at 0.75: 1 + 0.5 * (2 - 1)
        ([2.0], 0.5, True, 1.0),  # the median of [1, 1, 2]
        ([1.2, 1.4], 0.5, True, 1.1),  # the median of [1, 1, 1.2, 1.4]: (1 + 1.2) / 2
        ([0.5, 0.6], 0.75, True, 1.0),  # faster than estimated: never below 1
        ([3.0, 3.0, 3.0], 0.75, True, MAX_LEG_TIME_FACTOR),  # capped
        ([2.0], 0.75, False, 1.0),  # learning off
    ],
)
def test_learned_factor(ratios, quantile, learn, expected):
    assert learned_factor(ratios, quantile, learn) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    ("home", "estimate", "expected"),
    [(1200.0, 1000.0, 1.2), (500.0, 1000.0, 1.0), (5000.0, 1000.0, MAX_LEG_TIME_FACTOR), (math.inf, 1000.0, None)],
)
def test_goal_ratio_from(home, estimate, expected):
    got = goal_ratio_from(home, estimate)
    assert got == (None if expected is None else pytest.approx(expected))


@pytest.mark.parametrize(
    ("remaining", "estimate", "factor", "due"),
    [(3000.0, 1000.0, 3.0, True), (3000.1, 1000.0, 3.0, False), (100.0, 0.0, 3.0, False), (10.0, 1000.0, 1.0, True)],
)
def test_home_check_due(remaining, estimate, factor, due):
    assert home_check_due(remaining, estimate, factor) is due


def test_corrected_scales_all_legs_and_the_goal_column():
    travel = np.array([[0.0, 10.0, 20.0], [10.0, 0.0, 30.0], [20.0, 30.0, 0.0]])
    got = corrected(travel, 1.5, goal_index=2, goal_ratio=1.2)
    want = travel * 1.5
    want[:, 2] *= 1.2
    np.testing.assert_allclose(got, want)
    np.testing.assert_allclose(corrected(travel, 1.0, goal_index=2, goal_ratio=0.9), travel)  # ratio <= 1: none
    assert travel[0, 1] == 10.0  # the input is not modified


# ---------------------------------------------------------------------- route re-plans
@pytest.mark.parametrize(
    ("outcome", "actual", "expected", "reason"),
    [
        (LegOutcome.REACHED, 100.0, 100.0, None),
        (LegOutcome.REACHED, 100.0 * (1 + OPTIONS.late_tolerance) + 1.0, 100.0, "late-leg"),
        (LegOutcome.REACHED, 100.0 * (1 + OPTIONS.late_tolerance), 100.0, None),  # at the tolerance: on time
        (LegOutcome.ABORT_FOR_GOAL, 50.0, 100.0, "safety"),
        (LegOutcome.TARGET_BLOCKED, 50.0, 100.0, "target-blocked"),
        (LegOutcome.NO_FLYABLE_PATH, 0.0, 100.0, "no-flyable-path"),
        (LegOutcome.MISSED, 100.0, 100.0, "missed-station"),
        (LegOutcome.TARGET_DIED, 10.0, 100.0, "missed-station"),
        (LegOutcome.ABANDONED, 900.0, 100.0, "missed-station"),
    ],
)
def test_leg_replan_reason(outcome, actual, expected, reason):
    assert leg_replan_reason(outcome, actual, expected, OPTIONS.late_tolerance) == reason


def _review(**changes):
    base = dict(route_time=5000.0, planned_time=5000.0, remaining_time=6000.0, reserve=360.0, stations_left=3,
                open_stations=False)
    base.update(changes)
    return RouteReview(**base)


@pytest.mark.parametrize(
    ("changes", "reason"),
    [
        ({}, None),
        ({"route_time": 5700.0, "planned_time": 5650.0}, "drift"),  # no longer fits 6000 - 360
        ({"route_time": 5000.0 * (1 + OPTIONS.drift_threshold) + 1, "remaining_time": 1e5}, "drift"),
        ({"route_time": 5000.0 * (1 - OPTIONS.drift_threshold) - 1, "remaining_time": 6000.0}, "drift"),
        ({"remaining_time": 20000.0}, None),  # spare time but no open station
        ({"remaining_time": 20000.0, "open_stations": True}, "spare-time"),
        ({"remaining_time": 20000.0, "open_stations": True, "stations_left": 0}, None),
    ],
)
def test_route_replan_reason(changes, reason):
    assert route_replan_reason(_review(**changes), OPTIONS) == reason


def test_spare_time_needs_more_than_the_fraction():
    remaining = 10000.0
    # spare = remaining - reserve - route; exactly the fraction is not enough
    route = remaining - 360.0 - OPTIONS.spare_time_fraction * remaining
    review = _review(route_time=route, planned_time=route, remaining_time=remaining, open_stations=True)
    assert route_replan_reason(review, OPTIONS) is None
    review = _review(route_time=route - 1.0, planned_time=route - 1.0, remaining_time=remaining, open_stations=True)
    assert route_replan_reason(review, OPTIONS) == "spare-time"


@pytest.mark.parametrize(
    ("rest", "onward", "remaining", "reserve", "danger"),
    [(1000.0, 1000.0, 2400.0, 360.0, False), (1000.0, 1100.0, 2400.0, 360.0, True), (0.0, 0.0, 100.0, 360.0, True)],
)
def test_goal_in_danger(rest, onward, remaining, reserve, danger):
    assert goal_in_danger(rest, onward, remaining, reserve) is danger


# ---------------------------------------------------------------------- path refinements
def _path_review(**changes):
    base = dict(near_contact=False, target_offset=0.0, remaining_length=1000.0, holdable=True,
                limit_broken=False, planned_time=500.0, predicted_time=500.0)
    base.update(changes)
    return PathReview(**base)


@pytest.mark.parametrize(
    ("changes", "reason"),
    [
        ({}, None),
        ({"near_contact": True, "holdable": False, "target_offset": 1e4}, FollowOutcome.OBSTACLE),  # first
        ({"target_offset": 1e4, "holdable": False}, FollowOutcome.TARGET_MOVED),
        ({"target_offset": 49.0}, None),  # inside the capture radius of 50 m
        ({"holdable": False, "limit_broken": True}, FollowOutcome.CURRENT),
        ({"limit_broken": True}, FollowOutcome.LIMIT),
        ({"predicted_time": 500.0 * (1 + OPTIONS.current_change_threshold) + 1}, FollowOutcome.CURRENT),
        ({"predicted_time": 500.0 * (1 + OPTIONS.current_change_threshold) - 1}, None),
        ({"planned_time": 0.0, "predicted_time": 100.0}, None),
    ],
)
def test_refine_reason(changes, reason):
    assert refine_reason(_path_review(**changes), OPTIONS, capture_radius=50.0) == reason


def test_target_moved_scales_with_the_rest_of_the_leg():
    far = OPTIONS.target_move_fraction * 10000.0
    assert refine_reason(_path_review(remaining_length=10000.0, target_offset=far - 1), OPTIONS, 50.0) is None
    assert refine_reason(_path_review(remaining_length=10000.0, target_offset=far + 1), OPTIONS, 50.0) == (
        FollowOutcome.TARGET_MOVED)


# ---------------------------------------------------------------------- safety
LINE = np.column_stack([np.linspace(0.0, 2000.0, 201), np.zeros(201), np.full(201, 10.0)])
TIMES = np.linspace(0.0, 1000.0, 201)  # 2 m/s


@pytest.mark.parametrize(
    ("circle", "horizon", "zone", "contact"),
    [
        ((1000.0, 0.0, 100.0), 1e4, 0.0, True),  # on the path, within the horizon
        ((1000.0, 300.0, 100.0), 1e4, 0.0, False),  # 200 m clear of the path
        ((1000.0, 0.0, 100.0), 400.0, 0.0, False),  # reached at t = 450 s, beyond a 400 s look-ahead
        ((1950.0, 0.0, 100.0), 1e4, 0.0, False),  # covers the end: ignored out to its diameter
        ((1500.0, 0.0, 100.0), 1e4, 600.0, False),  # inside the goal zone
        ((1500.0, 0.0, 100.0), 1e4, 300.0, True),  # outside the goal zone
    ],
)
def test_near_contact(circle, horizon, zone, contact):
    obstacles = StaticCircles([circle[0]], [circle[1]], [circle[2]])
    assert near_contact(obstacles, LINE, TIMES, 0.0, zone, horizon) is contact


def test_a_covering_obstacle_hides_only_its_own_contacts():
    """Strong-current seed 9 flew 460 s through a charted obstacle: a moving obstacle's
    far-future circle covered the target and its allowance hid every other contact."""
    charted = StaticCircles([1000.0], [0.0], [100.0])  # on the path at t = 500 s
    at_target = StaticCircles([1950.0], [0.0], [5000.0])  # covers the end (and everything)
    both = ObstacleUnion((charted, at_target))
    clear_of_charted = LINE[np.abs(LINE[:, 0] - 1000.0) > 150.0]
    times = TIMES[np.abs(LINE[:, 0] - 1000.0) > 150.0]
    assert near_contact(both, LINE, TIMES, 0.0, 0.0, 1e4) is True
    assert near_contact(both, clear_of_charted, times, 0.0, 0.0, 1e4) is False


class _Growing(ObstacleField):
    """One circle at (50, 0) m whose radius grows by 1 m/s from 50 m (an ageing prediction)."""

    count = 1

    def circles(self, t):
        t = np.asarray(t, dtype=float)[..., None]
        return np.full(t.shape, 50.0), np.zeros(t.shape), 50.0 + t


def test_a_covering_allowance_needs_an_arrival_within_the_horizon():
    # The end (t = 5000 s) is covered only in a prediction far beyond the 600 s look-ahead:
    # a contact with that obstacle now, within the horizon, still counts.
    slow = TIMES * 5.0
    assert near_contact(_Growing(), LINE, slow, 0.0, 0.0, 600.0) is True
    assert near_contact(_Growing(), LINE, slow, 0.0, 0.0, 1e5) is False  # arrival in the horizon


def test_near_contact_without_obstacles():
    assert near_contact(NO_OBSTACLES, LINE, TIMES, 0.0, 0.0, 1e4) is False


class _Path:
    def __init__(self, penalties, times=(0.0, 1.0)):
        self.penalties = penalties
        self.times = np.asarray(times)


@pytest.mark.parametrize(
    ("penalties", "times", "fly", "land", "excess"),
    [
        ({}, (0.0, 1.0), True, False, 0.0),
        ({"obstacle": 5.0}, (0.0, 1.0), True, False, 0.0),  # obstacles are the safety logic's business
        ({"sway": 0.2, "yaw_rate": 0.1}, (0.0, 1.0), False, False, 0.3),
        ({"land": 1.0}, (0.0, 1.0), False, True, 0.0),
        ({}, (0.0, math.inf), False, True, 0.0),  # a track that cannot be held
    ],
)
def test_flyable_and_land(penalties, times, fly, land, excess):
    path = _Path(penalties, times)
    assert flyable(path) is fly
    assert on_land(path) is land
    assert limit_excess(path) == pytest.approx(excess)


# ---------------------------------------------------------------------- typed outcomes
def test_every_stopping_outcome_is_a_leg_outcome():
    for outcome in FollowOutcome:
        if outcome.refines or outcome in (FollowOutcome.ARRIVED, FollowOutcome.TARGET_DIED):
            continue
        assert LegOutcome(outcome.value).value == outcome.value
        assert EventKind(outcome.value).value == outcome.value  # and it is recorded as an event


def test_event_log_writes_plain_json():
    import json

    log = EventLog()
    log.add(EventKind.REFINE, 12.5, reason=FollowOutcome.OBSTACLE, station=3)
    assert json.loads(json.dumps(log)) == [{"t": 12.5, "event": "refine", "reason": "obstacle", "station": 3}]


class _OnwardTimes:
    """A leg-time model whose target -> goal estimate is set by the test; counts its calls."""

    factor = 1.0

    def __init__(self, onward: float) -> None:
        self.onward = onward
        self.calls = 0

    def leg_times(self, positions, snap, t, legs, goal_index):
        self.calls += 1
        return np.full(len(legs), self.onward)


def test_the_goal_danger_check_skips_the_estimate_only_far_from_the_threshold():
    from types import SimpleNamespace

    from uuvplan.mission.watch import ONWARD_MARGIN, ONWARD_SLACK, LegWatch

    times = _OnwardTimes(onward=1000.0)
    state = SimpleNamespace(t=0.0, remaining_time=10_000.0)
    watch = LegWatch(None, state, None, OPTIONS, None, times, 360.0, goal=1, target=0, capture_radius=50.0,
                     events=None)
    snap = SimpleNamespace(positions=np.zeros((2, 3)))
    path = SimpleNamespace(times=np.array([0.0, 500.0]))
    assert not watch._goal_in_danger(snap, path, 0) and times.calls == 1  # the first check estimates
    assert not watch._goal_in_danger(snap, path, 0) and times.calls == 1  # far from it: skipped
    # closer than the margin: estimated again, and a doubled estimate is seen at once
    state.remaining_time = 500.0 + ONWARD_MARGIN * 1000.0 + ONWARD_SLACK + 360.0 - 1.0
    times.onward = 2000.0
    assert not watch._goal_in_danger(snap, path, 0) and times.calls == 2
    state.remaining_time = 500.0 + 2000.0 + 360.0 - 1.0
    assert watch._goal_in_danger(snap, path, 0) and times.calls == 3
