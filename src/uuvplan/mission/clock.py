"""Compute time of the planners: CPU time as CPU time, wall-clock time as wall-clock time.

A planner call is timed by a :class:`Stopwatch` started in the thread that runs it:

* ``cpu`` [s] is that thread's CPU time (:func:`time.thread_time`, user + system).
  The concurrent base layer plans in its own worker thread while the main thread
  flies and refines the legs, so the two layers' CPU times add up to the CPU the
  planning took, with nothing counted twice.  Process CPU time
  (:func:`time.process_time`) would not: a delta taken in either thread would hold
  the other thread's work too.  numpy and most numba kernels run in the calling
  thread; a DE population's cost may be split over a small thread pool
  (:mod:`uuvplan.path.threads`), whose CPU time is counted for the thread that asked
  for it (:func:`~uuvplan.path.threads.borrowed_cpu`), so the stopwatch still holds
  all of a planner call's CPU time.
* ``wall`` [s] is the elapsed wall-clock time (:func:`time.perf_counter`): what a
  vehicle waiting for the plan would wait, inflated on a loaded machine by other
  processes' time slices, so it is charged (``MissionOptions.charge_compute_time``)
  but never reported as CPU time.
"""

from __future__ import annotations

import sys
import time


def _borrowed() -> float:
    """What the cost pool spent for the calling thread [s] (the pool's module is not
    imported here: where it was never imported it spent nothing)."""
    threads = sys.modules.get("uuvplan.path.threads")
    return threads.borrowed_cpu() if threads is not None else 0.0


class Stopwatch:
    """CPU time of the calling thread (and of the cost pool for it) and wall-clock time
    since construction [s].

    Examples
    --------
    >>> sw = Stopwatch()
    >>> _ = sum(range(1000))
    >>> sw.cpu >= 0.0 and sw.wall >= 0.0
    True
    """

    __slots__ = ("_borrowed0", "_cpu0", "_wall0")

    def __init__(self) -> None:
        self._cpu0 = time.thread_time()
        self._borrowed0 = _borrowed()
        self._wall0 = time.perf_counter()

    @property
    def cpu(self) -> float:
        """CPU time [s] the calling thread used since the stopwatch started (with the cost
        pool's share of its populations; each clock's difference taken on its own)."""
        return (time.thread_time() - self._cpu0) + (_borrowed() - self._borrowed0)

    @property
    def wall(self) -> float:
        """Wall-clock time [s] elapsed since the stopwatch started."""
        return time.perf_counter() - self._wall0
