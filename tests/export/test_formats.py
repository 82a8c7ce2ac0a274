"""Every export format loads back in its own reader and matches the mission within 1 m."""

import csv
import json
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from uuvplan.errors import UuvplanError
from uuvplan.export import EXPORT_FORMATS, export_many, export_mission, mission_waypoints
from uuvplan.export.trace import MissingAnchorError, station_table
from uuvplan.geo import GeoAnchor, LocalProjection

TOL_M = 1.0


def _local(result, lon, lat):
    x, y = LocalProjection(GeoAnchor.from_dict(result.anchor)).to_local(lon, lat)
    return np.column_stack([x, y])


def _check_xy(result, wp, lon, lat, depth=None):
    xy = _local(result, np.asarray(lon), np.asarray(lat))
    assert xy.shape == (len(wp), 2)
    assert np.abs(xy - wp.xyz[:, :2]).max() < TOL_M
    if depth is not None:
        assert np.abs(np.asarray(depth) - wp.xyz[:, 2]).max() < TOL_M


def test_qgc_wpl_loads_in_pymavlink(result, tmp_path):
    mavwp = pytest.importorskip("pymavlink.mavwp")
    from pymavlink import mavutil

    path = export_mission(result, "qgc-wpl", tmp_path / "m.waypoints")
    loader = mavwp.MAVWPLoader()
    n = loader.load(str(path))
    wp = mission_waypoints(result)
    assert n == len(wp) + 1  # home item first
    items = [loader.wp(i) for i in range(1, n)]
    assert all(w.command == mavutil.mavlink.MAV_CMD_NAV_WAYPOINT for w in items)
    assert all(w.frame == mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT for w in items)
    _check_xy(result, wp, [w.y for w in items], [w.x for w in items], [-w.z for w in items])
    assert all(w.z <= 0 for w in items)  # depth is negative altitude


def test_qgc_plan_items(result, tmp_path):
    pytest.importorskip("pymavlink")
    from pymavlink import mavutil

    plan = json.loads(export_mission(result, "qgc-plan", tmp_path / "m.plan").read_text())
    assert plan["fileType"] == "Plan"
    items = plan["mission"]["items"]
    wp = mission_waypoints(result)
    assert len(items) == len(wp)
    msgs = [
        mavutil.mavlink.MAVLink_mission_item_message(1, 1, it["doJumpId"], it["frame"], it["command"], 0,
                                                     int(it["autoContinue"]), *it["params"])
        for it in items
    ]
    assert all(m.command == mavutil.mavlink.MAV_CMD_NAV_WAYPOINT for m in msgs)
    assert all(m.frame == mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT for m in msgs)
    _check_xy(result, wp, [m.y for m in msgs], [m.x for m in msgs], [-m.z for m in msgs])
    home = plan["mission"]["plannedHomePosition"]
    assert np.abs(_local(result, home[1], home[0]) - wp.xyz[0, :2]).max() < TOL_M


def test_geojson(result, tmp_path):
    data = json.loads(export_mission(result, "geojson", tmp_path / "m.geojson").read_text())
    assert data["type"] == "FeatureCollection"
    by_kind = {}
    for f in data["features"]:
        by_kind.setdefault(f["properties"]["kind"], []).append(f)
    wp = mission_waypoints(result)
    (traj,) = by_kind["trajectory"]
    c = np.asarray(traj["geometry"]["coordinates"])
    _check_xy(result, wp, c[:, 0], c[:, 1], -c[:, 2])
    st = station_table(result)
    stations = by_kind["station"]
    assert [f["properties"]["label"] for f in stations] == list(range(1, st.count + 1))
    c = np.asarray([f["geometry"]["coordinates"] for f in stations])
    assert np.abs(_local(result, c[:, 0], c[:, 1]) - st.positions[:, :2]).max() < TOL_M
    props = [f["properties"] for f in stations]
    assert [p["visited"] for p in props] == [True, True, True, False, True, True]
    assert [p["drifting"] for p in props] == [False, True, False, True, False, False]
    assert props[3]["died"] and props[3]["value"] == 7
    routes = by_kind["global-route"]
    assert [r["properties"]["route"] for r in routes] == [[1, 2, 4, 6], [2, 3, 5, 6]]
    assert [r["properties"]["discarded"] for r in routes] == [True, False]
    c = np.asarray(routes[1]["geometry"]["coordinates"])
    assert np.abs(_local(result, c[:, 0], c[:, 1]) - st.positions[[1, 2, 4, 5], :2]).max() < TOL_M


def test_kml(result, tmp_path):
    path = export_mission(result, "kml", tmp_path / "m.kml")
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    root = ET.parse(path).getroot()
    lines = root.findall(".//k:LineString", ns)
    assert all(ls.find("k:altitudeMode", ns).text == "absolute" for ls in lines)
    c = np.array([[float(v) for v in s.split(",")] for s in lines[0].find("k:coordinates", ns).text.split()])
    wp = mission_waypoints(result)
    _check_xy(result, wp, c[:, 0], c[:, 1], -c[:, 2])
    marks = root.findall(".//k:Folder/k:Placemark", ns)
    assert [m.find("k:name", ns).text for m in marks] == [str(i) for i in range(1, 7)]
    assert "value 7" in marks[3].find("k:description", ns).text


def _parse_moos(text):
    body = re.search(r"Behavior\s*=\s*BHV_Waypoint\s*\{(.*?)\}", text, re.S).group(1)
    params = dict(
        (k.strip(), v.strip()) for k, v in (line.split("=", 1) for line in body.splitlines() if "=" in line)
    )
    return params, np.array([[float(v) for v in p.split(",")] for p in params["points"].split(":")])


@pytest.mark.parametrize("fixture", ["result", "result_no_anchor"])
def test_moos(fixture, request, tmp_path):
    res = request.getfixturevalue(fixture)
    params, pts = _parse_moos(export_mission(res, "moos", tmp_path / "m.bhv").read_text())
    wp = mission_waypoints(res)
    assert np.abs(pts - wp.xyz[:, :2]).max() < TOL_M
    assert float(params["speed"]) > 0


def test_csv(result, tmp_path):
    with export_mission(result, "csv", tmp_path / "m.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    wp = mission_waypoints(result)
    assert list(rows[0]) == ["t", "x", "y", "z", "lon", "lat", "depth", "station"]
    _check_xy(result, wp, [float(r["lon"]) for r in rows], [float(r["lat"]) for r in rows],
              [float(r["depth"]) for r in rows])
    xyz = np.array([[float(r[k]) for k in "xyz"] for r in rows])
    assert np.abs(xyz - wp.xyz).max() < TOL_M
    assert [int(r["station"]) for r in rows if r["station"]] == [1, 2, 3, 5, 6]


def test_geo_formats_need_anchor(result_no_anchor, tmp_path):
    for name, spec in EXPORT_FORMATS.items():
        target = tmp_path / f"m{spec.suffix}"
        if spec.geo:
            with pytest.raises(MissingAnchorError, match="anchor"):
                export_mission(result_no_anchor, name, target)
            assert not target.exists()
        else:
            export_mission(result_no_anchor, name, target)
            assert target.exists()


def test_unknown_format_lists_valid(result, tmp_path):
    with pytest.raises(UuvplanError, match=r"unknown export format 'gpx'.*qgc-plan.*csv-local"):
        export_mission(result, "gpx", tmp_path / "x")


def test_export_many(result, tmp_path):
    paths = export_many(result, "kml, csv,kml", tmp_path / "out", stem="run")
    assert [p.name for p in paths] == ["run.kml", "run.csv"]
    (single,) = export_many(result, "geojson", tmp_path / "one.json")
    assert single == tmp_path / "one.json" and single.exists()
