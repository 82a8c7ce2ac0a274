"""`uuvplan mission` end to end on the embedded default scenario."""

from __future__ import annotations

import json

from uuvplan.cli import main
from uuvplan.report.mission_report import FIGURES


def test_mission_default_writes_every_file(tmp_path, capsys):
    out = tmp_path / "run"
    status = main(["mission", "--out", str(out), "--quiet", "--export", "geojson,csv", "--html"])
    captured = capsys.readouterr()
    assert status in (0, 1)
    assert "Table" in captured.out or "Global Path" in captured.out
    for name in ("mission.json", "table1.csv", "table1.md", "mission.html", *FIGURES):
        assert (out / name).is_file(), name
        assert (out / name).stat().st_size > 0
    assert any(p.suffix == ".geojson" for p in out.iterdir())
    data = json.loads((out / "mission.json").read_text())
    assert data["global_plans"] and data["visits"][0]["station"] == 0
    assert status == (0 if data["success"] else 1)


def test_mission_bad_inputs_give_one_line_errors(tmp_path, capsys):
    assert main(["mission", "--scenario", str(tmp_path / "missing.toml"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "\n" not in err
    bad = tmp_path / "bad.toml"
    bad.write_text("[vehicle]\nspeed = -1.0\n")
    assert main(["mission", "--scenario", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "vehicle.speed" in err
    assert main(["mission", "--export", "nonsense", "--quiet"]) == 2
    assert "nonsense" in capsys.readouterr().err
