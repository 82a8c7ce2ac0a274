"""Every open station waits out a block: the vehicle holds station instead of flying home.

Strong-current seed 9 found no flyable way to any station from its start (the current was above
the sway limit across every track), left them all for ``retry_after`` seconds, and, with only the
goal left in the route, flew home at t = 902 s with 83 % of its battery unused.
"""

from __future__ import annotations

import dataclasses
import math

from uuvplan.mission import Mission


def _blocked_everywhere(small_scenario, fast, until: float) -> Mission:
    mission = Mission(small_scenario(), 2, options=fast)
    mission._global_plan("initial")
    open_stations = [s for s in range(mission.n) if s not in (mission.start, mission.goal)]
    mission._blocked = dict.fromkeys(open_stations, until)
    mission._global_plan("test: every station blocked")
    assert mission._plan is not None and mission._plan.remaining == [mission.goal]
    return mission


def test_the_vehicle_holds_until_the_first_block_ends(small_scenario, fast):
    mission = _blocked_everywhere(small_scenario, fast, until=900.0)
    leg = mission.step()
    waits = [e for e in mission.events if e.get("event") == "wait"]
    assert waits and all(e["reason"] == "blocked" for e in waits)
    # At most goal_wait (600 s) at a time, until the block ends; then a station is flown, not the goal.
    assert [round(e["duration"]) for e in waits] == [600, 300]
    assert leg is not None and leg.t_start == 900.0 and leg.to_station != mission.goal
    assert "held station 2 times (900 s)" in mission.result().summary()


def test_no_wait_the_battery_cannot_afford(small_scenario, fast):
    # Blocked until after the battery would be spent: home, as before.
    mission = _blocked_everywhere(small_scenario, fast, until=3600.0)
    leg = mission.step()
    assert not [e for e in mission.events if e.get("event") == "wait"]
    assert leg is not None and leg.to_station == mission.goal and math.isclose(leg.t_start, 0.0)


def _home_plans(mission, shut_now: bool):
    """Previews of the way home: shut after any wait; shut now too or open now."""
    real = mission.inner.preview

    def preview(st, leg, target, goal, snap, delay, entry):
        plan = real(st, leg, target, goal, snap, delay, entry)
        if target == mission.goal and (delay > 0 or shut_now):
            plan = dataclasses.replace(plan, penalties={**plan.penalties, "sway": 0.2})
        return plan

    mission.inner.preview = preview


def test_no_wait_that_would_shut_an_open_way_home(small_scenario, fast):
    mission = _blocked_everywhere(small_scenario, fast, until=900.0)
    _home_plans(mission, shut_now=False)
    leg = mission.step()
    assert not [e for e in mission.events if e.get("event") == "wait"]
    assert leg is not None and leg.to_station == mission.goal


def test_the_vehicle_waits_when_the_way_home_is_shut_now_too(small_scenario, fast):
    # Strong-current seed 1 (2026-12-24): every station blocked at t = 3,986 s and the way home
    # outside the sway limit now and after a wait; it flew home at once with 66 % of its battery
    # unused and three sway violations.  Waiting cannot shut a way that is shut already.
    mission = _blocked_everywhere(small_scenario, fast, until=900.0)
    _home_plans(mission, shut_now=True)
    mission.step()
    waits = [e for e in mission.events if e.get("event") == "wait"]
    assert waits and all(e["reason"] == "blocked" for e in waits)
