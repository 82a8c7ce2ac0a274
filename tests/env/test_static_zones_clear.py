"""Random static no-go zones never cover the start or the goal (a mission that starts inside
one has no safe plan at all: Monte Carlo run 33 of seed 1 collided in its first 12 s).

Checked by the zones' own truth: their radius sampled every minute over the whole mission,
against the distance from the start and the goal.  The zones as drawn before they are kept
clear (the obstacle stream of :func:`build_world`, documented as its fourth) do cover them
for some seeds, so the check has something to find; a world whose zones stay away is the
one it always was.
"""

from __future__ import annotations

import numpy as np

from uuvplan.scenario import build as b
from uuvplan.scenario import build_world, default_scenario
from uuvplan.scenario.build import ZONE_ROOM


def _crowded():
    """Big zones in a small open sea."""
    return default_scenario().replace(
        area={"width": 3000.0, "height": 3000.0, "depth": 200.0, "nx": 150, "ny": 150},
        coast={"source": "open"},
        network={"n_stations": 6, "start": 1, "goal": 6},
        obstacles={"static_count": 4, "static_radius_min": 200.0, "static_radius_max": 290.0,
                   "moving_count": 0},
    )


def _closest(zones, ends, times) -> float:
    """Least gap [m] between the start/goal and any zone's true circle over ``times``."""
    cx, cy, r = zones.circles(times)
    return min(float((np.hypot(cx - x, cy - y) - r).min()) for x, y in ends)


def _as_drawn(scenario, seed):
    """The static zones of ``build_world(scenario, default_rng(seed))`` before they are kept clear."""
    r_coast, r_current, _, r_obstacles = np.random.default_rng(seed).spawn(4)
    land, anchor = b.build_land(scenario, r_coast)
    current = b.build_current(scenario, r_current, anchor)
    land = b._with_current_land(land, current)
    return b.build_obstacles(scenario, r_obstacles, land, current)[0]


def test_no_zone_ever_covers_the_start_or_the_goal():
    scenario = _crowded()
    times = np.arange(0.0, scenario.mission.time_budget + 60.0, 60.0)
    covered_before = 0
    for seed in range(12):
        world = build_world(scenario, np.random.default_rng(seed))
        net = world.network
        ends = np.asarray(net.anchors, dtype=float)[[net.start, net.goal], :2]
        gap = _closest(world.static_obstacles, ends, times)
        assert gap >= ZONE_ROOM - 1e-6, f"seed {seed}: a zone comes within {gap:.0f} m of the start or goal"
        covered_before += _closest(_as_drawn(scenario, seed), ends, times) < 0.0
    assert covered_before > 0, "no seed had a zone on the start or goal: the test shows nothing"


def test_worlds_without_such_a_zone_are_unchanged():
    scenario = default_scenario()
    for seed in range(5):
        world = build_world(scenario, np.random.default_rng(seed))
        drawn = _as_drawn(scenario, seed)
        net = world.network
        ends = np.asarray(net.anchors, dtype=float)[[net.start, net.goal], :2]
        far = all(float(np.min(np.hypot(drawn.x - x, drawn.y - y) - drawn.max_radius)) >= ZONE_ROOM
                  for x, y in ends)
        if far:
            assert np.array_equal(world.static_obstacles.x, drawn.x)
            assert np.array_equal(world.static_obstacles.y, drawn.y)
