"""Wall-clock budgets: the ``--timeout`` value, and a nesting ``SIGALRM`` for one process.

The experiment runner does not interrupt a run in place (an alarm inside a lazy import
leaves the worker's modules half-initialised, and every later run in it fails): a run
past its budget has its worker process ended and replaced (see
:mod:`uuvplan.experiments.workers`).  :func:`sigalrm_after` remains for a process that ends
with its one job (``uuvplan mission --timeout``'s backstop, the fault benchmark).
"""

from __future__ import annotations

import math
import signal
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from uuvplan.experiments.errors import ExperimentError

#: Largest wall-clock budget kept [s] (about 31.7 years): a larger finite one is capped to
#: it, since the operating system's timers overflow beyond ~1e10 s.
MAX_TIMEOUT = 1e9


class RunTimeout(BaseException):  # not Exception: no ``except Exception`` in a run swallows it
    """Raised by :func:`sigalrm_after` when its budget is spent."""


def timeout_budget(seconds: float | None, option: str = "--timeout") -> float | None:
    """A wall-clock budget [s] as the runner keeps it: ``None`` and ``inf`` mean none, a
    finite one above :data:`MAX_TIMEOUT` is capped to it.

    Raises
    ------
    ExperimentError
        NaN, zero, a negative number or a non-number.
    """
    if seconds is None:
        return None
    if isinstance(seconds, bool) or not isinstance(seconds, int | float):
        raise ExperimentError(f"{option} {seconds!r}: give a number of seconds > 0 (inf: no budget)")
    value = float(seconds)
    if math.isnan(value) or value <= 0:
        raise ExperimentError(f"{option} {value:g}: give a number of seconds > 0 (inf: no budget)")
    if math.isinf(value):
        return None
    return min(value, MAX_TIMEOUT)


@contextmanager
def sigalrm_after(seconds: float, exc: type[BaseException]) -> Iterator[None]:
    """Raise ``exc`` in the main thread after ``seconds`` (``SIGALRM``), nesting politely:
    an alarm already pending that fires first is left alone, and one that fires later is
    re-armed with its remaining time when the block ends.  ``inf`` arms nothing; a finite
    budget beyond :data:`MAX_TIMEOUT` is capped to it."""
    if math.isinf(seconds):
        yield
        return
    seconds = min(float(seconds), MAX_TIMEOUT)
    outer, _ = signal.getitimer(signal.ITIMER_REAL)
    if outer and outer <= seconds:
        yield  # the outer alarm fires first: ours would never be heard
        return

    def expire(signum: int, frame: Any) -> None:
        raise exc

    start = time.monotonic()
    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
        if outer:
            signal.setitimer(signal.ITIMER_REAL, max(outer - (time.monotonic() - start), 1e-3))
