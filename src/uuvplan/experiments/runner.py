"""Executor-agnostic experiment runner with streamed, resumable results.

An experiment is ``n`` independent runs of one picklable, top-level *run
function* ``fn(spec: RunSpec) -> dict``.  Run ``i`` gets its own random stream,
the ``i``-th child of ``numpy.random.SeedSequence(seed).spawn(n)`` (which does
not depend on ``n``), so a run's result depends only on ``(seed, i, params)``:
identical whichever executor ran it, on whichever worker, in whatever order.

Executors
---------
* ``workers=1``: in this process, one run after the other (no pickling; easy to debug).
* ``workers=N`` (default: all cores): a local ``concurrent.futures.ProcessPoolExecutor``
  (``forkserver`` start method on POSIX: fresh, single-threaded workers, safe even when
  the parent holds threads).
* ``scheduler="tcp://HOST:8786"``: a Dask distributed cluster through
  ``distributed.Client(address).get_executor()``; ``scheduler="local:N"`` starts a
  ``LocalCluster(n_workers=N, threads_per_worker=1)`` for trying it out.  Dask is the
  optional extra ``uuvplan[dask]``, imported only here.

On-disk layout (``out`` directory)
----------------------------------
* ``experiment.json``: the experiment's identity (name, seed, parameters).  Re-running
  with the same ``out`` and different parameters is refused (use a new ``out``); the run
  count ``n`` is not part of the identity, since runs ``0..n-1`` do not depend on ``n``: a
  larger ``n`` extends an experiment, a smaller one reports its first runs.
* ``runs.jsonl``: one JSON object per finished run (see :class:`RunRecord`), appended as
  runs finish, in completion order.  Only the parent process writes it: each line is
  written whole (one ``os.write`` on an ``O_APPEND`` descriptor, repeated until every byte
  is out) and ``fsync``-ed before the next run is stored, so a crash can at worst leave
  one truncated *last* line.  A resume detects it, cuts it off the file (with a warning)
  and redoes that run.  When a run index occurs several times, the last line wins.
* ``experiment.lock``: an advisory ``fcntl.flock`` lock held by the process that runs or
  resumes the experiment, so two resumes into one directory cannot duplicate or lose runs:
  the second is refused with :class:`ExperimentLocked`.

Resuming: runs whose last record is ``ok`` (with a ``result`` dict) are skipped; runs
recorded as ``failed`` or ``timeout`` (the run function raised, its worker died, it ran
past ``timeout``), and records that are malformed (``ok`` without a result, a wrong
type), are retried, so a transient failure heals on the next invocation while a
deterministic one is recorded again.

Process hygiene: pool workers die with the process that started them (a watchdog on its
pid, and ``PR_SET_PDEATHSIG`` on Linux), and the forkserver exits once they are gone, so a
``kill -9`` of the parent leaves no process behind.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import errno
import json
import logging
import math
import multiprocessing
import os
import re
import select
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uuvplan.errors import UuvplanError

log = logging.getLogger(__name__)

RUNS_FILE = "runs.jsonl"
EXPERIMENT_FILE = "experiment.json"
LOCK_FILE = "experiment.lock"
FORMAT_VERSION = 1

#: Largest ``experiment.json`` read [bytes]: it holds a scenario dict, never megabytes.
MAX_EXPERIMENT_FILE = 16 * 2**20

#: Record statuses; every status but ``ok`` is an error run (retried on resume).
STATUSES = ("ok", "failed", "timeout")


class ExperimentError(UuvplanError):
    """An experiment that cannot start: bad options, a mismatching ``--out``, no Dask."""


class ExperimentLocked(ExperimentError):
    """Another process holds the experiment directory's lock (it is running or resuming)."""


class RunTimeout(BaseException):  # not Exception: no ``except Exception`` in a run swallows it
    """Raised inside a run that exceeds its wall-clock budget (see ``timeout``)."""


# -- run specification and record ------------------------------------------------------------
@dataclass(frozen=True)
class RunSpec:
    """One run of an experiment.

    Attributes
    ----------
    index : int
        0-based run index.
    params : dict
        JSON-serialisable parameters of the run (the experiment's common parameters).
    seed : numpy.random.SeedSequence
        The run's own stream: child ``index`` of ``SeedSequence(experiment_seed)``.
    """

    index: int
    params: dict[str, Any]
    seed: np.random.SeedSequence

    def child_seeds(self, k: int) -> list[np.random.SeedSequence]:
        """``k`` independent sub-streams of this run's seed.

        Equal to ``self.seed.spawn(k)`` on a fresh copy, but never mutates ``self.seed``
        (``spawn`` counts its children), so calling it twice gives the same streams.
        """
        return [
            np.random.SeedSequence(self.seed.entropy, spawn_key=(*self.seed.spawn_key, j))
            for j in range(k)
        ]

    def rng(self) -> np.random.Generator:
        """A generator on this run's stream."""
        return np.random.default_rng(
            np.random.SeedSequence(self.seed.entropy, spawn_key=self.seed.spawn_key)
        )


@dataclass
class RunRecord:
    """The outcome of one run, as stored in one line of ``runs.jsonl``.

    Attributes
    ----------
    index : int
        Run index.
    status : str
        ``"ok"`` or ``"failed"``.
    result : dict or None
        What the run function returned (``ok`` only).
    error : dict or None
        ``{"type": ..., "message": ..., "traceback": ...}`` (``failed`` only).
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
    def from_dict(cls, data: dict[str, Any]) -> RunRecord:
        """Inverse of :meth:`to_dict`.

        Raises ``ValueError`` when ``data`` has no usable run index (not a dict, ``index``
        missing or not an integer >= 0).  Any other defect (an unknown status, ``ok``
        without a result dict, a non-dict error, a wrong ``wall_time``) gives a
        ``failed`` record that says what was wrong, so the run is redone, never counted
        as finished.
        """
        if not isinstance(data, dict):
            raise ValueError(f"a run record is a JSON object, not {type(data).__name__}")
        index = data.get("index")
        if type(index) is not int or index < 0:  # bool and float are not run indices
            raise ValueError(f"run record index {index!r} is not an integer >= 0")
        status, result, error = data.get("status"), data.get("result"), data.get("error")
        wall = data.get("wall_time", 0.0)
        key = data.get("spawn_key", [])
        problem = None
        if status not in STATUSES:
            problem = f"unknown status {str(status)[:40]!r}"
        elif status == "ok" and not isinstance(result, dict):
            problem = f"status ok but result is {type(result).__name__}, not a dict"
        elif status != "ok" and error is not None and not isinstance(error, dict):
            problem = f"error is {type(error).__name__}, not a dict"
        if type(wall) not in (int, float) or not math.isfinite(wall):
            wall = 0.0
        if not (isinstance(key, list) and all(type(k) is int for k in key)):
            key = []
        if problem is not None:
            return cls(index, "failed", error={"type": "MalformedRecord", "message": problem,
                                               "traceback": ""},
                       wall_time=float(wall), spawn_key=key)  # fmt: skip
        return cls(
            index=index,
            status=str(status),
            result=result if status == "ok" else None,
            error={str(k): str(v) for k, v in error.items()} if isinstance(error, dict) else None,
            wall_time=float(wall),
            spawn_key=key,
        )


@dataclass
class ExperimentResult:
    """All runs ``0..n-1`` of an experiment (sorted by index) and what this call did.

    ``records`` holds the latest record of every run that has one; ``n_resumed`` runs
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


def make_run_specs(
    n: int, seed: int | np.random.SeedSequence, params: dict[str, Any] | None = None
) -> list[RunSpec]:
    """The ``n`` run specs of an experiment: run ``i`` gets child ``i`` of ``SeedSequence(seed)``."""
    if n < 1:
        raise ExperimentError(f"n = {n}: the number of runs must be at least 1")
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    # Build the children explicitly (what spawn(n) returns) so ``root`` is not mutated.
    children = [
        np.random.SeedSequence(root.entropy, spawn_key=(*root.spawn_key, i)) for i in range(n)
    ]
    common = dict(params or {})
    return [RunSpec(i, common, ss) for i, ss in enumerate(children)]


def execute_run(
    fn: Callable[[RunSpec], dict[str, Any]], spec: RunSpec, timeout: float | None = None
) -> dict[str, Any]:
    """Run ``fn(spec)`` and return its :class:`RunRecord` as a dict; never raises.

    Executed on the worker: an exception inside the run becomes a ``failed`` record with
    its type, message and traceback, so one bad run never stops the others.  With
    ``timeout`` [s] (wall clock), a run still going after that long is stopped by
    ``SIGALRM`` and recorded with status ``timeout``.  The alarm needs the main thread of
    a POSIX process (the local pool's workers and ``workers=1`` from a script or the CLI);
    elsewhere (Dask's worker threads) the budget is not enforced and a warning says so.
    """
    start = time.perf_counter()
    try:
        with _alarm(timeout):
            result = fn(spec)
        if not isinstance(result, dict):
            raise TypeError(f"run function returned {type(result).__name__}, expected dict")
        record = RunRecord(spec.index, "ok", result=_jsonable(result))
    except RunTimeout:
        record = RunRecord(spec.index, "timeout", error={
            "type": "Timeout",
            "message": f"the run took longer than --timeout {timeout:g} s and was stopped",
            "traceback": "",
        })  # fmt: skip
    except Exception as exc:
        record = RunRecord(spec.index, "failed", error=_error_dict(exc))
    record.wall_time = time.perf_counter() - start
    record.spawn_key = list(spec.seed.spawn_key)
    return record.to_dict()


@contextmanager
def _alarm(timeout: float | None) -> Iterator[None]:
    """Raise :class:`RunTimeout` in this thread after ``timeout`` seconds of wall clock."""
    if timeout is None:
        yield
        return
    if not hasattr(signal, "setitimer") or threading.current_thread() is not threading.main_thread():
        log.warning("--timeout is not enforced here (not the main thread of a POSIX process)")
        yield
        return

    with sigalrm_after(float(timeout), RunTimeout):
        yield


@contextmanager
def sigalrm_after(seconds: float, exc: type[BaseException]) -> Iterator[None]:
    """Raise ``exc`` in the main thread after ``seconds`` (``SIGALRM``), nesting politely:
    an alarm already pending that fires first is left alone, and one that fires later is
    re-armed with its remaining time when the block ends."""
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


def _error_dict(exc: BaseException) -> dict[str, str]:
    return {
        "type": type(exc).__name__,
        "message": str(exc),
        "traceback": "".join(traceback.format_exception(exc))[-4000:],
    }


def _jsonable(value: Any, strict: bool = True) -> Any:
    """Numpy scalars/arrays into plain JSON values; ``strict``: NaN/inf -> None."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v, strict) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v, strict) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist(), strict)
    if isinstance(value, np.generic):
        value = value.item()
    if strict and isinstance(value, float) and not math.isfinite(value):
        return None
    return value


# -- the run store -----------------------------------------------------------------------------
class RunStore:
    """``experiment.json`` + ``runs.jsonl`` in one directory (see the module docstring)."""

    def __init__(self, out: str | Path) -> None:
        self.out = Path(out)

    @property
    def runs_path(self) -> Path:
        """Path of ``runs.jsonl``."""
        return self.out / RUNS_FILE

    @property
    def lock_path(self) -> Path:
        """Path of ``experiment.lock``."""
        return self.out / LOCK_FILE

    @contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the directory's exclusive lock (``fcntl.flock``) while the block runs.

        Raises
        ------
        ExperimentLocked
            Another process holds it (it is running or resuming this experiment).
        """
        self._mkdir()
        try:
            import fcntl
        except ImportError:  # not POSIX: no lock, as before
            yield
            return
        try:
            # O_CLOEXEC (Python's default): workers and the forkserver never inherit it.
            fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise ExperimentError(f"--out {self.out}: cannot create {LOCK_FILE} ({exc.strerror})") from None
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    raise ExperimentError(f"--out {self.out}: cannot lock {LOCK_FILE} ({exc.strerror})") from None
                holder = os.pread(fd, 64, 0).decode("ascii", "replace").strip()
                who = f" (pid {holder})" if holder.isdigit() else ""
                raise ExperimentLocked(
                    f"--out {self.out}: another uuvplan process{who} is running this experiment; "
                    "wait for it to finish, or use another --out"
                ) from None
            # The holder's pid, for the message above (informative only: the lock is the flock).
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            yield
        finally:
            os.close(fd)  # releases the lock

    def _mkdir(self) -> None:
        try:
            self.out.mkdir(parents=True, exist_ok=True)
        except (FileExistsError, NotADirectoryError):
            raise ExperimentError(f"--out {self.out}: a file is in the way; give a directory") from None
        except OSError as exc:
            raise ExperimentError(f"--out {self.out}: cannot create it ({exc.strerror})") from None

    def open(self, identity: dict[str, Any]) -> None:
        """Create the directory, or check that an existing one holds the same experiment."""
        self._mkdir()
        path = self.out / EXPERIMENT_FILE
        # Compare what JSON keeps (tuples become lists; inf stays inf: a scenario may hold it).
        identity = json.loads(json.dumps(_jsonable(identity, strict=False)))
        if path.exists() or path.is_symlink():
            stored = read_experiment_file(path)
            if stored.get("identity") != identity:
                diff = _describe_diff(stored.get("identity") or {}, identity)
                raise ExperimentError(
                    f"--out {self.out} holds a different experiment (differs in {diff}); "
                    "use a new --out directory or the same options"
                )
            return
        if self.runs_path.exists():
            raise ExperimentError(
                f"{self.runs_path} exists without {EXPERIMENT_FILE}; use a new --out directory"
            )
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps({"format": FORMAT_VERSION, "identity": identity}, indent=1))
        os.replace(tmp, path)

    def load(self, repair: bool = False) -> dict[int, RunRecord]:
        """Latest record per run index.

        A last line without its newline (a crash mid-write) is not a record: with
        ``repair`` (the lock held) it is cut off the file, so the redone run's line starts
        on a line of its own.  Other unreadable lines are skipped with a warning; a line
        that names its run but is malformed counts as a failed run (see
        :meth:`RunRecord.from_dict`).
        """
        records: dict[int, RunRecord] = {}
        path = self.runs_path
        if not path.exists():
            return records
        if not path.is_file():
            raise ExperimentError(f"{path}: not a regular file; use a new --out directory")
        data = path.read_bytes()
        end = len(data)
        if data and not data.endswith(b"\n"):
            end = data.rfind(b"\n") + 1
            log.warning("%s: the last line is truncated (an interrupted write); that run is redone",
                        path)  # fmt: skip
            if repair:
                with path.open("r+b") as fh:
                    fh.truncate(end)
                    fh.flush()
                    os.fsync(fh.fileno())
        for lineno, raw in enumerate(data[:end].split(b"\n"), start=1):
            if not raw.strip():
                continue
            try:
                rec = RunRecord.from_dict(json.loads(raw.decode("utf-8")))
            except (ValueError, RecursionError):  # JSONDecodeError, UnicodeDecodeError included
                log.warning("%s:%d: unreadable run record skipped", path, lineno)
                continue
            records[rec.index] = rec
        return records

    def append(self, record: RunRecord) -> None:
        """Append one record as one whole line (write until done, then fsync).

        ``O_APPEND`` puts every write at the end of the file; a regular file takes the
        whole line in one ``write`` except on a full disk, where the loop either finishes
        the line or raises (the partial line is then cut off on the next resume).
        """
        line = (json.dumps(record.to_dict(), allow_nan=False) + "\n").encode()
        try:
            fd = os.open(self.runs_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        except OSError as exc:
            raise ExperimentError(f"{self.runs_path}: cannot write ({exc.strerror})") from None
        try:
            view = memoryview(line)
            while view:
                written = os.write(fd, view)
                view = view[written:]
            os.fsync(fd)
        except OSError as exc:
            raise ExperimentError(f"{self.runs_path}: cannot write ({exc.strerror})") from None
        finally:
            os.close(fd)


def read_experiment_file(path: Path) -> dict[str, Any]:
    """``experiment.json`` as a dict with a dict ``identity``; ExperimentError otherwise."""
    bad = f"{path}: not a uuvplan experiment file; use a new --out directory"
    try:
        if not path.is_file():
            raise ExperimentError(f"{path}: not a regular file; use a new --out directory")
        if path.stat().st_size > MAX_EXPERIMENT_FILE:
            raise ExperimentError(bad)
        stored = json.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise ExperimentError(f"{path}: no such file; run the experiment first") from None
    except OSError as exc:
        raise ExperimentError(f"{path}: cannot read ({exc.strerror})") from None
    except (ValueError, RecursionError):  # not UTF-8, not JSON, nested too deep
        raise ExperimentError(bad) from None
    if not isinstance(stored, dict) or not isinstance(stored.get("identity"), dict):
        raise ExperimentError(bad)
    return stored


def _diff_keys(a: dict[str, Any], b: dict[str, Any], prefix: str = "") -> list[str]:
    """Dotted paths of the keys whose values differ (nested dicts compared key by key)."""
    keys = []
    for k in sorted(set(a) | set(b)):
        va, vb = a.get(k), b.get(k)
        if isinstance(va, dict) and isinstance(vb, dict):
            keys += _diff_keys(va, vb, f"{prefix}{k}.")
        elif va != vb:
            keys.append(f"{prefix}{k}")
    return keys


def _describe_diff(stored: dict[str, Any], new: dict[str, Any]) -> str:
    """``seed 1 -> 2, params.sigma 500 -> 250`` (at most 4 keys, then ``and N more``)."""
    keys = _diff_keys(stored, new)
    if not keys:
        return "its file format"

    def at(d: Any, path: str) -> Any:
        for part in path.split("."):
            d = d.get(part) if isinstance(d, dict) else None
        return d

    def short(v: Any) -> str:
        text = json.dumps(v)
        return text if len(text) <= 30 else text[:27] + "..."

    parts = [f"{k} {short(at(stored, k))} -> {short(at(new, k))}" for k in keys[:4]]
    if len(keys) > 4:
        parts.append(f"and {len(keys) - 4} more")
    return ", ".join(parts)


# -- executors -----------------------------------------------------------------------------------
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


class _SerialExecutor(cf.Executor):
    """Runs each submitted call at once in this process (for ``workers=1``)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
        future: cf.Future[Any] = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            future.set_exception(exc)
        return future


@contextmanager
def open_executor(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """The executor for ``workers`` / ``scheduler`` (see the module docstring); closes it after."""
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
    if n == 1:
        yield _SerialExecutor()
        return
    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    context = multiprocessing.get_context(method)
    if method == "forkserver":
        _forkserver_dies_with_parent(context)
    pool = cf.ProcessPoolExecutor(
        max_workers=n, mp_context=context, initializer=_worker_init, initargs=(os.getpid(),)
    )
    try:
        yield pool
    except BaseException:
        # Interrupted (Ctrl-C): do not wait for the runs in flight; finished ones are stored.
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


#: ``prctl`` option: the signal the kernel sends a process when its parent dies (Linux).
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """Ask the kernel to SIGKILL this process when its parent (thread) dies (Linux only)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # no libc prctl: the pid watchdog below still works
        pass


def _worker_init(parent_pid: int) -> None:
    """Pool worker start-up: exit as soon as ``parent_pid`` (the experiment's process) dies.

    A pool worker blocks reading its call queue, whose write end the other workers hold
    too, so it never sees EOF when the parent is killed: without this it lives on, and the
    forkserver with it (every worker holds the forkserver's alive pipe).  Two guards:
    ``PR_SET_PDEATHSIG`` (the kernel kills the worker when its direct parent dies: the
    forkserver, or the experiment's process with ``spawn``) and a daemon thread that waits
    on a pidfd of ``parent_pid`` (or polls it) and ends the process when it is gone.
    """
    _die_with_parent()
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


def _forkserver_dies_with_parent(context: Any) -> None:
    """Have the forkserver (started on the first pool) killed when this process dies.

    The forkserver is a per-process singleton; it imports its preload modules at start, so
    :mod:`uuvplan.experiments._deathsig` sets ``PR_SET_PDEATHSIG`` there.  The kernel ties
    that signal to the *thread* that started the forkserver, so only the main thread, which
    lives as long as the process, arms it; from other threads the workers' own guards
    (:func:`_worker_init`) still end them, and the forkserver exits once they are gone.
    """
    if threading.current_thread() is not threading.main_thread():
        return
    from multiprocessing import forkserver

    preload = list(getattr(forkserver._forkserver, "_preload_modules", ["__main__"]))
    module = "uuvplan.experiments._deathsig"
    if module not in preload:
        context.set_forkserver_preload([*preload, module])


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
        Wall-clock budget of one run [s]; a run that exceeds it is stopped and recorded
        with status ``timeout`` (see :func:`execute_run`).  Not part of the identity.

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
    if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
        raise ExperimentError(f"--timeout {timeout}: give a number of seconds > 0")
    make_run_specs(n, seed, params)  # bad n fails before anything is created
    if out is None:
        return _run_experiment(fn, n, seed, params, name, None, workers, scheduler, executor,
                               progress, stop_after, on_record, timeout)  # fmt: skip
    store = RunStore(out)
    with store.lock():
        return _run_experiment(fn, n, seed, params, name, store, workers, scheduler, executor,
                               progress, stop_after, on_record, timeout)  # fmt: skip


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
) -> ExperimentResult:
    t_start = time.perf_counter()
    out = store.out if store is not None else None
    params = dict(params or {})
    specs = make_run_specs(n, seed, params)
    done: dict[int, RunRecord] = {}
    if store is not None:
        store.open({"name": name, "seed": seed, "params": params})
        done = {i: r for i, r in store.load(repair=True).items() if i < n}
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
            ctx = _borrowed(executor) if executor is not None else open_executor(workers, scheduler)
            with ctx as ex:
                for record in _execute_all(ex, fn, pending, timeout):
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


def _execute_all(
    ex: cf.Executor,
    fn: Callable[[RunSpec], dict[str, Any]],
    specs: Sequence[RunSpec],
    timeout: float | None = None,
) -> Iterable[RunRecord]:
    """Submit every spec; yield records as runs complete (a dead worker -> a failed record)."""
    if isinstance(ex, _SerialExecutor):  # one at a time, so each record is stored at once
        for spec in specs:
            yield RunRecord.from_dict(execute_run(fn, spec, timeout))
        return
    futures = {ex.submit(execute_run, fn, spec, timeout): spec for spec in specs}
    try:
        for fut in cf.as_completed(futures):
            spec = futures[fut]
            try:
                data = fut.result()
                yield RunRecord.from_dict(data)
            except Exception as exc:
                yield RunRecord(
                    spec.index,
                    "failed",
                    error=_error_dict(exc),
                    spawn_key=list(spec.seed.spawn_key),
                )
    finally:
        for fut in futures:
            fut.cancel()


def load_experiment(out: str | Path, n: int | None = None) -> ExperimentResult:
    """Read an experiment directory written by :func:`run_experiment` (no runs executed)."""
    store = RunStore(out)
    identity = read_experiment_file(store.out / EXPERIMENT_FILE)["identity"]
    records = store.load()
    if n is not None:
        records = {i: r for i, r in records.items() if i < n}
    n_eff = n if n is not None else (max(records) + 1 if records else 0)
    return ExperimentResult(
        name=identity.get("name", "experiment"),
        seed=identity.get("seed", 0),
        n=n_eff,
        params=identity.get("params", {}),
        records=[records[i] for i in sorted(records)],
        out=store.out,
        n_resumed=len(records),
        interrupted=len(records) < n_eff,
    )


# -- a cheap deterministic run function -----------------------------------------------------------
def probe_run(spec: RunSpec) -> dict[str, Any]:
    """A cheap deterministic run that consumes its stream: for tests and cluster checks.

    ``params``: ``size`` (samples drawn, default 1000), ``fail_at`` (list of run indices
    that raise ``RuntimeError``), ``sleep`` (seconds to wait, default 0).  Returns summary
    statistics of the draws, which differ from run to run and repeat exactly for a seed.
    """
    size = int(spec.params.get("size", 1000))
    if spec.index in set(spec.params.get("fail_at", [])):
        raise RuntimeError(f"probe run {spec.index} fails on purpose")
    if spec.params.get("sleep"):
        time.sleep(float(spec.params["sleep"]))
    rng = spec.rng()
    x = rng.normal(size=size)
    return {
        "index": spec.index,
        "mean": float(x.mean()),
        "std": float(x.std(ddof=1)) if size > 1 else 0.0,
        "max": float(x.max()),
        "k": int(rng.integers(0, 1_000_000)),
    }
