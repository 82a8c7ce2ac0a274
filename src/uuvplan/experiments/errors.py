"""The experiment runner's errors."""

from __future__ import annotations

from uuvplan.errors import UuvplanError


class ExperimentError(UuvplanError):
    """An experiment that cannot start: bad options, a mismatching ``--out``, no Dask."""


class ExperimentLocked(ExperimentError):
    """Another process holds the experiment directory's lock (it is running or resuming)."""
