import json

from uuvplan.cli import main


def test_export_cli(result, tmp_path, capsys):
    src = tmp_path / "res.json"
    result.save(src)
    assert main(["export", str(src), "--format", "qgc-wpl,geojson", "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out.split()
    assert out == [str(tmp_path / "o" / n) for n in ("res.waypoints", "res.labels.csv", "res.geojson")]
    assert json.loads((tmp_path / "o" / "res.geojson").read_text())["type"] == "FeatureCollection"


def test_export_cli_errors(tmp_path, capsys):
    assert main(["export", str(tmp_path / "missing.json"), "-f", "kml"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "no such file" in err and len(err.strip().splitlines()) == 1
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["export", str(bad), "-f", "kml"]) == 2
    assert "not valid JSON" in capsys.readouterr().err
    bad.write_text('{"x": 1}')
    assert main(["export", str(bad), "-f", "kml"]) == 2
    assert "not a uuvplan mission result" in capsys.readouterr().err
    assert main(["export", str(bad), "-f", "gpx"]) == 2
    assert "valid: qgc-plan" in capsys.readouterr().err


def test_export_cli_no_anchor(result_no_anchor, tmp_path, capsys):
    src = tmp_path / "res.json"
    result_no_anchor.save(src)
    assert main(["export", str(src), "-f", "kml", "-o", str(tmp_path)]) == 2
    assert "anchor" in capsys.readouterr().err
    assert main(["export", str(src), "-f", "moos", "-o", str(tmp_path / "x.bhv")]) == 0


def test_export_warns_once_that_depths_are_synthetic(result, tmp_path, caplog):
    from uuvplan.export import export_many, export_mission

    with caplog.at_level("WARNING", logger="uuvplan.export.formats"):
        export_many(result, "kml,csv,qgc-wpl", tmp_path)
        export_mission(result, "geojson", tmp_path / "m.geojson")
    msgs = [r.getMessage() for r in caplog.records]
    assert len(msgs) == 2 and all("depths are synthetic" in m and "bathymetry" in m for m in msgs)
    assert all("\n" not in m for m in msgs)


def test_export_cli_takes_the_seabed_from_the_trace(tmp_path, capsys, caplog):
    """A mission flown over a seabed exports without the synthetic-depth warning, and every
    waypoint keeps depth <= seabed - clearance (a flat 40 m seabed with 5 m clearance: checked
    against 35 m, not the package's limit; on a flat seabed the runs between waypoints follow)."""
    import csv

    import numpy as np
    from tests.mission.conftest import FAST, _small_scenario

    from uuvplan.mission import run_mission

    scenario = _small_scenario(
        area={"width": 3000.0, "height": 3000.0, "depth": 40.0, "nx": 300, "ny": 300},
        coast={"source": "open", "anchor_lon": 15.9, "anchor_lat": 43.7},
        bathymetry={"kind": "flat", "clearance": 5.0, "flat": {"depth": 40.0}},
    )
    src = tmp_path / "m.json"
    run_mission(scenario, 2, options=FAST).save(src)
    with caplog.at_level("WARNING"):
        assert main(["export", str(src), "-f", "csv", "--tolerance", "30", "-o", str(tmp_path / "o.csv")]) == 0
    assert not [r for r in caplog.records if "synthetic" in r.getMessage()]
    assert "warning" not in capsys.readouterr().err
    with open(tmp_path / "o.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    z = np.array([float(r["z"]) for r in rows])
    assert np.all(z <= 35.0 + 1e-6) and np.all(z >= -1e-9)
    assert all(abs(float(r["depth_limit"]) - 35.0) < 1e-9 for r in rows)


def test_export_refuses_a_seabed_it_cannot_rebuild(tmp_path, capsys):
    """A trace flown over a seabed whose world cannot be rebuilt (its chart is gone) is one error
    line and exit 2: its depths would otherwise go out unchecked."""
    from pathlib import Path

    data = json.loads((Path(__file__).parent / "data" / "small_mission.json").read_text())
    data.update(schema_version=3, bathymetry={"seabed": {"kind": "flat", "depth": 50.0}, "clearance": 5.0},
                scenario='name = "x"\n[coast]\nsource = "/nonexistent/chart.png"\n')
    src = tmp_path / "m.json"
    src.write_text(json.dumps(data))
    assert main(["export", str(src), "-f", "csv-local", "-o", str(tmp_path / "o.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "cannot be rebuilt" in err and "\n" not in err
    assert not (tmp_path / "o.csv").exists()
