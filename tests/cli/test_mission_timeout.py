"""``uuvplan mission --timeout``: the mission stops between legs with one line, exit 124."""

from __future__ import annotations

import json

import pytest

from uuvplan.cli import main
from uuvplan.mission.result import MissionResult
from uuvplan.scenario import default_scenario, write_scenario


@pytest.fixture
def small_toml(tmp_path):
    scenario = default_scenario().replace(
        name="small",
        area={"width": 3000.0, "height": 3000.0, "depth": 200.0, "nx": 300, "ny": 300},
        coast={"source": "open"},
        network={"n_stations": 6, "start": 1, "goal": 6, "mean_lifetime": float("inf")},
        current={"kind": "uniform", "u": 0.0, "v": 0.0},
        obstacles={"static_count": 0, "moving_count": 0},
        mission={"time_budget": 3600.0, "capture_radius": 50.0, "reserve": 0.0},
        planner={"global_method": "de", "local_method": "graph"},
    )
    return write_scenario(scenario, tmp_path / "small.toml")


def test_timeout_stops_between_legs_with_one_line(tmp_path, capsys, small_toml):
    out = tmp_path / "run"
    code = main(["mission", "--scenario", str(small_toml), "--out", str(out), "--quiet",
                 "--no-figures", "--timeout", "1e-6"])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 124
    err = captured.err.strip()
    assert err.startswith("error: --timeout 1e-06 s: the mission was stopped after 1 leg,")
    assert "\n" not in err and "Traceback" not in captured.err
    # the partial trace is complete up to the stop, readable, and honest
    result = MissionResult.load(out / "mission.json")
    assert len(result.legs) == 1 and not result.success
    assert "stopped by --timeout" in result.message
    data = json.loads((out / "mission.json").read_text())
    assert data["success"] is False


@pytest.mark.parametrize("value", ["0", "-3"])
def test_a_timeout_that_is_not_positive_is_one_line(tmp_path, capsys, value):
    code = main(["mission", "--out", str(tmp_path / "x"), "--quiet", "--timeout", value])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith(f"error: --timeout {value}") and err.count("\n") == 1


@pytest.mark.slow
def test_a_generous_timeout_changes_nothing(tmp_path, capsys, small_toml):
    out = tmp_path / "run"
    code = main(["mission", "--scenario", str(small_toml), "--out", str(out), "--quiet",
                 "--no-figures", "--timeout", "3600"])  # fmt: skip
    assert code in (0, 1)
    assert "error" not in capsys.readouterr().err
    assert MissionResult.load(out / "mission.json").legs


def test_an_out_that_cannot_be_created_fails_before_the_flight(tmp_path, capsys, small_toml):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    code = main(["mission", "--scenario", str(small_toml), "--out", str(blocker / "sub"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1
    assert "choose another --out" in err
