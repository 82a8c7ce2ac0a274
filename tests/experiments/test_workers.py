"""The worker pool (issue 23, items 6-8): a run past its budget, or a worker that dies,
costs that run only; any positive budget works, ``inf`` means none."""

from __future__ import annotations

import math
import os
import signal
import time

import pytest
from experiment_fakes import lazy_import_run, pid_run, small_scenario_file, write_lazy_package

from uuvplan.experiments.alarm import MAX_TIMEOUT, sigalrm_after, timeout_budget
from uuvplan.experiments.runner import ExperimentError, RunStore, probe_run, run_experiment


def _results(exp):
    return {r.index: (r.status, r.result) for r in exp.records}


@pytest.mark.parametrize("workers", [1, 2])
def test_a_timeout_inside_a_lazy_import_costs_that_run_only(tmp_path, workers):
    """Run 1 is still importing when its budget ends: the in-place alarm of old left the
    package half-initialised and every later run of that process failed; its worker is
    now ended and replaced."""
    slow = list(range(workers))  # every worker's first run: each one is hit
    params = {"path": str(write_lazy_package(tmp_path / "pkgs")), "slow_at": slow, "sleep": 120.0}
    exp = run_experiment(lazy_import_run, 6, 1, params, out=tmp_path / "out", workers=workers,
                         progress=False, timeout=8.0)  # fmt: skip
    expected = ["timeout"] * workers + ["ok"] * (6 - workers)
    assert [r.status for r in exp.records] == expected, [r.error for r in exp.records]
    assert exp.records[0].error["type"] == "Timeout" and "replaced" in exp.records[0].error["message"]
    assert all(r.result["value"] == 42 for r in exp.ok_records)
    assert exp.records[0].wall_time < 60  # ended, not waited for


def test_a_worker_that_kills_itself_loses_only_its_run(tmp_path):
    params = {"size": 50, "kill_at": [1], "sleep": 0.1}
    exp = run_experiment(probe_run, 6, 4, params, out=tmp_path, workers=2, progress=False)
    assert exp.complete
    statuses = {r.index: r.status for r in exp.records}
    assert statuses == {0: "ok", 1: "failed", 2: "ok", 3: "ok", 4: "ok", 5: "ok"}
    died = exp.records[1].error
    assert died["type"] == "WorkerDied" and "SIGKILL" in died["message"]
    clean = run_experiment(probe_run, 6, 4, {"size": 50}, workers=1, progress=False)
    assert {i: r.result for i, r in enumerate(exp.records) if r.ok} == {
        i: r.result for i, r in enumerate(clean.records) if i != 1
    }
    assert RunStore(tmp_path).load()[1].status == "failed"  # an error run: retried on resume
    again = run_experiment(probe_run, 6, 4, params, out=tmp_path, workers=2, progress=False)
    assert again.n_resumed == 5 and again.n_executed == 1


def test_a_worker_killed_from_outside_mid_run_loses_only_its_run(tmp_path):
    import threading

    pids = tmp_path / "pids"
    pids.mkdir()
    params = {"pid_dir": str(pids), "hold_at": [2], "hold": 120.0, "sleep": 1.0}  # runs 4-6 not yet begun
    holder = pids / "2.pid"

    def kill_the_holder():  # as an operator, or the OOM killer, would
        deadline = time.monotonic() + 60
        while not (holder.exists() and holder.read_text()) and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.3)
        os.kill(int(holder.read_text()), signal.SIGKILL)

    killer = threading.Thread(target=kill_the_holder, daemon=True)
    killer.start()
    exp = run_experiment(pid_run, 6, 2, params, workers=2, progress=False)
    killer.join(5)
    statuses = [r.status for r in exp.records]
    assert statuses == ["ok", "ok", "failed", "ok", "ok", "ok"], [r.error for r in exp.records]
    assert exp.records[2].error["type"] == "WorkerDied"
    assert exp.records[2].wall_time < 60


def test_a_huge_budget_is_capped_and_inf_is_none():
    assert timeout_budget(1e10) == MAX_TIMEOUT and timeout_budget(math.inf) is None
    assert timeout_budget(None) is None and timeout_budget(2.5) == 2.5
    for bad in (math.nan, 0.0, -1.0, "5", True):
        with pytest.raises(ExperimentError, match="--timeout"):
            timeout_budget(bad)
    with sigalrm_after(1e10, RuntimeError):  # once an OverflowError
        assert 0 < signal.getitimer(signal.ITIMER_REAL)[0] <= MAX_TIMEOUT
    assert signal.getitimer(signal.ITIMER_REAL)[0] == 0.0
    with sigalrm_after(math.inf, RuntimeError):
        assert signal.getitimer(signal.ITIMER_REAL)[0] == 0.0


@pytest.mark.parametrize(("workers", "timeout"), [(2, 1e10), (1, math.inf), (1, 1e300)])
def test_any_positive_budget_runs_every_run(workers, timeout):
    exp = run_experiment(probe_run, 3, 1, {"size": 20}, workers=workers, progress=False, timeout=timeout)
    assert [r.status for r in exp.records] == ["ok", "ok", "ok"], [r.error for r in exp.records]
    clean = run_experiment(probe_run, 3, 1, {"size": 20}, workers=1, progress=False)
    assert _results(exp) == _results(clean)


def test_the_cli_budget_type():
    from uuvplan.cli.mission import _hard_stop, timeout_seconds

    assert timeout_seconds("1e10") == MAX_TIMEOUT and timeout_seconds("inf") is None
    assert timeout_seconds("0") == 0.0  # refused by the command's own one-line check
    with _hard_stop(timeout_seconds("1e10")):  # the mission's backstop alarm: no OverflowError
        pass
    assert signal.getitimer(signal.ITIMER_REAL)[0] == 0.0


def test_experiment_cli_timeout_values(tmp_path, capsys):
    from uuvplan.cli import main

    assert main(["experiment", "trials", "--timeout=-inf", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --timeout -inf") and err.count("\n") == 1
    # inf is no budget: nothing to enforce, so a Dask cluster is not refused for it
    assert main(["experiment", "trials", "--timeout", "inf", "--scheduler", "nowhere",
                 "--out", str(tmp_path / "x")]) == 2  # fmt: skip
    assert "--scheduler 'nowhere'" in capsys.readouterr().err


@pytest.mark.slow
def test_mission_cli_with_a_huge_timeout_flies(tmp_path, capsys):
    from uuvplan.cli import main

    path = small_scenario_file(tmp_path)
    code = main(["mission", "--scenario", str(path), "--out", str(tmp_path / "m"), "--quiet",
                 "--no-figures", "--timeout", "1e10"])  # fmt: skip
    assert code in (0, 1), capsys.readouterr().err
    assert "Traceback" not in capsys.readouterr().err
