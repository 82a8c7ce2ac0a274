"""The forked figure worker (:mod:`uuvplan.report.figure_worker`): same files, errors raised here."""

from __future__ import annotations

import os
import sys
import threading

import pytest

from uuvplan.report import figure_worker

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the worker forks on Linux only")


@pytest.fixture
def single_threaded():
    """Tests that need the worker to fork here: in a full run an earlier test may have left a
    thread in this process (a thread pool, numba's threading layer), and then the worker rightly
    declines; the same checks run in a fresh process in :func:`test_the_worker_in_a_fresh_process`."""
    if not figure_worker._single_threaded():
        pytest.skip("another thread runs in this test process: the worker (rightly) does not fork here")


def test_the_worker_in_a_fresh_process(tmp_path):
    # The fork path, whatever earlier tests left running in this process: jobs drawn in a child,
    # back in order; a job the child could not do drawn in the parent; an error raised here.
    import subprocess
    import textwrap

    script = textwrap.dedent(f"""
        import os, pathlib
        from uuvplan.report import figure_worker
        os.environ[figure_worker.WORKER_ENV] = "1"
        parent = os.getpid()
        tmp = pathlib.Path({str(tmp_path)!r})
        def writer(path, only_here=False):
            def job():
                if only_here and os.getpid() != parent:
                    raise RuntimeError("only in the parent")
                path.write_text(str(os.getpid()))
                return path
            return job
        paths = [tmp / f"{{k}}.txt" for k in range(3)]
        worker = figure_worker.start([writer(paths[0]), writer(paths[1], True), writer(paths[2])])
        assert worker is not None
        assert worker.wait() == paths
        pids = [int(p.read_text()) for p in paths]
        assert pids[0] != parent and pids[2] != parent and pids[1] == parent, pids
        def broken():
            raise OSError(28, "No space left on device")
        try:
            figure_worker.start([broken]).wait()
        except OSError as exc:
            print("raised:", exc)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "raised: [Errno 28] No space left on device" in done.stdout


def _writer(path, *, fail_in_child: bool = False):
    parent = os.getpid()

    def job():
        if fail_in_child and os.getpid() != parent:
            raise RuntimeError("only in the worker")
        path.write_text(f"written by {os.getpid()}")
        return path

    return job


def test_jobs_run_in_a_child_and_come_back_in_order(tmp_path, monkeypatch, single_threaded):
    monkeypatch.setenv(figure_worker.WORKER_ENV, "1")
    paths = [tmp_path / f"{k}.txt" for k in range(3)]
    worker = figure_worker.start([_writer(p) for p in paths])
    assert worker is not None
    assert worker.wait() == paths
    assert all(p.read_text() != f"written by {os.getpid()}" for p in paths)  # the child drew them


def test_a_job_the_child_could_not_do_is_done_here(tmp_path, monkeypatch, single_threaded):
    monkeypatch.setenv(figure_worker.WORKER_ENV, "1")
    good, bad = tmp_path / "good.txt", tmp_path / "bad.txt"
    worker = figure_worker.start([_writer(good), _writer(bad, fail_in_child=True)])
    assert worker is not None
    assert worker.wait() == [good, bad]
    assert bad.read_text() == f"written by {os.getpid()}"


def test_an_error_is_raised_here_as_without_a_worker(tmp_path, monkeypatch, single_threaded):
    monkeypatch.setenv(figure_worker.WORKER_ENV, "1")

    def broken():
        raise OSError(28, "No space left on device")

    worker = figure_worker.start([broken])
    assert worker is not None
    with pytest.raises(OSError, match="No space left"):
        worker.wait()


def test_no_fork_when_turned_off_or_with_other_threads(monkeypatch, single_threaded):
    monkeypatch.setenv(figure_worker.WORKER_ENV, "0")
    assert figure_worker.start([lambda: None]) is None  # type: ignore[list-item, return-value]
    monkeypatch.setenv(figure_worker.WORKER_ENV, "1")
    assert figure_worker.start([]) is None
    stop = threading.Event()
    thread = threading.Thread(target=stop.wait)
    thread.start()
    try:
        assert not figure_worker.worker_possible()  # a fork would copy a process with a thread
    finally:
        stop.set()
        thread.join()
    assert figure_worker.worker_possible()


def test_a_busy_machine_gets_no_worker(monkeypatch):
    monkeypatch.delenv(figure_worker.WORKER_ENV, raising=False)
    monkeypatch.setattr(figure_worker, "_single_threaded", lambda: True)  # the load rule alone
    monkeypatch.setattr(figure_worker, "_cpus", lambda: 2)
    monkeypatch.setattr(os, "getloadavg", lambda: (3.5, 3.0, 2.0))
    monkeypatch.setattr(figure_worker, "_runnable_now", lambda: 3)  # busy now too
    assert not figure_worker.worker_possible()
    monkeypatch.setattr(figure_worker, "_runnable_now", lambda: None)  # unknown: the average decides
    assert not figure_worker.worker_possible()
    # missions one after another: the damped average is high, but only this process runs now
    monkeypatch.setattr(figure_worker, "_runnable_now", lambda: 1)
    assert figure_worker.worker_possible()
    monkeypatch.setattr(figure_worker, "_runnable_now", lambda: 3)
    monkeypatch.setattr(os, "getloadavg", lambda: (1.1, 1.0, 1.0))
    assert figure_worker.worker_possible()
    monkeypatch.setattr(figure_worker, "_cpus", lambda: 1)
    assert not figure_worker.worker_possible()


def test_the_runnable_count_is_read_from_the_kernel():
    now = figure_worker._runnable_now()
    assert now is None or now >= 1  # this process is running as it reads


def test_stop_ends_the_child_and_its_file_in_progress(tmp_path, monkeypatch, single_threaded):
    import time

    monkeypatch.setenv(figure_worker.WORKER_ENV, "1")
    partial = tmp_path / ".half.tmp"

    def slow():
        from uuvplan.report.figure_basics import PARTIAL_FILES

        PARTIAL_FILES.add(partial)  # what save_png_atomic does with its temporary file
        partial.write_text("half")
        time.sleep(60)
        return partial

    worker = figure_worker.start([slow])
    assert worker is not None
    for _ in range(3000):  # until the child is inside the job (or 30 s: then it is stopped before)
        if partial.exists():
            break
        time.sleep(0.01)
    worker.stop()
    assert worker._process.exitcode is not None  # ended, not left running
    assert not partial.exists()


def test_idle_cost_threads_do_not_stop_the_worker(monkeypatch, single_threaded):
    # The population cost's thread pool (uuvplan.path.threads) outlives the flight: the worker
    # ends its idle threads before it decides, so a mission's report still forks.
    from uuvplan.path import threads

    monkeypatch.setenv(figure_worker.WORKER_ENV, "1")
    threads.set_cost_threads(2)
    try:
        assert threads.map_chunks(lambda a, b: a, [(0, 1), (1, 2)]) == [0, 1]
        assert threading.active_count() > 1
        assert figure_worker.worker_possible()
        assert threading.active_count() == 1
    finally:
        threads.set_cost_threads(None)
