"""Optimisers shared by the planning layers (Differential Evolution)."""

from uuvplan.optim.de import STRATEGIES, DEParams, DEResult, minimize

__all__ = ["STRATEGIES", "DEParams", "DEResult", "minimize"]
