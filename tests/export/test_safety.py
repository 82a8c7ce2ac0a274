"""Exports that could hurt a vehicle or lose a mission (issue 23, items 1, 9 and 15).

* The Python export API and the CLI are one code path: both keep the depths to the seabed the
  trace records, and an export that cannot is an error, not a log line.
* A mission's own trace always exports: a number that is not finite (the ``route_time`` of a
  route to safety) is ``null`` with a reason.
* The warnings say what is true of the trace.
"""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from uuvplan.cli import main
from uuvplan.errors import DataFormatError, UuvplanError
from uuvplan.export import EXPORT_FORMATS, export_many, export_mission, mission_waypoints
from uuvplan.mission.result import MissionResult

from .conftest import make_result


@pytest.fixture(scope="module")
def seabed_mission(tmp_path_factory) -> tuple[MissionResult, Path]:
    """A small mission flown over a flat 40 m seabed with 5 m clearance (limit 35 m)."""
    from tests.mission.conftest import FAST, _small_scenario

    from uuvplan.mission import run_mission

    scenario = _small_scenario(
        area={"width": 3000.0, "height": 3000.0, "depth": 40.0, "nx": 300, "ny": 300},
        coast={"source": "open", "anchor_lon": 15.9, "anchor_lat": 43.7},
        bathymetry={"kind": "flat", "clearance": 5.0, "flat": {"depth": 40.0}},
    )
    src = tmp_path_factory.mktemp("seabed") / "m.json"
    result = run_mission(scenario, 2, options=FAST)
    result.save(src)
    return MissionResult.load(src), src


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# -- item 1: one code path, the seabed honoured --------------------------------------------------
def test_python_export_keeps_to_the_recorded_seabed(seabed_mission, tmp_path, caplog):
    result, _ = seabed_mission
    with caplog.at_level("WARNING"):
        out = export_mission(result, "csv", tmp_path / "api.csv", tolerance=30.0)
    assert not [r for r in caplog.records if "synthetic" in r.getMessage() or "no bathymetry" in r.getMessage()]
    rows = _rows(out)
    assert rows and "depth_limit" in rows[0]
    assert all(abs(float(r["depth_limit"]) - 35.0) < 1e-9 for r in rows)
    assert max(float(r["z"]) for r in rows) <= 35.0 + 1e-6


def test_python_and_cli_exports_are_the_same_file(seabed_mission, tmp_path):
    result, src = seabed_mission
    api = export_mission(result, "csv", tmp_path / "api.csv", tolerance=30.0)
    assert main(["export", str(src), "-f", "csv", "--tolerance", "30", "-o", str(tmp_path / "cli.csv")]) == 0
    assert api.read_text() == (tmp_path / "cli.csv").read_text()
    many = export_many(result, "csv", tmp_path / "many.csv", tolerance=30.0)
    assert many[0].read_text() == api.read_text()


def test_waypoints_thinned_without_the_seabed_are_refused(seabed_mission, tmp_path):
    result, _ = seabed_mission
    bare = mission_waypoints(result, 30.0)  # no depth limit
    with pytest.raises(UuvplanError, match="depth limit"):
        export_mission(result, "csv", tmp_path / "x.csv", waypoints=bare)
    assert not (tmp_path / "x.csv").exists()


def test_python_export_of_a_seabed_it_cannot_rebuild_is_an_error(tmp_path):
    data = json.loads((Path(__file__).parent / "data" / "small_mission.json").read_text())
    data.update(schema_version=3, bathymetry={"seabed": {"kind": "flat", "depth": 50.0}, "clearance": 5.0},
                scenario='name = "x"\n[coast]\nsource = "/nonexistent/chart.png"\n')
    src = tmp_path / "m.json"
    src.write_text(json.dumps(data))
    result = MissionResult.load(src)
    for call in (lambda: export_mission(result, "csv-local", tmp_path / "o.csv"),
                 lambda: export_many(result, "csv-local,moos", tmp_path / "dir")):
        with pytest.raises(DataFormatError, match="cannot be rebuilt"):
            call()
    assert not (tmp_path / "o.csv").exists() and not (tmp_path / "dir").exists()


# -- item 15: the warning on a tampered trace says what is true ----------------------------------
def test_a_trajectory_below_the_recorded_seabed_is_called_edited(seabed_mission, tmp_path, caplog):
    result, _ = seabed_mission
    traj = [list(r) for r in result.trajectory]
    traj[len(traj) // 2][3] = 39.0  # below 35 m
    tampered = dataclasses.replace(result, trajectory=traj)
    with caplog.at_level("WARNING"):
        export_mission(tampered, "csv", tmp_path / "t.csv", tolerance=30.0)
    msgs = [r.getMessage() for r in caplog.records if "below the seabed" in r.getMessage()]
    assert len(msgs) == 1
    assert "flown without this bathymetry" not in msgs[0] and "edited or damaged" in msgs[0]
    assert max(float(r["z"]) for r in _rows(tmp_path / "t.csv")) <= 35.0 + 1e-6


# -- item 9: a mission's own trace always exports ------------------------------------------------
def _safety_route_result() -> MissionResult:
    r = make_result()
    plans = list(r.global_plans)
    plans[0] = dataclasses.replace(plans[0], route_time=float("inf"))
    return dataclasses.replace(r, global_plans=plans)


def test_an_infinite_route_time_exports_as_null_with_a_reason(tmp_path):
    src = tmp_path / "m.json"
    _safety_route_result().save(src)
    result = MissionResult.load(src)
    assert result.global_plans[0].route_time == float("inf")
    written = export_many(result, list(EXPORT_FORMATS), tmp_path / "out")
    assert {p.suffix for p in written} >= {".geojson", ".kml", ".plan", ".csv", ".bhv"}
    features = json.loads((tmp_path / "out" / "mission.geojson").read_text())["features"]
    first = next(f for f in features if f["properties"]["kind"] == "global-route")["properties"]
    assert first["route_time"] is None and "unknown" in first["route_time_unknown"]
    second = [f for f in features if f["properties"]["kind"] == "global-route"][1]["properties"]
    assert second["route_time"] == 8000.0 and "route_time_unknown" not in second


def test_cli_exports_a_safety_route_trace(tmp_path, capsys):
    src = tmp_path / "m.json"
    _safety_route_result().save(src)
    assert main(["export", str(src), "-f", "geojson,kml", "-o", str(tmp_path / "o")]) == 0
    assert (tmp_path / "o" / "m.geojson").is_file() and (tmp_path / "o" / "m.kml").is_file()
    text = (tmp_path / "o" / "m.geojson").read_text()
    assert "Infinity" not in text and "NaN" not in text
    json.loads(text)  # strict JSON


def test_no_exported_json_holds_a_non_finite_number(tmp_path):
    """Every number of every JSON export is finite (the class of item 9, not the instance)."""
    r = _safety_route_result()
    written = export_many(r, ["geojson", "qgc-plan"], tmp_path)

    def walk(node):
        if isinstance(node, dict):
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)
        elif isinstance(node, float):
            assert np.isfinite(node)

    for path in written:
        walk(json.loads(path.read_text()))
