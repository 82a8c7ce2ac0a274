"""When the graph planner finds no route it names the cause: the current or the geometry."""

from __future__ import annotations

import numpy as np
import pytest

from uuvplan.env.currents import UniformCurrent
from uuvplan.env.landmask import LandMask
from uuvplan.errors import InfeasibleProblemError
from uuvplan.path import LegProblem, plan_path

BOUNDS = (0.0, 0.0, 3500.0, 2000.0)


def test_a_head_current_faster_than_the_vehicle_is_named() -> None:
    # 3.5 m/s against a 2.82 m/s vehicle: no lattice route, but open water in still water
    p = LegProblem([200, 1000, 0], [3200, 1000, 0], current=UniformCurrent(-3.5, 0.0), bounds=BOUNDS)
    with pytest.raises(InfeasibleProblemError, match="against the current"):
        plan_path(p, method="graph")


def test_a_land_wall_is_still_blamed_on_the_geometry() -> None:
    water = np.ones((200, 350), dtype=bool)
    water[:, 170:180] = False  # a wall from the south edge to the north edge
    land = LandMask(water, BOUNDS)
    p = LegProblem([200, 1000, 0], [3200, 1000, 0], current=UniformCurrent(0.3, 0.0), land=land, bounds=BOUNDS)
    with pytest.raises(InfeasibleProblemError, match="different bodies of water"):
        plan_path(p, method="graph")


def test_the_reason_survives_a_process_boundary() -> None:
    import pickle

    p = LegProblem([200, 1000, 0], [3200, 1000, 0], current=UniformCurrent(-3.5, 0.0), bounds=BOUNDS)
    with pytest.raises(InfeasibleProblemError) as info:
        plan_path(p, method="graph")
    again = pickle.loads(pickle.dumps(info.value))
    assert isinstance(again, InfeasibleProblemError) and "against the current" in str(again)
