"""The protocols: records from a mission trace, resuming gives the uninterrupted table."""

from __future__ import annotations

import pytest
from experiment_fakes import FAIL_AT, fake_montecarlo, fake_trial

from uuvplan.experiments.protocols import (
    local_cost_ratio,
    montecarlo_record,
    parse_station_range,
    run_montecarlo,
    run_trials,
    trial_record,
)
from uuvplan.experiments.runner import ExperimentError
from uuvplan.mission.result import (
    GlobalPlanRecord,
    LegRecord,
    LocalPlanRecord,
    MissionResult,
    VisitRecord,
)


def _plan(leg, kind, start, end, history, time):
    return LocalPlanRecord(
        leg=leg, from_station=0, to_station=1, t0=0.0, kind=kind, reason="", points=[start, end],
        times=[0.0, time], time=time, length=0.0, feasible=True, penalties={}, kinematics={},
        history=history, cpu_time=0.1, method="de",
    )  # fmt: skip


def _gplan(i, cost, gap=None):
    return GlobalPlanRecord(
        index=i, t=0.0, from_station=0, route=[0, 1, 2], route_time=100.0, available_time=200.0,
        value=5.0, n_stations=3, cost=cost, cpu_time=0.5, method="de", reason="initial",
        exact_gap=gap,
    )  # fmt: skip


def _mission():
    legs = [
        LegRecord(0, 0, 1, 0.0, 50.0, 40.0, 50.0, 1, True),
        LegRecord(1, 1, 2, 50.0, 90.0, 40.0, 40.0, 0, True),
    ]
    local = [
        _plan(0, "plan", [0, 0, 0], [100, 0, 0], [60.0, 55.0], 50.0),
        _plan(0, "refine", [0, 0, 0], [100, 0, 0], [52.0, 50.0], 50.0),  # the one that flew
        _plan(1, "plan", [100, 0, 0], [100, 200, 0], [], 90.0),  # no history: its time
    ]
    visits = [VisitRecord(s, 0.0, [0, 0, 0], 1.0, 2.0) for s in (0, 1, 2)]
    return MissionResult(
        scenario_name="t", seed=1, options={}, budget=200.0,
        global_plans=[_gplan(0, 1.07, 0.02), _gplan(1, 1.1)], local_plans=local, legs=legs,
        visits=visits, trajectory=[], collisions=[], residual_time=110.0, reached_goal=True,
        success=True, message="ok", total_value=4.0, planning_cpu_time=1.5, wall_time=2.0,
        stations={"values": [0, 2, 2]}, final_cost=1.2,
    )  # fmt: skip


def test_trial_record_fields():
    rec = trial_record(4, _mission())
    assert rec["run"] == 4 and rec["success"] is True
    assert rec["global_replans"] == 1 and rec["global_path_time"] == 90.0
    assert rec["residual_time"] == 110.0 and rec["visited_stations"] == 3
    assert rec["total_cost"] == 1.2 and rec["cpu_time"] == 1.5 and rec["route"] == [1, 2, 3]


def test_montecarlo_record_costs():
    rec = montecarlo_record(0, _mission(), n_stations=3, speed=2.0)
    # leg 0: final cost 50 over 100 m / 2 m/s = 50 s -> 1.0; leg 1: time 90 s over 100 s -> 0.9
    assert rec["local_cost"] == pytest.approx(0.95)
    assert local_cost_ratio(_mission(), 2.0) == pytest.approx(0.95)
    assert rec["global_cost"] == 1.07 and rec["mission_cost"] == 1.2 and rec["exact_gap"] == 0.02


def _csv(out):
    return (out / "table2.csv").read_text()


def test_trials_interrupted_by_failures_resume_to_the_uninterrupted_table(tmp_path):
    params = {"scenario": "fake", "sigma": 1.0}
    FAIL_AT.update({1, 4})
    try:
        broken = run_trials(
            6, 9, params=params, out=tmp_path / "a", workers=1, progress=False, run_fn=fake_trial
        )
    finally:
        FAIL_AT.clear()
    assert len(broken.table.rows) == 4 and broken.table.n_failed_runs == 2
    resumed = run_trials(
        6, 9, params=params, out=tmp_path / "a", workers=1, progress=False, run_fn=fake_trial
    )
    assert resumed.experiment.n_resumed == 4 and resumed.experiment.n_executed == 2
    run_trials(
        6, 9, params=params, out=tmp_path / "b", workers=1, progress=False, run_fn=fake_trial
    )
    assert _csv(tmp_path / "a") == _csv(tmp_path / "b")
    assert (tmp_path / "a" / "table2.md").read_text() == (tmp_path / "b" / "table2.md").read_text()


def test_trials_stopped_after_k_runs_resume_to_the_uninterrupted_table(tmp_path):
    params = {"scenario": "fake", "sigma": 1.0}
    part = run_trials(5, 2, params=params, out=tmp_path / "a", workers=1, progress=False,
                      stop_after=2, run_fn=fake_trial)  # fmt: skip
    assert part.experiment.interrupted and len(part.table.rows) == 2
    run_trials(
        5, 2, params=params, out=tmp_path / "a", workers=1, progress=False, run_fn=fake_trial
    )
    run_trials(
        5, 2, params=params, out=tmp_path / "b", workers=1, progress=False, run_fn=fake_trial
    )
    assert _csv(tmp_path / "a") == _csv(tmp_path / "b")


def test_montecarlo_protocol_writes_its_files(tmp_path):
    out = run_montecarlo(5, 1, stations="20-25", params={"scenario": "fake", "sigma": 1.0},
                         out=tmp_path, workers=1, progress=False, run_fn=fake_montecarlo)  # fmt: skip
    assert {f.name for f in out.files} == {"montecarlo.csv", "montecarlo.md", "fig12_costs.png"}
    assert all(20 <= r["n_stations"] <= 25 for r in out.summary.rows)


@pytest.mark.parametrize(
    ("text", "expected"), [("20-50", (20, 50)), ("30", (30, 30)), ((5, 9), (5, 9))]
)
def test_station_ranges(text, expected):
    assert parse_station_range(text) == expected


@pytest.mark.parametrize("text", ["50-20", "1-5", "a-b", "20-30-40", ""])
def test_bad_station_ranges(text):
    with pytest.raises(ExperimentError, match="--stations"):
        parse_station_range(text)
