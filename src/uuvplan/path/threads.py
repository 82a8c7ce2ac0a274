"""Threads for one population's cost: a single mission may use more than one core.

The compiled population cost (:func:`uuvplan.path._kernels.population_cost`) releases
the GIL (``nogil``) and treats every path of a population alone, so the rows of one DE
population can be split over a few threads and the results are the same numbers, bit for
bit, as one call over all of them.  The DE cost is about a third of a default mission's
time, and a single mission otherwise runs on one core.

How many threads: ``UUVPLAN_THREADS`` when set (an integer >= 1), else
:data:`DEFAULT_MAX_THREADS` or the cores this process may run on, whichever is fewer.
Worker processes of an experiment get ``cores // workers`` (at least 1) from their pool
(:mod:`uuvplan.experiments.workers`): the runs already fill the cores there.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Callable, Sequence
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
#: Per calling thread: CPU time [s] the pool spent for it (``cpu``).
_borrowed = threading.local()


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity where the OS reports it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _from_env() -> int | None:
    raw = os.environ.get(THREADS_ENV)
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


def cost_threads() -> int:
    """Threads a population's cost is split over (module docstring)."""
    if _threads is not None:
        return _threads
    env = _from_env()
    return env if env is not None else min(DEFAULT_MAX_THREADS, available_cores())


def set_cost_threads(n: int | None) -> None:
    """Use ``n`` threads (>= 1) for a population's cost from now on; None: the default."""
    global _threads
    if n is not None and (int(n) != n or n < 1):
        raise ValueError(f"threads must be an integer >= 1, got {n!r}")
    _threads = None if n is None else int(n)


def chunks(n_rows: int) -> list[tuple[int, int]]:
    """Row ranges ``[(start, stop), ...]`` covering ``n_rows`` rows, one per thread used."""
    parts = max(1, min(cost_threads(), n_rows // MIN_CHUNK))
    bounds = [round(i * n_rows / parts) for i in range(parts + 1)]
    return [(bounds[i], bounds[i + 1]) for i in range(parts)]


def _executor(size: int) -> ThreadPoolExecutor:
    global _pool, _pool_size, _pool_pid
    with _lock:
        # A forked child inherits the pool but not its threads: it would wait forever.
        if _pool is None or _pool_size < size or _pool_pid != os.getpid():
            if _pool is not None and _pool_pid == os.getpid():
                _pool.shutdown(wait=False)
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


def map_chunks(fn: Callable[[int, int], T], ranges: Sequence[tuple[int, int]]) -> list[T]:
    """``[fn(start, stop) for each range]``, the first in this thread and the others in the
    pool's threads (``fn`` must release the GIL to gain anything); the pool threads' CPU
    time is counted for this thread (:func:`borrowed_cpu`)."""
    if len(ranges) <= 1:
        return [fn(a, b) for a, b in ranges]
    pool = _executor(len(ranges) - 1)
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
