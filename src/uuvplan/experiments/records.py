"""Run records: what one run left in ``runs.jsonl``, and the one strict reader of a record.

A record is one JSON object per line: ``index`` (0-based run index), ``status``
(``ok``/``failed``/``timeout``), ``result`` (the run function's dict, ``ok`` only),
``error`` (``{"type", "message", "traceback"}``, otherwise), ``wall_time`` [s] and
``spawn_key`` (the run's ``SeedSequence.spawn_key``: ``[index]`` under an integer
experiment seed).  :func:`read_record` is the only way a record is read, from the file
or from a worker: it checks types, ranges and consistency, and anything it cannot trust
becomes an error run (status ``failed``, ``error.type`` ``MalformedRecord``), which is
redone on resume, never counted as finished and never a traceback.
"""

from __future__ import annotations

import logging
import math
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uuvplan.experiments.specs import RunSpec

log = logging.getLogger(__name__)

#: Record statuses; every status but ``ok`` is an error run (retried on resume).
STATUSES = ("ok", "failed", "timeout")

#: Result keys that are measured, not computed: they differ between two executions of one
#: run, so they are left out where two records of a run are compared.
TIMING_KEYS = frozenset({"cpu_time", "wall_time"})

#: A check of a run function's result dict: ``(result, index, params) -> problem or None``.
ResultCheck = Callable[[dict[str, Any], int, dict[str, Any]], str | None]


class RecordError(ValueError):
    """A line that names no usable run (not an object, no integer index >= 0)."""


@dataclass
class RunRecord:
    """The outcome of one run, as stored in one line of ``runs.jsonl``.

    Attributes
    ----------
    index : int
        Run index (0-based).
    status : str
        ``"ok"``, ``"failed"`` or ``"timeout"``.
    result : dict or None
        What the run function returned (``ok`` only).
    error : dict or None
        ``{"type": ..., "message": ..., "traceback": ...}`` (error runs only).
    wall_time : float
        Seconds the run took on its worker.
    spawn_key : list of int
        The run's ``SeedSequence.spawn_key`` (with the experiment seed, reproduces it).
    """

    index: int
    status: str
    result: dict[str, Any] | None = None
    error: dict[str, str] | None = None
    wall_time: float = 0.0
    spawn_key: list[int] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when the run finished without raising and returned its result dict."""
        return self.status == "ok" and isinstance(self.result, dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {
            "index": self.index,
            "status": self.status,
            "result": self.result,
            "error": self.error,
            "wall_time": self.wall_time,
            "spawn_key": list(self.spawn_key),
        }

    @classmethod
    def from_dict(cls, data: Any, **checks: Any) -> RunRecord:
        """The strict reader (:func:`read_record`) under its old name."""
        return read_record(data, **checks)


def malformed(index: int, problem: str, spawn_key: Sequence[int] = (), wall_time: float = 0.0) -> RunRecord:
    """An error run for a record that cannot be trusted (redone on resume)."""
    return RunRecord(index, "failed", error={"type": "MalformedRecord", "message": problem, "traceback": ""},
                     wall_time=wall_time, spawn_key=list(spawn_key))  # fmt: skip


def _number(value: Any) -> bool:
    return type(value) in (int, float)


def non_finite_path(value: Any, path: str = "result", depth: int = 0) -> str | None:
    """The dotted path of the first NaN/inf (or a value nested past 64 levels) in ``value``."""
    if depth > 64:
        return path
    if type(value) is float and not math.isfinite(value):
        return path
    if isinstance(value, dict):
        for k, v in value.items():
            found = non_finite_path(v, f"{path}.{k}", depth + 1)
            if found:
                return found
    elif isinstance(value, list):
        for i, v in enumerate(value):
            found = non_finite_path(v, f"{path}[{i}]", depth + 1)
            if found:
                return found
    return None


def read_record(
    data: Any,
    *,
    spawn_prefix: Sequence[int] | None = (),
    result_check: ResultCheck | None = None,
    params: dict[str, Any] | None = None,
) -> RunRecord:
    """Check one record and return it; a record that cannot be trusted is an error run.

    Parameters
    ----------
    data : object
        One parsed ``runs.jsonl`` line (or a worker's record dict).
    spawn_prefix : sequence of int, optional
        The experiment seed's own ``spawn_key`` (``()`` for an integer seed): the record's
        ``spawn_key`` must be ``[*spawn_prefix, index]``.  ``None`` skips the check.
    result_check : callable, optional
        The protocol's check of an ``ok`` result (:mod:`uuvplan.experiments.results`).
    params : dict, optional
        The experiment's parameters, for ``result_check`` (budgets, station values).

    Returns
    -------
    RunRecord
        As stored, or status ``failed`` with ``error.type`` ``MalformedRecord`` saying what
        was wrong (an unknown status, ``ok`` without a result dict, a NaN, a wrong type, a
        range or consistency the protocol's check refuses, a ``spawn_key`` that is not the
        run's).

    Raises
    ------
    RecordError
        ``data`` names no run: not an object, or ``index`` missing or not an integer >= 0.
    """
    if not isinstance(data, dict):
        raise RecordError(f"a run record is a JSON object, not {type(data).__name__}")
    index = data.get("index")
    if type(index) is not int or index < 0:  # bool and float are not run indices
        raise RecordError(f"run record index {str(index)[:40]!r} is not an integer >= 0")
    status, result, error = data.get("status"), data.get("result"), data.get("error")
    wall: Any = data.get("wall_time")
    key: Any = data.get("spawn_key")
    good_key = isinstance(key, list) and all(type(k) is int and k >= 0 for k in key)
    keep_key: list[int] = list(key) if good_key else []
    good_wall = _number(wall) and math.isfinite(wall) and wall >= 0
    keep_wall = float(wall) if good_wall else 0.0

    def bad(problem: str) -> RunRecord:
        return malformed(index, problem, keep_key, keep_wall)

    if status not in STATUSES:
        return bad(f"unknown status {str(status)[:40]!r} (one of {', '.join(STATUSES)})")
    if not good_wall:
        return bad(f"wall_time {str(wall)[:40]!r} is not a number of seconds >= 0")
    if not good_key:
        return bad(f"spawn_key {str(key)[:40]!r} is not a list of integers >= 0")
    if spawn_prefix is not None and key != [*spawn_prefix, index]:
        return bad(f"spawn_key {key} is not run {index + 1}'s ({[*spawn_prefix, index]}): the record "
                   "is of another run or another experiment")  # fmt: skip
    if status == "ok":
        if not isinstance(result, dict):
            return bad(f"status ok but result is {type(result).__name__}, not an object")
        if error is not None:
            return bad("status ok but an error is recorded too")
        where = non_finite_path(result)
        if where is not None:
            return bad(f"{where} is not a finite number (NaN, inf, or nested too deep)")
        if result_check is not None:
            problem = result_check(result, index, dict(params or {}))
            if problem is not None:
                return bad(problem)
        return RunRecord(index, "ok", result=result, wall_time=keep_wall, spawn_key=keep_key)
    if result is not None:
        return bad(f"status {status} but a result is recorded")
    if not isinstance(error, dict):
        return bad(f"status {status} but error is {type(error).__name__}, not an object")
    if not all(isinstance(error.get(k), str) for k in ("type", "message")):
        return bad("error.type and error.message must be strings")
    if not all(isinstance(v, str) for v in error.values()):
        return bad("every error field must be a string")
    return RunRecord(index, str(status), error=dict(error), wall_time=keep_wall, spawn_key=keep_key)


def computed(result: dict[str, Any] | None) -> dict[str, Any]:
    """A result without its measured keys (:data:`TIMING_KEYS`), for comparing two runs."""
    return {k: v for k, v in (result or {}).items() if k not in TIMING_KEYS}


def execute_run_one_thread(fn: Callable[[RunSpec], dict[str, Any]], spec: RunSpec) -> dict[str, Any]:
    """:func:`execute_run` with a population's cost on one thread (:mod:`uuvplan.path.threads`):
    for executors that run several runs at once in a process (a Dask worker's threads), where
    the runs already fill the cores.  It holds for the run's thread only
    (:func:`~uuvplan.path.threads.one_thread_here`): the process's own setting is not
    changed (a thread pool of the caller's process is such an executor too)."""
    from uuvplan.path.threads import one_thread_here

    with one_thread_here():
        return execute_run(fn, spec)


def execute_run(
    fn: Callable[[RunSpec], dict[str, Any]], spec: RunSpec, timeout: float | None = None
) -> dict[str, Any]:
    """Run ``fn(spec)`` and return its :class:`RunRecord` as a dict; never raises.

    Executed on the worker: an exception inside the run becomes a ``failed`` record with
    its type, message and traceback, so one bad run never stops the others.  The budget
    ``timeout`` is not enforced here: the local pool ends a worker whose run is past it
    (:class:`~uuvplan.experiments.workers.WorkerPool`); elsewhere (an executor given by
    the caller, a Dask cluster) a warning says that it is not enforced.
    """
    if timeout is not None:
        log.warning(
            "--timeout is not enforced on this executor (only the local worker pool ends a "
            "run past its budget)"
        )
    start = time.perf_counter()
    try:
        result = fn(spec)
        if not isinstance(result, dict):
            raise TypeError(f"run function returned {type(result).__name__}, expected dict")
        record = RunRecord(spec.index, "ok", result=jsonable(result))
    except Exception as exc:
        record = RunRecord(spec.index, "failed", error=error_dict(exc))
    record.wall_time = time.perf_counter() - start
    record.spawn_key = list(spec.seed.spawn_key)
    return record.to_dict()


def error_dict(exc: BaseException) -> dict[str, str]:
    """``{"type", "message", "traceback"}`` of an exception (traceback cut to 4000 chars)."""
    return {
        "type": type(exc).__name__,
        "message": str(exc),
        "traceback": "".join(traceback.format_exception(exc))[-4000:],
    }


def jsonable(value: Any, strict: bool = True) -> Any:
    """Numpy scalars/arrays into plain JSON values; ``strict``: NaN/inf -> None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v, strict) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v, strict) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist(), strict)
    if isinstance(value, np.generic):
        value = value.item()
    if strict and isinstance(value, float) and not math.isfinite(value):
        return None
    return value
