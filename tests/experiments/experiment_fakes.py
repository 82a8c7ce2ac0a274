"""Shared helpers of the experiment tests: cheap deterministic stand-ins for a mission."""

from __future__ import annotations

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
