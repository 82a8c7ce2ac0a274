"""Property-based tests of the mission.json reader (issue 13, item 2).

A real saved mission.json (``data/small_mission.json``: a 3-station mission on an 800 m
open-sea square, written by ``MissionResult.save``; :func:`regenerate` rebuilds it) is
mutated at random -- a value's type, a deleted key or item, truncation, another
encoding, flipped bytes, deep nesting -- and ``uuvplan export`` must answer with

* exit 0 and an export that passes an independent check (the GeoJSON parses as strict
  RFC 8259 JSON with every coordinate on the globe; the KML parses as XML and the CSV
  with Python's csv module, with finite coordinates on the globe), or
* exit 2 and exactly one stderr line ``error: ...``,

never a traceback or another exit status.  The default run draws 150 examples (a few
seconds); the ``slow`` test draws 2,000.  The command runs in-process through a parser
built once (what ``uuvplan.cli.main`` does per call, less the 17 ms of building it);
``test_reader.py`` checks the same cases through ``main`` itself.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uuvplan.cli import build_parser
from uuvplan.errors import UuvplanError

DATA = Path(__file__).parent / "data" / "small_mission.json"
ORIGINAL = DATA.read_bytes()
DOC = json.loads(ORIGINAL)


def regenerate(path: Path = DATA) -> None:  # pragma: no cover - run by hand
    """Fly the small mission again and save it (the fixture of these tests)."""
    from uuvplan.mission import Mission, MissionOptions
    from uuvplan.scenario import default_scenario

    scenario = default_scenario().replace(
        name="fault-small",
        area={"width": 800.0, "height": 800.0, "depth": 100.0, "nx": 80, "ny": 80},
        coast={"source": "open", "anchor_lon": 148.78, "anchor_lat": -20.35},
        network={"n_stations": 3, "start": 1, "goal": 3, "mean_lifetime": float("inf")},
        current={"kind": "uniform", "u": 0.0, "v": 0.0},
        obstacles={"static_count": 0, "moving_count": 0},
        mission={"time_budget": 1800.0, "capture_radius": 30.0, "reserve": 0.0},
    )
    options = MissionOptions(global_params={"pop_size": 20, "max_generations": 40}, local_method="graph")
    Mission(scenario, 3, options=options).run().save(path)


# -- mutations ---------------------------------------------------------------------------------------
def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path into the document; long lists contribute their first, a middle and
    their last item only (a trajectory has hundreds of alike rows)."""
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        picks = range(len(node)) if len(node) <= 4 else sorted({0, 1, len(node) // 2, len(node) - 1})
        for i in picks:
            out += _paths(node[i], (*prefix, i))
    return out


PATHS = _paths(DOC)[1:]

#: An explicit alphabet: hypothesis then skips building its Unicode charmap (seconds).
_TEXT = st.text(alphabet="a1 .-éΩ\x00\"\\", max_size=8)

VALUES = st.one_of(
    st.none(), st.booleans(), _TEXT,
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from(["inf", "-inf", "nan", "1", "0", "", "1e999", 10**400 // 10**390]),
    st.lists(st.integers(-5, 5), max_size=4), st.dictionaries(_TEXT, st.integers(), max_size=2),
)  # fmt: skip


def _get(doc: Any, path: tuple) -> Any:
    for p in path:
        doc = doc[p]
    return doc


def _apply(doc: Any, path: tuple, fn) -> None:
    parent = _get(doc, path[:-1])
    fn(parent, path[-1])


@st.composite
def mutated(draw) -> bytes:
    """A mutation of the saved file (bytes)."""
    kind = draw(st.sampled_from(["value", "delete", "nest", "truncate", "encoding", "bytes", "twice"]))
    doc = json.loads(ORIGINAL)
    if kind in ("value", "delete", "nest", "twice"):
        for _ in range(2 if kind == "twice" else 1):
            path = draw(st.sampled_from(PATHS))
            try:
                _get(doc, path)
            except (KeyError, IndexError, TypeError):
                continue  # an earlier mutation removed it
            if kind == "delete":
                _apply(doc, path, lambda parent, key: parent.pop(key))
            elif kind == "nest":
                depth = draw(st.integers(1, 60))

                def wrap(parent, key, depth=depth):
                    value = parent[key]
                    for _ in range(depth):
                        value = [value]
                    parent[key] = value

                _apply(doc, path, wrap)
            else:
                value = draw(VALUES)
                _apply(doc, path, lambda parent, key, value=value: parent.__setitem__(key, value))
        return json.dumps(doc).encode()
    if kind == "truncate":
        return ORIGINAL[: draw(st.integers(0, len(ORIGINAL) - 1))]
    if kind == "encoding":
        text = ORIGINAL.decode()
        if draw(st.booleans()):  # a non-ASCII name, so latin-1 differs from UTF-8
            text = text.replace('"fault-small"', '"fault-smäll-Ω"', 1)
        enc = draw(st.sampled_from(["utf-16", "utf-16-le", "utf-16-be", "utf-32", "latin-1", "cp1252"]))
        return text.encode(enc, errors="replace")
    data = bytearray(ORIGINAL)  # flip a few bytes
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(data) - 1))
        data[i] = draw(st.integers(0, 255))
    return bytes(data)


# -- the contract ------------------------------------------------------------------------------------
def _strict(text: str) -> Any:
    def refuse(token):
        raise AssertionError(f"{token} in the output: not RFC 8259 JSON")

    return json.loads(text, parse_constant=refuse)


def _check_geojson(path: Path) -> None:
    doc = _strict(path.read_text(encoding="utf-8"))
    assert doc["type"] == "FeatureCollection"
    for feature in doc["features"]:
        geom = feature["geometry"]
        rows = [geom["coordinates"]] if geom["type"] == "Point" else geom["coordinates"]
        for lon, lat, alt in rows:
            assert -180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0 and math.isfinite(alt)


def _check_kml(path: Path) -> None:
    root = ET.parse(path).getroot()
    for node in root.iter("{http://www.opengis.net/kml/2.2}coordinates"):
        for triple in (node.text or "").split():
            lon, lat, alt = (float(v) for v in triple.split(","))
            assert -180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0 and math.isfinite(alt)


def _check_csv(path: Path) -> None:
    import csv

    with path.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:7] == ["t", "x", "y", "z", "lon", "lat", "depth"]
    for row in rows[1:]:
        t, x, y, z, lon, lat, depth = (float(v) for v in row[:7])
        assert all(math.isfinite(v) for v in (t, x, y, z, depth))
        assert -180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0


CHECKS = {"geojson": (".geojson", _check_geojson), "kml": (".kml", _check_kml), "csv": (".csv", _check_csv)}


PARSER = build_parser()


def _cli(argv: list[str]) -> int:
    """``uuvplan.cli.main(argv)`` with the parser built once (same dispatch and errors)."""
    args = PARSER.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UuvplanError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def check_contract(data: bytes, fmt: str, tmp: Path) -> int:
    """Run ``uuvplan export`` on ``data``; assert the contract; return the exit status."""
    src = tmp / "mission.json"
    src.write_bytes(data)
    suffix, check = CHECKS[fmt]
    out = tmp / f"out{suffix}"
    out.unlink(missing_ok=True)
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = _cli(["export", str(src), "-f", fmt, "-o", str(out)])
        except SystemExit as exc:  # argparse: never expected here
            code = exc.code if isinstance(exc.code, int) else -1
    text = err.getvalue()
    assert "Traceback" not in text, text
    if code == 0:
        check(out)
    else:
        lines = [ln for ln in text.splitlines() if not ln.startswith("WARNING ")]
        assert code == 2, (code, text)
        assert len(lines) == 1 and lines[0].startswith("error: "), text
        assert not out.exists(), "a refused export left a file behind"
    return code


def test_the_unmutated_file_exports(tmp_path):
    for fmt in CHECKS:
        assert check_contract(ORIGINAL, fmt, tmp_path) == 0


_SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                       HealthCheck.too_slow])  # fmt: skip


@settings(max_examples=150, **_SETTINGS)
@given(data=mutated(), fmt=st.sampled_from(sorted(CHECKS)))
def test_a_mutated_mission_json_exports_or_is_one_line(tmp_path, data, fmt):
    check_contract(data, fmt, tmp_path)


@pytest.mark.slow
@settings(max_examples=2000, **_SETTINGS)
@given(data=mutated(), fmt=st.sampled_from(sorted(CHECKS)))
def test_a_mutated_mission_json_exports_or_is_one_line_many(tmp_path, data, fmt):
    check_contract(data, fmt, tmp_path)
