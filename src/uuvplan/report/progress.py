"""Progress for batch logs: plain lines on a stream when it is not a terminal.

A progress bar redraws one terminal line with carriage returns; in a log file
or a CI console that is either nothing (tqdm disables itself) or one
unreadable line.  These reporters write one complete line per event instead:
per finished run of an experiment (:class:`LineProgress`, the subset of the
tqdm interface the experiment runner uses) and per executed leg of a mission
(:func:`mission_progress_lines`, a ``progress`` callback for
:class:`uuvplan.mission.Mission`).  Lines can be thinned to at most one per
``interval`` seconds of wall time; the last one is always written.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any, TextIO


def _clock(seconds: float) -> str:
    """``75`` -> ``1 min 15 s``; ``3725`` -> ``1 h 02 min``."""
    s = round(seconds)
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {(s % 3600) // 60:02d} min"


class LineProgress:
    """One line per update on ``stream``: ``trials: 3/30 runs (10 %), failed 0, 21 s elapsed``.

    Parameters
    ----------
    total : int
        Number of runs in all (resumed ones included).
    initial : int
        Runs already done (resumed) when it starts.
    desc : str
        Name at the start of every line.
    stream : text stream, optional
        Where to write (default ``sys.stderr``).
    interval : float
        Least wall time [s] between two lines (0: a line per update); the line
        for the last run is always written.
    unit : str
        What is counted.
    """

    def __init__(
        self,
        total: int,
        initial: int = 0,
        desc: str = "",
        stream: TextIO | None = None,
        interval: float = 0.0,
        unit: str = "runs",
    ) -> None:
        self.total = int(total)
        self.n = int(initial)
        self.desc = desc
        self.unit = unit
        self.interval = float(interval)
        self._stream = stream
        self._postfix: dict[str, Any] = {}
        self._t0 = time.monotonic()
        self._last = -float("inf")
        if initial:
            self._write(f"{self.n}/{self.total} {self.unit} already done")

    def _write(self, text: str) -> None:
        stream = self._stream if self._stream is not None else sys.stderr
        stream.write(f"{self.desc}: {text}\n" if self.desc else text + "\n")
        stream.flush()

    def set_postfix(self, refresh: bool = False, **values: Any) -> None:
        """Values appended to the next line (``failed=2`` -> ``failed 2``)."""
        self._postfix.update(values)

    def update(self, n: int = 1) -> None:
        """``n`` more done: write a line (unless the last one is less than ``interval`` old)."""
        self.n += n
        now = time.monotonic()
        if self.n < self.total and now - self._last < self.interval:
            return
        self._last = now
        pct = 100.0 * self.n / self.total if self.total else 100.0
        extra = "".join(f", {k} {v}" for k, v in self._postfix.items())
        self._write(f"{self.n}/{self.total} {self.unit} ({pct:.0f} %){extra}, "
                    f"{_clock(now - self._t0)} elapsed")

    def close(self) -> None:
        """Nothing to tidy (the interface of a tqdm bar)."""


class VehiclePlace:
    """Where the vehicle is after each leg, told from the progress it reports.

    ``MissionProgress.last_station`` is the leg's target, reached or not: a leg left
    before its station (no flyable path, the track lost) reports it all the same.  A
    leg reached its target when the count of visits grew; otherwise the vehicle is
    where it was when no mission time passed, else somewhere between stations.
    """

    def __init__(self) -> None:
        self._visited = 1  # the start counts as visited at t = 0 (MissionResult.visits[0])
        self._t = 0.0
        self._where = "at the start"

    def update(self, p: Any) -> str:
        """The place after the leg ``p`` reports, e.g. ``at station 8``, or ``station 8 not
        reached, still at station 3`` (one line, no trailing punctuation)."""
        target = f"station {int(p.last_station) + 1}"
        if int(p.visited) > self._visited:
            where = f"at {target}"
            text = where
        elif float(p.t) == self._t:
            where = self._where
            text = f"{target} not reached, still {where}"
        else:
            where = "between stations"
            text = f"{target} not reached, {where}"
        self._visited, self._t, self._where = int(p.visited), float(p.t), where
        return text


def mission_progress_lines(
    stream: TextIO | None = None, interval: float = 0.0
) -> Callable[[Any], None]:
    """A mission ``progress`` callback that writes one line per executed leg.

    The callback receives a :class:`uuvplan.mission.MissionProgress` (``t``,
    ``remaining_time``, ``budget`` [s], ``legs_done``, ``visited``,
    ``last_station`` 0-based) and writes e.g. ``mission: leg 3, t = 2,084 s
    (14 % of 14,400 s), 4 stations visited, at station 11, 6 s elapsed``; a leg
    that did not reach its station says so and where the vehicle is
    (:class:`VehiclePlace`): ``station 8 not reached, still at station 3``.

    Parameters
    ----------
    stream : text stream, optional
        Where to write (default ``sys.stderr``).
    interval : float
        Least wall time [s] between two lines (0: a line per leg).
    """
    t0 = time.monotonic()
    last = [-float("inf")]
    place = VehiclePlace()

    def report(p: Any) -> None:
        where = place.update(p)  # every leg, written or not, so the place stays right
        now = time.monotonic()
        if now - last[0] < interval:
            return
        last[0] = now
        budget = float(p.budget)
        used = budget - float(p.remaining_time)
        pct = 100.0 * used / budget if budget > 0 else 0.0
        out = stream if stream is not None else sys.stderr
        out.write(
            f"mission: leg {p.legs_done}, t = {p.t:,.0f} s ({pct:.0f} % of {budget:,.0f} s), "
            f"{p.visited} stations visited, {where}, "
            f"{_clock(now - t0)} elapsed\n"
        )
        out.flush()

    return report
