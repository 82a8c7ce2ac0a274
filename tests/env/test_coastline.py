"""Shipped coastal areas, GSHHG extraction and the `coast` CLI."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from uuvplan.cli import coast as coast_cli
from uuvplan.env.coastline import (
    DEFAULT_COAST,
    _gshhg_files,
    available_coasts,
    coast_from_dict,
    extract_coast,
    load_coast,
    write_coast,
)
from uuvplan.errors import DataFormatError, ScenarioError


def run_cli(*argv: str) -> int:
    parser = argparse.ArgumentParser(prog="uuvplan")
    coast_cli.register(parser.add_subparsers())
    args = parser.parse_args(list(argv))
    return int(args.func(args))


def test_at_least_two_shipped_areas_including_default() -> None:
    names = available_coasts()
    assert len(names) >= 2
    assert DEFAULT_COAST in names


@pytest.mark.parametrize("name", available_coasts())
def test_shipped_coast_loads_with_land_and_water(name: str) -> None:
    coast = load_coast(name)
    assert coast.name == name
    assert coast.mask.shape == (1000, 1000)
    assert coast.mask.bounds == (0.0, 0.0, *coast.size)
    assert coast.size == (10_000.0, 10_000.0)
    assert 0.6 <= coast.mask.water_fraction < 0.98  # mostly water, but real land
    assert len(coast.polygons) >= 3
    # Polygon vertices lie in the area (up to the stored 1e-6 deg rounding).
    allxy = np.vstack(coast.polygons)
    assert allxy.min() > -1.0 and allxy.max() < 10_001.0
    # Cached: the same object comes back.
    assert load_coast(name) is coast


@pytest.mark.parametrize("name", available_coasts())
def test_shipped_coast_round_trips_lonlat_within_one_metre(name: str) -> None:
    coast = load_coast(name, shape=(100, 100))
    proj = coast.anchor.projection()
    allxy = np.vstack(coast.polygons)
    lon, lat = proj.to_lonlat(allxy[:, 0], allxy[:, 1])
    x, y = proj.to_local(lon, lat)
    assert np.max(np.hypot(x - allxy[:, 0], y - allxy[:, 1])) < 1.0
    # The anchor is the SW corner.
    x0, y0 = proj.to_local(coast.anchor.lon, coast.anchor.lat)
    assert abs(float(x0)) < 1e-6 and abs(float(y0)) < 1e-6


def test_shape_is_configurable() -> None:
    coast = load_coast(DEFAULT_COAST, shape=(200, 250))
    assert coast.mask.shape == (200, 250)
    assert coast.mask.cell_size == pytest.approx((40.0, 50.0))


def test_unknown_coast_and_bad_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="coast list"):
        load_coast("atlantis")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "uuvplan-coast/1", "name": "x"}))
    with pytest.raises(DataFormatError, match="missing key"):
        load_coast(str(bad))


def test_coast_file_round_trip(tmp_path: Path) -> None:
    data = {
        "format": "uuvplan-coast/1",
        "name": "box",
        "anchor": {"lon": 10.0, "lat": 50.0},
        "size": [2000.0, 1000.0],
        "polygons": [[[10.005, 50.002], [10.01, 50.002], [10.01, 50.006], [10.005, 50.006]]],
    }
    path = write_coast(data, tmp_path / "box.json")
    coast = load_coast(str(path), shape=(100, 200))
    assert coast.name == "box" and coast.size == (2000.0, 1000.0)
    assert 0.0 < 1.0 - coast.mask.water_fraction < 0.3
    assert coast_from_dict(data, (100, 200)).mask.water_fraction == coast.mask.water_fraction




def _has_gshhg() -> bool:
    try:
        _gshhg_files()
    except ScenarioError:
        return False
    return True


needs_gshhg = pytest.mark.skipif(not _has_gshhg(), reason="optional extra 'coast' not installed")


@needs_gshhg
def test_extract_matches_shipped_default() -> None:
    shipped = load_coast(DEFAULT_COAST, shape=(200, 200))
    data = extract_coast(shipped.anchor.lon, shipped.anchor.lat, 10_000.0, "again")
    again = coast_from_dict(data, (200, 200))
    assert np.mean(again.mask.water == shipped.mask.water) > 0.999


@needs_gshhg
def test_extract_centre_and_errors() -> None:
    data = extract_coast(148.85, -20.25, 4000.0, "c", centre=True)
    lon, lat = data["anchor"]["lon"], data["anchor"]["lat"]
    assert lon < 148.85 and lat < -20.25
    with pytest.raises(ScenarioError, match="no water"):
        extract_coast(134.0, -25.0, 5000.0, "desert")
    with pytest.raises(ScenarioError, match="lon"):
        extract_coast(190.0, 0.0, 5000.0, "x")
    with pytest.raises(ScenarioError, match="size"):
        extract_coast(148.8, -20.3, 10.0, "x")


def test_cli_list_and_show(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli("coast", "list") == 0
    out = capsys.readouterr().out
    for name in available_coasts():
        assert name in out
    png = tmp_path / "c.png"
    assert run_cli("coast", "show", DEFAULT_COAST, "--out", str(png), "--shape", "100") == 0
    assert png.stat().st_size > 1000


@needs_gshhg
def test_cli_extract_and_bad_input(tmp_path: Path) -> None:
    out = tmp_path / "p.json"
    assert run_cli("coast", "extract", "--lon", "148.8", "--lat", "-20.3", "--size", "3000",
                   "--name", "p", "--out", str(out)) == 0
    assert load_coast(str(out), shape=(50, 50)).size == (3000.0, 3000.0)
    with pytest.raises(ScenarioError):
        run_cli("coast", "extract", "--lon", "-200", "--lat", "0", "--name", "x")
    with pytest.raises(ScenarioError, match="no water"):
        run_cli("coast", "extract", "--lon", "134", "--lat", "-25", "--name", "x",
                "--out", str(tmp_path / "x.json"))
