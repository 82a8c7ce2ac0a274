"""Run specifications: run ``i`` of an experiment and its own random stream."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from uuvplan.experiments.errors import ExperimentError


@dataclass(frozen=True)
class RunSpec:
    """One run of an experiment.

    Attributes
    ----------
    index : int
        0-based run index.
    params : dict
        JSON-serialisable parameters of the run (the experiment's common parameters).
    seed : numpy.random.SeedSequence
        The run's own stream: child ``index`` of ``SeedSequence(experiment_seed)``.
    """

    index: int
    params: dict[str, Any]
    seed: np.random.SeedSequence

    def child_seeds(self, k: int) -> list[np.random.SeedSequence]:
        """``k`` independent sub-streams of this run's seed.

        Equal to ``self.seed.spawn(k)`` on a fresh copy, but never mutates ``self.seed``
        (``spawn`` counts its children), so calling it twice gives the same streams.
        """
        return [
            np.random.SeedSequence(self.seed.entropy, spawn_key=(*self.seed.spawn_key, j))
            for j in range(k)
        ]

    def rng(self) -> np.random.Generator:
        """A generator on this run's stream."""
        return np.random.default_rng(
            np.random.SeedSequence(self.seed.entropy, spawn_key=self.seed.spawn_key)
        )


def run_spec(index: int, seed: int | np.random.SeedSequence, params: dict[str, Any] | None = None) -> RunSpec:
    """The spec of run ``index`` alone: child ``index`` of ``SeedSequence(seed)``, as in
    :func:`make_run_specs` (which it equals for every ``n > index``)."""
    if type(index) is not int or index < 0:
        raise ExperimentError(f"run index {index!r}: give an integer >= 0")
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    child = np.random.SeedSequence(root.entropy, spawn_key=(*root.spawn_key, index))
    return RunSpec(index, dict(params or {}), child)


def make_run_specs(
    n: int, seed: int | np.random.SeedSequence, params: dict[str, Any] | None = None
) -> list[RunSpec]:
    """The ``n`` run specs of an experiment: run ``i`` gets child ``i`` of ``SeedSequence(seed)``."""
    if n < 1:
        raise ExperimentError(f"n = {n}: the number of runs must be at least 1")
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    # Build the children explicitly (what spawn(n) returns) so ``root`` is not mutated.
    children = [
        np.random.SeedSequence(root.entropy, spawn_key=(*root.spawn_key, i)) for i in range(n)
    ]
    common = dict(params or {})
    return [RunSpec(i, common, ss) for i, ss in enumerate(children)]
