"""Leg files and the `uuvplan path solve` command."""

from __future__ import annotations

import json

import numpy as np
import pytest

from uuvplan.cli import main
from uuvplan.errors import DataFormatError
from uuvplan.path.legfile import leg_from_dict

LEG = {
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


def write(tmp_path, data, name="leg.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return str(path)


def test_leg_from_dict_builds_problem():
    p = leg_from_dict(LEG)
    assert p.t0 == 100.0 and p.speed == 2.82
    assert p.limits is not None and p.limits.yaw_rate_max == pytest.approx(np.radians(17))
    assert p.land is not None and not p.land.is_water(800.0, 1100.0)
    assert p.obstacles.count == 1
    u, _v = p.current.velocity(0.0, 0.0, 0.0)
    assert float(u) != 0.0
    assert leg_from_dict({**LEG, "limits": None}).limits is None


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ({"start": None}, "start"),
        ({"goal": [1, "a", 0]}, "goal[1]"),
        ({"bounds": [[0, 0], [-1, 5]]}, "bounds"),
        ({"current": [{"type": "gyre"}]}, "current[0].type"),
        ({"current": [{"type": "lamb_oseen", "x": 0, "y": 0, "radius": 10}]}, "current[0].strength"),
        ({"limits": {"surge": -1}}, "limits.surge"),
        ({"obstacles": [{"x": 0, "y": 0}]}, "obstacles[0].radius"),
        ({"land": [[[0, 0], [1, 1]]]}, "land[0]"),
        ({"through_water_speed": 0}, "through_water_speed"),
        ({"start": [800, 1100, 0]}, "start"),  # on land
        ({"colour": "red"}, "colour"),
    ],
)
def test_malformed_leg_names_the_key(change, key):
    data = {**LEG, **change}
    with pytest.raises(DataFormatError, match=rf"'{__import__('re').escape(key)}'"):
        leg_from_dict(data)


def test_missing_key_named():
    data = {k: v for k, v in LEG.items() if k != "bounds"}
    with pytest.raises(DataFormatError, match="'bounds'"):
        leg_from_dict(data)


def test_cli_error_exits_2_without_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["path", "solve", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err and err.count("\n") == 1
    assert main(["path", "solve", write(tmp_path, {**LEG, "goal": "x"})]) == 2
    assert "'goal'" in capsys.readouterr().err


@pytest.mark.parametrize("method", ["de", "graph"])
def test_cli_json_output(tmp_path, capsys, method):
    data = {**LEG, "land": [], "obstacles": []}
    rc = main(["path", "solve", write(tmp_path, data), "--method", method, "--seed", "3", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"time", "length", "feasible", "waypoints"}
    assert rc == (0 if out["feasible"] else 1)
    wp = np.asarray(out["waypoints"], dtype=float)
    assert wp.shape[1] == 4
    assert wp[0, 0] == pytest.approx(100.0)
    assert np.allclose(wp[0, 1:], LEG["start"]) and np.allclose(wp[-1, 1:], LEG["goal"])
    assert np.all(np.linalg.norm(np.diff(wp[:, 1:], axis=0), axis=1) <= 20.0 + 1e-6)
    assert wp[-1, 0] - wp[0, 0] == pytest.approx(out["time"], abs=1e-3)  # times printed to 1 ms


def test_cli_text_output(tmp_path, capsys):
    rc = main(["path", "solve", write(tmp_path, LEG), "--method", "de"])
    text = capsys.readouterr().out
    assert "time:" in text and "feasible:" in text
    assert rc in (0, 1)
