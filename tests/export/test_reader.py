"""The strict mission.json reader and the checked output writer (issue 13, item 1).

Every malformed file is one line ``error: ...`` with exit status 2 from ``uuvplan
export`` and ``uuvplan report``; valid exports are strict RFC 8259 JSON (checked with a
parser that refuses NaN/Infinity) with coordinates on the globe.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest

from uuvplan.cli import main
from uuvplan.errors import DataFormatError, UuvplanError
from uuvplan.jsonio import OutputError, read_json, write_bytes, write_json
from uuvplan.mission.result import MissionResult


def strict_json(text: str):
    """Parse as RFC 8259 demands: NaN, Infinity and -Infinity are not JSON."""

    def refuse(token):
        raise AssertionError(f"{token} in the output: not RFC 8259 JSON")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture
def saved(result, tmp_path) -> Path:
    path = tmp_path / "mission.json"
    result.save(path)
    return path


def _mutated(saved: Path, change) -> Path:
    data = json.loads(saved.read_text())
    change(data)
    saved.write_text(json.dumps(data))
    return saved


def _one_line_error(capsys, *needles: str) -> str:
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, (needle, err)
    return err


@pytest.mark.parametrize(
    ("change", "where"),
    [
        (lambda d: d["visits"][1].update(station="1"), "visits[1].station: must be an integer"),
        (lambda d: d["visits"][1].update(station=None), "visits[1].station: must be an integer"),
        (lambda d: d["visits"][1].update(station=1.0), "visits[1].station: must be an integer"),
        (lambda d: d["visits"][1].update(station=True), "visits[1].station: must be an integer"),
        (lambda d: d["visits"][1].update(station=99), "visits[1].station: station 99 does not exist"),
        (lambda d: d["visits"][2].update(t="100"), "visits[2].t: must be a number"),
        (lambda d: d["visits"][2].update(t=None), "visits[2].t: must be a number"),
        (lambda d: d["stations"].update(values=["1"] * 6), "stations.values[0]: must be a number"),
        (lambda d: d["stations"].update(values=[1] * 5), "stations.values: needs 6 entries"),
        (lambda d: d["stations"].update(anchors=[["0", 0, 0]] * 6), "stations.anchors[0][0]"),
        (lambda d: d.update(budget=10**30), "budget: must be a finite number"),
        (lambda d: d.update(budget="14400"), "budget: must be a number"),
        (lambda d: d["trajectory"][3].__setitem__(1, None), "trajectory[3][1]: must be a number"),
        (lambda d: d["trajectory"][3].__setitem__(1, 1e12), "trajectory[3][1]: must be a finite"),
        (lambda d: d["trajectory"][3].pop(), "trajectory[3]: must have 4 entries"),
        (lambda d: d.update(trajectory=[]), "trajectory: must have at least 1"),
        (lambda d: d["global_plans"][0].update(route=[0, "1"]), "global_plans[0].route[1]"),
        (lambda d: d["legs"][0].update(reached="yes"), "legs[0].reached: must be true or false"),
        (lambda d: d.update(anchor={"lon": 500, "lat": 0}), "anchor.lon"),
        (lambda d: d.update(visits="none"), "visits: must be a list"),
        (lambda d: d["visits"].append([1, 2]), "visits[5]: must be an object"),
        (lambda d: d["collisions"].append({"t": 1.0, "position": [0, 0, 0], "kind": "land",
                                           "depth": 0.0}),
         "success: is true but the trace records 1 collisions"),
        (lambda d: d.update(residual_time=-5.0), "success: is true but the residual time is negative"),
        (lambda d: d.update(schema_version=99), "schema_version 99 is not supported"),
        (lambda d: d.pop("visits"), "missing keys visits"),
        (lambda d: d.update(surprise=1), "surprise: is not a mission result key"),
    ],
)  # fmt: skip
def test_a_malformed_field_is_one_line_naming_it(saved, capsys, change, where):
    _mutated(saved, change)
    assert main(["export", str(saved), "-f", "geojson"]) == 2
    _one_line_error(capsys, where, str(saved))
    assert main(["report", str(saved), "--no-figures", "--no-html", "--export", "none"]) == 2
    _one_line_error(capsys, where)


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (bytes(range(256)) * 4, "not UTF-8"),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "not UTF-8"),
        (b"", "not valid JSON"),
        (b"[1, 2", "not valid JSON"),
        (b"[" * 200_000 + b"]" * 200_000, "nested deeper"),
        (b'{"options": ' + b"[" * 40 + b"]" * 40 + b"}", "nested deeper than 32"),
        (b'{"budget": NaN}', "NaN is not a JSON number"),
        (b'{"budget": Infinity}', "Infinity is not a JSON number"),
        (b'{"budget": 1' + b"0" * 400 + b"}", "an integer of 401 digits"),
        (b"[1, 2, 3]", "not a uuvplan mission result"),
        (b"null", "not a uuvplan mission result"),
    ],
)  # fmt: skip
def test_a_file_that_is_not_strict_utf8_json_is_one_line(tmp_path, capsys, content, needle):
    path = tmp_path / "mission.json"
    path.write_bytes(content)
    assert main(["export", str(path), "-f", "kml"]) == 2
    _one_line_error(capsys, needle)


@pytest.mark.parametrize("encoding", ["utf-16", "utf-16-le", "utf-32"])
def test_a_utf16_or_utf32_file_says_so(saved, capsys, encoding):
    text = saved.read_text()
    saved.write_bytes(text.encode(encoding))
    assert main(["export", str(saved), "-f", "kml"]) == 2
    err = _one_line_error(capsys, "not UTF-8")
    assert "UTF-16" in err or "UTF-32" in err


def test_a_utf8_bom_is_accepted(saved, tmp_path, capsys):
    saved.write_bytes(b"\xef\xbb\xbf" + saved.read_bytes())
    assert main(["export", str(saved), "-f", "geojson", "-o", str(tmp_path / "o.geojson")]) == 0


def test_a_directory_instead_of_the_file_is_one_line(tmp_path, capsys):
    (tmp_path / "mission.json").mkdir()
    assert main(["export", str(tmp_path / "mission.json"), "-f", "kml"]) == 2
    _one_line_error(capsys, "is a directory")
    assert main(["report", str(tmp_path / "mission.json"), "--no-figures"]) == 2
    _one_line_error(capsys, "is a directory")


def test_a_real_result_round_trips_exactly(result, tmp_path):
    path = tmp_path / "m.json"
    result.save(path)
    assert MissionResult.load(path).to_dict() == json.loads(path.read_text())


def test_every_record_field_has_a_check():
    from dataclasses import fields

    import uuvplan.mission.result as R
    from uuvplan.mission.trace_schema import _RECORD_LISTS, RECORD_FIELDS, TOP_FIELDS

    for name, checks in RECORD_FIELDS.items():
        assert set(checks) == {f.name for f in fields(getattr(R, name))}, name
    assert set(TOP_FIELDS) | set(_RECORD_LISTS) == {f.name for f in fields(R.MissionResult)}


# -- the writer ---------------------------------------------------------------------------------
def test_geojson_export_is_strict_json_on_the_globe(saved, tmp_path):
    out = tmp_path / "m.geojson"
    assert main(["export", str(saved), "-f", "geojson", "-o", str(out)]) == 0
    doc = strict_json(out.read_text())
    for feature in doc["features"]:
        coords = feature["geometry"]["coordinates"]
        rows = [coords] if feature["geometry"]["type"] == "Point" else coords
        for lon, lat, alt in rows:
            assert -180 <= lon <= 180 and -90 <= lat <= 90 and math.isfinite(alt)


def test_the_writer_refuses_non_finite_numbers(tmp_path):
    with pytest.raises(OutputError, match=r"non-finite number at features\[1\]\.x"):
        write_json(tmp_path / "a.json", {"features": [{"x": 1.0}, {"x": math.nan}]})
    with pytest.raises(OutputError, match=r"at t\[0\]"):
        write_json(tmp_path / "a.json", {"t": [math.inf]})
    assert not (tmp_path / "a.json").exists()  # nothing half-written


def test_out_under_a_regular_file_is_one_line(saved, tmp_path, capsys):
    blocker = tmp_path / "file.txt"
    blocker.write_text("x")
    assert main(["export", str(saved), "-f", "kml,geojson", "-o", str(blocker / "sub")]) == 2
    _one_line_error(capsys, "is not a directory", "choose another --out")
    assert main(["export", str(saved), "-f", "kml", "-o", str(blocker / "sub" / "m.kml")]) == 2
    _one_line_error(capsys, "choose another --out")
    assert main(["report", str(saved), "--out", str(blocker / "sub"), "--no-figures", "--no-html",
                 "--export", "none"]) == 2  # fmt: skip
    _one_line_error(capsys, "choose another --out")


def test_out_that_cannot_be_created_is_one_line(saved, tmp_path, capsys):
    too_long = tmp_path / ("d" * 300) / "m.kml"  # NAME_MAX is 255 on Linux filesystems
    assert main(["export", str(saved), "-f", "kml", "-o", str(too_long)]) == 2
    _one_line_error(capsys, "choose another --out")


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_a_full_device_is_one_line(saved, capsys):
    for fmt in ("geojson", "kml", "qgc-plan", "csv", "moos"):
        assert main(["export", str(saved), "-f", fmt, "-o", "/dev/full"]) == 2, fmt
        _one_line_error(capsys, "no space left on the device")
    with pytest.raises(OutputError, match="no space left"):
        write_bytes("/dev/full", b"x" * 10_000)


def test_a_directory_as_the_target_file_is_refused(tmp_path):
    (tmp_path / "x.json").mkdir()
    with pytest.raises(OutputError, match="is a directory"):
        write_json(tmp_path / "x.json", {"a": 1})


def test_read_json_refuses_what_json_loads_would_take(tmp_path):
    path = tmp_path / "x.json"
    path.write_text('{"a": NaN}')
    with pytest.raises(DataFormatError, match="NaN"):
        read_json(path, fix="fix it")
    path.write_bytes(b'{"a": 1}')
    assert read_json(path, fix="fix it") == {"a": 1}
    assert issubclass(OutputError, UuvplanError)


def test_kml_of_a_name_with_control_characters_is_well_formed_xml(saved, tmp_path, capsys):
    import xml.etree.ElementTree as ET

    _mutated(saved, lambda d: d.update(scenario_name="bad\x00name\x1b"))
    out = tmp_path / "m.kml"
    assert main(["export", str(saved), "-f", "kml", "-o", str(out)]) == 0
    ET.parse(out)  # XML 1.0 forbids NUL and ESC: they must not reach the file
    # ...and GeoJSON escapes them (strict JSON still)
    out = tmp_path / "m.geojson"
    assert main(["export", str(saved), "-f", "geojson", "-o", str(out)]) == 0
    assert strict_json(out.read_text())["name"] == "bad\x00name\x1b"
