"""What a run left (issue 22, item 4): the records carry the unused battery and the
stations left with their reason, the tables show them and flag hollow runs; records
written before these keys existed still read and show them as unknown."""

from __future__ import annotations

import copy

from uuvplan.experiments.protocols import montecarlo_record, trial_record
from uuvplan.experiments.records import read_record
from uuvplan.experiments.results import check_montecarlo, check_trial
from uuvplan.experiments.tables import montecarlo_summary, table2
from uuvplan.mission.result import MissionResult, VisitRecord


def _mission(visited, residual, events=(), deaths=None, n=6):
    """A finished mission over ``n`` stations (start 1, goal n) that visited ``visited``."""
    visits = [VisitRecord(s, 10.0 * k, [0, 0, 0], 1.0, 2.0) for k, s in enumerate(visited)]
    stations = {"anchors": [[0.0, 0.0, 0.0]] * n, "values": [3.0] * n, "start": 0, "goal": n - 1}
    if deaths is not None:
        stations["death_times"] = deaths
    return MissionResult(
        scenario_name="t", seed=1, options={}, budget=1000.0, global_plans=[], local_plans=[],
        legs=[], visits=visits, trajectory=[], collisions=[], residual_time=residual,
        reached_goal=True, success=True, message="goal reached", total_value=3.0 * len(visited),
        planning_cpu_time=1.0, wall_time=2.0, stations=stations, final_cost=1.1,
        events=list(events),
    )  # fmt: skip


HOLLOW = _mission([0, 2, 5], 700.0, events=[{"event": "no-flyable-path", "station": 1, "t": 5.0}],
                  deaths=[float("inf"), float("inf"), float("inf"), 50.0, float("inf"), float("inf")])  # fmt: skip
FULL = _mission([0, 1, 2, 3, 4, 5], 100.0)
PARAMS = {"scenario": {"mission": {"time_budget": 1000.0}, "network": {"n_stations": 6, "value_max": 10}},
          "stations": [6, 6]}  # fmt: skip


def test_the_records_say_what_was_left_and_why():
    rec = trial_record(0, HOLLOW)
    assert rec["unused_battery"] == 0.7 and rec["hollow"] is True
    assert rec["stations_left"] == {"2": "no flyable path", "4": "died", "5": "out of time"}
    assert rec["left_summary"] == HOLLOW.left_summary()
    full = trial_record(1, FULL)
    assert full["stations_left"] == {} and full["hollow"] is False and full["unused_battery"] == 0.1
    mc = montecarlo_record(0, HOLLOW, 6, 2.82)
    assert mc["hollow"] is True and mc["stations_left"] == rec["stations_left"]


def _params_for(record):
    params = copy.deepcopy(PARAMS)
    params["scenario"]["mission"]["time_budget"] = 1000.0
    return params


def test_the_strict_reader_takes_the_new_keys_and_old_records_without_them():
    for index, result in ((0, HOLLOW), (1, FULL)):
        for make, check in ((trial_record, check_trial), (None, check_montecarlo)):
            rec = make(index, result) if make else montecarlo_record(index, result, 6, 2.82)
            rec.pop("global_path_time", None)
            data = {"index": index, "status": "ok", "result": rec, "error": None, "wall_time": 1.0,
                    "spawn_key": [index]}  # fmt: skip
            assert read_record(data, result_check=check, params=_params_for(rec)).ok
            old = {k: v for k, v in rec.items() if k not in ("unused_battery", "stations_left", "hollow",
                                                              "left_summary")}  # fmt: skip
            data["result"] = old
            assert read_record(data, result_check=check, params=_params_for(rec)).ok


def test_table2_shows_unused_battery_and_stations_left_and_flags_hollow_runs():
    old = {k: v for k, v in trial_record(2, FULL).items() if k not in ("unused_battery", "stations_left",
                                                                          "hollow", "left_summary")}  # fmt: skip
    table = table2([trial_record(0, HOLLOW), trial_record(1, FULL), old])
    md = table.to_markdown()
    assert "| Unused battery | Stations left |" in md
    row1 = next(line for line in md.splitlines() if line.startswith("| 1 |"))
    assert "yes, **hollow**" in row1 and "70 %" in row1
    assert "3 left: 1 died (4), 1 no flyable path (2), 1 out of time (5)" in row1
    row2 = next(line for line in md.splitlines() if line.startswith("| 2 |"))
    assert "none left" in row2 and "10 %" in row2 and "hollow" not in row2
    row3 = next(line for line in md.splitlines() if line.startswith("| 3 |"))
    assert row3.endswith("| yes | – | – |")  # an old record: unknown, not "none"
    assert table.summary() == "3/3 successful missions, 1 flagged hollow"
    csv = table.to_csv().splitlines()
    assert csv[0].endswith("unused_battery,hollow,stations_left")
    assert csv[1].endswith("0.7,1,2:no flyable path;4:died;5:out of time")


def test_the_montecarlo_table_flags_hollow_runs_with_what_they_left():
    summary = montecarlo_summary([montecarlo_record(0, HOLLOW, 6, 2.82), montecarlo_record(1, FULL, 6, 2.82)])
    assert summary.summary() == "2/2 successful missions, 1 flagged hollow"
    md = summary.to_markdown()
    assert "1 flagged hollow" in md and "Runs flagged hollow or unsuccessful:" in md
    assert "| 1 | 6 | 3 | 9 | 70 % | 3 left: 1 died (4), 1 no flyable path (2), 1 out of time (5) | yes, **hollow** |" in md
    assert "| 2 | 6 |" not in md  # only the flagged ones in the summary
    assert "| 2 | 6 | 6 | 18 | 10 % | none left | yes |" in summary.runs_markdown()
    assert "Unused battery (fraction of the budget) | 2 | 0.4000" in md
    assert summary.to_csv().splitlines()[1].endswith("0.7,1,2:no flyable path;4:died;5:out of time")
