"""``uuvplan report --currents FILE`` keeps the scenario the trace records (issue 23, item 15)."""

from __future__ import annotations

import dataclasses

from tests.export.conftest import make_result

from uuvplan.cli import main
from uuvplan.mission.rebuild import scenario_text
from uuvplan.scenario import default_scenario


def _capture(monkeypatch):
    seen = {}

    def fake_rebuild_report(result, out, *, scenario=None, **kw):
        seen["scenario"] = scenario
        return []

    import uuvplan.report.mission_report as mr

    monkeypatch.setattr(mr, "rebuild_report", fake_rebuild_report)
    return seen


def test_currents_replace_the_current_of_the_recorded_scenario(tmp_path, capsys, monkeypatch):
    cheap = default_scenario().replace(name="cheap", network={"n_stations": 6, "goal": 6})
    src = tmp_path / "m.json"
    dataclasses.replace(make_result(), scenario=scenario_text(cheap), scenario_name="cheap").save(src)
    nc = tmp_path / "c.nc"
    nc.write_bytes(b"")  # only its path is used here
    seen = _capture(monkeypatch)
    assert main(["report", str(src), "--currents", str(nc), "--out", str(tmp_path / "o")]) == 0, capsys.readouterr()
    s = seen["scenario"]
    assert s.name == "cheap" and s.network.n_stations == 6  # not the embedded default
    assert s.current.kind == "netcdf" and s.current.active.file == str(nc.resolve())


def test_currents_of_an_old_trace_use_the_default_scenario(tmp_path, capsys, monkeypatch):
    src = tmp_path / "m.json"
    make_result().save(src)  # records no scenario (as schema 2 traces)
    nc = tmp_path / "c.nc"
    nc.write_bytes(b"")
    seen = _capture(monkeypatch)
    assert main(["report", str(src), "--currents", str(nc), "--out", str(tmp_path / "o")]) == 0
    assert seen["scenario"].name == default_scenario().name
