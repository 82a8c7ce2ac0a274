"""A seabed with the wrong sign is refused (issue 23, item 4): the water of the land mask must
lie below sea level, and the message says which convention the file seems to use."""

from __future__ import annotations

import numpy as np
import pytest
from tests.env.test_bathymetry import ANCHOR, AREA, ELEVATION, write_gebco

from uuvplan.env.bathymetry import load_seabed
from uuvplan.env.landmask import LandMask
from uuvplan.errors import DataFormatError

pytest.importorskip("netCDF4")


def _land() -> LandMask:
    """Water everywhere but a square island in the middle of the area."""
    water = np.ones((60, 60), dtype=bool)
    water[25:35, 25:35] = False
    return LandMask(water, AREA)


def test_a_gebco_file_with_the_right_sign_passes(tmp_path):
    seabed = load_seabed(write_gebco(tmp_path / "g.nc"), bounds=AREA, anchor=ANCHOR, land=_land())
    assert float(seabed.depth_at(5000.0, 5000.0)) > 0


def test_positive_elevation_is_called_a_depth(tmp_path):
    path = write_gebco(tmp_path / "pos.nc", -ELEVATION)  # elevation positive down: the sea above the surface
    with pytest.raises(DataFormatError) as info:
        load_seabed(path, bounds=AREA, anchor=ANCHOR, land=_land())
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg
    assert "at or above sea level under 100 % of the water" in msg
    assert "read as elevation" in msg and "seems to give depth positive down" in msg


def test_a_negative_depth_is_called_an_elevation(tmp_path):
    path = write_gebco(tmp_path / "neg.nc", ELEVATION, name="depth")  # depth negative below sea level
    with pytest.raises(DataFormatError, match=r"read as depth .* seems to give elevation, negative below sea level"):
        load_seabed(path, bounds=AREA, anchor=ANCHOR, land=_land())


def test_a_few_dry_cells_at_the_shore_pass(tmp_path):
    """Drying banks: a third of the grid at sea level is not a sign error."""
    elev = ELEVATION.copy()
    elev[0, :] = 2.0  # the southern row above sea level
    load_seabed(write_gebco(tmp_path / "bank.nc", elev), bounds=AREA, anchor=ANCHOR, land=_land())


def test_longitudes_beyond_360_are_an_error(tmp_path):
    from tests.env.test_bathymetry import LAT, LON

    path = write_gebco(tmp_path / "lon.nc", lon=LON + 360.0, lat=LAT)
    with pytest.raises(DataFormatError, match=r"coordinate 'lon' spans 508\.7\.\.508\.9 degrees, outside -180\.\.360"):
        load_seabed(path, bounds=AREA, anchor=ANCHOR)


def test_scenario_check_refuses_the_wrong_sign(tmp_path, capsys):
    import tomli_w

    from uuvplan.cli import main

    path = write_gebco(tmp_path / "pos.nc", -ELEVATION)
    scenario = {
        "area": {"width": AREA[2], "height": AREA[3], "depth": 100.0, "nx": 100, "ny": 100},
        "coast": {"source": "open", "anchor_lon": ANCHOR.lon, "anchor_lat": ANCHOR.lat},
        "bathymetry": {"kind": "netcdf", "netcdf": {"file": str(path)}},
    }
    toml = tmp_path / "s.toml"
    toml.write_text(tomli_w.dumps(scenario))
    rc = main(["scenario", "check", str(toml)])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("error: bathymetry.netcdf.file:") and err.count("\n") == 1, err
    assert "seems to give depth positive down" in err
