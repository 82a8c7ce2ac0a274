"""Regression tests of a user-side audit of bad input: each case is a mistake a user can make
from the command line, answered by exit status 2 and one ``error: <field>: ...`` line naming
the field to fix (or, for a plan that is not safe to fly, a one-line warning).

The expectations are written from the outside (the fields and values the user typed, and
geometry built here: a chart whose land wall splits the water in two), not from the code
under test.
"""

from __future__ import annotations

import dataclasses
import logging
import shutil
from importlib import resources

import numpy as np
import pytest

from uuvplan.cli import main
from uuvplan.errors import UuvplanWarning


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def _one_line_error(rc: int, err: str, field: str) -> None:
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"error: {field}"), err
    assert "Traceback" not in err


def _toml(tmp_path, text: str, name: str = "s.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# -- the time budget is named when it is the bad value ------------------------------------------
@pytest.mark.parametrize("value", ["nan", "0.5", "-3.0", "0.0"])
def test_bad_time_budget_names_the_time_budget(tmp_path, capsys, value):
    # drift_dt (60 s) and reserve (360 s) are compared with the budget: before the fix a NaN or
    # sub-second budget was reported as a bad network.drift_dt, which is not the value to fix.
    path = _toml(tmp_path, f"[mission]\ntime_budget = {value}\n")
    rc, _, err = _run(capsys, "scenario", "check", path)
    _one_line_error(rc, err, "mission.time_budget")


def test_drift_step_longer_than_a_valid_budget_still_names_drift_dt(tmp_path, capsys):
    path = _toml(tmp_path, "[mission]\ntime_budget = 30.0\nreserve = 0.0\n")
    rc, _, err = _run(capsys, "scenario", "check", path)
    _one_line_error(rc, err, "network.drift_dt")


# -- explicit stations ---------------------------------------------------------------------------
@pytest.mark.parametrize("xy", [(10000.0, 500.0), (500.0, 10000.0)])
def test_station_on_the_far_edge_of_the_area_is_outside(tmp_path, capsys, xy):
    # In open sea there is no land: a station at x = width was called "on land" before.
    path = _toml(tmp_path, f"""
[coast]
source = "open"
[area]
nx = 100
ny = 100
[network]
n_stations = 2
goal = 2
stations = [[{xy[0]}, {xy[1]}, 10.0, 0.0], [5000.0, 5000.0, 10.0, 3.0]]
""")
    rc, _, err = _run(capsys, "scenario", "check", path)
    _one_line_error(rc, err, "network.stations[0]")
    assert "outside the area" in err


def _wall_chart(tmp_path) -> None:
    """A 200 x 200 chart: blue water cut in two by a yellow land wall over its full height
    (columns 95..104, i.e. x = 4750..5250 m of a 10 km area)."""
    from PIL import Image

    img = np.zeros((200, 200, 3), dtype=np.uint8)
    img[:] = (20, 60, 200)
    img[:, 95:105] = (200, 180, 90)
    Image.fromarray(img).save(tmp_path / "wall.png")


def _wall_scenario(tmp_path, stations: str, goal: int):
    _wall_chart(tmp_path)
    n = stations.count("[") - 1
    return _toml(tmp_path, f"""
[coast]
source = "wall.png"
[area]
nx = 200
ny = 200
[network]
n_stations = {n}
goal = {goal}
stations = {stations}
""")


GOAL_BEYOND_THE_WALL = "[[2000.0, 5000.0, 10.0, 0.0], [3000.0, 4500.0, 10.0, 5.0], [8500.0, 5000.0, 10.0, 5.0]]"


def test_goal_beyond_a_land_wall_is_an_error_in_check(tmp_path, capsys):
    path = _wall_scenario(tmp_path, GOAL_BEYOND_THE_WALL, goal=3)
    rc, out, err = _run(capsys, "scenario", "check", path)
    _one_line_error(rc, err, "network.goal")
    assert "ok" not in out


def test_goal_beyond_a_land_wall_is_refused_before_the_mission_flies(tmp_path, capsys):
    # Before the fix the mission flew straight through the wall (65 land collisions, status 1).
    path = _wall_scenario(tmp_path, GOAL_BEYOND_THE_WALL, goal=3)
    out_dir = tmp_path / "run"
    rc, _, err = _run(capsys, "mission", "--scenario", path, "--out", out_dir, "--quiet", "--no-figures")
    _one_line_error(rc, err, "network.goal")
    assert not (out_dir / "mission.json").exists()


def test_station_beyond_a_land_wall_warns_and_the_scenario_loads(tmp_path):
    from uuvplan.scenario import load_scenario

    stations = "[[2000.0, 5000.0, 10.0, 0.0], [8000.0, 4500.0, 10.0, 5.0], [3000.0, 6000.0, 10.0, 5.0]]"
    path = _wall_scenario(tmp_path, stations, goal=3)
    with pytest.warns(UuvplanWarning, match=r"network\.stations\[1\]: station 2 .*never be visited"):
        scenario = load_scenario(path)
    assert scenario.network.goal == 3


def test_stations_on_one_side_of_the_wall_are_fine(tmp_path, capsys, recwarn):
    stations = "[[2000.0, 5000.0, 10.0, 0.0], [3000.0, 4500.0, 10.0, 5.0], [3000.0, 6000.0, 10.0, 5.0]]"
    path = _wall_scenario(tmp_path, stations, goal=3)
    rc, out, err = _run(capsys, "scenario", "check", path)
    assert rc == 0 and "ok" in out and err == ""
    assert not [w for w in recwarn if issubclass(w.category, UuvplanWarning)]


# -- coast.source: a coast .json file (README: "Set coast.source to a .json made this way") -------
def _shipped_coast_file(tmp_path, name: str = "sibenik"):
    src = resources.files("uuvplan").joinpath(f"data/coast/{name}.json")
    dst = tmp_path / f"my-{name}.json"
    with resources.as_file(src) as p:
        shutil.copyfile(p, dst)
    return dst


def test_coast_json_file_is_a_coast_source(tmp_path, capsys):
    _shipped_coast_file(tmp_path)
    path = _toml(tmp_path, '[coast]\nsource = "my-sibenik.json"\n[area]\nnx = 200\nny = 200\n')
    rc, out, err = _run(capsys, "scenario", "check", path)
    assert rc == 0, err
    # the file's own anchor (docs/coast.md: sibenik's SW corner is lon 15.78, lat 43.63)
    assert "my-sibenik.json" in out and "lon 15.78 lat 43.63" in out


def test_coast_json_gives_the_shipped_coasts_land(tmp_path):
    from uuvplan.scenario import build_world, default_scenario, load_scenario

    _shipped_coast_file(tmp_path)
    path = _toml(tmp_path, '[coast]\nsource = "my-sibenik.json"\n[area]\nnx = 200\nny = 200\n')
    mine = build_world(load_scenario(path))
    shipped = build_world(default_scenario().replace(coast={"source": "sibenik"},
                                                     area={"nx": 200, "ny": 200}))
    assert np.array_equal(mine.land.water, shipped.land.water)


@pytest.mark.parametrize(
    ("content", "area", "field"),
    [
        (None, "", "coast.source"),                           # no such file
        ('{"format": "something-else"}', "", "coast.source"),  # not a coast file
        ("not json at all", "", "coast.source"),
        ("copy", "[area]\nwidth = 5000.0\n", "area.width"),    # the file is 10 km wide
    ],
)
def test_bad_coast_json_is_one_line_error(tmp_path, capsys, content, area, field):
    if content == "copy":
        shutil.copyfile(_shipped_coast_file(tmp_path), tmp_path / "c.json")
    elif content is not None:
        (tmp_path / "c.json").write_text(content)
    path = _toml(tmp_path, f'[coast]\nsource = "c.json"\n{area}')
    rc, _, err = _run(capsys, "scenario", "check", path)
    _one_line_error(rc, err, field)


# -- messages that named nothing, or nothing useful -------------------------------------------
def test_key_in_a_kind_without_settings_says_so(tmp_path, capsys):
    path = _toml(tmp_path, '[current]\nkind = "none"\n[current.none]\nu = 1.0\n')
    rc, _, err = _run(capsys, "scenario", "check", path)
    _one_line_error(rc, err, "current.none.u")
    assert "(known: )" not in err and "no keys" in err


def test_unreadable_netcdf_current_names_the_key(tmp_path, capsys):
    pytest.importorskip("xarray")
    (tmp_path / "c.nc").write_text("this is not NetCDF\n")
    path = _toml(tmp_path, '[current]\nkind = "netcdf"\n[current.netcdf]\nfile = "c.nc"\n')
    rc, _, err = _run(capsys, "scenario", "check", path)
    _one_line_error(rc, err, "current.netcdf.file")
    path = _toml(tmp_path, '[current]\nkind = "netcdf"\n[current.netcdf]\nfile = "missing.nc"\n')
    rc, _, err = _run(capsys, "scenario", "check", path)
    _one_line_error(rc, err, "current.netcdf.file")


def test_unreadable_netcdf_seabed_names_the_key(tmp_path, capsys):
    pytest.importorskip("xarray")
    (tmp_path / "b.nc").write_text("this is not NetCDF\n")
    path = _toml(tmp_path, '[bathymetry]\nkind = "netcdf"\n[bathymetry.netcdf]\nfile = "b.nc"\n')
    rc, _, err = _run(capsys, "scenario", "check", path)
    _one_line_error(rc, err, "bathymetry.netcdf.file")


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["mission", "--export", "kml,gpx", "--no-figures"], "--export"),
        (["report", "RESULT", "--export", "gpx"], "--export"),
        (["export", "RESULT", "--format", "gpx"], "--format"),
    ],
)
def test_unknown_export_format_names_the_option(tmp_path, capsys, argv, option):
    from tests.export.conftest import make_result

    result = tmp_path / "m.json"
    make_result().save(result)
    argv = [str(result) if a == "RESULT" else a for a in argv]
    rc, _, err = _run(capsys, *argv, "--out", tmp_path / "o")
    _one_line_error(rc, err, option)
    assert "'gpx'" in err and "valid: qgc-plan" in err
    assert not (tmp_path / "o").exists()


def test_experiment_with_a_huge_run_count_is_refused_at_once(tmp_path, capsys):
    # 10**9 runs used to build 10**9 run specs in memory before anything else happened.
    rc, _, err = _run(capsys, "experiment", "trials", "--n", "1000000000", "--out", tmp_path / "x",
                      "--workers", "1")
    _one_line_error(rc, err, "--n 1000000000")
    assert not (tmp_path / "x").exists()


# -- the export of a mission that did not succeed says so ---------------------------------------
def test_export_of_an_unsuccessful_mission_warns(tmp_path, capsys, caplog):
    from tests.export.conftest import make_result

    good = make_result()
    assert good.success
    bad = dataclasses.replace(good, success=False, residual_time=-250.0)  # the battery ran out
    for name, result in (("good", good), ("bad", bad)):
        result.save(tmp_path / f"{name}.json")
    with caplog.at_level(logging.WARNING, logger="uuvplan.export.formats"):
        rc, _, _ = _run(capsys, "export", tmp_path / "good.json", "-f", "kml", "-o", tmp_path / "g.kml")
    assert rc == 0
    assert not [r for r in caplog.records if "did not succeed" in r.getMessage()]
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="uuvplan.export.formats"):
        rc, out, _ = _run(capsys, "export", tmp_path / "bad.json", "-f", "kml,csv", "-o", tmp_path / "b")
    assert rc == 0 and "bad.kml" in out  # still written: the trace is what was flown
    msgs = [r.getMessage() for r in caplog.records if "did not succeed" in r.getMessage()]
    assert len(msgs) == 1 and "BATTERY EXHAUSTED" in msgs[0] and "\n" not in msgs[0]


# -- more found in the audit -------------------------------------------------------------------
def test_zero_sway_limit_is_refused_by_the_scenario(tmp_path, capsys):
    # It passed `scenario check` and failed at mission time as "limits.sway_max" (a name the
    # file does not have).
    path = _toml(tmp_path, "[vehicle]\nsway_max = 0.0\n")
    rc, _, err = _run(capsys, "scenario", "check", path)
    _one_line_error(rc, err, "vehicle.sway_max")


def _two_station_scenario(tmp_path, budget: float):
    # start (6500, 500), goal (8500, 9000): 8732 m straight; at min(speed, surge_max) = 2.7 m/s
    # that is 3234 s.
    return _toml(tmp_path, f"""
[network]
n_stations = 2
goal = 2
stations = [[6500.0, 500.0, 10.0, 0.0], [8500.0, 9000.0, 10.0, 5.0]]
[mission]
time_budget = {budget}
reserve = 10.0
""")


def test_goal_beyond_the_battery_in_still_water_warns(tmp_path):
    from uuvplan.scenario import load_scenario

    path = _two_station_scenario(tmp_path, 1000.0)  # less than the 3234 s needed
    with pytest.warns(UuvplanWarning, match=r"mission\.time_budget: 1000 s .* 3234 s .* 8732 m"):
        load_scenario(path)


def test_goal_within_the_battery_does_not_warn(tmp_path, recwarn):
    from uuvplan.scenario import load_scenario

    load_scenario(_two_station_scenario(tmp_path, 3300.0))
    assert not [w for w in recwarn if issubclass(w.category, UuvplanWarning)]


def test_output_into_a_closed_pipe_is_no_traceback():
    # `uuvplan coast list | head -0`: the reader is gone before the first line is written.
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "uuvplan", "coast", "list"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.stderr.close()
    assert proc.wait(timeout=120) == 141
    assert "Traceback" not in err and "BrokenPipe" not in err


@pytest.mark.parametrize("method", ["de", "graph"])
def test_leg_whose_goal_land_cuts_off_is_one_line_error(tmp_path, capsys, method):
    # A land strip x = 1500..1700 m over the whole height of the 3500 x 2000 m area: before,
    # `de` planned through it (status 1) and `graph` blamed "land, obstacles and bounds".
    leg = tmp_path / "leg.json"
    leg.write_text('{"start": [200, 500], "goal": [3200, 1500], "bounds": [[0, 0], [3500, 2000]], '
                   '"land": [[[1500, -10], [1700, -10], [1700, 2010], [1500, 2010]]]}')
    rc, out, err = _run(capsys, "path", "solve", leg, "--method", method)
    assert rc == 2 and out == ""
    assert err.startswith("error: ") and "key 'goal'" in err and len(err.strip().splitlines()) == 1


def test_leg_round_an_island_still_plans(tmp_path, capsys):
    leg = tmp_path / "leg.json"
    leg.write_text('{"start": [200, 1000], "goal": [3200, 1000], "bounds": [[0, 0], [3500, 2000]], '
                   '"land": [[[1500, 600], [1700, 600], [1700, 1400], [1500, 1400]]]}')
    rc, out, _ = _run(capsys, "path", "solve", leg, "--method", "graph")
    assert rc in (0, 1) and "feasible:" in out


@pytest.mark.parametrize(
    ("table", "key", "option", "method"),
    [("global_params", "pop_size = 40", "--global", "exact"),
     ("local_params", "n_ctrl = 5", "--local", "graph")],
)
def test_planner_option_that_cannot_read_the_files_table_says_why(tmp_path, capsys, table, key, option, method):
    # The file's keys belong to its own planner (de); the option chose another one.
    path = _toml(tmp_path, f"[planner.{table}]\n{key}\n")
    rc, _, err = _run(capsys, "mission", "--scenario", path, option, method, "--out", tmp_path / "o",
                      "--quiet", "--no-figures")
    _one_line_error(rc, err, f"planner.{table}.{key.split()[0]}")
    assert f"{option} {method}" in err
    assert not (tmp_path / "o" / "mission.json").exists()


def test_scenario_init_into_a_directory_or_a_new_one(tmp_path, capsys):
    from uuvplan.scenario import default_scenario_text

    rc, _, err = _run(capsys, "scenario", "init", "--out", tmp_path, "--force")
    _one_line_error(rc, err, f"--out {tmp_path}")
    assert "is a directory" in err
    target = tmp_path / "new" / "dir" / "s.toml"  # like `scenario show --out`, the folder is made
    rc, out, err = _run(capsys, "scenario", "init", "--out", target)
    assert out.strip() == f"wrote {target}"
    assert rc == 0 and err == "" and target.read_text(encoding="utf-8") == default_scenario_text()
    assert [p.name for p in target.parent.iterdir()] == ["s.toml"]  # no temporary file left


def test_experiment_sigma_wider_than_the_area_is_refused(tmp_path, capsys):
    # The default area is 10 km: a 1e9 m move leaves it on almost every try, and a station
    # that finds no water is kept in place, so the runs would silently be unperturbed.
    rc, _, err = _run(capsys, "experiment", "trials", "--n", "1", "--sigma", "1e9", "--workers", "1",
                      "--out", tmp_path / "x")
    _one_line_error(rc, err, "--sigma")
    assert "10000 m" in err and not (tmp_path / "x").exists()


@pytest.mark.parametrize(("end", "xy"), [("start", (200, 1000)), ("goal", (3200, 1000))])
def test_leg_end_inside_an_obstacle_is_one_line_error(tmp_path, capsys, end, xy):
    leg = tmp_path / "leg.json"
    leg.write_text('{"start": [200, 1000], "goal": [3200, 1000], "bounds": [[0, 0], [3500, 2000]], '
                   f'"obstacles": [{{"x": 1700, "y": 300, "radius": 50}}, '
                   f'{{"x": {xy[0] + 30}, "y": {xy[1]}, "radius": 100}}]}}')
    for method in ("de", "graph"):
        rc, out, err = _run(capsys, "path", "solve", leg, "--method", method)
        assert rc == 2 and out == ""
        assert f"key '{end}' lies inside obstacles[1]" in err and len(err.strip().splitlines()) == 1


def test_report_of_a_mission_whose_chart_moved_says_how_to_go_on(tmp_path, capsys):
    stations = "[[2000.0, 5000.0, 10.0, 0.0], [3000.0, 4500.0, 10.0, 5.0], [3000.0, 6000.0, 10.0, 5.0]]"
    path = _wall_scenario(tmp_path, stations, goal=3)
    src = tmp_path / "run"
    rc, _, _ = _run(capsys, "mission", "--scenario", path, "--out", src, "--quiet", "--no-figures")
    assert rc in (0, 1)
    (tmp_path / "wall.png").rename(tmp_path / "moved.png")
    rc, _, err = _run(capsys, "report", src / "mission.json", "--out", tmp_path / "r", "--no-html")
    _one_line_error(rc, err, "coast.source")
    assert "--scenario FILE" in err


def test_geo_export_without_an_anchor_is_refused_before_the_flight(tmp_path, capsys):
    # Before, the mission flew, then the export failed and the summary was never printed.
    path = _toml(tmp_path, '[coast]\nsource = "open"\n[area]\nnx = 100\nny = 100\n'
                 '[network]\nn_stations = 3\ngoal = 3\n')
    rc, out, err = _run(capsys, "mission", "--scenario", path, "--export", "moos,kml",
                        "--out", tmp_path / "o", "--quiet", "--no-figures")
    _one_line_error(rc, err, "--export kml")
    assert "coast.anchor_lon" in err and out == "" and not (tmp_path / "o").exists()


def test_report_geo_export_without_an_anchor_writes_nothing(tmp_path, capsys):
    from tests.export.conftest import make_result

    src = tmp_path / "m.json"
    make_result(anchor=None).save(src)
    rc, _, err = _run(capsys, "report", src, "--export", "moos,kml", "--out", tmp_path / "r", "--no-html")
    assert rc == 2 and err.startswith("error: ") and "anchor" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()  # before: the figures and tables, then the error


@pytest.mark.parametrize(
    ("argv", "option"),
    [(["--lon", "200", "--lat", "0"], "--lon"), (["--lon", "10", "--lat", "100"], "--lat"),
     (["--lon", "10", "--lat", "0", "--size", "10"], "--size"),
     (["--lon", "10", "--lat", "0", "--name", "a b"], "--name")],
)
def test_coast_extract_errors_name_the_option(tmp_path, capsys, argv, option):
    if "--name" not in argv:
        argv = [*argv, "--name", "x"]
    rc, _, err = _run(capsys, "coast", "extract", *argv, "--out", tmp_path / "x.json")
    _one_line_error(rc, err, option)
    assert not (tmp_path / "x.json").exists()


@pytest.mark.parametrize(
    ("fmt", "name", "ok"),
    [("kml", "route.csv", False), ("qgc-plan", "route.kml", False), ("kml", "route.kml", True),
     ("csv-local", "route.csv", True), ("csv", "route.local.csv", True), ("geojson", "route.json", True),
     ("qgc-wpl", "route.txt", True)],
)
def test_export_into_a_file_named_for_another_format(tmp_path, capsys, fmt, name, ok):
    from tests.export.conftest import make_result

    src = tmp_path / "m.json"
    make_result().save(src)
    rc, out, err = _run(capsys, "export", src, "--format", fmt, "--out", tmp_path / name)
    if ok:
        assert rc == 0 and out.splitlines()[0] == str(tmp_path / name)
    else:
        _one_line_error(rc, err, f"--out {tmp_path / name}")
        assert not (tmp_path / name).exists()


# -- library messages stay readable ----------------------------------------------------------------
def test_unknown_de_strategy_lists_the_names_a_file_can_give(tmp_path, capsys):
    path = _toml(tmp_path, '[planner.global_params]\nstrategy = "foo"\n')
    rc, _, err = _run(capsys, "scenario", "check", path)
    if rc == 0:  # checked only when the planner is built: the mission refuses it before flying
        rc, _, err = _run(capsys, "mission", "--scenario", path)
    _one_line_error(rc, err, "planner.global_params")
    assert "'foo'" in err and "paper" in err and "rand1" in err
    assert "or a callable" not in err  # a file cannot hold a callable


def test_a_file_that_is_not_netcdf_gets_a_whole_sentence(tmp_path, capsys):
    pytest.importorskip("xarray")
    bogus = tmp_path / "x.nc"
    bogus.write_text("not a netcdf file\n", encoding="utf-8")
    path = _toml(tmp_path, f'[current]\nkind = "netcdf"\n[current.netcdf]\nfile = "{bogus}"\n'
                           '[coast]\nsource = "whitsunday"\n')
    rc, _, err = _run(capsys, "mission", "--scenario", path)
    _one_line_error(rc, err, "current.netcdf.file")
    assert "not a readable NetCDF file" in err
    assert err.strip().endswith(")") and "installing add" not in err  # not cut mid-word
