"""`uuvplan mission` end to end on the embedded default scenario."""

from __future__ import annotations

import json

from uuvplan.cli import main
from uuvplan.report.mission_report import FIGURES


def test_mission_default_writes_every_file(tmp_path, capsys):
    out = tmp_path / "run"
    status = main(["mission", "--out", str(out), "--quiet", "--export", "geojson,csv", "--html"])
    captured = capsys.readouterr()
    assert status in (0, 1)
    assert "Table" in captured.out or "Global Path" in captured.out
    for name in ("mission.json", "table1.csv", "table1.md", "mission.html", *FIGURES):
        assert (out / name).is_file(), name
        assert (out / name).stat().st_size > 0
    assert any(p.suffix == ".geojson" for p in out.iterdir())
    data = json.loads((out / "mission.json").read_text())
    assert data["global_plans"] and data["visits"][0]["station"] == 0
    assert status == (0 if data["success"] else 1)


def test_mission_bad_inputs_give_one_line_errors(tmp_path, capsys):
    assert main(["mission", "--scenario", str(tmp_path / "missing.toml"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "\n" not in err
    bad = tmp_path / "bad.toml"
    bad.write_text("[vehicle]\nspeed = -1.0\n")
    assert main(["mission", "--scenario", str(bad), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "vehicle.speed" in err
    assert main(["mission", "--export", "nonsense", "--quiet"]) == 2
    assert "nonsense" in capsys.readouterr().err


def test_every_loop_option_reaches_mission_options():
    """Each mission-loop option sets its MissionOptions field; unset, the defaults stay."""
    import math

    from uuvplan.cli import build_parser
    from uuvplan.cli.mission import LOOP_OPTIONS, load_scenario_and_options
    from uuvplan.mission import MissionOptions

    parser = build_parser()
    _, plain = load_scenario_and_options(parser.parse_args(["mission"]))
    assert plain == MissionOptions()
    args = parser.parse_args(["mission", "--sonar-interval", "inf", "--goal-wait", "inf", "--retry-after", "900",
                              "--reserve", "0", "--max-refinements-per-leg", "2", "--no-learn-leg-times"])
    _, opts = load_scenario_and_options(args)
    assert math.isinf(opts.sonar_interval) and math.isinf(opts.goal_wait)
    assert (opts.retry_after, opts.reserve, opts.max_refinements_per_leg) == (900.0, 0.0, 2)
    assert opts.learn_leg_times is False
    fields = {f.name for f in __import__("dataclasses").fields(MissionOptions)}
    assert {name for name, *_ in LOOP_OPTIONS} <= fields


def test_loop_option_bad_values_are_usage_errors(capsys):
    import pytest

    for argv in (["--sonar-interval", "0"], ["--check-interval", "inf"], ["--leg-time-quantile", "1.5"],
                 ["--goal-wait", "nan"], ["--max-refinements-per-leg", "1.5"]):
        with pytest.raises(SystemExit) as stop:
            main(["mission", "--quiet", *argv])
        assert stop.value.code == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("error:") and "\n" not in err and argv[0] in err


def test_shipped_whitsunday_shelf_keeps_stations_above_its_seabed():
    import numpy as np

    from uuvplan.scenario import build_world, load_scenario, shipped_scenarios

    assert "whitsunday-shelf" in shipped_scenarios()
    s = load_scenario("whitsunday-shelf")
    assert s.bathymetry.kind == "shelf"
    world = build_world(s)
    a = world.network.anchors
    assert np.all(a[:, 2] <= world.depth_limit(a[:, 0], a[:, 1]))
    assert a[:, 2].max() <= s.bathymetry.shelf.max_depth - s.bathymetry.clearance
