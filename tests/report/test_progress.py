"""Progress lines say where the vehicle is, not only which station a leg aimed at."""

from __future__ import annotations

import io
from types import SimpleNamespace

from uuvplan.report.progress import VehiclePlace, mission_progress_lines


def _p(t, visited, target, legs=1):
    return SimpleNamespace(t=t, remaining_time=14400.0 - t, budget=14400.0, legs_done=legs, visited=visited,
                           last_station=target)


def test_a_left_station_is_not_where_the_vehicle_is():
    place = VehiclePlace()
    assert place.update(_p(500.0, 2, 2)) == "at station 3"
    # abandoned before any time passed: still where it was
    assert place.update(_p(500.0, 2, 7)) == "station 8 not reached, still at station 3"
    # flown part of the way, then left
    assert place.update(_p(900.0, 2, 7)) == "station 8 not reached, between stations"
    assert place.update(_p(900.0, 2, 5)) == "station 6 not reached, still between stations"
    assert place.update(_p(1400.0, 3, 5)) == "at station 6"


def test_first_leg_left_at_the_start():
    assert VehiclePlace().update(_p(0.0, 1, 4)) == "station 5 not reached, still at the start"


def test_progress_lines_use_the_place():
    buf = io.StringIO()
    cb = mission_progress_lines(buf)
    cb(_p(600.0, 2, 3, legs=1))
    cb(_p(600.0, 2, 8, legs=2))
    first, second = buf.getvalue().splitlines()
    assert ", 2 stations visited, at station 4, " in first
    assert ", 2 stations visited, station 9 not reached, still at station 4, " in second
