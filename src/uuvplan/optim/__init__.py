"""Optimisers shared by the planning layers (Differential Evolution and its stop criteria)."""

from uuvplan.optim.de import (
    STRATEGIES,
    DEParams,
    DEResult,
    DEState,
    DifferentialEvolution,
    minimize,
    stop_criterion,
)
from uuvplan.optim.stop import (
    AnyOf,
    Converged,
    ConvergenceWindow,
    MaxGenerations,
    Stall,
    StopCriterion,
    TimeLimit,
)

__all__ = [
    "STRATEGIES",
    "AnyOf",
    "Converged",
    "ConvergenceWindow",
    "DEParams",
    "DEResult",
    "DEState",
    "DifferentialEvolution",
    "MaxGenerations",
    "Stall",
    "StopCriterion",
    "TimeLimit",
    "minimize",
    "stop_criterion",
]
