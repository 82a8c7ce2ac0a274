"""Small, fast mission scenarios for the loop's behaviour tests."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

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


def load_fault_benchmark():
    """``benchmarks/fault_benchmark.py`` as a module (its injected faults and re-check)."""
    if "fault_benchmark" in sys.modules:
        return sys.modules["fault_benchmark"]
    path = Path(__file__).resolve().parents[2] / "benchmarks" / "fault_benchmark.py"
    spec = importlib.util.spec_from_file_location("fault_benchmark", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["fault_benchmark"] = module
    spec.loader.exec_module(module)
    return module
