"""Scenario files: defaults, round trip, validation errors naming the field, world building."""

from __future__ import annotations

import numpy as np
import pytest

from uuvplan.env.landmask import LandMask
from uuvplan.errors import ScenarioError, UuvplanError
from uuvplan.scenario import (
    Scenario,
    build_world,
    check_land,
    default_scenario,
    default_scenario_text,
    load_scenario,
    perturb_network,
    write_scenario,
)


@pytest.fixture(scope="module")
def small() -> Scenario:
    # The default with a coarse map (fast to build).
    return default_scenario().replace(area={"nx": 200, "ny": 200})


def test_default_has_the_paper_values():
    s = default_scenario()
    assert (s.area.width, s.area.height, s.area.depth) == (10_000.0, 10_000.0, 1_000.0)
    assert (s.area.nx, s.area.ny) == (1000, 1000)
    assert (s.network.n_stations, s.network.start, s.network.goal) == (20, 1, 20)
    assert (s.start_index, s.goal_index) == (0, 19)
    assert s.vehicle.speed == 2.82 and s.vehicle.surge_max == 2.7 and s.vehicle.sway_max == 0.5
    assert s.vehicle.yaw_rate_max == 17.0
    assert s.vehicle.yaw_rate_max_rad == pytest.approx(np.radians(17.0))
    assert s.mission.time_budget == 14_400.0
    assert s.current.kind == "vortex" and (s.current.vortex.noise_min, s.current.vortex.noise_max) == (0.1, 0.8)
    assert s.planner.global_params == {} and s.planner.local_params == {}  # planners' own defaults


def test_dataclass_defaults_are_the_default_file():
    assert Scenario() == default_scenario()
    assert default_scenario().coast.source == "whitsunday"


def test_default_file_round_trips(tmp_path):
    s = default_scenario()
    path = write_scenario(s, tmp_path / "s.toml")
    assert load_scenario(path) == s
    (tmp_path / "d.toml").write_text(default_scenario_text())
    assert load_scenario(tmp_path / "d.toml") == s
    assert Scenario.from_dict(s.to_dict()) == s


def test_inf_lifetime_and_explicit_stations_round_trip(tmp_path):
    rows = [[100.0, 100.0, 10.0, 0.0], [5000.0, 5000.0, 500.0, 7.0, 200.0], [9000.0, 9000.0, 0.0, 0.0]]
    s = default_scenario().replace(network={"mean_lifetime": float("inf"), "stations": rows,
                                            "n_stations": 3, "goal": 3}, coast={"source": "open"})
    back = load_scenario(write_scenario(s, tmp_path / "s.toml"))
    assert back == s and back.network.mean_lifetime == float("inf")


def test_same_seed_same_world(small):
    a, b = build_world(small), build_world(small)
    np.testing.assert_array_equal(a.network.anchors, b.network.anchors)
    np.testing.assert_array_equal(a.network.offsets, b.network.offsets)
    np.testing.assert_array_equal(a.snapshot(900.0).positions, b.snapshot(900.0).positions)
    ua, va = a.current.velocity(500.0, 3000.0, 4000.0)
    ub, vb = b.current.velocity(500.0, 3000.0, 4000.0)
    assert (ua, va) == (ub, vb)
    np.testing.assert_array_equal(a.obstacles.circles(300.0)[0], b.obstacles.circles(300.0)[0])
    c = build_world(small.replace(seed=2))
    assert not np.array_equal(a.network.anchors, c.network.anchors)
    # Independent streams: more obstacles leave the stations where they were.
    d = build_world(small.replace(obstacles={"moving_count": 5}))
    np.testing.assert_array_equal(a.network.anchors, d.network.anchors)


def test_built_world_follows_the_scenario(small):
    w = build_world(small)
    assert w.network.n == 20 and (w.network.start, w.network.goal) == (0, 19)
    assert w.bounds == (0.0, 0.0, 10_000.0, 10_000.0)
    assert w.static_obstacles.count == 3 and w.moving_obstacles.count == 3
    assert w.network.drifting.sum() == 9
    a = w.network.anchors
    assert w.land.is_water(a[:, 0], a[:, 1]).all()


def test_explicit_stations_are_used(small):
    rows = [[100.0, 100.0, 10.0, 0.0, 0.0], [5000.0, 5000.0, 500.0, 7.0, 200.0],
            [9000.0, 9000.0, 0.0, 0.0, 0.0]]
    w = build_world(small.replace(network={"stations": rows, "n_stations": 3, "goal": 3},
                                  coast={"source": "open"}))
    np.testing.assert_array_equal(w.network.anchors, np.array(rows)[:, :3])
    np.testing.assert_array_equal(w.network.drifting, [False, True, False])
    assert w.network.values[1] == 7.0


def _write(tmp_path, text):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


def _with(section_key: str, value: str) -> str:
    """The default file with ``section.key = value`` substituted."""
    return _with_text(default_scenario_text(), section_key, value)


BAD_VALUES = [
    ("area.width", "-10.0", "area.width"),
    ("area.depth", "0", "area.depth"),
    ("area.nx", "1", "area.nx"),
    ("network.n_stations", "1", "network.n_stations"),
    ("network.goal", "1", "network.goal"),  # start == goal
    ("network.goal", "21", "network.goal"),
    ("network.start", "0", "network.start"),
    ("network.drifting_fraction", "1.5", "network.drifting_fraction"),
    ("network.bound_sigma", "-1.0", "network.bound_sigma"),
    ("network.value_max", "0", "network.value_max"),
    ("network.sonar_sigma", "nan", "network.sonar_sigma"),
    ("network.mean_lifetime", "0.0", "network.mean_lifetime"),
    ("network.n_stations", '"twenty"', "network.n_stations"),
    ("current.kind", '"tornado"', "current.kind"),
    ("current.vortex.noise_max", "1.5", "current.vortex.noise_max"),
    ("current.vortex.radius_max", "10.0", "current.vortex.radius_max"),
    ("current.vortex.u", "5.0", "current.vortex.u"),
    ("obstacles.moving_count", "-1", "obstacles.moving_count"),
    ("obstacles.confidence", "1.0", "obstacles.confidence"),
    ("vehicle.speed", "0.0", "vehicle.speed"),
    ("vehicle.yaw_rate_max", "-17.0", "vehicle.yaw_rate_max"),
    ("vehicle.current_knowledge", '"psychic"', "vehicle.current_knowledge"),
    ("mission.time_budget", "-1.0", "mission.time_budget"),
    ("mission.reserve", "20000.0", "mission.reserve"),
    ("mission.capture_radius", "true", "mission.capture_radius"),
    ("coast.source", '"atlantis"', "coast.source"),
    ("coast.kmeans_clusters", "1", "coast.kmeans_clusters"),
]


@pytest.mark.parametrize(("key", "value", "field"), BAD_VALUES, ids=[f"{k}={v}" for k, v, _ in BAD_VALUES])
def test_bad_values_name_the_field(tmp_path, key, value, field):
    text = _with(key, value)
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, text))
    message = str(info.value)
    assert field in message
    assert "\n" not in message


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        ("[[20000.0, 10.0, 10.0, 1.0], [10.0, 10.0, 1.0, 0.0]]", r"stations\[0\].*outside the area"),
        ("[[10.0, 10.0, 1.0, 0.0], [10.0, 10.0, 1500.0, 0.0]]", r"stations\[1\].*depth"),
        ("[[10.0, 10.0, 1.0], [10.0, 10.0, 1.0, 0.0]]", r"stations\[0\].*\[x, y, z, value\]"),
        ("[[10.0, 10.0, 1.0, -3.0], [10.0, 10.0, 1.0, 0.0]]", r"stations\[0\].*value"),
        ("[[10.0, 10.0, 1.0, 0.0]]", r"network\.n_stations"),
    ],
)
def test_bad_explicit_stations_name_the_row(tmp_path, rows, message):
    text = _with("network.stations", rows)
    text = _with_text(_with_text(text, "network.n_stations", "2"), "network.goal", "2")
    with pytest.raises(ScenarioError, match=message):
        load_scenario(_write(tmp_path, text))


def _with_text(text: str, section_key: str, value: str) -> str:
    section, key = section_key.rsplit(".", 1)
    out, current = [], None
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("["):
            current = stripped.strip("[]").strip()
        if current == section and stripped.split("=")[0].strip() == key:
            line = f"{key} = {value}"
        out.append(line)
    return "\n".join(out) + "\n"


def test_unknown_keys_are_rejected(tmp_path):
    with pytest.raises(ScenarioError, match=r"network\.colour: unknown key"):
        load_scenario(_write(tmp_path, default_scenario_text().replace(
            "[network]\n", "[network]\ncolour = 'red'\n")))
    with pytest.raises(ScenarioError, match="weather: unknown key"):
        load_scenario(_write(tmp_path, default_scenario_text() + "\n[weather]\nrain = 1\n"))


def test_malformed_toml_names_the_line(tmp_path):
    with pytest.raises(ScenarioError, match=r"malformed TOML.*line 3"):
        load_scenario(_write(tmp_path, 'name = "x"\nseed = 1\n[area\n'))


def test_missing_file_is_a_user_error(tmp_path):
    with pytest.raises(UuvplanError, match="not found"):
        load_scenario(tmp_path / "nope.toml")


def test_stations_on_land_are_rejected(small):
    water = np.ones((100, 100), dtype=bool)
    water[40:60, 40:60] = False  # land square 4000..6000 m
    land = LandMask(water, small.area.bounds)
    s = small.replace(network={"stations": [[1000.0, 1000.0, 0.0, 0.0], [5000.0, 5000.0, 0.0, 3.0],
                                            [9000.0, 9000.0, 0.0, 0.0]], "n_stations": 3, "goal": 3})
    with pytest.raises(ScenarioError, match=r"network\.stations\[1\].*station 2.*on land"):
        check_land(s, land)


def test_replace_validates_and_rejects_unknown_fields(small):
    assert small.replace(network__n_stations=30, network={"goal": 30}).network.goal == 30
    with pytest.raises(ScenarioError, match=r"network\.goal"):
        small.replace(network={"n_stations": 10})  # goal 20 no longer exists
    with pytest.raises(ScenarioError, match=r"network\.bogus"):
        small.replace(network={"bogus": 1})
    with pytest.raises(ScenarioError, match="planet"):
        small.replace(planet="mars")


def test_perturb_network_moves_stations_in_water(small):
    base = build_world(small)
    trial = perturb_network(small, np.random.default_rng(5), 300.0)
    assert isinstance(trial, Scenario) and len(trial.network.stations) == 20
    rows = np.array(trial.network.stations)
    moved = np.hypot(*(rows[:, :2] - base.network.anchors[:, :2]).T)
    assert 50.0 < np.median(moved) < 1000.0
    np.testing.assert_array_equal(rows[:, 3], base.network.values)
    w = build_world(trial)
    assert w.land.is_water(w.network.anchors[:, 0], w.network.anchors[:, 1]).all()
    # Same trial seed, same trial; and a World can be perturbed directly.
    again = perturb_network(small, np.random.default_rng(5), 300.0)
    assert again == trial
    w2 = perturb_network(base, np.random.default_rng(5), 300.0)
    assert w2.network.n == 20 and not np.array_equal(w2.network.anchors, base.network.anchors)


# -- [current]: kind + one sub-table per kind; the flat form of uuvplan <= 0.3 ---------------------
_FLAT_CURRENT = """
[current]
kind = "vortex"
n_vortices = 3
peak_speed_max = 0.25
file = ""
depth = -1.0
depth_average = false
time_origin = ""
u = 0.1
v = 0.0
"""


def _replace_current(text: str, table: str) -> str:
    head, _, rest = text.partition("[current]")
    return head + table.strip() + "\n\n[obstacles]" + rest.partition("[obstacles]")[2]


def test_flat_current_reads_as_its_kinds_table(tmp_path):
    flat = load_scenario(_write(tmp_path, _replace_current(default_scenario_text(), _FLAT_CURRENT)))
    new = default_scenario().replace(current={"vortex": {"n_vortices": 3, "peak_speed_max": 0.25, "u": 0.1}})
    assert flat.current == new.current
    assert flat.current.vortex.n_vortices == 3 and flat.current.vortex.u == 0.1
    # write_scenario writes the new form, which reads back to the same scenario
    back = load_scenario(write_scenario(flat, tmp_path / "back.toml"))
    assert back == flat
    assert "[current.vortex]" in (tmp_path / "back.toml").read_text()


@pytest.mark.parametrize(("table", "message"), [
    ('kind = "uniform"\nn_vortices = 3', r"current\.n_vortices: belongs to current kind vortex, not to the selected kind 'uniform'"),
    ('kind = "vortex"\nfile = "x.nc"', r"current\.file: belongs to current kind netcdf"),
    ('kind = "none"\nu = 0.3', r"current\.u: belongs to current kind vortex / uniform / netcdf"),
    ('kind = "vortex"\nbogus = 1', r"current\.bogus: unknown key"),
    ('kind = "vortex"\nn_vortices = 2\n[current.vortex]\nn_vortices = 3', r"current\.n_vortices: given both flat and in \[current\.vortex\]"),
    ('kind = "vortex"\n[current.vortex]\nfile = "x.nc"', r"current\.vortex\.file: unknown key"),
    ('kind = "tornado"', r"current\.kind: must be one of vortex, uniform, none, netcdf"),
    ('kind = "netcdf"', r"current\.netcdf\.file: kind = 'netcdf' needs the path"),
])
def test_current_table_mistakes_name_the_key(tmp_path, table, message):
    text = _replace_current(default_scenario_text(), "[current]\n" + table)
    with pytest.raises(ScenarioError, match=message) as info:
        load_scenario(_write(tmp_path, text), check_water=False)
    assert "\n" not in str(info.value)


def test_current_kinds_build_the_same_field_as_before():
    # Independent reference: the current's formula for a uniform field is (u, v) everywhere.
    s = default_scenario().replace(area={"nx": 100, "ny": 100}, current={"kind": "uniform", "u": 0.3, "v": -0.2})
    assert s.current.to_table() == {"kind": "uniform", "uniform": {"u": 0.3, "v": -0.2}}
    u, v = build_world(s).current.velocity(100.0, [10.0, 9000.0], [10.0, 500.0])
    assert np.all(u == 0.3) and np.all(v == -0.2)
    # switching kind keeps the other kinds' settings but uses only the selected one
    none = s.replace(current={"kind": "none"})
    assert none.current.uniform.u == 0.3
    assert np.all(build_world(none).current.velocity(0.0, 10.0, 10.0)[0] == 0.0)


def test_summary_names_every_registered_kind():
    from uuvplan.scenario import current_kinds, scenario_summary

    base = default_scenario()
    for kind in current_kinds():
        extra = {"netcdf": {"file": "ocean.nc"}} if kind == "netcdf" else {}
        lines = scenario_summary(base.replace(current={"kind": kind, **extra})).splitlines()
        line = next(x for x in lines if x.startswith("current"))
        assert line.startswith("current   ") and kind in line


# -- planner tables: parsed by the chosen planner's own params class --------------------------------
def test_de_ls_settings_can_be_set_and_unknown_keys_list_the_valid_ones():
    from uuvplan.registry import parse_params
    from uuvplan.route.de_planner import DELS_DE_DEFAULTS, DELSParams

    s = default_scenario().replace(planner={"global_method": "de-ls",
                                            "global_params": {"starts": 3, "pop_size": 12}})
    p = parse_params("route", "de-ls", s.planner.global_params)
    assert isinstance(p, DELSParams) and p.starts == 3 and p.de.pop_size == 12
    assert p.de.max_generations == DELS_DE_DEFAULTS.max_generations  # the memetic planner's own engine
    with pytest.raises(ScenarioError, match=r"planner\.global_params\.starts: unknown parameter of the 'de' "
                                            r"route planner \(known: pop_size, scale"):
        default_scenario().replace(planner={"global_params": {"starts": 3}})
    with pytest.raises(ScenarioError, match=r"planner\.local_params\.pop_size: .*'graph'.*known: spacing"):
        default_scenario().replace(planner={"local_method": "graph", "local_params": {"pop_size": 30}})


def test_scenario_package_does_not_import_the_mission_layer():
    import ast
    from pathlib import Path

    import uuvplan.scenario as pkg

    allowed = ("uuvplan.env", "uuvplan.path", "uuvplan.registry", "uuvplan.planner_tables", "uuvplan.errors", "uuvplan.geo",
               "uuvplan.scenario")
    for path in Path(pkg.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("uuvplan"):
                assert node.module.startswith(allowed), f"{path.name} imports {node.module}"


def test_every_key_is_documented_with_its_unit_and_in_the_template():
    """docs/scenario.md and the `scenario init` template list every field of the schema."""
    import dataclasses
    import re
    from pathlib import Path

    from uuvplan.scenario import SECTIONS, current_kinds, current_source

    docs = (Path(__file__).parents[1] / "docs" / "scenario.md").read_text()
    template = default_scenario_text()
    tables = {name: cls for name, cls in SECTIONS.items() if name != "current"}
    tables.update({f"current.{k}": current_source(k).config for k in current_kinds()})
    for table, cls in tables.items():
        heading = re.search(rf"^##+ `\[{re.escape(table)}\]`.*?(?=^##)", docs, re.S | re.M)
        assert heading, f"docs/scenario.md has no section [{table}]"
        section = heading.group(0)
        for f in dataclasses.fields(cls):
            assert f"`{f.name}`" in section or f"`[{table}.{f.name}]`" in section, \
                f"{table}.{f.name} missing from docs/scenario.md"
            unit = f.metadata.get("unit", "")
            if unit in ("m", "s", "m/s", "deg", "deg/s"):
                assert f"| {unit} |" in section, f"{table}.{f.name}: unit {unit} not in its table"
            if table in SECTIONS or table == "current.vortex":
                assert re.search(rf"^(# )?{f.name} = |^(# )?\[{table}\.{f.name}\]", template, re.M), \
                    f"{table}.{f.name} not in the template"


def test_a_registered_current_kind_is_read_built_and_described():
    """Adding a current kind = a settings dataclass, build, describe and one registration."""
    from dataclasses import dataclass

    from uuvplan.env.currents import UniformCurrent
    from uuvplan.scenario import (
        CurrentSettings,
        CurrentSource,
        register_current_source,
        scenario_summary,
        unregister_current_source,
    )
    from uuvplan.scenario._checks import setting

    @dataclass(frozen=True)
    class TideConfig(CurrentSettings):
        speed: float = setting(0.2, unit="m/s", ge=0, le=2)

    register_current_source(CurrentSource(
        "tide", TideConfig, lambda c, s, rng, anchor: UniformCurrent(c.speed, 0.0),
        lambda c, w: f"tide ({c.speed:g} m/s east)"))
    try:
        s = default_scenario().replace(area={"nx": 100, "ny": 100}, current={"kind": "tide", "speed": 0.4})
        assert s.current.to_table() == {"kind": "tide", "tide": {"speed": 0.4}}
        assert build_world(s).current.velocity(0.0, 100.0, 100.0)[0] == pytest.approx(0.4)
        assert "current   tide (0.4 m/s east)" in scenario_summary(s)
        with pytest.raises(ScenarioError, match=r"current\.tide\.speed: must be in 0\.\.2 m/s, got 3"):
            s.replace(current={"tide": {"speed": 3.0}})
    finally:
        unregister_current_source("tide")


def test_replace_types_values_as_the_file_reader_does():
    """``Scenario.replace`` from Python is typed like a file (issue 23: the class of item 2)."""
    import numpy as np
    import pytest as _pytest

    from uuvplan.errors import ScenarioError
    from uuvplan.scenario import default_scenario

    s = default_scenario()
    for kw, field in (({"network__start": 5.0}, "network.start"),
                      ({"obstacles": {"static_count": True}}, "obstacles.static_count"),
                      ({"area": {"nx": "300"}}, "area.nx")):
        with _pytest.raises(ScenarioError, match=field):
            s.replace(**kw)
    r = s.replace(area={"nx": np.int64(300), "ny": 300}, mission={"time_budget": 3600})
    assert r.area.nx == 300 and type(r.area.nx) is int
    assert r.mission.time_budget == 3600.0 and type(r.mission.time_budget) is float
