"""What a person reads from an experiment: run numbers, identity mismatches, progress lines."""

from __future__ import annotations

import io
import logging
import re

import pytest

from uuvplan.cli import build_parser, main
from uuvplan.experiments.runner import ExperimentError, RunStore, probe_run, run_experiment
from uuvplan.report.progress import LineProgress, mission_progress_lines


def test_changed_seed_names_only_the_seed(tmp_path, capsys):
    from uuvplan.cli.experiment import _params

    args = build_parser().parse_args(["experiment", "trials", "--out", str(tmp_path)])
    RunStore(tmp_path).open({"name": "trials", "seed": 1, "params": _params(args)})
    assert main(["experiment", "trials", "--out", str(tmp_path), "--seed", "2", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "(differs in seed 1 -> 2);" in err and "format" not in err and "\n" not in err
    assert main(["experiment", "trials", "--out", str(tmp_path), "--sigma", "250", "--quiet"]) == 2
    assert "(differs in params.sigma 500.0 -> 250.0);" in capsys.readouterr().err


def test_identity_diff_lists_nested_keys_and_caps_the_list(tmp_path):
    store = RunStore(tmp_path)
    store.open({"name": "x", "seed": 1, "params": {"a": {"b": 1, "c": 2}, "d": 1}})
    with pytest.raises(ExperimentError, match=r"differs in params\.a\.c 2 -> 3\)"):
        store.open({"name": "x", "seed": 1, "params": {"a": {"b": 1, "c": 3}, "d": 1}})
    with pytest.raises(ExperimentError, match=r"and 2 more\)"):
        store.open({"name": "y", "seed": 2, "params": {"a": {"b": 2, "c": 3}, "d": 2, "e": 0}})


def test_runs_are_numbered_from_1_in_warnings_and_summaries(tmp_path, caplog, capsys):
    with caplog.at_level(logging.WARNING, logger="uuvplan.experiments.runner"):
        exp = run_experiment(probe_run, 4, 1, {"size": 10, "fail_at": [2]}, workers=1, progress=False)
    assert [r.index for r in exp.failed_records] == [2]  # 0-based inside (runs.jsonl)
    (msg,) = [r.getMessage() for r in caplog.records if "failed" in r.getMessage()]
    assert msg.startswith("experiment run 3 of 4 failed: RuntimeError")
    from uuvplan.cli.experiment import _report

    _report(exp, [])
    assert re.search(r"^  run 3: RuntimeError", capsys.readouterr().out, re.M)


def test_line_progress_per_run_and_throttled():
    buf = io.StringIO()
    bar = LineProgress(4, initial=1, desc="trials", stream=buf)
    for _ in range(3):
        bar.set_postfix(failed=0)
        bar.update(1)
    lines = buf.getvalue().splitlines()
    assert lines[0] == "trials: 1/4 runs already done"
    assert [ln.split(" runs")[0] for ln in lines[1:]] == ["trials: 2/4", "trials: 3/4", "trials: 4/4"]
    assert lines[-1].startswith("trials: 4/4 runs (100 %), failed 0, ")
    buf = io.StringIO()
    bar = LineProgress(50, stream=buf, interval=3600.0)
    for _ in range(50):
        bar.update(1)
    assert len(buf.getvalue().splitlines()) == 2  # the first and the last


def test_runner_writes_lines_when_stderr_is_not_a_terminal(capsys):
    run_experiment(probe_run, 3, 1, {"size": 10}, workers=1)  # progress=None; pytest's stderr is no tty
    err = capsys.readouterr().err.splitlines()
    assert [ln.split(" runs")[0] for ln in err] == ["experiment: 1/3", "experiment: 2/3", "experiment: 3/3"]
    run_experiment(probe_run, 3, 1, {"size": 10}, workers=1, progress=False)
    assert capsys.readouterr().err == ""


def test_mission_progress_lines():
    from types import SimpleNamespace

    buf = io.StringIO()
    cb = mission_progress_lines(buf)
    cb(SimpleNamespace(t=2084.0, remaining_time=12316.0, budget=14400.0, legs_done=3, visited=4,
                       last_station=10))
    line = buf.getvalue()
    assert line.startswith("mission: leg 3, t = 2,084 s (14 % of 14,400 s), 4 stations visited, "
                           "at station 11, ") and line.endswith(" elapsed\n")


def test_an_unsuccessful_run_is_reported_with_its_verdict(capsys):
    """A run that reached the goal but broke a limit says so, not just 'goal reached'."""
    from types import SimpleNamespace

    from uuvplan.cli.experiment import _report

    ok = SimpleNamespace(index=0, result={"success": False, "message": "goal reached",
                                          "verdict": "GOAL REACHED WITH 2 LIMIT VIOLATIONS"})
    old = SimpleNamespace(index=1, result={"success": False, "message": "goal reached", "collisions": 3})
    exp = SimpleNamespace(ok_records=[ok, old], failed_records=[], records=[ok, old], n=2, n_resumed=0,
                          n_executed=2, wall_time=1.0, name="montecarlo")
    _report(exp, [])
    out = capsys.readouterr().out
    assert "run 1 unsuccessful: GOAL REACHED WITH 2 LIMIT VIOLATIONS (goal reached)" in out
    assert "run 2 unsuccessful: goal reached 3 collision samples" in out  # a record of an older version
