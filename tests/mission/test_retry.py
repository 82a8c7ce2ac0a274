"""A station left for want of a flyable path (the current) is tried again after ``retry_after``."""

from __future__ import annotations

import dataclasses
import math

import pytest

from uuvplan.errors import ScenarioError
from uuvplan.mission import MissionOptions
from uuvplan.mission.loop import Mission
from uuvplan.mission.result import LegOutcome


@pytest.mark.parametrize("outcome", [LegOutcome.NO_FLYABLE_PATH, LegOutcome.ABANDONED])
def test_a_station_left_for_the_current_comes_back(small_scenario, fast, outcome):
    m = Mission(small_scenario(), 1, options=dataclasses.replace(fast, retry_after=900.0))
    st = m.state
    st.t = 1000.0
    target = 3
    m._leg_record(0, None, target, 1000.0, 50.0, 0, outcome)
    assert target not in st.missed
    snap = m.world.snapshot(st.t, st.position)
    assert target in m.base.excluded(snap, st.visited, st.missed, m._blocked, 1000.0 + 899.0)
    assert target not in m.base.excluded(snap, st.visited, st.missed, m._blocked, 1000.0 + 901.0)


def test_retry_after_inf_gives_the_station_up(small_scenario, fast):
    m = Mission(small_scenario(), 1, options=dataclasses.replace(fast, retry_after=math.inf))
    m.state.t = 1000.0
    m._leg_record(0, None, 3, 1000.0, 50.0, 0, LegOutcome.NO_FLYABLE_PATH)
    assert 3 in m.state.missed


def test_a_missed_station_stays_missed(small_scenario, fast):
    # the path ended outside the capture radius: not a current that will turn
    m = Mission(small_scenario(), 1, options=fast)
    m._leg_record(0, None, 3, 0.0, 50.0, 0, LegOutcome.MISSED)
    assert 3 in m.state.missed


@pytest.mark.parametrize("bad", [0.0, -5.0, float("nan")])
def test_retry_after_must_be_positive(bad):
    with pytest.raises(ScenarioError, match="retry_after"):
        MissionOptions(retry_after=bad)
