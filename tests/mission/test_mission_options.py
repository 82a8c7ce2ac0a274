"""Mission features beyond the default loop: NetCDF currents, exact reference."""

from __future__ import annotations

import numpy as np
import pytest

from uuvplan.env.currents import LambOseenVortex
from uuvplan.errors import ScenarioError
from uuvplan.mission import run_mission

pytest.importorskip("xarray")
pytest.importorskip("netCDF4")


def test_mission_on_netcdf_currents(tmp_path, small_scenario, fast):
    from uuvplan.env.netcdf import write_currents
    from uuvplan.geo import GeoAnchor

    base = small_scenario(coast={"source": "open", "anchor_lon": 148.8, "anchor_lat": -20.3})
    path = tmp_path / "vortex.nc"
    write_currents(
        LambOseenVortex(1500.0, 1500.0, 600.0, 3000.0), path, anchor=GeoAnchor(148.8, -20.3),
        bounds=base.area.bounds, shape=(31, 31), times=np.array([0.0, 7200.0]),
    )
    scenario = base.with_currents_file(path)
    assert scenario.current.kind == "netcdf"
    result = run_mission(scenario, seed=2, options=fast)
    assert result.reached_goal
    assert result.anchor == {"lon": 148.8, "lat": -20.3}


def test_missing_currents_file_is_a_clear_error(tmp_path, small_scenario):
    with pytest.raises(ScenarioError, match="--currents"):
        small_scenario().with_currents_file(tmp_path / "none.nc")


def test_netcdf_current_needs_an_anchor(tmp_path, small_scenario):
    from uuvplan.scenario import build_world

    path = tmp_path / "c.nc"
    path.write_bytes(b"")
    scenario = small_scenario().with_currents_file(path)  # open sea, no anchor
    with pytest.raises(ScenarioError, match="anchor"):
        build_world(scenario)


def test_exact_reference_records_gap(small_scenario, fast):
    result = run_mission(small_scenario(), seed=3, options=fast.replace(exact_reference=True))
    first = result.global_plans[0]
    assert first.exact_value is not None
    assert first.exact_value >= first.value - 1e-9
    assert 0.0 <= first.exact_gap <= 1.0
