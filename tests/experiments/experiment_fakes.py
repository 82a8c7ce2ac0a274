"""Shared helpers of the experiment tests: cheap deterministic stand-ins for a mission."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Any

from uuvplan.experiments.runner import RunSpec

#: Run indices that raise in :func:`fake_trial` (tests set and clear it; serial runs only).
FAIL_AT: set[int] = set()


def fake_trial(spec: RunSpec) -> dict[str, Any]:
    """A Table II-shaped record drawn from the run's own stream (cheap, deterministic)."""
    if spec.index in FAIL_AT:
        raise ValueError(f"trial {spec.index} breaks on purpose")
    rng = spec.rng()
    residual = float(rng.uniform(0.0, 600.0))
    return {
        "run": spec.index,
        "success": bool(rng.uniform() < 0.9),
        "global_replans": int(rng.integers(1, 8)),
        "global_path_time": 14_400.0 - residual,
        "residual_time": residual,
        "total_value": float(rng.integers(25, 55)),
        "visited_stations": int(rng.integers(5, 16)),
        "total_cost": float(rng.uniform(1.0, 1.6)),
        "cpu_time": float(rng.uniform(1.0, 5.0)),
    }


def fake_montecarlo(spec: RunSpec) -> dict[str, Any]:
    """A Fig. 12-shaped record drawn from the run's own stream."""
    rng = spec.rng()
    lo, hi = spec.params["stations"]
    return {
        "run": spec.index,
        "n_stations": int(rng.integers(lo, hi + 1)),
        "success": True,
        "local_cost": float(rng.normal(0.9, 0.05)),
        "global_cost": float(rng.normal(1.05, 0.01)),
        "mission_cost": float(rng.normal(1.2, 0.02)),
        "total_value": float(rng.integers(25, 55)),
        "exact_gap": None if spec.index % 2 else float(rng.uniform(0, 0.05)),
    }


#: A package whose heavy part is imported lazily, on first use, and that cannot recover
#: from an interrupted import: the shape of the real failure (``partially initialized
#: module 'shapely' has no attribute 'lib'`` in every later run of a worker whose import an
#: alarm interrupted).  ``SLEEP`` [s] is how long the heavy part takes to import.
LAZY_INIT = '''
SLEEP = 0.0
_core = None
_loading = False


def core():
    global _core, _loading
    if _loading:
        raise AttributeError("partially initialized module 'lazypkg' has no attribute 'core' "
                             "(most likely due to an interrupted import)")
    if _core is None:
        import importlib

        _loading = True
        _core = importlib.import_module("lazypkg._core")
        _loading = False
    return _core
'''

LAZY_CORE = '''
import time

import lazypkg

time.sleep(lazypkg.SLEEP)
VALUE = 42
'''


def write_lazy_package(root: Path) -> Path:
    """Write ``lazypkg`` (see :data:`LAZY_INIT`) under ``root``; returns ``root``."""
    pkg = root / "lazypkg"
    pkg.mkdir(parents=True, exist_ok=True)
    (pkg / "__init__.py").write_text(LAZY_INIT)
    (pkg / "_core.py").write_text(LAZY_CORE)
    return root


def lazy_import_run(spec: RunSpec) -> dict[str, Any]:
    """Use ``lazypkg`` from ``params["path"]``; runs in ``slow_at`` import it for ``sleep`` s."""
    import importlib

    if spec.params["path"] not in sys.path:
        sys.path.insert(0, spec.params["path"])
    lazypkg = importlib.import_module("lazypkg")
    lazypkg.SLEEP = float(spec.params["sleep"]) if spec.index in spec.params.get("slow_at", []) else 0.0
    value = lazypkg.core().VALUE
    rng = spec.rng()
    return {"index": spec.index, "value": value, "draw": float(rng.uniform())}


def pid_run(spec: RunSpec) -> dict[str, Any]:
    """Write this worker's pid to ``params["pid_dir"]/INDEX.pid``; runs in ``hold_at`` then
    wait ``hold`` seconds (to be killed from outside), the others ``sleep`` seconds."""
    Path(spec.params["pid_dir"], f"{spec.index}.pid").write_text(str(os.getpid()))
    if spec.index in spec.params.get("hold_at", []):
        time.sleep(float(spec.params["hold"]))
    else:
        time.sleep(float(spec.params.get("sleep", 0.0)))
    return {"index": spec.index, "draw": float(spec.rng().uniform())}


def small_scenario_file(folder: Path) -> Path:
    """A real, cheap scenario file (open sea, 6 stations, 1 h, small DE budgets) in ``folder``."""
    from uuvplan.scenario import default_scenario, write_scenario

    small = default_scenario().replace(
        area={"width": 3000.0, "height": 3000.0, "depth": 200.0, "nx": 300, "ny": 300},
        coast={"source": "open"},
        network={"n_stations": 6, "start": 1, "goal": 6, "mean_lifetime": float("inf")},
        current={"kind": "uniform", "u": 0.0, "v": 0.0},
        obstacles={"static_count": 0, "moving_count": 0},
        mission={"time_budget": 3600.0, "capture_radius": 50.0, "reserve": 0.0},
        planner={"global_params": {"pop_size": 20, "max_generations": 40},
                 "local_params": {"pop_size": 16, "max_generations": 25}},
    )  # fmt: skip
    return write_scenario(small, Path(folder) / "s.toml")
