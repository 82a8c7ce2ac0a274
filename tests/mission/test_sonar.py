"""The sonar between checks: an obstacle that appears close ahead, nearer than one check
interval of travel, is avoided (``MissionOptions.sonar_interval``).

The flown trajectory is judged by its own geometry: it is resampled every metre (straight
lines between the recorded samples) and its distance to the true circle is taken after the
obstacle appeared; nothing of the loop's own collision records is used.  With the scans off
(the paper's loop, checks every 120 s) the same obstacle is hit, so the scenario is one the
regular checks alone miss.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from uuvplan.errors import ScenarioError
from uuvplan.mission import Mission, MissionOptions
from uuvplan.scenario import build_world


def _closest_approach(trajectory, x: float, y: float, t_from: float) -> float:
    """Least distance [m] of the flown polyline from ``(x, y)`` after ``t_from`` (1 m resampling)."""
    traj = np.asarray(trajectory, dtype=float)
    best = np.inf
    for a, b in itertools.pairwise(traj):
        if b[0] < t_from:
            continue
        n = max(int(np.ceil(np.hypot(b[1] - a[1], b[2] - a[2]))), 1)
        s = np.linspace(0.0, 1.0, n + 1)
        px, py = a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2])
        best = min(best, float(np.min(np.hypot(px - x, py - y))))
    return best


@pytest.fixture(scope="module")
def close_ahead():
    """Seed 1 of the small scenario and an 80 m obstacle 200 m ahead on its second leg."""
    from tests.mission.conftest import FAST, _small_scenario, load_fault_benchmark

    scenario = _small_scenario()
    world = build_world(scenario, np.random.default_rng(1))
    clean = Mission(scenario, 1, options=FAST, world=world).run()
    leg = clean.legs[1]
    plan = next(p for p in clean.local_plans if p.leg == leg.index)
    pts, times = np.asarray(plan.points, dtype=float), np.asarray(plan.times, dtype=float)
    t_spawn = leg.t_start + 0.3 * (leg.t_end - leg.t_start)
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts[:, :2], axis=0).T))])
    at = float(np.interp(t_spawn, times, along)) + 200.0
    assert at < 0.8 * along[-1], "the test leg is too short for its obstacle"
    x, y = float(np.interp(at, along, pts[:, 0])), float(np.interp(at, along, pts[:, 1]))
    popup = load_fault_benchmark().PopUpObstacle(x, y, 80.0, t_spawn)  # the fault benchmark's
    return scenario, dataclasses.replace(world, moving_obstacles=popup), popup, FAST


def test_the_sonar_avoids_an_obstacle_close_ahead(close_ahead):
    scenario, world, popup, fast = close_ahead
    result = Mission(scenario, 1, options=fast, world=world).run()
    gap = _closest_approach(result.trajectory, popup.x, popup.y, popup.t_spawn)
    assert gap >= popup.radius, f"flown {popup.radius - gap:.1f} m into the obstacle"
    assert result.success, result.verdict
    refine = [e for e in result.events if e["event"] == "refine" and e.get("reason") == "obstacle"]
    assert refine and refine[0]["t"] < popup.t_spawn + 2 * fast.sonar_interval


def test_the_checks_alone_fly_into_it(close_ahead):
    scenario, world, popup, fast = close_ahead
    result = Mission(scenario, 1, options=fast.replace(sonar_interval=float("inf")), world=world).run()
    assert _closest_approach(result.trajectory, popup.x, popup.y, popup.t_spawn) < popup.radius
    assert not result.success  # and the verdict says so


def test_sonar_interval_is_validated():
    with pytest.raises(ScenarioError, match="sonar_interval"):
        MissionOptions(sonar_interval=0.0)
    assert MissionOptions(sonar_interval=float("inf")).sonar_interval == float("inf")
