"""Threads for one population's cost: a single mission may use more than one core.

The compiled population cost (:func:`uuvplan.path._kernels.population_cost`) releases
the GIL (``nogil``) and treats every path of a population alone, so the rows of one DE
population can be split over a few threads and the results are the same numbers, bit for
bit, as one call over all of them.  The DE cost is about a third of a default mission's
time, and a single mission otherwise runs on one core.

How many threads: ``UUVPLAN_THREADS`` when set (an integer >= 1: always that many),
else at most :data:`DEFAULT_MAX_THREADS` or the cores this process may run on, whichever
is fewer, and then only where splitting is measured to pay (:class:`SplitChooser`).
Worker processes of an experiment get at most ``cores // workers`` (at least 1) from
their pool (:mod:`uuvplan.experiments.workers`), in place of ``UUVPLAN_THREADS``: the
runs already fill the cores there; runs on other executors one
(:func:`one_thread_here`).

Why measure: the gain depends on the host.  On one 2-vCPU virtual machine the split took
a default mission from 4.8 to 4.0 s; on another of the same kind it gained nothing in a
mission (3.76 against 3.75 s median over seeds 1-10) and cost 24 % more CPU time,
although the same split of a population evaluated in a tight loop ran 1.3x faster there:
between two populations the DE's Python work lets the idle second vCPU sleep, and waking
it takes about as long as the half of a population it is handed.  Which way a split goes
changes no number of the result (the parts are the same arithmetic), only the time.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import math
import os
import statistics
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

log = logging.getLogger(__name__)

#: Environment variable that sets the number of threads of a population's cost.
THREADS_ENV = "UUVPLAN_THREADS"
#: Most threads used by default (a population of 30 paths splits into chunks of 15: more
#: threads would cost more in hand-offs than they save).
DEFAULT_MAX_THREADS = 2
#: Fewest paths a thread is given (below this the hand-off, tens of microseconds, outweighs
#: the work).
MIN_CHUNK = 8

T = TypeVar("T")

_lock = threading.Lock()
_pool: ThreadPoolExecutor | None = None
_pool_size = 0
_pool_pid = 0
_threads: int | None = None
#: True when ``_threads`` (or the environment) fixes the count; False: at most that many,
#: split only where measured to pay.
_forced = False
#: Per calling thread: CPU time [s] the pool spent for it (``cpu``).
_borrowed = threading.local()


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity where the OS reports it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _from_env() -> int | None:
    return _parse_env(os.environ.get(THREADS_ENV))


@functools.lru_cache(maxsize=8)
def _parse_env(raw: str | None) -> int | None:
    """``UUVPLAN_THREADS``'s value as a count (None: unset or invalid); cached per value, so
    that an invalid one is warned about once, not at every population."""
    if raw is None or raw.strip() == "":
        return None
    try:
        n = int(raw)
    except ValueError:
        n = 0
    if n < 1:
        log.warning("%s=%r is not an integer >= 1; using the default thread count", THREADS_ENV, raw)
        return None
    return n


#: Per thread: a count set by :func:`one_thread_here` (None: the process's setting).
_here = threading.local()


@contextlib.contextmanager
def one_thread_here() -> Iterator[None]:
    """Inside the block, this thread's populations are computed on this thread alone,
    whatever the process's setting (runs of an executor that runs several at once in one
    process, a Dask worker's threads: the runs already fill the cores)."""
    saved = getattr(_here, "threads", None)
    _here.threads = 1
    try:
        yield
    finally:
        _here.threads = saved


def cost_threads() -> int:
    """Most threads a population's cost is split over (module docstring)."""
    here = getattr(_here, "threads", None)
    if here is not None:
        return int(here)
    if _threads is not None:
        return _threads
    env = _from_env()
    return env if env is not None else min(DEFAULT_MAX_THREADS, available_cores())


def threads_forced() -> bool:
    """True when :func:`cost_threads` is used for every population (``UUVPLAN_THREADS`` or
    :func:`set_cost_threads` with ``measured=False``, or :func:`one_thread_here`); False when
    a split is made only where :class:`SplitChooser` has measured it to pay."""
    if getattr(_here, "threads", None) is not None:
        return True
    if _threads is not None:
        return _forced
    return _from_env() is not None


def set_cost_threads(n: int | None, *, measured: bool = False) -> None:
    """Use ``n`` threads (>= 1) for a population's cost from now on; None: the default.

    ``measured=True`` makes ``n`` a ceiling: populations are split only where the split is
    measured to be faster (:class:`SplitChooser`), as by default.
    """
    global _threads, _forced
    if n is not None and (int(n) != n or n < 1):
        raise ValueError(f"threads must be an integer >= 1, got {n!r}")
    _threads = None if n is None else int(n)
    _forced = n is not None and not measured


#: A split is kept when it takes at most this fraction of the unsplit wall time per unit of
#: work (the second thread's CPU time is the price of the rest).
SPLIT_GAIN = 0.9
#: Splittable populations per probe: the first ones and every :data:`REPROBE_EVERY`-th
#: stretch alternate between split and unsplit, timed, and the rest follow the faster.
PROBE_CALLS = 64
#: Splittable populations between the starts of two probes (the host's load changes).
REPROBE_EVERY = 1024


class SplitChooser:
    """Whether to split a population, from the wall time per unit of work each way.

    Probes alternate split and unsplit calls (consecutive populations of one DE are
    nearly the same work, so the two halves of a probe meet the same legs), then the
    choice holds until the next probe.  Which way a call goes changes no result.
    """

    def __init__(self) -> None:
        self.calls = 0
        self.split = False
        self._rates: dict[bool, list[float]] = {False: [], True: []}  # wall [s] per unit of work

    def _phase(self) -> int:
        return self.calls % REPROBE_EVERY

    def want_split(self) -> bool:
        """Split the next splittable population?"""
        phase = self._phase()
        if phase < PROBE_CALLS:
            return phase % 2 == 1
        return self.split

    def record(self, split: bool, wall: float, work: float) -> None:
        """Count a splittable population's call: split or not, its wall time [s] and work
        (rows x samples)."""
        phase = self._phase()
        self.calls += 1
        if phase >= PROBE_CALLS:
            return
        # Each way's first call of a probe is left out (the process's first call loads the
        # compiled kernel, a pool's first starts its thread), and the medians are compared
        # (a collector's pause or a page fault in one call does not decide).
        if phase >= 2:
            self._rates[split].append(wall / max(work, 1.0))
        if phase == PROBE_CALLS - 1:
            one, two = self._rates[False], self._rates[True]
            self.split = bool(one and two) and statistics.median(two) <= SPLIT_GAIN * statistics.median(one)
            log.debug("population split %s: %.3g s per unit unsplit, %.3g split", "kept" if self.split
                      else "not kept", statistics.median(one) if one else math.nan,
                      statistics.median(two) if two else math.nan)
            self._rates = {False: [], True: []}


_chooser = SplitChooser()


def chunks(n_rows: int) -> list[tuple[int, int]]:
    """Row ranges ``[(start, stop), ...]`` covering ``n_rows`` rows, one per thread used
    (one range where a split is possible but not measured to pay)."""
    parts = max(1, min(cost_threads(), n_rows // MIN_CHUNK))
    if splittable(n_rows):
        with _lock:
            split = _chooser.want_split()
        if not split:
            parts = 1
    bounds = [round(i * n_rows / parts) for i in range(parts + 1)]
    return [(bounds[i], bounds[i + 1]) for i in range(parts)]


def splittable(n_rows: int) -> bool:
    """Whether a population of ``n_rows`` rows is one the chooser decides on (more than one
    thread allowed, enough rows, the count not forced)."""
    return min(cost_threads(), n_rows // MIN_CHUNK) > 1 and not threads_forced()


def _executor_locked(size: int) -> ThreadPoolExecutor:
    """The pool with at least ``size`` threads; the caller holds ``_lock``."""
    global _pool, _pool_size, _pool_pid
    # A forked child inherits the pool but not its threads: it would wait forever.
    if _pool is None or _pool_size < size or _pool_pid != os.getpid():
        if _pool is not None and _pool_pid == os.getpid():
            _pool.shutdown(wait=False)  # (its queued work still runs)
        _pool = ThreadPoolExecutor(max_workers=size, thread_name_prefix="uuvplan-cost")
        _pool_size = size
        _pool_pid = os.getpid()
    return _pool


def borrowed_cpu() -> float:
    """CPU time [s] the pool's threads have spent on the calling thread's populations so far
    (:class:`uuvplan.mission.clock.Stopwatch` adds it to the thread's own CPU time)."""
    return float(getattr(_borrowed, "cpu", 0.0))


def _timed(fn: Callable[[int, int], T], a: int, b: int) -> tuple[T, float]:
    c0 = time.thread_time()
    out = fn(a, b)
    return out, time.thread_time() - c0


def map_chunks(fn: Callable[[int, int], T], ranges: Sequence[tuple[int, int]], work: float | None = None
               ) -> list[T]:
    """``[fn(start, stop) for each range]``, the first in this thread and the others in the
    pool's threads (``fn`` must release the GIL to gain anything); the pool threads' CPU
    time is counted for this thread (:func:`borrowed_cpu`).  With ``work`` (rows x
    samples) a splittable population's wall time is given to the chooser."""
    if work is not None and ranges and splittable(ranges[-1][1] - ranges[0][0]):
        t0 = time.perf_counter()
        out = _map(fn, ranges)
        wall = time.perf_counter() - t0
        with _lock:
            _chooser.record(len(ranges) > 1, wall, work)
        return out
    return _map(fn, ranges)


def _map(fn: Callable[[int, int], T], ranges: Sequence[tuple[int, int]]) -> list[T]:
    if len(ranges) <= 1:
        return [fn(a, b) for a, b in ranges]
    with _lock:
        # submitted under the lock: a release() or a larger pool from another thread cannot
        # shut this pool down between its lookup and the submits
        pool = _executor_locked(len(ranges) - 1)
        futures = [pool.submit(_timed, fn, a, b) for a, b in ranges[1:]]
    first = fn(*ranges[0])
    rest = [f.result() for f in futures]
    _borrowed.cpu = borrowed_cpu() + sum(cpu for _, cpu in rest)
    return [first, *(out for out, _ in rest)]


def release() -> None:
    """End the pool's threads (they are idle between populations; a later split starts them
    again).  A process that forks (the report's figure worker) must hold no other thread."""
    global _pool, _pool_size
    with _lock:
        if _pool is not None and _pool_pid == os.getpid():
            _pool.shutdown(wait=True)
        _pool, _pool_size = None, 0
