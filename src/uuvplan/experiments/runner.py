"""Executor-agnostic experiment runner with streamed, resumable results.

An experiment is ``n`` independent runs of one picklable, top-level *run function*
``fn(spec: RunSpec) -> dict``.  Run ``i`` gets its own random stream, the ``i``-th child
of ``numpy.random.SeedSequence(seed).spawn(n)`` (which does not depend on ``n``), so a
run's result depends only on ``(seed, i, params)``: identical whichever executor ran it,
on whichever worker, in whatever order.

The parts, one per module: :mod:`~uuvplan.experiments.specs` (run specs and their
streams), :mod:`~uuvplan.experiments.records` (a run's record and the one strict reader
of it), :mod:`~uuvplan.experiments.results` (the protocols' result checks),
:mod:`~uuvplan.experiments.store` (``experiment.json``, ``runs.jsonl``, the lock),
:mod:`~uuvplan.experiments.executors` and :mod:`~uuvplan.experiments.workers` (where runs
execute; the worker pool that ends a run past its budget and replaces a dead worker),
and this module, which wires them.

Resuming: runs whose deciding record is ``ok`` are skipped; runs recorded as ``failed``
or ``timeout`` (the run function raised, its worker died, it ran past ``timeout``), and
records the strict reader does not trust, are retried, so a transient failure heals on
the next invocation while a deterministic one is recorded again.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uuvplan.experiments.alarm import RunTimeout, sigalrm_after, timeout_budget
from uuvplan.experiments.errors import ExperimentError, ExperimentLocked
from uuvplan.experiments.executors import (
    SerialExecutor,
    default_workers,
    open_executor,
    parse_scheduler,
)
from uuvplan.experiments.records import (
    STATUSES,
    RecordError,
    ResultCheck,
    RunRecord,
    error_dict,
    execute_run,
    execute_run_one_thread,
    read_record,
)
from uuvplan.experiments.results import RESULT_CHECKS
from uuvplan.experiments.specs import RunSpec, make_run_specs, run_spec
from uuvplan.experiments.store import (
    EXPERIMENT_FILE,
    LOCK_FILE,
    RUNS_FILE,
    RunStore,
    read_experiment_file,
)
from uuvplan.experiments.workers import WorkerPool

log = logging.getLogger(__name__)

__all__ = [
    "EXPERIMENT_FILE",
    "LOCK_FILE",
    "RUNS_FILE",
    "STATUSES",
    "ExperimentError",
    "ExperimentLocked",
    "ExperimentResult",
    "RunRecord",
    "RunSpec",
    "RunStore",
    "RunTimeout",
    "default_workers",
    "execute_run",
    "load_experiment",
    "make_run_specs",
    "open_executor",
    "parse_scheduler",
    "probe_run",
    "read_experiment_file",
    "read_record",
    "run_experiment",
    "run_spec",
    "sigalrm_after",
]


@dataclass
class ExperimentResult:
    """All runs ``0..n-1`` of an experiment (sorted by index) and what this call did.

    ``records`` holds the deciding record of every run that has one; ``n_resumed`` runs
    were already finished on disk, ``n_executed`` ran in this call; ``interrupted`` is
    true when the call stopped before every run had a record (``stop_after``).
    """

    name: str
    seed: int
    n: int
    params: dict[str, Any]
    records: list[RunRecord]
    out: Path | None
    n_resumed: int = 0
    n_executed: int = 0
    wall_time: float = 0.0
    interrupted: bool = False

    @property
    def ok_records(self) -> list[RunRecord]:
        """Successful runs, by index."""
        return [r for r in self.records if r.ok]

    @property
    def failed_records(self) -> list[RunRecord]:
        """Failed runs, by index."""
        return [r for r in self.records if not r.ok]

    @property
    def results(self) -> list[dict[str, Any]]:
        """The ``result`` dicts of the successful runs, by index."""
        return [r.result for r in self.ok_records if r.result is not None]

    @property
    def complete(self) -> bool:
        """True when every run ``0..n-1`` has a record (ok or failed)."""
        return len(self.records) == self.n


def spawn_prefix(seed: int | np.random.SeedSequence) -> list[int]:
    """The experiment seed's own ``spawn_key``: run ``i``'s is this plus ``[i]``."""
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return [int(k) for k in root.spawn_key]


# -- progress ------------------------------------------------------------------------------------
def _progress_bar(total: int, initial: int, desc: str, enabled: bool | None) -> Any:
    """A tqdm bar on a terminal; one line per finished run when stderr is not a terminal
    (batch logs, CI) and ``enabled`` is None; nothing when ``enabled`` is False."""
    from tqdm.auto import tqdm

    if enabled is None:
        if not sys.stderr.isatty():
            from uuvplan.report.progress import LineProgress

            return LineProgress(total, initial, desc)
        enabled = True
    return tqdm(
        total=total,
        initial=initial,
        desc=desc,
        unit="run",
        file=sys.stderr,
        disable=not enabled,
        dynamic_ncols=True,
    )


# -- the runner ----------------------------------------------------------------------------------
def run_experiment(
    fn: Callable[[RunSpec], dict[str, Any]],
    n: int,
    seed: int,
    params: dict[str, Any] | None = None,
    *,
    name: str = "experiment",
    out: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    executor: cf.Executor | None = None,
    progress: bool | None = None,
    stop_after: int | None = None,
    on_record: Callable[[RunRecord], None] | None = None,
    timeout: float | None = None,
    result_check: ResultCheck | None = None,
) -> ExperimentResult:
    """Run (or resume) ``n`` runs of ``fn`` and return every run's record.

    Parameters
    ----------
    fn : callable
        Top-level (picklable) ``fn(spec: RunSpec) -> dict`` of JSON-serialisable values.
    n : int
        Number of runs (``>= 1``).
    seed : int
        Experiment seed; run ``i`` uses child ``i`` of ``SeedSequence(seed)``.
    params : dict, optional
        JSON-serialisable parameters given to every run (part of the experiment identity).
    name : str
        Experiment name (part of the identity; e.g. the protocol).
    out : path, optional
        Directory for ``experiment.json`` and ``runs.jsonl``; without it nothing is written
        and nothing resumes.
    workers, scheduler : optional
        Where runs execute (see the module docstring); default: a process pool over all cores.
    executor : concurrent.futures.Executor, optional
        Use this executor instead (left open).
    progress : bool, optional
        True: a tqdm bar on stderr; False: nothing; None (default): the bar when stderr
        is a terminal, else one line per finished run (for batch logs).
    stop_after : int, optional
        Stop after this many runs finished in this call (the rest stay pending on disk);
        for budgets and tests of resuming.
    on_record : callable, optional
        Called in this process with every new record, in completion order.
    timeout : float, optional
        Wall-clock budget of one run [s]; a run that exceeds it has its worker process
        ended and replaced, and is recorded with status ``timeout`` (the other runs go
        on).  ``inf`` means none; a finite budget above
        :data:`~uuvplan.experiments.alarm.MAX_TIMEOUT` is capped to it.  With ``workers=1``
        the runs then execute in one worker process, not in this one.  Not enforced on a
        Dask cluster or a given ``executor`` (a warning says so).  Not part of the identity.
    result_check : callable, optional
        Check of an ``ok`` result by the strict record reader (default: the protocol's
        for ``name`` ``trials`` / ``montecarlo``, none otherwise).

    Returns
    -------
    ExperimentResult

    Raises
    ------
    ExperimentError
        Bad ``n`` / ``workers`` / ``scheduler`` / ``timeout``, or an ``out`` that holds a
        different experiment.
    ExperimentLocked
        Another process is running or resuming the experiment in ``out``.
    """
    timeout = timeout_budget(timeout)
    make_run_specs(n, seed, params)  # bad n fails before anything is created
    check = result_check if result_check is not None else RESULT_CHECKS.get(name)
    if out is None:
        return _run_experiment(fn, n, seed, params, name, None, workers, scheduler, executor,
                               progress, stop_after, on_record, timeout, check)  # fmt: skip
    store = RunStore(out)
    with store.lock():
        return _run_experiment(fn, n, seed, params, name, store, workers, scheduler, executor,
                               progress, stop_after, on_record, timeout, check)  # fmt: skip


def _run_experiment(
    fn: Callable[[RunSpec], dict[str, Any]],
    n: int,
    seed: int,
    params: dict[str, Any] | None,
    name: str,
    store: RunStore | None,
    workers: int | None,
    scheduler: str | None,
    executor: cf.Executor | None,
    progress: bool | None,
    stop_after: int | None,
    on_record: Callable[[RunRecord], None] | None,
    timeout: float | None,
    check: ResultCheck | None,
) -> ExperimentResult:
    t_start = time.perf_counter()
    out = store.out if store is not None else None
    params = dict(params or {})
    specs = make_run_specs(n, seed, params)
    prefix = spawn_prefix(seed)

    def checked(record: RunRecord) -> RunRecord:  # every new record, as a stored one is read
        return read_record(record.to_dict(), spawn_prefix=prefix, result_check=check, params=params)

    done: dict[int, RunRecord] = {}
    if store is not None:
        store.open({"name": name, "seed": seed, "params": params})
        loaded = store.load(repair=True, spawn_prefix=prefix, result_check=check, params=params)
        done = {i: r for i, r in loaded.items() if i < n}
    resumed = {i for i, r in done.items() if r.ok}
    pending = [s for s in specs if s.index not in resumed]
    if resumed:
        log.info("%s: %d of %d runs already done in %s", name, len(resumed), n, out)
    if stop_after is not None:
        pending = pending[: max(0, stop_after)]

    pending_idx = {s.index for s in pending}
    n_failed = sum(1 for i, r in done.items() if not r.ok and i not in pending_idx)
    executed = 0
    bar = _progress_bar(len(resumed) + len(pending), len(resumed), name, progress)
    try:
        if pending:
            ctx = (_borrowed(executor) if executor is not None
                   else open_executor(workers, scheduler, isolate=timeout is not None))  # fmt: skip
            with ctx as ex:
                for raw in _execute_all(ex, fn, pending, timeout):
                    record = checked(raw)
                    if store is not None:
                        store.append(record)
                    done[record.index] = record
                    executed += 1
                    if not record.ok:
                        n_failed += 1
                        err = record.error or {}
                        # Runs are numbered from 1 wherever a person reads them (the tables,
                        # the CLI); runs.jsonl keeps the 0-based index of the seed stream.
                        log.warning(
                            "%s run %d of %d failed: %s: %s",
                            name,
                            record.index + 1,
                            n,
                            err.get("type"),
                            err.get("message"),
                        )
                    bar.set_postfix(failed=n_failed, refresh=False)
                    bar.update(1)
                    if on_record is not None:
                        on_record(record)
    finally:
        bar.close()
    records = [done[i] for i in sorted(done)]
    return ExperimentResult(
        name=name,
        seed=seed,
        n=n,
        params=params,
        records=records,
        out=Path(out) if out is not None else None,
        n_resumed=len(resumed),
        n_executed=executed,
        wall_time=time.perf_counter() - t_start,
        interrupted=len(records) < n,
    )


@contextmanager
def _borrowed(executor: cf.Executor) -> Iterator[cf.Executor]:
    yield executor


def _from_worker(data: Any, spec: RunSpec) -> RunRecord:
    try:
        return read_record(data, spawn_prefix=None)
    except RecordError as exc:
        return RunRecord(spec.index, "failed", error=error_dict(exc), spawn_key=list(spec.seed.spawn_key))


def _execute_all(
    ex: Any,
    fn: Callable[[RunSpec], dict[str, Any]],
    specs: Sequence[RunSpec],
    timeout: float | None = None,
) -> Iterable[RunRecord]:
    """Run every spec on ``ex``; yield records as runs complete (a dead worker -> a failed record)."""
    if isinstance(ex, WorkerPool):  # ends a run past its budget, replaces a dead worker
        yield from ex.run(fn, specs, timeout)
        return
    if timeout is not None:
        log.warning("--timeout is not enforced on this executor (%s): only the local worker pool "
                    "ends a run past its budget", type(ex).__name__)  # fmt: skip
    if isinstance(ex, SerialExecutor):  # one at a time, so each record is stored at once
        for spec in specs:
            yield _from_worker(execute_run(fn, spec), spec)
        return
    # Other executors (a Dask cluster) may run several runs at once per process.
    futures = {ex.submit(execute_run_one_thread, fn, spec): spec for spec in specs}
    try:
        for fut in cf.as_completed(futures):
            spec = futures[fut]
            try:
                yield _from_worker(fut.result(), spec)
            except Exception as exc:
                yield RunRecord(spec.index, "failed", error=error_dict(exc),
                                spawn_key=list(spec.seed.spawn_key))  # fmt: skip
    finally:
        for fut in futures:
            fut.cancel()


def load_experiment(out: str | Path, n: int | None = None) -> ExperimentResult:
    """Read an experiment directory written by :func:`run_experiment` (no runs executed)."""
    store = RunStore(out)
    identity = read_experiment_file(store.out / EXPERIMENT_FILE)["identity"]
    name = str(identity.get("name", "experiment"))
    seed = identity.get("seed", 0)
    params = identity.get("params") if isinstance(identity.get("params"), dict) else {}
    prefix = spawn_prefix(seed) if type(seed) is int and seed >= 0 else None
    records = store.load(spawn_prefix=prefix, result_check=RESULT_CHECKS.get(name), params=params)
    if n is not None:
        records = {i: r for i, r in records.items() if i < n}
    n_eff = n if n is not None else (max(records) + 1 if records else 0)
    return ExperimentResult(
        name=name,
        seed=seed,
        n=n_eff,
        params=params,
        records=[records[i] for i in sorted(records)],
        out=store.out,
        n_resumed=len(records),
        interrupted=len(records) < n_eff,
    )


# -- a cheap deterministic run function -----------------------------------------------------------
def probe_run(spec: RunSpec) -> dict[str, Any]:
    """A cheap deterministic run that consumes its stream: for tests and cluster checks.

    ``params``: ``size`` (samples drawn, default 1000), ``fail_at`` (list of run indices
    that raise ``RuntimeError``), ``sleep`` (seconds to wait, default 0), ``slow_at`` (run
    indices that sleep ``slow`` seconds instead), ``kill_at`` (run indices that kill their
    own worker process with ``SIGKILL`` after the sleep; refused in the experiment's own
    process).  Returns summary statistics of the draws, which differ from run to run and
    repeat exactly for a seed.
    """
    size = int(spec.params.get("size", 1000))
    if spec.index in set(spec.params.get("fail_at", [])):
        raise RuntimeError(f"probe run {spec.index} fails on purpose")
    if spec.index in set(spec.params.get("slow_at", [])):
        time.sleep(float(spec.params.get("slow", 0.0)))
    elif spec.params.get("sleep"):
        time.sleep(float(spec.params["sleep"]))
    if spec.index in set(spec.params.get("kill_at", [])):
        import multiprocessing
        import os
        import signal

        if multiprocessing.parent_process() is None:
            raise RuntimeError("probe run kill_at: refused in the experiment's own process (use workers >= 2)")
        os.kill(os.getpid(), signal.SIGKILL)
    rng = spec.rng()
    x = rng.normal(size=size)
    return {
        "index": spec.index,
        "mean": float(x.mean()),
        "std": float(x.std(ddof=1)) if size > 1 else 0.0,
        "max": float(x.max()),
        "k": int(rng.integers(0, 1_000_000)),
    }
