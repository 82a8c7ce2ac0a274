"""Small, fast mission scenarios for the loop's behaviour tests."""

from __future__ import annotations

import pytest

from uuvplan.mission import MissionOptions
from uuvplan.scenario import default_scenario

#: Cheap planner settings: the tests check behaviour, not optimality.
FAST = MissionOptions(
    global_params={"pop_size": 20, "max_generations": 40},
    local_params={"pop_size": 16, "max_generations": 25},
)


def _small_scenario(**changes):
    """Open sea, 8 stations, 3 km square, uniform current, no obstacles, 1 h battery."""
    base = default_scenario().replace(
        name="small",
        area={"width": 3000.0, "height": 3000.0, "depth": 200.0, "nx": 300, "ny": 300},
        coast={"source": "open"},
        network={"n_stations": 8, "start": 1, "goal": 8, "mean_lifetime": float("inf")},
        current={"kind": "uniform", "u": 0.0, "v": 0.0},
        obstacles={"static_count": 0, "moving_count": 0},
        mission={"time_budget": 3600.0, "capture_radius": 50.0, "reserve": 0.0},
    )
    return base.replace(**changes) if changes else base


@pytest.fixture
def fast() -> MissionOptions:
    """Cheap planner settings."""
    return FAST


@pytest.fixture
def small_scenario():
    """Factory: ``small_scenario(**changes)`` gives the small test scenario."""
    return _small_scenario
