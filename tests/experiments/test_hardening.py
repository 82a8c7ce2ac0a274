"""Experiment directories under abuse: truncated and malformed records, two resumes into
one directory, a broken experiment.json, a run past its timeout, SIGKILL of the parent."""

from __future__ import annotations

import fcntl
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from uuvplan.cli import main
from uuvplan.experiments.runner import (
    ExperimentError,
    ExperimentLocked,
    RunRecord,
    RunStore,
    probe_run,
    run_experiment,
)


def _results(exp):
    return {r.index: (r.status, r.result) for r in exp.records}


def test_a_truncated_last_line_is_cut_off_and_the_run_redone(tmp_path):
    run_experiment(probe_run, 4, 5, {}, out=tmp_path, workers=1, progress=False)
    path = tmp_path / "runs.jsonl"
    lines = path.read_bytes().splitlines(keepends=True)
    path.write_bytes(b"".join(lines[:3]) + lines[3][:20])  # a crash in the middle of a write
    again = run_experiment(probe_run, 4, 5, {}, out=tmp_path, workers=1, progress=False)
    assert again.n_resumed == 3 and again.n_executed == 1 and again.complete
    # the fragment is gone: every line of the file is one whole JSON record
    text = path.read_bytes()
    assert text.endswith(b"\n")
    assert [json.loads(line)["index"] for line in text.splitlines()] == [0, 1, 2, 3]
    clean = run_experiment(probe_run, 4, 5, {}, workers=1, progress=False)
    assert _results(again) == _results(clean)


@pytest.mark.parametrize(
    "record",
    [
        {"index": 1, "status": "ok", "result": None},
        {"index": 1, "status": "ok"},
        {"index": 1, "status": "ok", "result": [1, 2]},
        {"index": 1, "status": "done", "result": {"a": 1}},
        {"index": 1, "status": "failed", "error": "boom"},
    ],
)
def test_a_malformed_record_is_an_error_run_and_is_redone(tmp_path, record):
    run_experiment(probe_run, 3, 5, {}, out=tmp_path, workers=1, progress=False)
    path = tmp_path / "runs.jsonl"
    with path.open("a") as fh:
        fh.write(json.dumps(record) + "\n")  # the latest record of run 1
    stored = RunStore(tmp_path).load()
    assert not stored[1].ok and stored[1].status == "failed"
    again = run_experiment(probe_run, 3, 5, {}, out=tmp_path, workers=1, progress=False)
    assert again.n_resumed == 2 and again.n_executed == 1 and again.complete
    assert _results(again) == _results(run_experiment(probe_run, 3, 5, {}, workers=1, progress=False))


@pytest.mark.parametrize("data", [{"index": -1, "status": "ok"}, {"index": 1.0}, {"index": True},
                                  [1], "x", None])  # fmt: skip
def test_a_record_without_a_run_index_is_refused(data):
    with pytest.raises(ValueError):
        RunRecord.from_dict(data)


def test_summary_does_not_count_an_ok_without_result_as_finished(tmp_path):
    from experiment_fakes import fake_trial

    from uuvplan.experiments.runner import load_experiment
    from uuvplan.experiments.tables import table2

    run_experiment(fake_trial, 3, 1, {"p": 1}, out=tmp_path, workers=1, progress=False, stop_after=2)
    with (tmp_path / "runs.jsonl").open("a") as fh:
        fh.write(json.dumps({"index": 2, "status": "ok", "result": None}) + "\n")
    exp = load_experiment(tmp_path, n=3)
    assert len(exp.ok_records) == 2 and len(exp.failed_records) == 1
    assert table2(exp.results, n_runs=3).n_failed_runs == 1  # not "finished 3"


@pytest.mark.parametrize("content", [b"[1, 2, 3]", b"\xff\xfe\x00garbage", b'{"identity": 3}',
                                     b"[" * 100_000, b"null"])  # fmt: skip
def test_a_broken_experiment_json_is_one_line(tmp_path, capsys, content):
    (tmp_path / "experiment.json").write_bytes(content)
    code = main(["experiment", "trials", "--out", str(tmp_path), "--quiet", "--n", "1"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1
    assert "experiment.json" in err and "Traceback" not in err


def test_experiment_json_as_a_directory_is_one_line(tmp_path):
    (tmp_path / "experiment.json").mkdir()
    with pytest.raises(ExperimentError, match="not a regular file"):
        RunStore(tmp_path).open({"name": "x", "seed": 1, "params": {}})


def test_a_second_resume_into_a_locked_directory_is_refused(tmp_path, capsys):
    out = tmp_path / "exp"
    out.mkdir()
    # Hold the lock as another process would: flock on the documented lock file.
    fd = os.open(out / "experiment.lock", os.O_RDWR | os.O_CREAT)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(ExperimentLocked, match="another uuvplan process"):
            run_experiment(probe_run, 2, 1, {}, out=out, workers=1, progress=False)
        assert not (out / "runs.jsonl").exists()  # nothing ran, nothing was written
        code = main(["experiment", "trials", "--out", str(out), "--quiet", "--n", "1"])
        err = capsys.readouterr().err
        assert code == 2 and err.startswith("error: ") and err.count("\n") == 1
        assert "wait for it" in err
    finally:
        os.close(fd)
    exp = run_experiment(probe_run, 2, 1, {}, out=out, workers=1, progress=False)
    assert exp.complete  # the lock is free again once its holder is gone


def test_the_lock_is_released_after_a_run(tmp_path):
    run_experiment(probe_run, 2, 1, {}, out=tmp_path, workers=1, progress=False)
    fd = os.open(tmp_path / "experiment.lock", os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # would raise if still held
    finally:
        os.close(fd)


def test_a_run_past_its_timeout_is_a_timeout_run(tmp_path):
    params = {"size": 10, "sleep": 3.0}
    exp = run_experiment(probe_run, 1, 1, params, out=tmp_path, workers=1, progress=False,
                         timeout=0.2)  # fmt: skip
    (rec,) = exp.records
    assert rec.status == "timeout" and not rec.ok and rec.error["type"] == "Timeout"
    assert rec.wall_time < 2.5  # stopped, not waited for
    assert RunStore(tmp_path).load()[0].status == "timeout"
    with pytest.raises(ExperimentError, match="--timeout"):
        run_experiment(probe_run, 1, 1, params, workers=1, progress=False, timeout=-1)


def test_timeout_in_the_process_pool():
    exp = run_experiment(probe_run, 2, 1, {"size": 10, "sleep": 3.0}, workers=2, progress=False,
                         timeout=0.2)  # fmt: skip
    assert [r.status for r in exp.records] == ["timeout", "timeout"]


def test_experiment_cli_timeout_option(tmp_path, capsys):
    assert main(["experiment", "trials", "--timeout", "0", "--out", str(tmp_path / "x")]) == 2
    assert "--timeout 0" in capsys.readouterr().err
    assert main(["experiment", "trials", "--timeout", "5", "--scheduler", "local:2",
                 "--out", str(tmp_path / "x")]) == 2  # fmt: skip
    assert "cannot be enforced on a Dask cluster" in capsys.readouterr().err
    with pytest.raises(SystemExit) as stop:  # argparse's usage error, one line
        main(["experiment", "trials", "--timeout", "nan", "--out", str(tmp_path / "x")])
    assert stop.value.code == 2 and capsys.readouterr().err.count("\n") == 1


def test_a_station_range_beyond_the_scenario_limit_is_one_line(tmp_path, capsys):
    code = main(["experiment", "montecarlo", "--stations", "20-20000", "--n", "1",
                 "--out", str(tmp_path / "x"), "--quiet"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error: --stations 20-20000: network.n_stations")
    assert err.count("\n") == 1


# -- SIGKILL of the parent, then resume -------------------------------------------------------------
_SCRIPT = textwrap.dedent(
    """
    import sys
    from uuvplan.experiments.runner import probe_run, run_experiment

    if __name__ == "__main__":
        run_experiment(probe_run, 10, 3, {"size": 50, "sleep": 0.15}, out=sys.argv[1],
                       workers=int(sys.argv[2]), progress=False)
    """
)


def _session_processes(sid: int) -> list[int]:
    """Live (not zombie) processes of session ``sid``, from /proc."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        state, session = fields[0], int(fields[3])
        if session == sid and state != "Z":
            pids.append(int(entry.name))
    return pids


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("workers", [2, 1])
def test_sigkill_of_the_parent_leaves_nothing_behind_and_resume_is_identical(tmp_path, workers):
    script = tmp_path / "exp.py"
    script.write_text(_SCRIPT)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, str(script), str(out), str(workers)],
                            start_new_session=True)  # fmt: skip
    runs = out / "runs.jsonl"
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline:  # kill it mid-way: some runs stored, some not
            if runs.exists() and runs.read_bytes().count(b"\n") >= 2:
                break
            assert proc.poll() is None, "the experiment ended before it could be killed"
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        left = _session_processes(proc.pid)
        deadline = time.monotonic() + 10
        while left and time.monotonic() < deadline:
            time.sleep(0.1)
            left = _session_processes(proc.pid)
        assert left == [], f"processes left behind after SIGKILL: {left}"
    finally:
        for pid in _session_processes(proc.pid):  # never leave them to the next test
            os.kill(pid, signal.SIGKILL)
    stored = RunStore(out).load()
    assert 2 <= len(stored) < 10
    resumed = run_experiment(probe_run, 10, 3, {"size": 50, "sleep": 0.15}, out=out, workers=2,
                             progress=False)  # fmt: skip
    assert resumed.complete and resumed.n_resumed == len(stored)
    clean = run_experiment(probe_run, 10, 3, {"size": 50}, workers=1, progress=False)
    assert _results(resumed) == _results(clean)
    lines = runs.read_bytes().splitlines()
    assert sorted(json.loads(line)["index"] for line in lines) == list(range(10))


def test_alarms_nest_politely():
    from uuvplan.experiments.runner import RunTimeout, sigalrm_after

    class Outer(BaseException):
        pass

    with pytest.raises(Outer):  # the outer alarm fires first: the inner one is not armed
        with sigalrm_after(0.2, Outer), sigalrm_after(30.0, RunTimeout):
            time.sleep(5)
    with pytest.raises(Outer):  # the inner one fires, then the outer one is re-armed
        with sigalrm_after(0.4, Outer):
            with pytest.raises(RunTimeout), sigalrm_after(0.05, RunTimeout):
                time.sleep(5)
            time.sleep(5)
    assert signal.getitimer(signal.ITIMER_REAL)[0] == 0.0


@pytest.mark.slow
def test_a_real_trial_past_its_timeout_is_listed_and_retried(tmp_path, capsys):
    out = tmp_path / "t"
    argv = ["experiment", "trials", "--n", "1", "--workers", "1", "--out", str(out), "--quiet",
            "--timeout", "0.3"]  # fmt: skip
    assert main(argv) == 1
    printed = capsys.readouterr().out
    assert "run 1: timed out: the run took longer than --timeout 0.3 s" in printed
    (rec,) = RunStore(out).load().values()
    assert rec.status == "timeout"
