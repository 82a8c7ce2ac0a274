"""The self-contained mission viewer: data content, and headless-Chromium checks.

The browser tests open the page as a user would and drive the time slider over every
frame; any exception or console error on any frame fails them.  They run on a
synthetic trace and on real missions (``real_missions`` in conftest.py: re-plans from
the vehicle's position between stations, route node -1, and a station that dies).
"""

import json
import re

import numpy as np
import pytest

from uuvplan.env.landmask import LandMask
from uuvplan.env.obstacles import StaticCircles
from uuvplan.report.viewer import ViewerSource, mission_viewer_data, write_mission_html

from .cdp import Browser, find_chromium
from .conftest import make_result


def _source():
    water = np.ones((100, 100), dtype=bool)
    water[80:, :15] = False  # an island in the north-west corner
    land = LandMask(water, (0.0, 0.0, 10000.0, 10000.0))
    base = np.array([[500, 500, 10], [3000, 1500, 40], [5000, 4000, 25],
                     [2000, 6000, 60], [7000, 7000, 30], [9000, 9000, 15]], dtype=float)
    obst = StaticCircles(np.array([4000.0, 6000.0]), np.array([3000.0, 5500.0]), np.array([200.0, 300.0]))

    def stations(t):
        pos = base.copy()
        pos[[1, 3], 0] += 100 * np.sin(t / 500.0)  # the drifting ones
        return pos, np.array([True, True, True, t < 3000.0, True, True])

    def bounds(t, t_obs, _v):
        cx, cy, r = obst.circles(t)
        return cx, cy, r + 50 + 0.01 * (t - t_obs)

    def current(t, x, y):
        return 0.5 * np.cos(y / 2000.0 + t / 3000.0), 0.3 * np.sin(x / 2000.0)

    return ViewerSource(stations=stations, obstacles=obst.circles, obstacle_bounds=bounds,
                        current=current, land=land)


def test_viewer_data(result):
    d = mission_viewer_data(result, _source(), n_frames=50, current_grid=8)
    f = d["frames"]
    assert len(f["t"]) == 50 and f["t"][0] == 0 and f["t"][-1] == pytest.approx(result.trajectory[-1][0], abs=0.01)
    assert np.allclose(f["vehicle"][0], result.trajectory[0][1:], atol=0.1)
    assert f["alive"][0][3] == 1 and f["alive"][-1][3] == 0
    assert f["stations"][0][1] != f["stations"][20][1]  # drifting station moved
    assert len(f["current_u"][0]) == 64
    assert None in f["current_u"][0]  # arrows over land are dropped
    assert len(f["obstacle_bounds"][10]) == 2
    assert [g["t_end"] is None for g in d["global_plans"]] == [False, True]
    kinds = [(p["kind"], p["discarded"]) for p in d["local_plans"]]
    assert ("plan", True) in kinds and ("refine", False) in kinds
    assert d["land"]["png"].startswith("data:image/png;base64,")


def test_viewer_from_world(result):
    scenario = pytest.importorskip("uuvplan.scenario")
    world = scenario.build_world(scenario.default_scenario(), np.random.default_rng(3))
    d = mission_viewer_data(result, ViewerSource.from_world(world), n_frames=5, current_grid=4)
    assert len(d["frames"]["stations"][0]) == world.network.n
    assert len(d["frames"]["obstacles"][0]) == world.obstacles.count


def test_viewer_geo_ticks_read_back_through_pyproj(result):
    """Each lon tick sits where the top edge has that longitude, each lat tick where the right
    edge has that latitude, checked with a transverse Mercator built here from pyproj itself."""
    from pyproj import Transformer

    d = mission_viewer_data(result, None, n_frames=3)
    x0, _, x1, y1 = d["bounds"]
    tm = Transformer.from_crs(
        "EPSG:4326", f"+proj=tmerc +lat_0={result.anchor['lat']} +lon_0={result.anchor['lon']} +k=1 "
        "+x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs", always_xy=True)
    geo = d["geo"]
    assert len(geo["lon"]) >= 3 and len(geo["lat"]) >= 3
    for x, label in geo["lon"]:
        lon, _ = tm.transform(x, y1, direction="INVERSE")
        assert label.endswith("°E") and float(label[:-2]) == pytest.approx(lon, abs=2e-5)
        assert x0 <= x <= x1
    for y, label in geo["lat"]:
        _, lat = tm.transform(x1, y, direction="INVERSE")
        assert label.endswith("°N") and float(label[:-2]) == pytest.approx(lat, abs=2e-5)
    assert mission_viewer_data(make_result(anchor=None), None, n_frames=3)["geo"] is None
    assert d["trajectory"]["z"][0] == pytest.approx(result.trajectory[0][3], abs=0.1)


def test_html_is_self_contained(result, tmp_path):
    path = write_mission_html(result, _source(), tmp_path / "m.html", n_frames=40)
    html = path.read_text()
    assert path.stat().st_size < 2_000_000
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", html)
    data = re.search(r'<script id="mission-data" type="application/json">(.*?)</script>', html, re.S).group(1)
    assert json.loads(data)["title"] == "synthetic"


BROWSER = find_chromium()
def _errors(events):
    """Exceptions and console / log errors among the DevTools events."""
    return [e for e in events if e.get("method") == "Runtime.exceptionThrown"
            or (e.get("method") == "Runtime.consoleAPICalled" and e["params"]["type"] in ("error", "assert"))
            or (e.get("method") == "Log.entryAdded" and e["params"]["entry"]["level"] == "error")]


def _open(b, path):
    s = b.new_page()
    for domain in ("Runtime", "Log", "Page", "Network"):
        b.send(f"{domain}.enable", session=s)
    b.send("Emulation.setDeviceMetricsOverride",
           {"width": 1280, "height": 1000, "deviceScaleFactor": 1, "mobile": False}, s)
    b.send("Page.navigate", {"url": path.as_uri()}, s)
    b.wait_event("Page.loadEventFired")
    assert b.evaluate(s, "document.body.dataset.ready") == "1"
    return s


# Moves the slider to every frame as a user would (an 'input' event); per frame it records
# the frame the page says it drew, its clock and its "Now" table.  draw() sets the state at
# its very end, so a frame that throws half way shows up as a stale frame number too.
SCRUB_ALL = """(() => {
  const slider = document.getElementById('slider'), out = [];
  for (let k = 0; k < uuvplanViewer.nFrames; k++) {
    slider.value = String(k);
    slider.dispatchEvent(new Event('input'));
    const rows = {};
    for (const tr of document.querySelectorAll('#now tr')) rows[tr.cells[0].textContent] = tr.cells[1].textContent;
    out.push({frame: uuvplanViewer.state.frame, draws: uuvplanViewer.state.drawCount,
              clock: document.getElementById('clock').textContent, now: rows,
              activeGlobal: uuvplanViewer.state.activeGlobal});
  }
  return out;
})()"""


# What the page drew besides the mission: axes, scale bar, speed key, goal, depth strip, layout.
ELEMENTS = """(() => {
  const st = uuvplanViewer.state, map = document.getElementById('map'), depth = document.getElementById('depth');
  const r = map.getBoundingClientRect(), side = document.getElementById('side').getBoundingClientRect();
  return {ticks: st.ticks, scaleBar: st.scaleBar, speedKey: st.speedKey, goal: st.goal,
          depthPoints: st.depthPoints, depthHeight: depth ? depth.height : 0, depthWidth: depth ? depth.width : 0,
          mapW: map.width, mapH: map.height, cssW: r.width, winW: window.innerWidth, winH: window.innerHeight,
          bottom: Math.max(r.bottom, depth ? depth.getBoundingClientRect().bottom : 0), sideLeft: side.left,
          mapRight: r.right, place: document.getElementById('place').textContent};
})()"""


def _check_elements(b, s, data, geo=True):
    """The map's decorations exist and the map fills the window beside the side panel."""
    el = b.evaluate(s, ELEMENTS)
    x0, _, x1, _ = data["bounds"]
    assert el["ticks"]["x"] >= 3 and el["ticks"]["y"] >= 3, el["ticks"]
    if geo:
        assert el["ticks"]["lon"] >= 2 and el["ticks"]["lat"] >= 2, el["ticks"]
        assert "°" in el["place"]
    # a round 1/2/5 x 10^k length of at most a fifth of the width, at least a tenth
    bar = el["scaleBar"]
    mant = bar / 10 ** np.floor(np.log10(bar))
    assert any(np.isclose(mant, m) for m in (1, 2, 5)) and (x1 - x0) / 10 <= bar <= (x1 - x0) / 5 + 1e-9
    if data["current"] is not None and data["current"]["max_speed"] > 0:
        assert 0 < el["speedKey"] <= data["current"]["max_speed"]
    assert el["goal"] is not None and len(el["goal"]) == 2
    assert el["depthPoints"] == len(data["trajectory"]["t"]) and el["depthHeight"] > 50
    assert el["depthWidth"] == el["mapW"]
    # the map fills the window: most of its width left of the side panel, most of its height
    assert el["mapRight"] <= el["sideLeft"] + 1
    assert el["bottom"] <= el["winH"] + 1
    assert el["mapW"] >= 0.6 * (el["winW"] - 340) or el["bottom"] >= 0.9 * el["winH"], el
    return el


def _scrub_every_frame(b, s, n_frames):
    """Drive the slider over all frames; assert each drew without an error; return the states."""
    states = b.evaluate(s, SCRUB_ALL)
    assert len(states) == n_frames
    stale = [k for k, st in enumerate(states) if st["frame"] != k]
    assert stale == [], f"frames that did not finish drawing: {stale[:10]} ({len(stale)} of {n_frames})"
    assert [st["draws"] for st in states] == sorted({st["draws"] for st in states})  # one draw per move
    assert len({st["clock"] for st in states}) == n_frames  # the clock moves on every frame
    assert _errors(b.events) == [], _errors(b.events)[:3]
    return states


@pytest.mark.browser
@pytest.mark.skipif(BROWSER is None, reason="no chromium binary found (install Debian 'chromium')")
def test_viewer_in_headless_chromium(result, tmp_path):
    path = write_mission_html(result, _source(), tmp_path / "m.html", n_frames=60)
    b = Browser(BROWSER)
    try:
        s = _open(b, path)
        before = b.evaluate(s, "[JSON.stringify(uuvplanViewer.state), document.getElementById('map').toDataURL()]")
        # click the slider at 75 % of its width, as a user would
        rect = b.evaluate(s, "(() => { const r = document.getElementById('slider').getBoundingClientRect();"
                             " return [r.left, r.top, r.width, r.height]; })()")
        x, y = rect[0] + 0.75 * rect[2], rect[1] + rect[3] / 2
        for kind in ("mousePressed", "mouseReleased"):
            b.send("Input.dispatchMouseEvent", {"type": kind, "x": x, "y": y, "button": "left",
                                                "clickCount": 1}, s)
        after = b.evaluate(s, "[JSON.stringify(uuvplanViewer.state), document.getElementById('map').toDataURL()]")
        st0, st1 = json.loads(before[0]), json.loads(after[0])
        assert st0["frame"] == 0 and st1["frame"] > 30
        assert st1["vehicle"] != st0["vehicle"]
        assert before[1] != after[1]  # the canvas pixels changed
        assert st1["discardedGlobal"] == 1 and st1["activeGlobal"] == 1
        # hover station 2 (index 1): the tooltip shows its label, value and status
        xy = b.evaluate(s, "(() => { const r = document.getElementById('map').getBoundingClientRect();"
                           " const p = uuvplanViewer.stationCanvasXY(1);"
                           " const c = document.getElementById('map');"
                           " return [r.left + p[0] * r.width / c.width, r.top + p[1] * r.height / c.height]; })()")
        b.send("Input.dispatchMouseEvent", {"type": "mouseMoved", "x": xy[0], "y": xy[1]}, s)
        tip = b.evaluate(s, "document.getElementById('tip').textContent")
        assert "station 2" in tip and "value 5" in tip and "visited" in tip and "drifting" in tip
        # play advances the frames
        b.evaluate(s, "document.getElementById('slider').value = 0;"
                      "document.getElementById('slider').dispatchEvent(new Event('input'));"
                      "document.getElementById('play').click();"
                      "new Promise(r => setTimeout(r, 600))")
        assert b.evaluate(s, "uuvplanViewer.state.frame") > 0
        b.evaluate(s, "document.getElementById('play').click()")
        _scrub_every_frame(b, s, 60)
        data = json.loads(re.search(r'<script id="mission-data" type="application/json">(.*?)</script>',
                                    path.read_text(), re.S).group(1))
        _check_elements(b, s, data)
        # a smaller window: the map shrinks with it, still without an error
        b.send("Emulation.setDeviceMetricsOverride",
               {"width": 900, "height": 700, "deviceScaleFactor": 1, "mobile": False}, s)
        b.evaluate(s, "window.dispatchEvent(new Event('resize')); 0")
        small = _check_elements(b, s, data)
        assert small["mapW"] < 900
        assert _errors(b.events) == [], _errors(b.events)[:3]
        urls = [e["params"]["request"]["url"] for e in b.events if e.get("method") == "Network.requestWillBeSent"]
        assert all(u.startswith(("file:", "data:")) for u in urls), urls
    finally:
        b.close()


@pytest.mark.browser
@pytest.mark.skipif(BROWSER is None, reason="no chromium binary found (install Debian 'chromium')")
@pytest.mark.parametrize("anchor", [True, False])
def test_viewer_of_the_trace_alone(result, result_no_anchor, tmp_path, anchor):
    """Without a world (no current, no coast) and without an anchor the page still draws its
    metre axes, scale bar, goal and depth strip on every frame, and no lon/lat ticks or speed key."""
    res = result if anchor else result_no_anchor
    path = write_mission_html(res, None, tmp_path / "m.html", n_frames=30)
    data = json.loads(re.search(r'<script id="mission-data" type="application/json">(.*?)</script>',
                                path.read_text(), re.S).group(1))
    b = Browser(BROWSER)
    try:
        s = _open(b, path)
        _scrub_every_frame(b, s, 30)
        el = _check_elements(b, s, data, geo=anchor)
        assert el["speedKey"] is None
        if not anchor:
            assert el["ticks"]["lon"] == 0 and el["ticks"]["lat"] == 0 and el["place"] == ""
    finally:
        b.close()


def _check_real_mission(result, world, tmp_path, n_frames=200):
    """Every frame of a real mission's page draws without an error; plans from the vehicle's
    position are drawn from where it was and labelled 'v' in the Now table."""
    path = write_mission_html(result, world, tmp_path / "m.html", n_frames=n_frames)
    data = json.loads(re.search(r'<script id="mission-data" type="application/json">(.*?)</script>',
                                path.read_text(), re.S).group(1))
    for g, rec in zip(data["global_plans"], sorted(result.global_plans, key=lambda p: p.t), strict=True):
        traj = np.asarray(result.trajectory)
        at_t = [np.interp(rec.t, traj[:, 0], traj[:, i]) for i in (1, 2)]
        assert np.allclose(g["origin"], at_t, atol=0.1)
    b = Browser(BROWSER)
    try:
        s = _open(b, path)
        states = _scrub_every_frame(b, s, n_frames)
        _check_elements(b, s, data, geo=bool(result.anchor))
        assert _errors(b.events) == [], _errors(b.events)[:3]
    finally:
        b.close()
    t = np.asarray(data["frames"]["t"])
    for k, st in enumerate(states):
        active = [i for i, g in enumerate(data["global_plans"])
                  if g["t"] <= t[k] and (g["t_end"] is None or t[k] < g["t_end"])]
        assert st["activeGlobal"] == (active[-1] if active else -1)
        if active:
            plan = data["global_plans"][active[-1]]
            labels = "-".join("v" if s < 0 else str(s + 1) for s in plan["route"])
            assert st["now"]["route"] == labels
    return data, states


@pytest.mark.browser
@pytest.mark.skipif(BROWSER is None, reason="no chromium binary found (install Debian 'chromium')")
def test_viewer_real_missions_every_frame(real_missions, tmp_path):
    mid = dead = 0
    for seed, result, world, _ in real_missions:
        data, states = _check_real_mission(result, world, tmp_path / f"s{seed}")
        mid += sum(1 for st in states if st["now"].get("route", "").startswith("v-"))
        alive = np.asarray(data["frames"]["alive"])
        dead += int((alive[0] == 1).sum() - (alive[-1] == 1).sum())
    assert mid > 0, "no frame showed a re-plan from the vehicle's position"
    assert dead > 0, "no station died in the missions shown"


@pytest.mark.slow
@pytest.mark.browser
@pytest.mark.skipif(BROWSER is None, reason="no chromium binary found (install Debian 'chromium')")
@pytest.mark.parametrize("seed", [1, 2, 5, 6, 8])
def test_viewer_default_missions_every_frame(seed, tmp_path):
    from .conftest import fly

    result, world, _ = fly(seed, fast=False)
    _check_real_mission(result, world, tmp_path)
