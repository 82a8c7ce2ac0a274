"""The ``flyable`` leg-time estimate against closed-form references.

In a uniform current ``c`` a track-frame vehicle flying a straight track of
unit direction ``t`` keeps its hull on the track, so the current's cross
component ``c_perp`` is its sway and its ground speed is
``c_par + sqrt(V^2 - c_perp^2)`` (through-water speed ``V``): the time of a
straight leg of length ``L`` is ``L`` over that.  Where ``|c_perp| > sway_max``
the track is closed, and a target outside both cones of holdable headings
(around the current and against it) is out of reach in open water: a path of
holdable headings of one cone moves only within that cone (it is convex), and
turning from one cone into the other sweeps a heading the vehicle cannot hold.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uuvplan.env.currents import UniformCurrent
from uuvplan.env.landmask import LandMask
from uuvplan.mission.estimates import UNHOLDABLE_FACTOR, land_times, leg_time_matrix
from uuvplan.mission.flyable import flyable_times
from uuvplan.path.kinematics import VehicleLimits

SPEED = 2.0
LIMITS = VehicleLimits(surge_max=SPEED, sway_max=0.5, body_frame="track")
SEA = LandMask.all_water((-6000.0, -6000.0, 6000.0, 6000.0), shape=(240, 240))


def _targets(bearings_deg: list[float], radius: float = 4000.0) -> np.ndarray:
    pts = [[0.0, 0.0, 0.0]]
    pts += [[radius * math.cos(math.radians(b)), radius * math.sin(math.radians(b)), 0.0] for b in bearings_deg]
    return np.asarray(pts)


def _straight_time(length: float, bearing: float, c: tuple[float, float]) -> float:
    t = np.array([math.cos(bearing), math.sin(bearing)])
    par = float(np.dot(c, t))
    perp = float(c[1] * t[0] - c[0] * t[1])
    return length / (par + math.sqrt(SPEED**2 - perp**2))


def test_still_water_is_the_land_estimate() -> None:
    pts = _targets([0.0, 70.0, 200.0])
    still = flyable_times(pts, SPEED, SEA, UniformCurrent(0.0, 0.0), 0.0, LIMITS)
    np.testing.assert_allclose(still, land_times(pts, SPEED, SEA), rtol=1e-9)


def test_weak_current_times_match_the_closed_form() -> None:
    c = (0.3, -0.2)  # below the sway limit: every heading is holdable
    pts = _targets([0.0, 45.0, 135.0, 260.0])
    est = flyable_times(pts, SPEED, SEA, UniformCurrent(*c), 0.0, LIMITS)
    for j in range(1, len(pts)):
        for i, k in ((0, j), (j, 0)):
            d = pts[k, :2] - pts[i, :2]
            want = _straight_time(float(np.hypot(*d)), math.atan2(d[1], d[0]), c)
            assert est[i, k] == pytest.approx(want, rel=1e-9)


def test_a_strong_cross_current_closes_what_lies_outside_both_cones() -> None:
    # 0.8 m/s east, sway limit 0.5: holdable tracks lie within asin(0.5 / 0.8) = 38.7 deg of
    # east (with the current) or of west (against it).
    c = (0.8, 0.0)
    bearings = [30.0, 60.0, 90.0, 150.0, 200.0, 270.0]
    pts = _targets(bearings)
    est = flyable_times(pts, SPEED, SEA, UniformCurrent(*c), 0.0, LIMITS)
    land = land_times(pts, SPEED, SEA)
    for j, b in enumerate(bearings, start=1):
        inside = min(abs(b - 0.0), abs(b - 180.0), abs(b - 360.0)) < math.degrees(math.asin(0.5 / 0.8))
        if inside:
            assert est[0, j] == pytest.approx(_straight_time(4000.0, math.radians(b), c), rel=1e-9)
        else:
            # No route at all: the land estimate times the penalty (the current may change).
            assert est[0, j] == pytest.approx(land[0, j] * UNHOLDABLE_FACTOR, rel=1e-9)


def test_a_crab_frame_vehicle_reaches_every_bearing() -> None:
    crab = VehicleLimits(surge_max=SPEED, sway_max=0.5, body_frame="crab")
    pts = _targets([60.0, 90.0, 270.0])
    est = flyable_times(pts, SPEED, SEA, UniformCurrent(0.8, 0.0), 0.0, crab)
    land = land_times(pts, SPEED, SEA)
    assert np.all(est[0, 1:] < land[0, 1:] * UNHOLDABLE_FACTOR)


def test_the_estimate_goes_around_land_and_is_selected_by_name() -> None:
    island = LandMask.from_polygons([np.array([[-500.0, -1500.0], [500.0, -1500.0], [500.0, 1500.0],
                                               [-500.0, 1500.0]])], SEA.bounds, shape=(240, 240))
    pts = np.array([[-2500.0, 0.0, 0.0], [2500.0, 0.0, 0.0]])
    est = leg_time_matrix("flyable", pts, SPEED, land=island, current=UniformCurrent(0.0, 0.0), limits=LIMITS)
    straight = 5000.0 / SPEED
    # Around the island: longer than the straight line, at most the coarse graph's detour.
    assert straight * 1.05 < est[0, 1] < land_times(pts, SPEED, island)[0, 1] * 1.1


def test_a_channel_narrower_than_the_graph_keeps_the_land_estimate() -> None:
    # Two basins joined by a 60 m channel: the 200 m graph cannot pass it, the land estimate's
    # finer graphs can.  The current is not what closes the pair, so it is not penalised.
    wall = [np.array([[-100.0, -6000.0], [100.0, -6000.0], [100.0, -30.0], [-100.0, -30.0]]),
            np.array([[-100.0, 30.0], [100.0, 30.0], [100.0, 6000.0], [-100.0, 6000.0]])]
    land = LandMask.from_polygons(wall, SEA.bounds, shape=(1200, 1200))
    pts = np.array([[-2000.0, 1500.0, 0.0], [2000.0, 1500.0, 0.0]])
    est = flyable_times(pts, SPEED, land, UniformCurrent(0.0, 0.0), 0.0, LIMITS)
    want = land_times(pts, SPEED, land)
    assert np.isfinite(want[0, 1])
    np.testing.assert_allclose(est, want, rtol=1e-12)


def test_a_wide_area_gets_a_coarser_graph_of_bounded_size() -> None:
    from uuvplan.mission.flyable import FLOW_GRID, flow_resolution

    # The default 10 km area: the default spacing; 12 km: 50 nodes a side.
    assert flow_resolution(LandMask.all_water((0.0, 0.0, 10000.0, 10000.0), shape=(100, 100))) == FLOW_GRID
    assert flow_resolution(SEA) == 240.0
    wide = LandMask.all_water((0.0, 0.0, 70000.0, 50000.0), shape=(700, 500))
    assert flow_resolution(wide) == 1400.0
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(0, 70000, 300), rng.uniform(0, 50000, 300), np.zeros(300)])
    est = leg_time_matrix("flyable", pts, SPEED, land=wide, current=UniformCurrent(0.3, 0.0), limits=LIMITS)
    # Open water, a current within the sway limit: never faster than the straight line with the
    # whole current behind, never slower than the coarse graph's detour against it.
    straight = np.hypot(*(pts[:, None, :2] - pts[None, :, :2]).transpose(2, 0, 1))
    off = ~np.eye(300, dtype=bool)
    assert np.all(est[off] >= straight[off] / (SPEED + 0.3) * (1 - 1e-9))
    assert np.all(est[off] <= straight[off] / (SPEED - 0.3) * 1.03 + 2 * 1400.0 / (SPEED - 0.3))
