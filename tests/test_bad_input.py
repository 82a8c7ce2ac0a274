"""Bad input never gives a traceback, a hang or a silent wrong answer (issue 13).

A mutation harness over every input format the CLI reads: the scenario TOML,
LEG.json, the two orienteering formats, NetCDF currents, chart images and the
command-line options.  Each mutation runs through ``uuvplan.cli.main`` and must
honour the contract of ``uuvplan.errors``:

* exit status 2;
* stderr is exactly one line, starting ``error: `` (and naming the field);
* no traceback, within a time limit (in-process: a SIGALRM watchdog; the
  ``slow`` sweep re-runs every mutation in a subprocess with a hard timeout);
* files a previous good run left behind are not touched ("nothing is lost").

Property-based tests (hypothesis) mutate valid inputs at random and check the
same contract one level down, on the readers: a valid result that passes an
independent check, or the reader's own one-line error class, never anything
else.
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import re
import signal
import struct
import subprocess
import sys
import threading
import tomllib
import warnings
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uuvplan.cli import main
from uuvplan.errors import DataFormatError, ScenarioError, UuvplanWarning
from uuvplan.scenario import Scenario, default_scenario_text

DATA = Path(__file__).parent / "data" / "op"
TSILI = DATA / "tsiligirides_problem_2_budget_15.txt"
OPLIB = DATA / "att48-gen1-50.oplib"
#: Seconds one in-process invocation may take before it counts as a hang.
LIMIT_S = 30


# -- the contract ------------------------------------------------------------------------------
class Hang(Exception):
    """Raised by the watchdog inside a run that took longer than ``LIMIT_S``."""


@contextlib.contextmanager
def watchdog(seconds: float):
    """Interrupt the block after ``seconds`` (main thread only: SIGALRM)."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "setitimer"):
        yield
        return

    def fire(signum: int, frame: Any) -> None:
        raise Hang(f"no answer within {seconds} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def run(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str, str]:
    """``uuvplan ARGV`` in-process: (exit status, stdout, stderr)."""
    capsys.readouterr()
    with watchdog(LIMIT_S):
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse's own exits (--help, usage errors)
            rc = exc.code if isinstance(exc.code, int) else 2
    out = capsys.readouterr()
    return rc, out.out, out.err


def assert_one_line_error(rc: int, err: str, names: str | None = None) -> None:
    """Exit 2 and exactly one stderr line ``error: ...`` (naming ``names`` when given)."""
    assert "Traceback" not in err, err
    lines = err.splitlines()
    assert rc == 2, f"exit {rc}, stderr {err!r}"
    assert len(lines) == 1 and err.endswith("\n"), f"not one line: {err!r}"
    assert lines[0].startswith("error: "), lines[0]
    if names is not None:
        assert names in lines[0], f"{names!r} not named in {lines[0]!r}"


# -- scenario TOML -----------------------------------------------------------------------------
def default_dict() -> dict[str, Any]:
    data = tomllib.loads(default_scenario_text())
    # An open-sea map of 100 x 100 cells: the cases that pass validation build fast.
    data["coast"]["source"] = "open"
    data["area"]["nx"] = data["area"]["ny"] = 100
    return data


def with_values(changes: dict[str, Any]) -> dict[str, Any]:
    data = default_dict()
    for dotted, value in changes.items():
        *parents, key = dotted.split(".")
        node = data
        for p in parents:
            node = node.setdefault(p, {})
        node[key] = value
    return data


def toml(changes: dict[str, Any]) -> str:
    return tomli_w.dumps(with_values(changes))


_DEFAULT_TEXT = tomli_w.dumps(default_dict())

#: (id, file contents (str or bytes), the field the error must name)
SCENARIO_CASES: list[tuple[str, str | bytes, str]] = [
    ("drift-dt-tiny", toml({"network.drift_dt": 1e-3}), "network.drift_dt"),
    ("moving-dt-tiny", toml({"obstacles.moving_dt": 1e-3}), "obstacles.moving_dt"),
    ("budget-huge", toml({"mission.time_budget": 1e12}), "network.drift_dt"),
    ("budget-1e7", toml({"mission.time_budget": 1e7}), "network.drift_dt"),
    ("budget-inf", toml({"mission.time_budget": math.inf}), "mission.time_budget"),
    ("budget-nan", toml({"mission.time_budget": math.nan}), "mission.time_budget"),
    ("nul-in-file", toml({"current.kind": "netcdf", "current.netcdf.file": "a\x00b.nc"}), "current.netcdf.file"),
    ("nul-in-source", toml({"coast.source": "x\x00.png"}), "coast.source"),
    ("newline-in-name", toml({"name": "a\nb"}), "name"),
    ("nested-arrays", _DEFAULT_TEXT.replace("stations = []", "stations = " + "[" * 5000 + "]" * 5000),
     "nested too deeply"),
    ("vortex-1e6", toml({"current.vortex.peak_speed_max": 1e6}), "current.vortex.peak_speed_max"),
    ("vortex-beats-vehicle", toml({"current.vortex.peak_speed_min": 8.0, "current.vortex.peak_speed_max": 8.0}),
     "current.vortex.peak_speed_max"),
    ("vortex-noisy-beats-vehicle", toml({"current.vortex.peak_speed_max": 2.0}), "current.vortex.peak_speed_max"),  # 1.8 x 2
    ("vortex-plus-background", toml({"current.vortex.peak_speed_max": 1.2, "current.vortex.u": 0.8}), "current.vortex.peak_speed_max"),
    ("capture-20km", toml({"mission.capture_radius": 20_000.0}), "mission.capture_radius"),
    ("speed-1e-9", toml({"vehicle.speed": 1e-9}), "vehicle.speed"),
    ("speed-100", toml({"vehicle.speed": 100.0}), "vehicle.speed"),
    ("area-1m", toml({"area.width": 1.0, "area.height": 1.0}), "area.width"),
    ("area-1e308", toml({"area.width": 1e308, "area.height": 1e308}), "area.width"),
    ("map-huge", toml({"area.nx": 20_000, "area.ny": 20_000}), "area.nx"),
    ("depth-1e300", toml({"current.netcdf.depth": -1e300}), "current.netcdf.depth"),
    ("obstacle-1e5", toml({"obstacles.static_radius_min": 1e5, "obstacles.static_radius_max": 1e5}),
     "obstacles.static_radius_min"),
    ("pop-1e9", toml({"planner.global_params": {"pop_size": 10**9}}), "planner.global_params.pop_size"),
    ("generations-0", toml({"planner.global_params": {"max_generations": 0}}),
     "planner.global_params.max_generations"),
    ("n-ctrl-0", toml({"planner.local_params": {"n_ctrl": 0}}), "planner.local_params.n_ctrl"),
    ("half-width-neg", toml({"planner.local_params": {"half_width": -1.0}}),
     "planner.local_params.half_width"),
    ("gap-neg", toml({"planner.global_method": "exact", "planner.global_params": {"mip_rel_gap": -1.0}}),
     "planner.global_params.mip_rel_gap"),
    ("weights-table", toml({"planner.local_params": {"weights": {"land": 1.0}}}),
     "planner.local_params.weights"),
    ("pop-string", toml({"planner.global_params": {"pop_size": "40"}}), "planner.global_params.pop_size"),
    ("int-huge", toml({"network.n_stations": 10**30}), "network.n_stations"),
    ("float-key-int-huge", toml({"area.width": 10**400}), "area.width"),
    ("value-max-huge", toml({"network.value_max": 10**15}), "network.value_max"),
    ("seed-negative", toml({"seed": -1}), "seed"),
    ("string-for-number", toml({"vehicle.speed": "fast"}), "vehicle.speed"),
    ("bool-for-int", toml({"network.n_stations": True}), "network.n_stations"),
    ("unknown-key", toml({"vehicle.colour": "red"}), "vehicle.colour"),
    ("unknown-section", toml({"boat.x": 1}), "boat"),
    ("time-origin-garbage", toml({"current.netcdf.time_origin": "yesterday"}), "current.netcdf.time_origin"),
    ("utf16", _DEFAULT_TEXT.encode("utf-16"), "UTF-8"),
    ("latin1", _DEFAULT_TEXT.replace("paper-default", "caf\u00e9").encode("latin-1"), "UTF-8"),
    ("binary", bytes(range(256)) * 4, "UTF-8"),
    ("truncated", _DEFAULT_TEXT[: _DEFAULT_TEXT.index("paper-default") + 3], "malformed TOML"),
    ("empty-section-type", _DEFAULT_TEXT.replace("[vehicle]", "vehicle = 3\n[vehicle2]"), "vehicle"),
    ("not-a-table", "area = 5\n", "area"),
    # issue 23, item 2: every key of a planner table has its declared type
    ("lp-rounds-float", toml({"planner.global_method": "exact", "planner.global_params": {"lp_rounds": 5.0}}),
     "planner.global_params.lp_rounds"),
    ("node-rounds-1e20", toml({"planner.global_method": "exact", "planner.global_params": {"node_rounds": 1e20}}),
     "planner.global_params.node_rounds"),
    ("node-rounds-huge-int", toml({"planner.global_method": "exact", "planner.global_params": {"node_rounds": 10**18}}),
     "planner.global_params.node_rounds"),
    ("mtz-yes", toml({"planner.global_method": "exact", "planner.global_params": {"mtz": "yes"}}),
     "planner.global_params.mtz"),
    ("warm-start-0", toml({"planner.global_method": "exact", "planner.global_params": {"warm_start": 0}}),
     "planner.global_params.warm_start"),
    ("graph-fallback-no", toml({"planner.local_params": {"graph_fallback": "no"}}),
     "planner.local_params.graph_fallback"),
    ("hard-limits-x", toml({"planner.local_method": "graph", "planner.local_params": {"hard_limits": "x"}}),
     "planner.local_params.hard_limits"),
    ("smooth-minus-1", toml({"planner.local_method": "graph", "planner.local_params": {"smooth": -1}}),
     "planner.local_params.smooth"),
    ("race-float", toml({"planner.global_method": "de-ls", "planner.global_params": {"race": 2.5}}),
     "planner.global_params.race"),
    ("strategy-number", toml({"planner.global_params": {"strategy": 3}}), "planner.global_params.strategy"),
    # item 5: the uniform current's magnitude against what the vehicle can stem
    ("uniform-diagonal-2.83", toml({"current.kind": "uniform", "current.uniform.u": 2.0, "current.uniform.v": 2.0}),
     "current.uniform"),
    ("uniform-above-surge", toml({"current.kind": "uniform", "current.uniform.u": 2.8}), "vehicle.surge_max"),
    ("vortex-background-above-surge", toml({"current.vortex.u": 2.2}), "vehicle.surge_max"),  # 0.54 + 2.2 m/s
    # item 16: absurd magnitudes are errors with their plausible range
    ("bound-sigma-1e308", toml({"network.bound_sigma": 1e308}), "network.bound_sigma"),
    ("sonar-sigma-1e308", toml({"network.sonar_sigma": 1e308}), "network.sonar_sigma"),
    ("mooring-time-tiny", toml({"network.mooring_time": 1e-300}), "network.mooring_time"),
    ("vortex-radius-1e308", toml({"current.vortex.radius_max": 1e308}), "current.vortex.radius_max"),
    ("vortex-time-scale-1e308", toml({"current.vortex.time_scale": 1e308}), "current.vortex.time_scale"),
    ("vortex-time-scale-tiny", toml({"current.vortex.time_scale": 1e-300}), "current.vortex.time_scale"),
    ("static-radius-1e308", toml({"obstacles.static_radius_max": 1e308}), "obstacles.static_radius_max"),
    ("moving-radius-1e308", toml({"obstacles.moving_radius_max": 1e308}), "obstacles.moving_radius_max"),
    ("static-time-scale-1e308", toml({"obstacles.static_time_scale": 1e308}), "obstacles.static_time_scale"),
    ("moving-time-scale-1e308", toml({"obstacles.moving_time_scale": 1e308}), "obstacles.moving_time_scale"),
    ("moving-dt-1e308", toml({"obstacles.moving_dt": 1e308}), "obstacles.moving_dt"),
]


def _write(path: Path, content: str | bytes) -> Path:
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


@pytest.mark.parametrize(("content", "field"), [c[1:] for c in SCENARIO_CASES],
                         ids=[c[0] for c in SCENARIO_CASES])
def test_bad_scenario_is_one_line_error(tmp_path, capsys, content, field):
    path = _write(tmp_path / "bad.toml", content)
    rc, out, err = run(capsys, ["scenario", "check", str(path)])
    assert_one_line_error(rc, err, field)
    assert "ok" not in out


def test_scenario_that_is_a_directory_or_missing(tmp_path, capsys):
    for target in (tmp_path, tmp_path / "missing.toml"):
        rc, _, err = run(capsys, ["scenario", "check", str(target)])
        assert_one_line_error(rc, err, str(target))


def test_valid_mutation_still_passes(tmp_path, capsys):
    """A mutation inside every range: exit 0 and the summary states the changed values."""
    path = _write(tmp_path / "ok.toml", toml({"vehicle.speed": 2.0, "mission.time_budget": 7200.0,
                                              "network.n_stations": 12, "network.goal": 12}))
    rc, out, err = run(capsys, ["scenario", "check", str(path)])
    assert rc == 0, err
    assert err == ""
    assert "12 random stations" in out and "2 m/s" in out and "T_M 7200 s" in out


# -- absurd but in range: warnings --------------------------------------------------------------
@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"mission.capture_radius": 2000.0}, "mission.capture_radius"),
        ({"mission.time_budget": 30 * 86_400.0, "network.drift_dt": 600.0, "obstacles.moving_dt": 600.0},
         "mission.time_budget"),
        ({"vehicle.speed": 0.2, "current.vortex.peak_speed_max": 0.1, "current.vortex.peak_speed_min": 0.05},
         "vehicle.speed"),
        ({"obstacles.static_radius_max": 2000.0}, "obstacles.static_radius_max"),
    ],
)
def test_implausible_values_warn_naming_the_field(changes, field):
    with pytest.warns(UuvplanWarning, match=re.escape(field)):
        Scenario.from_dict(with_values(changes))


def test_cli_prints_a_warning_as_one_line():
    from uuvplan.cli.common import show_warnings_as_lines

    stream = __import__("io").StringIO()
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        saved = warnings.showwarning
        try:
            show_warnings_as_lines(stream)
            warnings.warn("mission.capture_radius: 2000 m is odd", UuvplanWarning, stacklevel=1)
        finally:
            warnings.showwarning = saved
    assert stream.getvalue() == "warning: mission.capture_radius: 2000 m is odd\n"


# -- LEG.json ----------------------------------------------------------------------------------
LEG: dict[str, Any] = {
    "start": [200, 1000, 10],
    "goal": [1400, 1000, 10],
    "t0": 100.0,
    "through_water_speed": 2.82,
    "limits": {"surge": 2.7, "sway": 0.5, "yaw_rate": 17},
    "current": [
        {"type": "uniform", "u": 0.1, "v": 0.0},
        {"type": "lamb_oseen", "x": 800, "y": 600, "radius": 300, "strength": -1500},
    ],
    "land": [[[700, 1300], [900, 1300], [850, 900], [750, 900]]],
    "obstacles": [{"x": 400, "y": 1100, "radius": 60}],
    "bounds": [[0, 0], [1600, 2000]],
}


def leg(**changes: Any) -> str:
    return json.dumps({**copy.deepcopy(LEG), **changes}, ensure_ascii=False)


_LEG_TEXT = json.dumps(LEG)
LEG_CASES: list[tuple[str, str | bytes, str]] = [
    ("utf16", _LEG_TEXT.encode("utf-16"), "UTF-8"),
    ("latin1", leg(name="caf\u00e9").encode("latin-1"), "UTF-8"),
    ("big-int", leg(t0=10**400), "'t0'"),
    ("big-int-digits", _LEG_TEXT.replace("100.0", "1" + "0" * 5000), "integer"),
    ("speed-1e-9", leg(through_water_speed=1e-9), "'through_water_speed'"),
    ("speed-1e9", leg(through_water_speed=1e9), "'through_water_speed'"),
    ("coords-1e15", leg(goal=[1e15, 1000, 10], bounds=[[0, 0], [1e16, 2000]]), "'bounds'"),
    ("t0-1e300", leg(t0=1e300), "'t0'"),
    ("t0-negative", leg(t0=-5.0), "'t0'"),
    ("nan", _LEG_TEXT.replace("100.0", "NaN"), "NaN"),
    ("infinity", _LEG_TEXT.replace("100.0", "Infinity"), "Infinity"),
    ("deep", _LEG_TEXT[:-1] + ', "land": ' + "[" * 50_000 + "]" * 50_000 + "}", "nested too deeply"),
    ("depth-1e9", leg(goal=[1400, 1000, 1e9]), "'goal[2]'"),
    ("depth-negative", leg(goal=[1400, 1000, -10]), "'goal[2]'"),
    ("tiny-bounds", leg(bounds=[[0, 0], [1e-9, 1e-9]], start=[0, 0, 0], goal=[1e-9, 1e-9, 0], land=[]),
     "'bounds'"),
    ("tiny-leg", leg(goal=[200.001, 1000, 10]), "'goal'"),
    ("vortex-1e9", leg(current=[{"type": "lamb_oseen", "x": 0, "y": 0, "radius": 1, "strength": 1e9}]),
     "'current[0].strength'"),
    ("current-fast", leg(current=[{"type": "uniform", "u": 1e6}]), "'current[0].u'"),
    ("many-obstacles", leg(obstacles=[{"x": 400, "y": 1100, "radius": 1}] * 5000), "'obstacles'"),
    ("obstacle-huge", leg(obstacles=[{"x": 400, "y": 1100, "radius": 1e12}]), "'obstacles[0].radius'"),
    ("yaw-1e9", leg(limits={"yaw_rate": 1e9}), "'limits.yaw_rate'"),
    ("top-list", "[]", "JSON object"),
    ("empty", "", "invalid JSON"),
    ("truncated", _LEG_TEXT[: len(_LEG_TEXT) // 2], "invalid JSON"),
    ("string-number", leg(t0="100"), "'t0'"),
    ("bool-number", leg(through_water_speed=True), "'through_water_speed'"),
]


@pytest.mark.parametrize(("content", "field"), [c[1:] for c in LEG_CASES], ids=[c[0] for c in LEG_CASES])
def test_bad_leg_is_one_line_error(tmp_path, capsys, content, field):
    path = _write(tmp_path / "leg.json", content)
    rc, out, err = run(capsys, ["path", "solve", str(path), "--json"])
    assert_one_line_error(rc, err, field)
    assert out == ""


# -- orienteering files ------------------------------------------------------------------------
def _tsili(line: int, old: str, new: str) -> str:
    lines = TSILI.read_text().splitlines()
    assert old in lines[line]
    lines[line] = lines[line].replace(old, new, 1)
    return "\n".join(lines) + "\n"


def _oplib(old: str, new: str) -> str:
    text = OPLIB.read_text()
    assert old in text
    return text.replace(old, new, 1)


OP_CASES: list[tuple[str, str | bytes, str]] = [
    ("underscore", _tsili(0, "15", "1_5"), ":1:"),
    ("arabic-indic", _tsili(1, "4.6", "\u0664.\u0666"), ":2:"),
    ("inf", _tsili(1, "4.6", "inf"), ":2:"),
    ("nan", _tsili(1, "4.6", "nan"), ":2:"),
    ("hex", _tsili(1, "4.6", "0x4"), ":2:"),
    ("overflow", _tsili(1, "4.6\t7.1", "1e154\t1e154"), ":2:"),
    ("budget-negative", _tsili(0, "15", "-15"), ":1:"),
    ("one-node", TSILI.read_text().splitlines()[0] + "\n1 2 3\n", "start and an end"),
    ("utf16", TSILI.read_text().encode("utf-16"), "UTF-8"),
    ("empty", "", "empty file"),
    ("dimension-1e9", _oplib("DIMENSION : 48", "DIMENSION : 1000000000"), "DIMENSION"),
    ("dimension-arabic", _oplib("DIMENSION : 48", "DIMENSION : \u0664\u0668"), "DIMENSION"),
    ("dimension-underscore", _oplib("DIMENSION : 48", "DIMENSION : 4_8"), "DIMENSION"),
    ("depot-1.5", _oplib("DEPOT_SECTION\n1\n", "DEPOT_SECTION\n1.5\n"), "node id"),
    ("score-id-2.7", _oplib("NODE_SCORE_SECTION\n1 ", "NODE_SCORE_SECTION\n2.7 "), "node id"),
    ("cost-limit-word", _oplib("COST_LIMIT : 5314", "COST_LIMIT : lots"), "COST_LIMIT"),
    # issue 23, item 14: the header's P and the columns are read, not ignored
    ("paths-3", _tsili(0, "15\t1", "15\t3"), ":1: P (the number of paths) must be 1"),
    ("paths-missing", _tsili(0, "15\t1", "15"), ":1: expected 'Tmax P'"),
    ("paths-1.5", _tsili(0, "15\t1", "15\t1.5"), ":1:"),
    ("header-extra", _tsili(0, "15\t1", "15\t1\t7"), ":1:"),
    ("fourth-column", _tsili(3, "\t", "\t9\t"), ":4: expected 'x y score' (3 numbers), got 4 columns"),
    ("oplib-coord-extra", _oplib("NODE_COORD_SECTION\n1 6734 1453", "NODE_COORD_SECTION\n1 6734 1453 7"),
     "got 4 columns"),
    ("oplib-score-extra", _oplib("NODE_SCORE_SECTION\n1 1", "NODE_SCORE_SECTION\n1 1 1"), "got 3 columns"),
]


@pytest.mark.parametrize(("content", "field"), [c[1:] for c in OP_CASES], ids=[c[0] for c in OP_CASES])
def test_bad_op_file_is_one_line_error(tmp_path, capsys, content, field):
    path = _write(tmp_path / "inst.txt", content)  # the reader picks the format by content
    rc, out, err = run(capsys, ["op", "solve", str(path), "--json"])
    assert_one_line_error(rc, err, field)
    assert out == ""


# -- NetCDF currents ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def nc_world():
    """A good NetCDF file over the default (Whitsunday) area and the fields to mutate it."""
    pytest.importorskip("xarray")
    pytest.importorskip("netCDF4")
    from uuvplan.scenario import build_land, default_scenario, world_rng

    s = default_scenario()
    _, anchor = build_land(s, world_rng(s.seed))
    return s, anchor


def _nc(tmp_path: Path, nc_world: Any, name: str, *, u: float = 0.3, mutate: Any = None,
        raw_times: bool = False) -> Path:
    import xarray as xr

    from uuvplan.env.currents import UniformCurrent
    from uuvplan.env.netcdf import write_currents

    s, anchor = nc_world
    good = tmp_path / f"{name}-base.nc"
    write_currents(UniformCurrent(u, -0.1), good, anchor=anchor, bounds=s.area.bounds, shape=(31, 31),
                   times=np.arange(0.0, 21_601.0, 3600.0))
    if mutate is None:
        return good
    with xr.open_dataset(good, decode_times=not raw_times) as ds:
        ds = mutate(ds.load())
    out = tmp_path / f"{name}.nc"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # xarray warns about the odd values we write on purpose
        ds.to_netcdf(out)
    return out


def _set_u(ds: Any, fill: Any, where: Any = None) -> Any:
    a = ds["uo"].values.copy()
    if where is None:
        a[...] = fill
    else:
        a[where] = fill
    ds["uo"] = (ds["uo"].dims, a, ds["uo"].attrs)
    return ds


def _patch_only(ds: Any) -> Any:
    a = np.full(ds["uo"].shape, np.nan, dtype=np.float32)
    a[:, 15:17, 15:17] = 0.2
    ds["uo"] = (ds["uo"].dims, a, ds["uo"].attrs)
    ds["vo"] = (ds["vo"].dims, a.copy(), ds["vo"].attrs)
    return ds


def _nan_lon(ds: Any) -> Any:
    lon = ds.lon.values.copy()
    lon[3] = np.nan
    return ds.assign_coords(lon=("lon", lon, ds.lon.attrs))


def _nat(ds: Any) -> Any:
    t = ds.time.values.copy()
    t[2] = np.datetime64("NaT")
    return ds.assign_coords(time=("time", t, ds.time.attrs))


NC_CASES: list[tuple[str, dict[str, Any], str]] = [
    ("inf-velocity", {"mutate": lambda d: _set_u(d, np.inf, (0, 5, 5))}, "infinite"),
    ("nan-longitude", {"mutate": _nan_lon}, "'lon'"),
    ("string-times", {"mutate": lambda d: d.assign_coords(time=("time", [f"t{i}" for i in range(d.time.size)])),
                      "raw_times": True}, "time coordinate"),
    ("bananas-units", {"mutate": lambda d: (d.time.attrs.update(units="bananas"), d)[1], "raw_times": True},
     "bananas"),
    ("nat-time", {"mutate": _nat}, "NaT"),
    ("2x2-patch", {"mutate": _patch_only}, "velocity data"),
    ("5-m-s", {"u": 5.0}, "current.netcdf.file"),
    ("1e30-m-s", {"u": 1e30}, "1e+30 m/s"),
]


def _nc_scenario(tmp_path: Path, nc: Path, **extra: Any) -> Path:
    data = tomllib.loads(default_scenario_text())
    data["area"]["nx"] = data["area"]["ny"] = 200
    data["current"].update({"kind": "netcdf", "netcdf": {"file": str(nc), **extra}})
    return _write(tmp_path / "nc.toml", tomli_w.dumps(data))


@pytest.mark.parametrize(("kw", "field"), [c[1:] for c in NC_CASES], ids=[c[0] for c in NC_CASES])
def test_bad_netcdf_is_one_line_error(tmp_path, capsys, nc_world, kw, field):
    nc = _nc(tmp_path, nc_world, "c", **kw)
    rc, out, err = run(capsys, ["scenario", "check", str(_nc_scenario(tmp_path, nc))])
    assert_one_line_error(rc, err, field)
    assert "ok" not in out


def test_netcdf_scenario_check_and_bad_origin(tmp_path, capsys, nc_world):
    nc = _nc(tmp_path, nc_world, "good")
    rc, out, err = run(capsys, ["scenario", "check", str(_nc_scenario(tmp_path, nc))])
    assert rc == 0 and err == ""
    assert out.splitlines()[0].endswith(": ok") and f"netcdf ({nc})" in out
    rc, _, err = run(capsys, ["scenario", "check", str(_nc_scenario(tmp_path, nc, time_origin="never"))])
    assert_one_line_error(rc, err, "current.netcdf.time_origin")
    text = tmp_path / "text.nc"
    text.write_text("not netcdf")
    rc, _, err = run(capsys, ["scenario", "check", str(_nc_scenario(tmp_path, text))])
    assert_one_line_error(rc, err, "text.nc")


# -- chart images ------------------------------------------------------------------------------
def _png_header(width: int, height: int) -> bytes:
    """A tiny PNG whose header claims ``width x height`` pixels (PNG spec chunk layout)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64))
            + chunk(b"IEND", b""))


def _image(kind: str) -> bytes:
    import io

    from PIL import Image

    a = np.zeros((100, 100, 3), np.uint8)
    a[...] = (200, 180, 120)  # buff land
    if kind == "two-water":
        a[0, :2] = (20, 40, 200)
    else:
        a[:, :50] = (20, 40, 200)
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, format="GIF" if kind == "gif" else "PNG")
    data = buf.getvalue()
    return data[:150] if kind == "truncated" else data


CHART_CASES: list[tuple[str, Any, str]] = [
    ("bomb-40000", lambda: _png_header(40_000, 40_000), "too large"),
    ("bomb-6000", lambda: _png_header(6000, 6000), "too large"),
    ("two-water-pixels", lambda: _image("two-water"), "water"),
    ("gif-as-png", lambda: _image("gif"), "GIF"),
    ("truncated", lambda: _image("truncated"), "chart image"),
    ("empty", lambda: b"", "chart image"),
    ("text", lambda: b"hello", "chart image"),
]


@pytest.mark.parametrize(("make", "field"), [c[1:] for c in CHART_CASES], ids=[c[0] for c in CHART_CASES])
def test_bad_chart_is_one_line_error(tmp_path, capsys, make, field):
    _write(tmp_path / "chart.png", make())
    path = _write(tmp_path / "s.toml", toml({"coast.source": "chart.png", "coast.anchor_lon": 148.0,
                                             "coast.anchor_lat": -20.0}))
    rc, _, err = run(capsys, ["scenario", "check", str(path)])
    assert_one_line_error(rc, err, field)


# -- coast files (uuvplan coast show FILE.json) --------------------------------------------------
def _coast(**changes: Any) -> str:
    from uuvplan.env.coastline import FORMAT

    data = {"format": FORMAT, "name": "mine", "anchor": {"lon": 148.78, "lat": -20.35},
            "size": [10_000.0, 10_000.0], "polygons": [[[148.8, -20.3], [148.81, -20.3], [148.81, -20.31]]],
            **changes}
    return json.dumps(data)


COAST_CASES: list[tuple[str, str | bytes, str]] = [
    ("size-string", _coast(size=["a", 5]), "'size'"),
    ("size-null", _coast(size=None), "'size'"),
    ("size-huge", _coast(size=[1e300, 1e300]), "'size'"),
    ("anchor-lat-100", _coast(anchor={"lon": 0, "lat": 100}), "lat"),
    ("anchor-list", _coast(anchor=[1, 2]), "'anchor'"),
    ("ragged-ring", _coast(polygons=[[[1, 2], [3]]]), "polygons[0]"),
    ("nan-ring", _coast(polygons=[[[1, 2], [3, 4], [5, float("nan")]]]), "polygons[0]"),
    ("polygons-dict", _coast(polygons={"a": 1}), "'polygons'"),
    ("utf16", _coast().encode("utf-16"), "UTF-8"),
    ("deep", '{"format": ' + "[" * 50_000 + "]" * 50_000 + "}", "nested too deeply"),
    ("truncated", _coast()[:40], "JSON"),
]


@pytest.mark.parametrize(("content", "field"), [c[1:] for c in COAST_CASES], ids=[c[0] for c in COAST_CASES])
def test_bad_coast_file_is_one_line_error(tmp_path, capsys, content, field):
    path = _write(tmp_path / "mine.json", content)
    rc, _, err = run(capsys, ["coast", "show", str(path), "--out", str(tmp_path / "c.png")])
    assert_one_line_error(rc, err, field)
    assert not (tmp_path / "c.png").exists()


# -- command-line options ----------------------------------------------------------------------
OPTION_CASES: list[tuple[str, list[str], str]] = [
    ("show-out-txt", ["scenario", "show", "--out", "x.txt"], "--out"),
    ("show-out-nosuffix", ["scenario", "show", "--out", "nosuffix"], "--out"),
    ("show-t-nan", ["scenario", "show", "--t", "nan", "--out", "x.png"], "--t"),
    ("show-t-negative", ["scenario", "show", "--t=-1", "--out", "x.png"], "--t"),
    ("show-t-beyond", ["scenario", "show", "--t", "1e12", "--out", "x.png"], "--t"),
    ("show-seed-negative", ["scenario", "show", "--seed=-1"], "--seed"),
    ("show-seed-huge", ["scenario", "show", "--seed", str(2**80)], "--seed"),
    ("show-out-dir", ["scenario", "show", "--out", "dir.png"], "--out"),
    ("coast-shape-huge", ["coast", "show", "--shape", "1000000000", "--out", "c.png"], "--shape"),
    ("coast-shape-one", ["coast", "show", "--shape", "1", "--out", "c.png"], "--shape"),
    ("coast-out-jpg", ["coast", "show", "--out", "c.jpg"], "--out"),
    ("coast-unknown", ["coast", "show", "atlantis", "--out", "c.png"], "atlantis"),
    ("extract-lon-nan", ["coast", "extract", "--lon", "nan", "--lat", "0", "--name", "x"], "--lon"),
    ("extract-size-huge", ["coast", "extract", "--lon", "0", "--lat", "0", "--size", "1e300",
                           "--name", "x"], "size"),
    ("extract-out-txt", ["coast", "extract", "--lon", "0", "--lat", "0", "--name", "x", "--out", "x.txt"],
     "--out"),
    ("path-method", ["path", "solve", "leg.json", "--method", "teleport"], "teleport"),
    # a mistyped command or option also shows the usage first: tests/cli/test_help.py
    ("op-method", ["op", "solve", "x.txt", "--method", "zz"], "--method"),
    ("path-seed-word", ["path", "solve", "leg.json", "--seed", "one"], "--seed"),
]


@pytest.mark.parametrize(("argv", "field"), [c[1:] for c in OPTION_CASES], ids=[c[0] for c in OPTION_CASES])
def test_bad_option_is_one_line_error(tmp_path, capsys, monkeypatch, argv, field):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "dir.png").mkdir()
    (tmp_path / "leg.json").write_text(json.dumps(LEG))
    rc, _, err = run(capsys, argv)
    assert_one_line_error(rc, err, field)
    assert not (tmp_path / "x.png").exists() and not (tmp_path / "c.png").exists()


def test_help_still_works(capsys):
    rc, out, _ = run(capsys, ["scenario", "show", "--help"])
    assert rc == 0 and "usage:" in out


# -- nothing is lost ---------------------------------------------------------------------------
def test_failed_runs_keep_previous_outputs(tmp_path, capsys, monkeypatch):
    """Outputs of an earlier good run survive every later failing run that names them."""
    monkeypatch.chdir(tmp_path)
    previous = {
        "fig.png": b"\x89PNG previous figure",
        "scenario.toml": b"# my scenario\n",
        "mine.json": b'{"previous": "coast"}',
        "run/mission.json": b'{"previous": "mission"}',
        "run/table1.csv": b"previous,table\n",
    }
    for name, data in previous.items():
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_bytes(data)
    bad = _write(tmp_path / "bad.toml", toml({"vehicle.speed": 1e-9}))
    for argv in (
        ["scenario", "show", str(bad), "--out", "fig.png"],
        ["scenario", "show", "--t", "nan", "--out", "fig.png"],
        ["scenario", "show", "--t", "1e12", "--out", "fig.png"],
        ["scenario", "init", "--out", "scenario.toml"],
        ["coast", "show", "--shape", "1", "--out", "fig.png"],
        ["coast", "extract", "--lon", "nan", "--lat", "0", "--name", "mine", "--out", "mine.json"],
        ["mission", "--scenario", str(bad), "--out", "run"],
    ):
        rc, _, err = run(capsys, argv)
        assert_one_line_error(rc, err)
        for name, data in previous.items():
            assert (tmp_path / name).read_bytes() == data, f"{argv} changed {name}"


def test_png_write_is_atomic(tmp_path):
    """A figure that fails half-way leaves the previous file and no temporary behind."""
    from matplotlib.figure import Figure

    from uuvplan.report.mapplot import save_png_atomic

    out = tmp_path / "fig.png"
    out.write_bytes(b"previous")

    class Broken(Figure):
        def savefig(self, fh: Any, **kw: Any) -> None:  # type: ignore[override]
            fh.write(b"half a png")
            raise OSError(28, "No space left on device")

    with pytest.raises(OSError):
        save_png_atomic(Broken(), out)
    assert out.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png"]
    fig = Figure()
    fig.add_subplot().plot([0, 1])
    save_png_atomic(fig, out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"  # PNG signature (PNG spec sec. 5.2)


# -- property-based: the readers ---------------------------------------------------------------
ODD_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from([0, -1, 1, 2**63, 10**400, 10**19]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e-300, 1e300, -1e300, 1e-9, 5e-324, 1e15]),
    st.text(max_size=8),
    st.sampled_from(["", "\x00", "a\nb", "open", "netcdf", "de", "graph", "exact"]),
    st.lists(st.integers(min_value=-5, max_value=5), max_size=3),
    st.lists(st.lists(st.floats(allow_nan=False, width=32), max_size=5), max_size=3),
    st.dictionaries(st.sampled_from(["pop_size", "x", "n_ctrl"]), st.integers(-5, 10**12), max_size=2),
)
_SCENARIO_KEYS = [(sec, key) for sec, table in default_dict().items() if isinstance(table, dict)
                  for key in table] + [(None, "name"), (None, "seed")]
FAST = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FAST
@given(st.lists(st.tuples(st.sampled_from(_SCENARIO_KEYS), ODD_VALUES), min_size=1, max_size=3))
def test_scenario_mutations_are_valid_or_one_line_errors(changes):
    check_scenario_mutation(changes)


def check_scenario_mutation(changes: list[tuple[tuple[str | None, str], Any]]) -> None:
    data = default_dict()
    for (section, key), value in changes:
        (data if section is None else data[section])[key] = value
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UuvplanWarning)
            s = Scenario.from_dict(data)
    except ScenarioError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    # Accepted: an independent check of the values that size the run (docs/scenario.md ranges).
    assert 100 <= s.area.width <= 1e6 and 100 <= s.area.height <= 1e6
    assert 0.1 <= s.vehicle.speed <= 30
    assert 1.5 * s.mission.time_budget / s.network.drift_dt <= 200_000
    assert s.obstacles.moving_count == 0 or 1.5 * s.mission.time_budget / s.obstacles.moving_dt <= 50_000
    assert all(math.isfinite(float(getattr(s.mission, k))) for k in ("time_budget", "capture_radius"))
    assert s.mission.capture_radius < min(s.area.width, s.area.height) / 2


_LEG_PATHS = [("start", None), ("goal", None), ("t0", None), ("through_water_speed", None), ("limits", "surge"),
              ("limits", "yaw_rate"), ("bounds", None), ("obstacles", None), ("land", None), ("current", None)]


@FAST
@given(st.lists(st.tuples(st.sampled_from(_LEG_PATHS), ODD_VALUES), min_size=1, max_size=3))
def test_leg_mutations_are_valid_or_one_line_errors(changes):
    from uuvplan.path.legfile import leg_from_dict

    data = copy.deepcopy(LEG)
    for (key, sub), value in changes:
        if sub is None:
            data[key] = value
        else:
            data[key][sub] = value
    try:
        p = leg_from_dict(data)
    except DataFormatError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    x0, y0, x1, y1 = p.bounds
    assert 10 <= x1 - x0 <= 1e6 and 10 <= y1 - y0 <= 1e6
    assert 0.1 <= p.speed <= 30 and 0 <= p.t0 <= 1e9
    assert np.all(np.isfinite(p.start)) and np.all(np.isfinite(p.goal))
    assert 0 <= p.start[2] <= 11_000 and 0 <= p.goal[2] <= 11_000


#: Tokens a mutated number may become (the formats allow plain ASCII decimals only).
TOKENS = st.one_of(
    st.text(alphabet="0123456789.eE+-_xX\u0660\u0664\u0966infa", min_size=1, max_size=6),
    st.sampled_from(["1_0", "\u0661", "inf", "nan", "Infinity", "0x1", "1e400", "1e154", "-0", "1e-400"]),
)


@FAST
@given(st.sampled_from(["tsili", "oplib"]), st.integers(min_value=0, max_value=10**6), TOKENS)
def test_op_token_mutations_are_valid_or_one_line_errors(tmp_path_factory, fmt, where, token):
    from uuvplan.route.instances import read_instance

    src = TSILI if fmt == "tsili" else OPLIB
    lines = src.read_text().splitlines()
    # Data lines only (every token a number): a header's comment may hold any text.
    numeric = [(i, j) for i, ln in enumerate(lines) if ln.split()
               and all(re.fullmatch(r"-?[0-9.]+", tok) for tok in ln.split())
               for j in range(len(ln.split()))]
    i, j = numeric[where % len(numeric)]
    parts = lines[i].split()
    parts[j] = token
    lines[i] = " ".join(parts)
    path = tmp_path_factory.mktemp("op") / src.name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    try:
        inst = read_instance(path)
    except DataFormatError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    # Accepted: the token is a plain ASCII decimal (independent grammar: Python's Decimal on
    # a character whitelist) and every number of the problem is finite.
    from decimal import Decimal

    assert set(token) <= set("0123456789.eE+-") and Decimal(token).is_finite()
    prob = inst.problem
    assert np.all(np.isfinite(prob.positions)) and np.isfinite(prob.budget)
    assert np.all(np.isfinite(prob.travel_time))


@FAST
@given(st.binary(max_size=300))
def test_random_bytes_never_crash_a_reader(tmp_path_factory, blob):
    from uuvplan.path.legfile import load_leg
    from uuvplan.route.instances import read_instance
    from uuvplan.scenario import load_scenario

    d = tmp_path_factory.mktemp("bytes")
    for reader, name, error in ((load_leg, "x.json", DataFormatError), (read_instance, "x.txt", DataFormatError),
                                (lambda p: load_scenario(p, check_water=False), "x.toml", ScenarioError)):
        path = d / name
        path.write_bytes(blob)
        with contextlib.suppress(error), warnings.catch_warnings():
            warnings.simplefilter("ignore", UuvplanWarning)
            reader(path)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(st.integers(2, 12), st.integers(2, 12), st.integers(0, 2**32 - 1), st.sampled_from([2, 3]))
def test_random_charts_give_a_mask_or_one_line_error(tmp_path, h, w, seed, k):
    from PIL import Image

    from uuvplan.env.chart import landmask_from_chart

    rng = np.random.default_rng(seed)
    img = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    path = tmp_path / f"c{seed}.png"
    Image.fromarray(img).save(path)
    try:
        mask = landmask_from_chart(path, (0.0, 0.0, 1000.0, 1000.0), np.random.default_rng(0), k=k)
    except DataFormatError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    assert mask.water.shape == (h, w) and mask.water.mean() >= 0.01


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(st.sampled_from(["u", "lon", "lat", "time"]), st.integers(0, 10**6),
       st.sampled_from([np.nan, np.inf, -np.inf, 1e30, -1e30, 0.0, 3.0, 1e-30]))
def test_netcdf_value_mutations_give_a_field_or_one_line_error(tmp_path, where, index, value):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("netCDF4")
    from uuvplan.env.netcdf import load_currents

    lon = np.linspace(9.99, 10.16, 8)
    lat = np.linspace(53.99, 54.1, 7)
    times = np.arange(3) * 1800.0
    u = np.full((3, 7, 8), 0.2)
    coords = {"time": times.copy(), "lon": lon.copy(), "lat": lat.copy()}
    if where == "u":
        u.flat[index % u.size] = value
    else:
        coords[where][index % coords[where].size] = value
    ds = xr.Dataset(
        {"u": (("time", "lat", "lon"), u, {"units": "m/s"}), "v": (("time", "lat", "lon"), np.zeros_like(u), {"units": "m/s"})},
        coords={"time": ("time", coords["time"], {"units": "s"}),
                "lat": ("lat", coords["lat"], {"units": "degrees_north"}),
                "lon": ("lon", coords["lon"], {"units": "degrees_east"})},
    )
    path = tmp_path / f"m{index}.nc"
    ds.to_netcdf(path)
    try:
        grid = load_currents(path, anchor=(10.0, 54.0), bounds=(0.0, 0.0, 5000.0, 5000.0), mission_time=3600.0)
    except DataFormatError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    speed = np.hypot(grid.u, grid.v)
    assert np.all(np.isnan(speed) | (speed <= 10.0)) and np.isfinite(speed).mean() >= 0.01
    assert np.all(np.isfinite(grid.times)) and np.all(np.isfinite(grid.x)) and np.all(np.isfinite(grid.y))


# -- the slow sweep: every case in a subprocess with a hard timeout ----------------------------
def _subprocess(argv: list[str], cwd: Path, timeout: float = 120.0) -> tuple[int, str, str]:
    try:
        p = subprocess.run([sys.executable, "-m", "uuvplan", *argv], capture_output=True, text=True,
                           timeout=timeout, cwd=cwd)
    except subprocess.TimeoutExpired:
        pytest.fail(f"uuvplan {' '.join(argv)[:100]} did not answer within {timeout} s")
    return p.returncode, p.stdout, p.stderr


@pytest.mark.slow
@pytest.mark.parametrize(
    ("kind", "content", "field"),
    [("scenario", *c[1:]) for c in SCENARIO_CASES] + [("leg", *c[1:]) for c in LEG_CASES],
    ids=[f"scenario-{c[0]}" for c in SCENARIO_CASES] + [f"leg-{c[0]}" for c in LEG_CASES],
)
def test_sweep_in_subprocess(tmp_path, kind, content, field):
    if kind == "scenario":
        path = _write(tmp_path / "bad.toml", content)
        argv = ["scenario", "check", str(path)]
    else:
        path = _write(tmp_path / "leg.json", content)
        argv = ["path", "solve", str(path)]
    rc, _, err = _subprocess(argv, tmp_path)
    assert_one_line_error(rc, err, field)


@pytest.mark.slow
def test_vortex_faster_than_the_vehicle_fails_fast_in_mission(tmp_path):
    """Issue 13's hang: an 8 m/s vortex ran `uuvplan mission` > 300 s; now a scenario error."""
    path = _write(tmp_path / "v8.toml", toml({"current.vortex.peak_speed_min": 8.0, "current.vortex.peak_speed_max": 8.0}))
    rc, _, err = _subprocess(["mission", "--scenario", str(path), "--out", "o"], tmp_path, timeout=60)
    assert_one_line_error(rc, err, "current.vortex.peak_speed_max")


@pytest.mark.slow
@settings(max_examples=2000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(_SCENARIO_KEYS), ODD_VALUES), min_size=1, max_size=5))
def test_scenario_mutations_many(changes):
    check_scenario_mutation(changes)
