"""Where runs execute: in this process, on the local worker pool, or on a Dask cluster.

* ``workers=1``: in this process, one run after the other (no pickling; easy to debug);
  with a ``timeout``, a pool of one worker process instead (a run past its budget is
  ended with its process, never interrupted inside this one).
* ``workers=N`` (default: all cores): a :class:`~uuvplan.experiments.workers.WorkerPool`.
* ``scheduler="tcp://HOST:8786"``: a Dask distributed cluster through
  ``distributed.Client(address).get_executor()``; ``scheduler="local:N"`` starts a
  ``LocalCluster(n_workers=N, threads_per_worker=1)`` for trying it out.  Dask is the
  optional extra ``uuvplan[dask]``, imported only here.  Runs execute in its worker
  threads, where no budget can be enforced.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import os
import re
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from uuvplan.experiments.errors import ExperimentError
from uuvplan.experiments.workers import WorkerPool

_SCHEDULER_RE = re.compile(r"^(?:(tcp|tls|ws|wss|ucx|inproc)://)?[A-Za-z0-9_.\-\[\]:]+:\d{1,5}$")


def parse_scheduler(address: str) -> tuple[str, int | str]:
    """Validate a ``--scheduler`` value: ``("local", n_workers)`` or ``("remote", address)``."""
    address = address.strip()
    if address.startswith("local"):
        m = re.fullmatch(r"local:(\d+)", address)
        if not m or int(m.group(1)) < 1:
            raise ExperimentError(
                f"--scheduler {address!r}: use local:N with N >= 1 workers, or tcp://HOST:PORT"
            )
        return "local", int(m.group(1))
    if not _SCHEDULER_RE.match(address) or int(address.rsplit(":", 1)[1]) > 65535:
        raise ExperimentError(
            f"--scheduler {address!r}: not a scheduler address; use tcp://HOST:PORT "
            "(e.g. tcp://10.0.0.5:8786) or local:N"
        )
    return "remote", address


def default_workers() -> int:
    """Number of usable cores (CPU affinity where the OS reports it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


class SerialExecutor(cf.Executor):
    """Runs each submitted call at once in this process (for ``workers=1``)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
        future: cf.Future[Any] = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            future.set_exception(exc)
        return future


@contextmanager
def open_executor(
    workers: int | None = None, scheduler: str | None = None, *, isolate: bool = False
) -> Iterator[Any]:
    """The executor for ``workers`` / ``scheduler`` (see the module docstring); closes it after.

    ``isolate``: even one worker is a process of its own (a :class:`WorkerPool`), so that a
    run past its budget can be ended without harm to the caller's process.
    """
    if scheduler is not None:
        if workers is not None:
            raise ExperimentError("--workers and --scheduler exclude each other; give one")
        kind, value = parse_scheduler(scheduler)
        with _dask_executor(kind, value) as ex:
            yield ex
        return
    n = default_workers() if workers is None else workers
    if n < 1:
        raise ExperimentError(f"--workers {n}: give at least 1 worker")
    if n == 1 and not isolate:
        yield SerialExecutor()
        return
    with WorkerPool(n) as pool:  # Ctrl-C: the runs in flight are not waited for
        yield pool


@contextmanager
def _dask_executor(kind: str, value: int | str) -> Iterator[Any]:
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ExperimentError("--scheduler needs Dask: pip install 'uuvplan[dask]'") from None
    # distributed logs its INFO chatter (scheduler address, worker start-up) by default;
    # keep it to warnings unless the user asked for debug output (-vv).
    if logging.getLogger().getEffectiveLevel() > logging.DEBUG:
        logging.getLogger("distributed").setLevel(logging.WARNING)
    cluster = None
    try:
        if kind == "local":
            cluster = LocalCluster(
                n_workers=int(value),
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
            client = Client(cluster)
        else:
            try:
                client = Client(str(value), timeout=20)
            except (OSError, TimeoutError) as exc:
                raise ExperimentError(
                    f"--scheduler {value}: cannot connect ({exc}); is `dask scheduler` running?"
                ) from None
        try:
            # pure=False: every submission is a new task (no key de-duplication).
            yield client.get_executor(pure=False)
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()
