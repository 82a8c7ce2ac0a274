"""The local worker pool and its workers' lifecycle.

:class:`WorkerPool` keeps ``n`` worker processes (``forkserver`` start method on POSIX:
fresh, single-threaded workers, safe even when the parent holds threads), each with a
pipe of its own and at most one run at a time, so the parent always knows which run is
where:

* **a run past its budget** (``timeout``) has its worker killed (``SIGKILL``) and
  replaced by a fresh one; the run is recorded with status ``timeout``.  Nothing is
  interrupted in place: an alarm inside a lazy import would leave the worker's modules
  half-initialised and fail every later run in it.
* **a worker that dies** (killed from outside, out of memory, a crash in native code)
  loses only the run it held: that run is recorded ``failed`` (``error.type``
  ``WorkerDied``), a fresh worker takes its place, and the other runs go on.

Process hygiene: workers die with the process that started them (a watchdog on its pid,
and ``PR_SET_PDEATHSIG`` on Linux), and the forkserver is killed with it too
(``PR_SET_PDEATHSIG``, armed from :mod:`uuvplan.experiments._deathsig`) or exits once its
workers are gone, so a ``kill -9`` of the parent leaves no process behind.
"""

from __future__ import annotations

import ctypes
import logging
import math
import multiprocessing
import os
import pickle
import select
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from uuvplan.experiments.records import RecordError, RunRecord, error_dict, execute_run, read_record
from uuvplan.experiments.specs import RunSpec

log = logging.getLogger(__name__)

#: ``prctl`` option: the signal the kernel sends a process when its parent dies (Linux).
_PR_SET_PDEATHSIG = 1

#: Longest single wait of the parent for its workers [s] (it re-checks the deadlines after).
_POLL = 60.0

#: Seconds a worker gets to exit after it was told to stop, before it is killed.
_STOP_GRACE = 5.0


def die_with_parent() -> None:
    """Ask the kernel to SIGKILL this process when its parent (thread) dies (Linux only)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # no libc prctl: the pid watchdog below still works
        pass


def worker_init(parent_pid: int) -> None:
    """Worker start-up: exit as soon as ``parent_pid`` (the experiment's process) dies.

    Two guards: ``PR_SET_PDEATHSIG`` (the kernel kills the worker when its direct parent
    dies: the forkserver, or the experiment's process with ``spawn``) and a daemon thread
    that waits on a pidfd of ``parent_pid`` (or polls it) and ends the process when it is
    gone.
    """
    die_with_parent()
    try:
        os.kill(parent_pid, 0)
    except ProcessLookupError:
        os._exit(70)
    except PermissionError:
        pass
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True,
                     name="uuvplan-parent-watch").start()  # fmt: skip


def _watch_parent(pid: int) -> None:
    try:
        fd = os.pidfd_open(pid)  # Linux >= 5.3: readable once the process has exited
    except (AttributeError, OSError):
        fd = None
    if fd is not None:
        select.select([fd], [], [])
        os._exit(70)
    while True:
        time.sleep(0.5)
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            os._exit(70)
        except PermissionError:
            pass


def forkserver_dies_with_parent(context: Any) -> None:
    """Have the forkserver (started on the first pool) killed when this process dies.

    The forkserver is a per-process singleton; it imports its preload modules at start, so
    :mod:`uuvplan.experiments._deathsig` sets ``PR_SET_PDEATHSIG`` there.  The kernel ties
    that signal to the *thread* that started the forkserver, so only the main thread, which
    lives as long as the process, arms it; from other threads the workers' own guards
    (:func:`worker_init`) still end them, and the forkserver exits once they are gone.
    """
    if threading.current_thread() is not threading.main_thread():
        return
    from multiprocessing import forkserver

    preload = list(getattr(forkserver._forkserver, "_preload_modules", ["__main__"]))
    module = "uuvplan.experiments._deathsig"
    if module not in preload:
        context.set_forkserver_preload([*preload, module])


def _worker_main(conn: Connection, parent_pid: int, threads: int = 1) -> None:
    """A worker's life: one task (a pickled ``(fn, spec)``) at a time until told to stop.

    ``threads``: the threads each of its runs may split a population's cost over (the
    pool's share of the cores, :mod:`uuvplan.path.threads`), at most: a split is made
    where it is measured to pay.
    """
    worker_init(parent_pid)
    from uuvplan.path.threads import set_cost_threads

    set_cost_threads(threads, measured=True)
    # Ctrl-C reaches the whole process group: the parent stops and ends its workers, which
    # need not print a traceback each.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        try:
            payload = conn.recv_bytes()
        except (EOFError, OSError):
            return
        if not payload:
            return  # the stop message
        try:
            fn, spec = pickle.loads(payload)
        except Exception as exc:  # the run function or its module cannot be loaded here
            conn.send({"load_error": error_dict(exc)})
            continue
        conn.send(execute_run(fn, spec))


@dataclass(eq=False)  # hashable by identity: the pool keys its busy workers by them
class _Worker:
    process: Any  # multiprocessing.Process of the pool's context
    conn: Connection

    def kill(self) -> None:
        if self.conn.closed:
            return
        if self.process.is_alive():
            self.process.kill()
        self.process.join(_STOP_GRACE)
        self.conn.close()


@dataclass
class _Job:
    spec: RunSpec
    started: float
    deadline: float


def _signal_name(exitcode: int | None) -> str:
    if exitcode is None:
        return "for an unknown reason"
    if exitcode < 0:
        try:
            return f"killed by {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"killed by signal {-exitcode}"
    return f"exit status {exitcode}"


class WorkerPool:
    """``n`` worker processes that each run one spec at a time (see the module docstring).

    Use as a context manager; :meth:`run` yields a record per spec in completion order.
    """

    def __init__(self, n: int) -> None:
        self.n = int(n)
        from uuvplan.path.threads import available_cores

        #: Threads per worker for a population's cost: the workers already fill the cores.
        self.threads = max(1, available_cores() // max(self.n, 1))
        method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
        self._context: Any = multiprocessing.get_context(method)
        if method == "forkserver":
            forkserver_dies_with_parent(self._context)
        self._idle: list[_Worker] = []
        self._busy: dict[_Worker, _Job] = {}
        self._all: set[_Worker] = set()  # every worker not yet killed (for close)
        #: Workers started over the pool's life (the first ``n`` and every replacement).
        self.started = 0

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close(kill=exc[0] is not None)

    def _start(self) -> _Worker:
        parent, child = self._context.Pipe(duplex=True)
        # daemon: at interpreter exit a worker is terminated, never waited for
        process = self._context.Process(target=_worker_main, args=(child, os.getpid(), self.threads), daemon=True,
                                        name=f"uuvplan-worker-{self.started + 1}")  # fmt: skip
        process.start()
        child.close()
        self.started += 1
        worker = _Worker(process, parent)
        self._all.add(worker)
        return worker

    def _take_worker(self) -> _Worker:
        while self._idle:
            worker = self._idle.pop()
            if worker.process.is_alive():
                return worker
            worker.kill()  # died while idle (killed from outside): replace it
        return self._start()

    def run(
        self, fn: Callable[[RunSpec], dict[str, Any]], specs: Sequence[RunSpec], timeout: float | None = None
    ) -> Iterator[RunRecord]:
        """Run every spec; yield each record as its run ends (see the module docstring).

        Parameters
        ----------
        fn : callable
            Top-level (picklable) run function.
        specs : sequence of RunSpec
            The runs, dispatched in this order.
        timeout : float, optional
            Wall-clock budget of one run [s], from its dispatch to its record.
        """
        todo = deque(specs)
        budget = math.inf if timeout is None else float(timeout)
        try:
            while todo or self._busy:
                while todo and len(self._busy) < self.n:
                    spec = todo.popleft()
                    try:
                        payload = pickle.dumps((fn, spec))
                    except Exception as exc:  # a lambda, a local function: this run only
                        yield RunRecord(spec.index, "failed", error=error_dict(exc),
                                        spawn_key=list(spec.seed.spawn_key))  # fmt: skip
                        continue
                    worker = self._take_worker()
                    try:
                        worker.conn.send_bytes(payload)
                    except OSError:  # it died between the check and the send: another one
                        worker.kill()
                        todo.appendleft(spec)
                        continue
                    now = time.monotonic()
                    self._busy[worker] = _Job(spec, now, now + budget)
                yield from self._collect()
        finally:
            # Interrupted (Ctrl-C, the consumer stopped): the runs in flight are not waited for.
            for worker in list(self._busy):
                worker.kill()
            self._busy.clear()

    def _collect(self) -> Iterator[RunRecord]:
        """Wait for the first worker to answer, die or pass its deadline; yield those records."""
        if not self._busy:
            return
        now = time.monotonic()
        wait_s = min(_POLL, max(0.0, min(job.deadline for job in self._busy.values()) - now))
        handles: list[Any] = []
        for worker in self._busy:
            handles += [worker.conn, worker.process.sentinel]
        ready = set(wait(handles, timeout=wait_s))
        now = time.monotonic()
        for worker, job in list(self._busy.items()):
            record = None
            if worker.conn in ready or worker.process.sentinel in ready:
                record = self._answer(worker, job)
            elif now >= job.deadline:
                worker.kill()
                record = RunRecord(job.spec.index, "timeout", error={
                    "type": "Timeout",
                    "message": f"the run took longer than --timeout {job.deadline - job.started:g} s; "
                               "its worker was ended and replaced",
                    "traceback": "",
                }, wall_time=now - job.started, spawn_key=list(job.spec.seed.spawn_key))  # fmt: skip
            if record is not None:
                del self._busy[worker]
                yield record

    def _answer(self, worker: _Worker, job: _Job) -> RunRecord:
        spec = job.spec
        try:
            if not worker.conn.poll():
                raise EOFError
            data = worker.conn.recv()
        except (EOFError, OSError, pickle.UnpicklingError):
            worker.process.join(_STOP_GRACE)
            how = _signal_name(worker.process.exitcode)
            worker.kill()
            log.warning("run %d: its worker process ended (%s); it is replaced and the other runs "
                        "go on", spec.index + 1, how)  # fmt: skip
            return RunRecord(spec.index, "failed", error={
                "type": "WorkerDied",
                "message": f"the worker process running it ended ({how}) before the run finished",
                "traceback": "",
            }, wall_time=time.monotonic() - job.started, spawn_key=list(spec.seed.spawn_key))  # fmt: skip
        self._idle.append(worker)
        if isinstance(data, dict) and "load_error" in data:
            return RunRecord(spec.index, "failed", error=data["load_error"],
                             spawn_key=list(spec.seed.spawn_key))  # fmt: skip
        try:  # the protocol's checks are the runner's (it reads every record once more)
            return read_record(data, spawn_prefix=None)
        except RecordError as exc:
            return RunRecord(spec.index, "failed", error=error_dict(exc), spawn_key=list(spec.seed.spawn_key))

    def close(self, kill: bool = False) -> None:
        """Stop the workers (told to stop, then killed after a grace; at once with ``kill``)."""
        workers = [w for w in self._all if not w.conn.closed]
        self._idle, self._busy, self._all = [], {}, set()
        for worker in workers:
            if not kill:
                try:
                    worker.conn.send_bytes(b"")
                except OSError:
                    pass
        deadline = time.monotonic() + (0.0 if kill else _STOP_GRACE)
        for worker in workers:
            worker.process.join(max(0.0, deadline - time.monotonic()))
            worker.kill()
