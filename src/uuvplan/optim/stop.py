"""Stop criteria of the iterable DE solver (:class:`uuvplan.optim.de.DifferentialEvolution`).

A criterion is a small object called with the solver's state after the
initial evaluation (generation 0) and after every generation; it returns the
name of the reason to stop, or ``None`` to go on.  Criteria keep no state of
their own: everything they test is in the :class:`StopState` they receive
(the generation count, the best-cost history, the population costs and the
elapsed wall time), so one criterion object may serve several runs.

Criteria
--------
:class:`MaxGenerations`
    ``generation >= n`` (``"max_generations"``).
:class:`TimeLimit`
    elapsed wall time ``>= seconds`` (``"time_limit"``).
:class:`Stall`
    the last ``n`` generations each improved the best cost by ``<= tol``
    (``"stall"``).
:class:`Converged`
    the population's cost spread ``max - min <= tol`` after at least one
    generation (``"converged"``; the initial population is not tested: a
    plateau of equal random costs there is no sign of convergence).
:class:`ConvergenceWindow`
    the best cost improved by less than ``tol`` over the last ``window``
    generations together (``"window"``): it catches a slow creep of small
    gains that never trips :class:`Stall`.
:class:`AnyOf`
    the first of its members that fires (their order decides the reason
    when several fire at once).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from uuvplan.errors import UuvplanError

__all__ = [
    "AnyOf",
    "Converged",
    "ConvergenceWindow",
    "MaxGenerations",
    "Stall",
    "StopCriterion",
    "StopState",
    "TimeLimit",
]


@runtime_checkable
class StopState(Protocol):
    """What a stop criterion may read (the solver's :class:`~uuvplan.optim.de.DEState`)."""

    @property
    def generation(self) -> int:
        """Generations run so far."""
        ...

    @property
    def history(self) -> Sequence[float]:
        """Best cost after the initial evaluation and after every generation."""
        ...

    @property
    def costs(self) -> NDArray[np.float64]:
        """Costs of the current population, shape ``(pop,)``."""
        ...

    @property
    def elapsed(self) -> float:
        """Wall time since the solver started [s]."""
        ...


@runtime_checkable
class StopCriterion(Protocol):
    """``criterion(state) -> reason | None``."""

    def __call__(self, state: StopState) -> str | None:
        """The reason to stop now, or ``None``."""
        ...


def _count(name: str, n: object, minimum: int) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or int(n) < minimum:
        raise UuvplanError(f"{name} must be an integer >= {minimum}, got {n!r}")
    return int(n)


def _nonneg(name: str, x: object) -> float:
    try:
        v = float(x)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise UuvplanError(f"{name} must be a number >= 0, got {x!r}") from None
    if not (np.isfinite(v) and v >= 0.0):
        raise UuvplanError(f"{name} must be a finite number >= 0, got {x!r}")
    return v


@dataclass(frozen=True)
class MaxGenerations:
    """Stop once ``n`` generations have run (``n = 0``: only the initial evaluation)."""

    n: int

    def __post_init__(self) -> None:
        _count("max_generations", self.n, 0)

    def __call__(self, state: StopState) -> str | None:
        """``"max_generations"`` when ``state.generation >= n``."""
        return "max_generations" if state.generation >= self.n else None


@dataclass(frozen=True)
class TimeLimit:
    """Stop once ``seconds`` [s] of wall time have passed since the solver started."""

    seconds: float

    def __post_init__(self) -> None:
        # inf is allowed (never fires); NaN fails the comparison
        if isinstance(self.seconds, bool) or not (isinstance(self.seconds, (int, float))
                                                  and self.seconds > 0):
            raise UuvplanError(f"time_limit must be a number of seconds > 0, got {self.seconds!r}")

    def __call__(self, state: StopState) -> str | None:
        """``"time_limit"`` when ``state.elapsed >= seconds``."""
        return "time_limit" if state.elapsed >= self.seconds else None


@dataclass(frozen=True)
class Stall:
    """Stop after ``n`` generations in a row that each improved the best cost by ``<= tol``."""

    n: int
    tol: float = 0.0

    def __post_init__(self) -> None:
        _count("stall_generations", self.n, 1)
        _nonneg("tol", self.tol)

    def __call__(self, state: StopState) -> str | None:
        """``"stall"`` when the last ``n`` per-generation gains are all ``<= tol``."""
        h = state.history
        if len(h) <= self.n:
            return None
        for k in range(1, self.n + 1):
            if h[-k - 1] - h[-k] > self.tol:
                return None
        return "stall"


@dataclass(frozen=True)
class Converged:
    """Stop once the population's cost spread ``max(costs) - min(costs)`` is ``<= tol``.

    Tested from the first generation on, never on the initial population.
    """

    tol: float

    def __post_init__(self) -> None:
        _nonneg("tol", self.tol)

    def __call__(self, state: StopState) -> str | None:
        """``"converged"`` when ``generation >= 1`` and the spread is ``<= tol``."""
        if state.generation < 1:
            return None
        c = state.costs
        return "converged" if float(np.max(c) - np.min(c)) <= self.tol else None


@dataclass(frozen=True)
class ConvergenceWindow:
    """Stop once the best cost improved by less than ``tol`` over the last ``window`` generations."""

    window: int
    tol: float

    def __post_init__(self) -> None:
        _count("window", self.window, 1)
        _nonneg("tol", self.tol)

    def __call__(self, state: StopState) -> str | None:
        """``"window"`` when ``history[-1 - window] - history[-1] < tol``."""
        h = state.history
        if len(h) <= self.window:
            return None
        return "window" if float(h[-1 - self.window] - h[-1]) < self.tol else None


class AnyOf:
    """The first of ``criteria`` that fires (in the order given)."""

    def __init__(self, *criteria: StopCriterion) -> None:
        for c in criteria:
            if not callable(c):
                raise UuvplanError(f"a stop criterion must be callable, got {c!r}")
        self.criteria: tuple[StopCriterion, ...] = tuple(criteria)

    def __call__(self, state: StopState) -> str | None:
        """The reason of the first member that fires, or ``None``."""
        for c in self.criteria:
            reason = c(state)
            if reason is not None:
                return reason
        return None

    def __repr__(self) -> str:
        return f"AnyOf({', '.join(map(repr, self.criteria))})"
