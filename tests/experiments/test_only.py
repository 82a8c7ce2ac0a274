"""One run of an experiment looked at alone (issue 22, item 5): ``--only RUN`` flies it
again on its own stream, says whether it is bit-identical to its record, and writes its
mission report."""

from __future__ import annotations

import json

import pytest
from experiment_fakes import small_scenario_file

from uuvplan.cli import main
from uuvplan.experiments import protocols
from uuvplan.experiments.protocols import Flight, replay_run
from uuvplan.experiments.runner import ExperimentError, RunSpec, run_experiment


def _fake_flight(spec: RunSpec) -> Flight:
    draw = float(spec.rng().uniform())
    return Flight(None, None, {"run": spec.index, "success": True, "value": draw, "cpu_time": draw * 7})


def _fake_run(spec: RunSpec) -> dict:
    record = dict(_fake_flight(spec).record)
    record["cpu_time"] = 123.0  # measured: differs from run to run, never compared
    return record


def test_replay_is_the_recorded_run_and_says_when_a_record_differs(tmp_path, monkeypatch):
    monkeypatch.setitem(protocols.FLIGHTS, "trials", _fake_flight)
    params = {"p": 1}
    run_experiment(_fake_run, 5, 3, params, name="trials", out=tmp_path, workers=1, progress=False)
    replay = replay_run("trials", 3, 3, params, out=tmp_path)
    assert replay.identical and replay.compared == 3  # run, success, value; cpu_time left out
    assert replay.flight.record["value"] == replay.stored["value"]
    alone = replay_run("trials", 3, 3, params, out=None)  # no directory: nothing to compare with
    assert alone.stored is None and not alone.identical and alone.flight.record == replay.flight.record
    lines = (tmp_path / "runs.jsonl").read_text().splitlines()
    rec = json.loads(lines[3])
    rec["result"]["value"] += 1.0
    (tmp_path / "runs.jsonl").write_text("\n".join([*lines[:3], json.dumps(rec), *lines[4:]]) + "\n")
    changed = replay_run("trials", 3, 3, params, out=tmp_path)
    assert changed.stored is not None and changed.differences == ["value"] and not changed.identical
    with pytest.raises(ExperimentError, match="different experiment"):
        replay_run("trials", 3, 4, params, out=tmp_path)
    assert replay_run("trials", 7, 3, params, out=tmp_path).stored is None  # never run: nothing to compare


@pytest.mark.parametrize("argv", [["--only", "0"], ["--only", "-2"], ["--only", "2", "--scheduler", "local:2"]])
def test_bad_only_is_one_line(argv, tmp_path, capsys):
    assert main(["experiment", "trials", *argv, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --only") and err.count("\n") == 1


@pytest.mark.slow
@pytest.mark.parametrize("protocol", ["trials", "montecarlo"])
def test_only_reflies_a_run_bit_identical_and_writes_its_report(tmp_path, capsys, protocol):
    path = small_scenario_file(tmp_path)
    out = tmp_path / "exp"
    common = ["experiment", protocol, "--scenario", str(path), "--n", "2", "--out", str(out), "--sigma", "100",
              *(["--stations", "5-7"] if protocol == "montecarlo" else [])]  # fmt: skip
    assert main([*common, "--workers", "1", "--quiet"]) == 0
    capsys.readouterr()
    assert main([*common, "--only", "2"]) == 0
    printed = capsys.readouterr().out
    assert f"run 2: bit-identical to its record in {out}/runs.jsonl" in printed
    assert "Table I" in printed
    written = {p.name for p in (out / "run2").iterdir()}
    assert {"mission.json", "table1.csv", "table1.md", "fig9_mission_map.png"} <= written
