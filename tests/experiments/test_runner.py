"""The experiment runner: determinism across executors, streaming, resuming, failures."""

from __future__ import annotations

import json

import numpy as np
import pytest

from uuvplan.experiments.runner import (
    ExperimentError,
    RunSpec,
    load_experiment,
    make_run_specs,
    parse_scheduler,
    probe_run,
    run_experiment,
)

PARAMS = {"size": 200, "fail_at": [3]}


def _results(exp):
    return {r.index: (r.status, r.result) for r in exp.records}


def test_specs_are_the_spawned_children_and_not_mutated():
    specs = make_run_specs(5, 42)
    spawned = np.random.SeedSequence(42).spawn(5)
    for spec, ss in zip(specs, spawned, strict=True):
        assert spec.seed.spawn_key == ss.spawn_key
        assert np.array_equal(spec.seed.generate_state(4), ss.generate_state(4))
    a = [s.generate_state(2).tolist() for s in specs[0].child_seeds(2)]
    b = [s.generate_state(2).tolist() for s in specs[0].child_seeds(2)]
    assert a == b and a[0] != a[1]
    # run i does not depend on n
    assert make_run_specs(3, 42)[2].rng().uniform() == make_run_specs(9, 42)[2].rng().uniform()


def test_same_seed_same_results_serial_process_pool_and_dask():
    pytest.importorskip("distributed")
    serial = run_experiment(probe_run, 6, 7, PARAMS, workers=1, progress=False)
    pool = run_experiment(probe_run, 6, 7, PARAMS, workers=2, progress=False)
    dask = run_experiment(probe_run, 6, 7, PARAMS, scheduler="local:2", progress=False)
    assert _results(serial) == _results(pool) == _results(dask)
    assert len({r.result["mean"] for r in serial.ok_records}) == 5  # streams differ per run
    other = run_experiment(probe_run, 6, 8, PARAMS, workers=1, progress=False)
    assert _results(other) != _results(serial)


def test_a_failing_run_is_recorded_and_the_others_finish(tmp_path):
    exp = run_experiment(probe_run, 5, 1, PARAMS, out=tmp_path, workers=2, progress=False)
    assert [r.index for r in exp.ok_records] == [0, 1, 2, 4]
    (bad,) = exp.failed_records
    assert bad.index == 3 and bad.error["type"] == "RuntimeError"
    assert "fails on purpose" in bad.error["message"]
    lines = (tmp_path / "runs.jsonl").read_text().splitlines()
    assert len(lines) == 5 and all(json.loads(line)["index"] in range(5) for line in lines)


def test_resume_after_a_failing_run_retries_it(tmp_path):
    from experiment_fakes import FAIL_AT, fake_trial

    FAIL_AT.update({2})
    try:
        first = run_experiment(fake_trial, 6, 3, {"p": 1}, out=tmp_path, workers=1, progress=False)
    finally:
        FAIL_AT.clear()
    assert [r.index for r in first.failed_records] == [2]
    second = run_experiment(fake_trial, 6, 3, {"p": 1}, out=tmp_path, workers=1, progress=False)
    assert second.n_resumed == 5 and second.n_executed == 1 and not second.failed_records
    clean = run_experiment(fake_trial, 6, 3, {"p": 1}, workers=1, progress=False)
    assert _results(second) == _results(clean)
    # the failed attempt stays in the log; the latest record wins
    assert len((tmp_path / "runs.jsonl").read_text().splitlines()) == 7


def test_stop_after_then_resume_skips_finished_runs(tmp_path):
    calls = []
    first = run_experiment(
        probe_run, 8, 5, {}, out=tmp_path, workers=1, progress=False, stop_after=3,
        on_record=calls.append,
    )  # fmt: skip
    assert first.interrupted and len(first.records) == 3 and len(calls) == 3
    second = run_experiment(probe_run, 8, 5, {}, out=tmp_path, workers=2, progress=False)
    assert second.n_resumed == 3 and second.n_executed == 5 and second.complete
    clean = run_experiment(probe_run, 8, 5, {}, workers=1, progress=False)
    assert _results(second) == _results(clean)
    assert _results(load_experiment(tmp_path)) == _results(clean)


def test_a_larger_n_extends_the_experiment(tmp_path):
    run_experiment(probe_run, 3, 5, {}, out=tmp_path, workers=1, progress=False)
    more = run_experiment(probe_run, 5, 5, {}, out=tmp_path, workers=1, progress=False)
    assert more.n_resumed == 3 and more.n_executed == 2
    fewer = run_experiment(probe_run, 2, 5, {}, out=tmp_path, workers=1, progress=False)
    assert fewer.n_executed == 0 and len(fewer.records) == 2


def test_a_truncated_last_line_is_ignored_and_redone(tmp_path):
    run_experiment(probe_run, 4, 5, {}, out=tmp_path, workers=1, progress=False)
    path = tmp_path / "runs.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:3]) + lines[3][:20])  # a crash in the middle of a write
    again = run_experiment(probe_run, 4, 5, {}, out=tmp_path, workers=1, progress=False)
    assert again.n_resumed == 3 and again.n_executed == 1 and again.complete


def test_other_parameters_in_the_same_out_are_refused(tmp_path):
    run_experiment(probe_run, 2, 5, {"size": 10}, out=tmp_path, workers=1, progress=False)
    with pytest.raises(ExperimentError, match="new --out"):
        run_experiment(probe_run, 2, 5, {"size": 11}, out=tmp_path, workers=1, progress=False)
    with pytest.raises(ExperimentError, match="seed"):
        run_experiment(probe_run, 2, 6, {"size": 10}, out=tmp_path, workers=1, progress=False)


def test_a_run_function_returning_no_dict_fails_cleanly():
    exp = run_experiment(_returns_list, 2, 1, workers=1, progress=False)
    assert all(r.error["type"] == "TypeError" for r in exp.records)


def _returns_list(spec: RunSpec):
    return [spec.index]


@pytest.mark.parametrize(
    ("address", "expected"),
    [("local:3", ("local", 3)), ("tcp://10.0.0.5:8786", ("remote", "tcp://10.0.0.5:8786")),
     ("scheduler.example.org:8786", ("remote", "scheduler.example.org:8786"))],
)  # fmt: skip
def test_scheduler_addresses(address, expected):
    assert parse_scheduler(address) == expected


@pytest.mark.parametrize(
    "address", ["local", "local:0", "local:x", "tcp://host", "foo", "tcp://h:99999"]
)
def test_malformed_scheduler_addresses(address):
    with pytest.raises(ExperimentError, match="--scheduler"):
        parse_scheduler(address)


def test_bad_counts():
    with pytest.raises(ExperimentError, match="at least 1"):
        run_experiment(probe_run, 0, 1, progress=False)
    with pytest.raises(ExperimentError, match="--workers"):
        run_experiment(probe_run, 2, 1, workers=0, progress=False)


def _cost_threads_run(spec: RunSpec) -> dict:
    from uuvplan.path.threads import cost_threads

    return {"threads": cost_threads()}


def test_each_worker_splits_a_population_over_its_share_of_the_cores():
    # Workers fill the cores already: each gets cores // workers threads for a population's
    # cost (uuvplan.path.threads); one run at a time in this process gets the default.
    from uuvplan.path.threads import DEFAULT_MAX_THREADS, available_cores

    pool = run_experiment(_cost_threads_run, 3, 1, {}, workers=2, progress=False)
    assert [r["threads"] for _, r in _results(pool).values()] == [max(1, available_cores() // 2)] * 3
    serial = run_experiment(_cost_threads_run, 2, 1, {}, workers=1, progress=False)
    assert [r["threads"] for _, r in _results(serial).values()] == [min(DEFAULT_MAX_THREADS, available_cores())] * 2
