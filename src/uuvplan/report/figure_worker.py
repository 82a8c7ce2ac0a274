"""Draw some figures in a forked child process while this process writes the rest.

The report's figures are independent CPU-bound jobs (matplotlib holds the GIL, so
threads would not help); on a machine with a second core, the two map figures
drawn in a child while the parent writes ``mission.json``, Table I and the other
figures take the report's wall time from the sum of both shares to about the larger.

The child is forked, so it shares everything the parent holds (the trace, the world,
matplotlib already imported) without pickling any of it.  Forking is only safe in a
process that runs no other thread: :func:`start` forks only then (no other Python
thread, no numba threading layer started), on Linux, with two CPUs or more of which
one is idle (the load average); ``UUVPLAN_FIGURE_WORKER=0`` turns it off, ``=1`` on
whatever the load.  Otherwise :func:`start` returns None and the caller draws
everything itself.  The worker is an optimisation only: any job it did not finish
(an error, a killed child) is drawn again in the parent by :meth:`Worker.wait`, so
the parent raises the error it raises without a worker.
"""

from __future__ import annotations

import logging
import os
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

#: Environment variable: "0" no worker, "1" a worker whenever forking is safe (busy machine or
#: not), unset: when forking is safe and a second CPU is idle.
WORKER_ENV = "UUVPLAN_FIGURE_WORKER"

Job = Callable[[], Path]


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _single_threaded() -> bool:
    """No other Python thread and no numba threading layer (whose native threads a fork
    would leave behind holding their locks).  The idle threads of the population cost
    (:mod:`uuvplan.path.threads`) are ended first."""
    threads = sys.modules.get("uuvplan.path.threads")
    if threads is not None:
        threads.release()
    if threading.active_count() > 1:
        return False
    numba = sys.modules.get("numba")
    if numba is not None:
        try:
            numba.threading_layer()
        except ValueError:  # no parallel region has run: no worker threads exist
            return True
        except Exception:  # an unknown numba: do not guess
            return False
        return False
    return True


def _idle_cpu(cpus: int) -> bool:
    """Whether a CPU is free: the 1-minute load average (this process's own run included)
    below ``cpus - 0.5``, or, right now, fewer tasks runnable than CPUs (this one included).
    On a busy machine a second process only adds the fork's cost (its copy-on-write pages,
    fonts loaded twice: about 0.4 s of CPU) and gains nothing.  The second rule is for
    missions run one after another: each raises the damped average above the first rule's
    bar for a minute, while the machine is idle between them."""
    try:
        if os.getloadavg()[0] < cpus - 0.5:
            return True
    except OSError:  # no load average
        return True
    now = _runnable_now()
    return now is not None and now < cpus


def _runnable_now() -> int | None:
    """Tasks runnable on the machine at this instant, this one included (the fourth field of
    Linux's ``/proc/loadavg``, ``running/total``); None where it cannot be read."""
    try:
        with open("/proc/loadavg", encoding="ascii") as fh:
            return int(fh.read().split()[3].split("/")[0])
    except (OSError, IndexError, ValueError):
        return None


def worker_possible() -> bool:
    """Whether :func:`start` would fork a worker here and now (``UUVPLAN_FIGURE_WORKER``:
    "0" never, "1" whenever forking is safe, unset when a second CPU is idle too)."""
    mode = os.environ.get(WORKER_ENV, "")
    if mode == "0" or not sys.platform.startswith("linux") or not _single_threaded():
        return False
    if mode == "1":
        return True
    cpus = _cpus()
    return cpus >= 2 and _idle_cpu(cpus)


class Worker:
    """A forked child drawing ``jobs``; :meth:`wait` returns their files."""

    def __init__(self, jobs: Sequence[Job]) -> None:
        import multiprocessing

        self._jobs = list(jobs)
        ctx = multiprocessing.get_context("fork")
        self._receive, send = ctx.Pipe(duplex=False)
        self._process: Any = ctx.Process(target=_run, args=(self._jobs, send), daemon=True,
                                         name="uuvplan-figures")
        self._process.start()
        send.close()  # the child holds its end: EOF here once it exits

    def wait(self) -> list[Path]:
        """Wait for the child; draw here every job it did not finish; the files in job order."""
        done: dict[int, Path] = {}
        try:
            while True:
                index, path = self._receive.recv()
                done[int(index)] = Path(path)
        except EOFError:  # the child has exited (or died)
            pass
        finally:
            self._process.join()
            self._receive.close()
        missing = [k for k in range(len(self._jobs)) if k not in done]
        if missing:
            log.debug("figure worker finished %d of %d jobs (exit %s); drawing the rest here",
                      len(done), len(self._jobs), self._process.exitcode)
        for k in missing:
            done[k] = self._jobs[k]()
        return [done[k] for k in range(len(self._jobs))]

    def stop(self) -> None:
        """End the child without waiting for its jobs (the caller failed: nothing to wait for)."""
        if self._process.is_alive():
            self._process.terminate()
        self._process.join()
        self._receive.close()


def _run(jobs: list[Job], send: Any) -> None:
    """The child: each job in turn, its file sent back as it is written."""
    child_signals()
    for k, job in enumerate(jobs):
        try:
            path = job()
        except Exception:  # the parent draws it again and raises the error itself
            log.debug("figure job %d failed in the worker", k, exc_info=True)
            continue
        send.send((k, str(path)))
    send.close()


def child_signals(on_stop: Callable[[int, Any], None] | None = None) -> None:
    """A figure child's signals: Ctrl-C reaches the whole process group, and the parent stops
    the child (:meth:`Worker.stop`, a cancelled standby), which must not print a traceback of
    its own; SIGTERM runs ``on_stop`` (default :func:`end_child`: the half-written file removed)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, on_stop or end_child)


def end_child(signum: int, frame: Any) -> None:
    """SIGTERM in a figure child (:meth:`Worker.stop`, a cancelled standby): remove the files
    it is writing (:data:`~uuvplan.report.figure_basics.PARTIAL_FILES`) and end the process now.

    Not by raising an exception to unwind: Python runs a signal handler between any two
    bytecodes, also inside a weakref callback or a ``__del__``, where it prints an exception
    raised there and ignores it, and the child would go on drawing.
    """
    basics = sys.modules.get("uuvplan.report.figure_basics")  # (no import in a signal handler)
    for path in list(basics.PARTIAL_FILES) if basics is not None else ():
        try:
            os.unlink(path)
        except OSError:  # not created yet, or already renamed into place
            pass
    os._exit(1)


def start(jobs: Sequence[Job]) -> Worker | None:
    """Start drawing ``jobs`` in a forked child, or None where forking is not safe or useful
    (:func:`worker_possible`): the caller then runs them itself."""
    if not jobs or not worker_possible():
        return None
    try:
        return Worker(jobs)
    except OSError as exc:  # no more processes allowed, no memory for the fork
        log.debug("no figure worker: %s", exc)
        return None


__all__ = ["WORKER_ENV", "Worker", "start", "worker_possible"]
