"""Shared references of the route tests."""

from __future__ import annotations

import itertools
from collections.abc import Callable

import pytest

from uuvplan.route import RouteProblem


def _brute_force(p: RouteProblem) -> float:
    """Best value over every ordered subset of the candidates (an independent reference)."""
    best = -1.0
    cand = p.candidates.tolist()
    for k in range(len(cand) + 1):
        for sub in itertools.permutations(cand, k):
            r = [p.start, *sub, p.goal]
            if p.route_time(r) <= p.budget:
                best = max(best, p.route_value(r))
    return best


@pytest.fixture
def brute_force() -> Callable[[RouteProblem], float]:
    """The optimum of a small problem by enumeration."""
    return _brute_force
