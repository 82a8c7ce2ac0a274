"""The one strict runs.jsonl reader (issue 23, item 10): a record of the wrong type, out
of range or inconsistent is an error run to redo, never a traceback and never a finished
run; duplicates are resolved deliberately."""

from __future__ import annotations

import copy
import json
import math

import pytest
from experiment_fakes import fake_trial
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uuvplan.experiments.records import RecordError, read_record
from uuvplan.experiments.results import check_montecarlo, check_trial
from uuvplan.experiments.runner import RunStore, load_experiment, run_experiment
from uuvplan.experiments.tables import montecarlo_summary, table2

#: What a trial of a small scenario (1 h battery, 8 stations, values 1..10) recorded.
PARAMS = {"scenario": {"mission": {"time_budget": 3600.0},
                       "network": {"n_stations": 8, "value_max": 10, "stations": []}},
          "sigma": 100.0}  # fmt: skip
RESULT = {
    "run": 1, "success": True, "reached_goal": True, "global_replans": 3,
    "global_path_time": 1898.0070515847658, "residual_time": 1701.9929484152342,
    "total_value": 24.0, "visited_stations": 8, "total_cost": 1.0109838371040785,
    "cpu_time": 0.24, "wall_time": 3.09, "local_refinements": 1, "collisions": 0,
    "limit_violations": 0, "n_stations": 8, "route": [1, 2, 6, 5, 3, 7, 4, 8],
    "message": "goal reached", "verdict": "SUCCESS", "unused_battery": 0.4727758190042317,
    "stations_left": {}, "hollow": False, "left_summary": "none left",
}  # fmt: skip
RECORD = {"index": 1, "status": "ok", "result": RESULT, "error": None, "wall_time": 3.46, "spawn_key": [1]}


def _read(record, check=check_trial):
    return read_record(record, spawn_prefix=[], result_check=check, params=PARAMS)


def _with(**changes):
    rec = copy.deepcopy(RECORD)
    for key, value in changes.items():
        if value is _DROP:
            rec["result"].pop(key)
        else:
            rec["result"][key] = value
    return rec


_DROP = object()


def test_the_real_record_reads_as_ok():
    rec = _read(copy.deepcopy(RECORD))
    assert rec.ok and rec.result == RESULT and rec.spawn_key == [1]


@pytest.mark.parametrize(
    ("changes", "says"),
    [
        ({"total_value": "abc"}, "total_value"),  # once: could not convert string to float
        ({"run": _DROP}, "result.run"),  # once: KeyError: 'run'
        ({"run": 2}, "result.run"),
        ({"residual_time": math.nan}, "finite"),
        ({"residual_time": None}, "residual_time"),
        ({"success": "yes"}, "result.success"),
        ({"success": _DROP}, "result.success"),
        ({"residual_time": 99999.0, "global_path_time": 3600.0 - 99999.0}, "battery budget"),
        ({"residual_time": 1000.0}, "is not the budget"),
        ({"total_value": 777.0}, "total_value 777"),
        ({"global_replans": -1}, "global_replans"),
        ({"visited_stations": 2.5}, "visited_stations"),
        ({"visited_stations": 9, "route": [1, 2, 3, 4, 5, 6, 7, 8, 8]}, "more than the 8 stations"),
        ({"route": [1, 2, 8]}, "route has 3"),
        ({"collisions": 2}, "success is true with 2 collisions"),
        ({"verdict": "GOAL REACHED WITH 3 LIMIT VIOLATIONS"}, "verdict"),
        ({"unused_battery": 0.9}, "unused_battery"),
        ({"unused_battery": 1.5}, "unused_battery"),
        ({"hollow": "no"}, "hollow"),
        ({"stations_left": {"3": "tired"}}, "known reason"),
        ({"stations_left": {"99": "died"}}, "station '99'"),
        ({"stations_left": {"6": "died"}}, "which was visited"),
        ({"stations_left": ["3"]}, "stations_left"),
        ({"total_cost": "1.0"}, "total_cost"),
    ],
)  # fmt: skip
def test_an_impossible_result_is_an_error_run(changes, says):
    rec = _read(_with(**changes))
    assert not rec.ok and rec.status == "failed" and rec.error["type"] == "MalformedRecord"
    assert says in rec.error["message"], rec.error["message"]


@pytest.mark.parametrize(
    ("field", "value", "says"),
    [
        ("spawn_key", [5], "not run 2's"),
        ("spawn_key", None, "spawn_key"),
        ("spawn_key", [1.0], "spawn_key"),
        ("status", "done", "unknown status"),
        ("wall_time", -1.0, "wall_time"),
        ("wall_time", "3", "wall_time"),
        ("error", {"type": "x", "message": "y"}, "an error is recorded too"),
    ],
)
def test_an_inconsistent_record_is_an_error_run(field, value, says):
    rec = copy.deepcopy(RECORD)
    rec[field] = value
    got = _read(rec)
    assert not got.ok and got.error["type"] == "MalformedRecord" and says in got.error["message"]


@pytest.mark.parametrize("record", [{"index": 1, "status": "failed", "error": "boom", "wall_time": 0.0,
                                     "spawn_key": [1]},
                                    {"index": 1, "status": "timeout", "error": {"type": 3, "message": "m"},
                                     "wall_time": 0.0, "spawn_key": [1]},
                                    {"index": 1, "status": "failed", "result": {"run": 1},
                                     "error": {"type": "E", "message": "m"}, "wall_time": 0.0, "spawn_key": [1]}])  # fmt: skip
def test_a_malformed_error_record_is_still_an_error_run(record):
    got = _read(record)
    assert got.status == "failed" and got.error["type"] == "MalformedRecord"


def test_montecarlo_checks_the_station_range():
    params = {**PARAMS, "stations": [20, 50]}
    rec = copy.deepcopy(RECORD)
    got = read_record(rec, spawn_prefix=[], result_check=check_montecarlo, params=params)
    assert not got.ok and "n_stations" in got.error["message"]


# -- through the store and the runner ---------------------------------------------------------------
def _trials(tmp_path, n=3):
    return run_experiment(fake_trial, n, 1, {"p": 1}, name="trials", out=tmp_path, workers=1,
                          progress=False)  # fmt: skip


def _line(tmp_path, index):
    for raw in (tmp_path / "runs.jsonl").read_text().splitlines():
        rec = json.loads(raw)
        if rec["index"] == index:
            return rec
    raise AssertionError(index)


def _append(tmp_path, rec, **dump):
    with (tmp_path / "runs.jsonl").open("a") as fh:
        fh.write(json.dumps(rec, **dump) + "\n")


@pytest.mark.parametrize(
    ("key", "value"),
    [("total_value", "abc"), ("run", None), ("residual_time", math.nan), ("success", "yes"),
     ("global_replans", 1.5), ("total_cost", [1])],
)  # fmt: skip
def test_a_tampered_record_is_redone_and_the_tables_never_raise(tmp_path, key, value):
    clean = _trials(tmp_path)
    rec = _line(tmp_path, 1)
    if value is None:
        rec["result"].pop(key)
    else:
        rec["result"][key] = value
    _append(tmp_path, rec)  # the latest record of run 2
    loaded = load_experiment(tmp_path, n=3)
    (bad,) = loaded.failed_records
    assert bad.index == 1 and bad.error["type"] == "MalformedRecord" and "line 4" in bad.error["message"]
    assert table2(loaded.results, n_runs=3).n_failed_runs == 1  # a table of the others, no traceback
    again = _trials(tmp_path)
    assert again.n_resumed == 2 and again.n_executed == 1 and not again.failed_records
    assert [r.result for r in again.records] == [r.result for r in clean.records]


def test_a_wrong_spawn_key_is_not_trusted(tmp_path):
    _trials(tmp_path)
    rec = _line(tmp_path, 2)
    rec["spawn_key"] = [7]
    _append(tmp_path, rec)
    assert not RunStore(tmp_path).load()[2].ok
    assert not load_experiment(tmp_path).records[2].ok


def test_the_latest_record_decides_and_conflicting_ok_records_are_redone(tmp_path):
    clean = _trials(tmp_path)
    # a failure after the ok record: the run is an error run again (retried)
    failed = {"index": 0, "status": "failed", "error": {"type": "E", "message": "m", "traceback": ""},
              "wall_time": 0.0, "spawn_key": [0]}  # fmt: skip
    _append(tmp_path, failed)
    assert load_experiment(tmp_path).records[0].status == "failed"
    again = _trials(tmp_path)
    assert again.n_executed == 1 and again.records[0].ok  # the retry appended after it
    # two ok records of one run that disagree: neither is trusted; the resume drops both
    other = _line(tmp_path, 2)
    other["result"]["total_value"] += 1.0
    _append(tmp_path, other)
    assert load_experiment(tmp_path).records[2].error["type"] == "MalformedRecord"
    assert "disagree" in load_experiment(tmp_path).records[2].error["message"]
    healed = _trials(tmp_path)
    assert healed.n_executed == 1 and [r.result for r in healed.records] == [r.result for r in clean.records]
    lines = [json.loads(raw) for raw in (tmp_path / "runs.jsonl").read_text().splitlines()]
    assert [r["index"] for r in lines].count(2) == 1  # only the redone record of run 3 is left
    assert all(r.ok for r in load_experiment(tmp_path).records)


def test_a_fresh_run_with_an_impossible_record_is_an_error_run():
    exp = run_experiment(_says_yes, 2, 1, {}, name="trials", workers=1, progress=False)
    assert [r.status for r in exp.records] == ["failed", "failed"]
    assert "result.success" in exp.records[0].error["message"]


def _says_yes(spec):
    return {"run": spec.index, "success": "yes"}


# -- property tests -----------------------------------------------------------------------------------
JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-10**20, 10**20) | st.floats(allow_nan=True) | st.text(max_size=8),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=4),
    max_leaves=12,
)  # fmt: skip


def _consumable(rec):
    """A record the reader passed must feed the tables without raising."""
    if rec.ok:
        table2([rec.result], n_runs=1).to_markdown()
        montecarlo_summary([rec.result], n_runs=1).to_markdown()


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(key=st.sampled_from(sorted(RESULT)), value=JSON)
def test_any_value_in_any_result_field_is_read_or_refused_never_raised(key, value):
    rec = _with(**{key: value})
    got = _read(rec)
    assert got.ok or got.error["type"] == "MalformedRecord"
    _consumable(got)


@settings(max_examples=300, deadline=None)
@given(key=st.sampled_from(["index", "status", "result", "error", "wall_time", "spawn_key"]), value=JSON)
def test_any_value_in_any_record_field_is_read_or_refused(key, value):
    rec = copy.deepcopy(RECORD)
    rec[key] = value
    try:
        got = _read(rec)
    except RecordError:
        assert key == "index"  # only a record that names no run is skipped
        return
    assert got.ok or got.status == "failed"
    _consumable(got)


@settings(max_examples=150, deadline=None)
@given(data=st.dictionaries(st.sampled_from(sorted(RESULT)), JSON, max_size=len(RESULT)))
def test_arbitrary_result_objects_are_read_or_refused(data):
    rec = copy.deepcopy(RECORD)
    rec["result"] = data
    got = _read(rec)
    assert got.ok or got.error["type"] == "MalformedRecord"
    _consumable(got)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(lines=st.lists(st.one_of(JSON.map(lambda v: json.dumps(v).encode()),
                                st.binary(max_size=40).filter(lambda b: b"\n" not in b)),
                      min_size=1, max_size=6))  # fmt: skip
def test_a_runs_file_of_anything_loads_without_raising(tmp_path_factory, lines):
    out = tmp_path_factory.mktemp("runs")
    (out / "runs.jsonl").write_bytes(b"\n".join([json.dumps(RECORD).encode(), *lines]) + b"\n")
    records = RunStore(out).load(spawn_prefix=[], result_check=check_trial, params=PARAMS)
    assert all(r.ok or r.status in ("failed", "timeout") for r in records.values())
    for rec in records.values():
        _consumable(rec)
