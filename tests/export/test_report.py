"""``uuvplan report``: a saved mission's report rebuilt without re-flying it."""

from __future__ import annotations

import dataclasses

import pytest
from PIL import Image

from uuvplan.cli import main
from uuvplan.export.formats import export_many
from uuvplan.report.mission_report import default_export_formats, write_mission_report
from uuvplan.report.viewer import write_mission_html

FIGS = ("fig9_mission_map.png", "fig10_kinematics.png", "fig11_convergence.png", "fig8_leg_current.png")


def test_report_rebuilds_what_the_mission_wrote(real_missions, tmp_path, capsys):
    _, result, world, limits = real_missions[0]
    # what `uuvplan mission --export ... --html` writes, from the world the mission flew in
    orig = tmp_path / "orig"
    write_mission_report(result, world, orig, figures=False, limits=limits)
    export_many(result, default_export_formats(result), orig)
    write_mission_html(result, world, orig / "mission.html")
    # the same from the saved trace alone
    saved = tmp_path / "saved"
    saved.mkdir()
    result.save(saved / "mission.json")
    assert main(["report", str(saved / "mission.json"), "--dpi", "200"]) == 0
    out = capsys.readouterr().out
    assert "wrote" in out and "mission.html" in out
    for f in sorted(p.name for p in orig.iterdir()):
        assert (saved / f).read_bytes() == (orig / f).read_bytes(), f
    for f in FIGS:
        assert (saved / f).read_bytes()[:4] == b"\x89PNG"
        assert [round(v) for v in Image.open(saved / f).info["dpi"]] == [200, 200], f
    # --out elsewhere, no figures, two formats, no viewer
    assert main(["report", str(saved / "mission.json"), "--out", str(tmp_path / "o"), "--no-figures",
                 "--export", "kml,csv", "--no-html"]) == 0
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["mission.csv", "mission.kml", "table1.csv",
                                                                  "table1.md"]


def _err(capsys):
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err, err
    return err


def test_report_errors_are_one_line(real_missions, tmp_path, capsys):
    _, result, _, _ = real_missions[0]
    assert main(["report", str(tmp_path / "missing.json")]) == 2
    assert "no such file" in _err(capsys)
    path = tmp_path / "m.json"
    dataclasses.replace(result, scenario_name="harbour").save(path)
    assert main(["report", str(path), "--out", str(tmp_path / "a")]) == 2
    assert "scenario 'harbour'" in _err(capsys) and not (tmp_path / "a" / "table1.csv").exists()
    dataclasses.replace(result, seed=result.seed + 1).save(path)
    assert main(["report", str(path)]) == 2
    assert "does not rebuild this mission's stations" in _err(capsys)
    dataclasses.replace(result, seed=None).save(path)
    assert main(["report", str(path)]) == 2
    assert "--no-figures" in _err(capsys)
    assert main(["report", str(path), "--export", "gpx"]) == 2
    assert "unknown export format 'gpx'" in _err(capsys)
    for cmd in (["report", str(path)], ["mission", "--out", str(tmp_path / "never")]):
        with pytest.raises(SystemExit) as exc:  # argparse's own check: status 2, one line
            main([*cmd, "--dpi", "0"])
        assert exc.value.code == 2
        assert "--dpi" in _err(capsys) and not (tmp_path / "never").exists()
    (tmp_path / "file").write_text("")
    assert main(["report", str(path), "--out", str(tmp_path / "file")]) == 2
    assert "--out" in _err(capsys)


@pytest.mark.parametrize("anchor", [True, False])
def test_default_formats(result, result_no_anchor, anchor):
    res = result if anchor else result_no_anchor
    assert default_export_formats(res) == (["qgc-plan", "qgc-wpl", "geojson", "kml", "moos", "csv"]
                                           if anchor else ["moos", "csv-local"])
