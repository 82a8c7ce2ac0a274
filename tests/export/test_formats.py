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


# -- QGroundControl's WPL rules -------------------------------------------------------------
# QGC (MissionController::_loadTextMissionFile, MissionItem::load(QTextStream&)) splits the
# first line on spaces and accepts exactly "QGC WPL 110" (or 120); then, until the end of the
# stream, every line must split on tabs into exactly 12 fields or the whole file is refused
# ("The mission file is corrupted"): no comments, no blank lines, no trailing fields.  The
# fields are seq, current (1 = current), frame, command (integers), param1..param7 (doubles:
# p5 = latitude, p6 = longitude, p7 = altitude) and autocontinue (integer, 1 = on).  QGC's
# toInt()/toDouble() silently read junk as 0, so this reader is stricter: every field must
# parse, and the sequence numbers run 0, 1, 2, ... (item 0 is the planned home in 110 files).
_INT = re.compile(r"^-?\d+$")


def read_qgc_wpl_strict(text):
    """Items of a WPL 110 file as QGC would load them; AssertionError on anything QGC rejects."""
    lines = text.split("\n")
    if lines and lines[-1] == "":  # the final newline ends the last line; nothing follows it
        lines.pop()
    lines = [ln[:-1] if ln.endswith("\r") else ln for ln in lines]
    assert lines and lines[0].split(" ") == ["QGC", "WPL", "110"], f"bad header {lines[:1]}"
    items = []
    for no, line in enumerate(lines[1:], start=2):
        f = line.split("\t")
        assert len(f) == 12, f"line {no}: {len(f)} tab-separated fields, QGC needs 12: {line!r}"
        for i in (0, 1, 2, 3, 11):
            assert _INT.match(f[i]), f"line {no}: field {i + 1} {f[i]!r} is not an integer"
        params = [float(v) for v in f[4:11]]
        assert all(np.isfinite(params)), f"line {no}: non-finite parameter"
        seq, cur, frame, cmd, auto = (int(f[i]) for i in (0, 1, 2, 3, 11))
        assert seq == len(items), f"line {no}: sequence number {seq}, expected {len(items)}"
        assert cur in (0, 1) and auto in (0, 1), f"line {no}: current/autocontinue must be 0 or 1"
        items.append({"seq": seq, "current": cur, "frame": frame, "command": cmd,
                      "params": params, "lat": params[4], "lon": params[5], "alt": params[6],
                      "autocontinue": auto})
    return items


def test_strict_wpl_reader_rejects_what_qgc_rejects():
    good = "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-20.3\t148.7\t0\t1\n"
    assert len(read_qgc_wpl_strict(good)) == 1
    for bad in (good.replace("110", "110 "), good + "# station 2\n", good + "\n",
                good.replace("\t1\n", "\t1\tstation 2\n"), good.replace("0\t1\t0", "1\t1\t0"),
                good.replace("\t16\t", "\t16.0\t"), "QGC WPL 110 \n"):
        with pytest.raises(AssertionError):
            read_qgc_wpl_strict(bad)


def _check_wpl(result, path):
    items = read_qgc_wpl_strict(path.read_text())
    wp = mission_waypoints(result)
    assert len(items) == len(wp) + 1  # home first
    home, rest = items[0], items[1:]
    assert home["frame"] == 0 and home["alt"] == 0
    assert all(it["command"] == 16 and it["frame"] == 3 and it["autocontinue"] == 1 for it in rest)
    _check_xy(result, wp, [it["lon"] for it in rest], [it["lat"] for it in rest], [-it["alt"] for it in rest])
    # the station labels live in the sidecar: WPL seq -> 1-based station, in visit order
    with path.with_name(path.stem + ".labels.csv").open() as fh:
        labels = list(csv.DictReader(fh))
    assert [int(r["station"]) for r in labels] == [v.station + 1 for v in result.visits]
    for r in labels:
        assert wp.station[int(r["seq"]) - 1] + 1 == int(r["station"])


def test_qgc_wpl_follows_qgc_rules(result, tmp_path):
    paths = export_many(result, "qgc-wpl", tmp_path / "m.waypoints")
    assert [p.name for p in paths] == ["m.waypoints", "m.labels.csv"]
    _check_wpl(result, paths[0])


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
    assert [r["properties"]["from_vehicle"] for r in routes] == [False, False]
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
    folders = {f.find("k:name", ns).text: f for f in root.findall(".//k:Folder", ns)}
    marks = folders["stations"].findall("k:Placemark", ns)
    assert [m.find("k:name", ns).text for m in marks] == [str(i) for i in range(1, 7)]
    assert "value 7" in marks[3].find("k:description", ns).text
    _check_kml_routes(result, root)


def _kml_coords(placemark, ns):
    text = placemark.find(".//k:coordinates", ns).text
    return np.array([[float(v) for v in s.split(",")] for s in text.split()])


def _check_kml_routes(result, root):
    """The flown route is the visits in order (named by them); one line per global plan."""
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    top = {p.find("k:name", ns).text: p for p in root.findall("k:Document/k:Placemark", ns)}
    visits = [v.station + 1 for v in result.visits]
    (name,) = [n for n in top if n.startswith("flown route")]
    assert name == "flown route (stations " + "-".join(map(str, visits)) + ")"
    c = _kml_coords(top[name], ns)
    xyz = np.array([v.position for v in result.visits])
    assert np.abs(_local(result, c[:, 0], c[:, 1]) - xyz[:, :2]).max() < TOL_M
    assert np.abs(-c[:, 2] - xyz[:, 2]).max() < TOL_M
    folders = {f.find("k:name", ns).text: f for f in root.findall(".//k:Folder", ns)}
    plans = folders["global plans"].findall("k:Placemark", ns)
    assert len(plans) == len(result.global_plans)
    traj = np.asarray(result.trajectory)
    st = station_table(result)
    for pm, plan in zip(plans, result.global_plans, strict=True):
        label = "-".join("v" if s < 0 else str(s + 1) for s in plan.route)
        assert pm.find("k:name", ns).text.endswith(": " + label)
        c = _kml_coords(pm, ns)
        expect = [np.interp(plan.t, traj[:, 0], traj[:, i]) for i in (1, 2)] if plan.route[0] < 0 \
            else st.positions[plan.route[0], :2]
        assert np.abs(_local(result, c[:1, 0], c[:1, 1])[0] - expect).max() < TOL_M
        assert len(c) == len(plan.route)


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


def test_real_missions_export(real_missions, tmp_path):
    """Real missions (re-plans from mid-leg included): WPL by QGC's rules, KML routes, GeoJSON."""
    for seed, res, _, _ in real_missions:
        out = tmp_path / f"s{seed}"
        paths = export_many(res, "qgc-wpl,kml,geojson", out)
        assert [p.name for p in paths] == ["mission.waypoints", "mission.labels.csv", "mission.kml",
                                           "mission.geojson"]
        _check_wpl(res, paths[0])
        _check_kml_routes(res, ET.parse(paths[2]).getroot())
        routes = [f for f in json.loads(paths[3].read_text())["features"]
                  if f["properties"]["kind"] == "global-route"]
        assert len(routes) == len(res.global_plans)
        for f, plan in zip(routes, res.global_plans, strict=True):
            assert f["properties"]["from_vehicle"] == (plan.route[0] < 0)
            assert len(f["geometry"]["coordinates"]) == len(plan.route)
