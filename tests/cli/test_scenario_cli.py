"""`uuvplan scenario init|show|check`: files, figures, one-line errors, exit codes."""

from __future__ import annotations

import numpy as np
import pytest

from uuvplan.cli import main
from uuvplan.scenario import build_world, default_scenario, default_scenario_text


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_init_writes_the_default_and_refuses_to_overwrite(tmp_path, capsys):
    path = tmp_path / "scenario.toml"
    rc, _, _ = _run(capsys, "scenario", "init", "--out", str(path))
    assert rc == 0 and path.read_text() == default_scenario_text()
    path.write_text("# mine\n")
    rc, _, err = _run(capsys, "scenario", "init", "--out", str(path))
    assert rc == 2 and err.startswith("error: ") and "--force" in err
    assert path.read_text() == "# mine\n"
    rc, _, _ = _run(capsys, "scenario", "init", "--out", str(path), "--force")
    assert rc == 0 and path.read_text() == default_scenario_text()


def test_check_prints_a_summary(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(default_scenario_text().replace("nx = 1000", "nx = 200").replace("ny = 1000", "ny = 200"))
    rc, out, _ = _run(capsys, "scenario", "check", str(path))
    assert rc == 0
    assert "ok" in out and "20 random stations, start 1, goal 20" in out and "whitsunday" in out


@pytest.mark.parametrize(
    ("text", "field"),
    [
        (default_scenario_text().replace("speed = 2.82", "speed = -2.82"), "vehicle.speed"),
        (default_scenario_text().replace("goal = 20", "goal = 1"), "network.goal"),
        (default_scenario_text().replace("[network]\n", "[network]\nflavour = 1\n"), "network.flavour"),
        (default_scenario_text().replace("width = 10000.0", "width = 'wide'"), "area.width"),
        ("[area\nwidth = 1\n", "line 1"),
    ],
    ids=["negative-speed", "start-is-goal", "unknown-key", "wrong-type", "malformed"],
)
def test_bad_files_give_one_line_errors_and_exit_2(tmp_path, capsys, text, field):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    for action in ("check", "show"):
        argv = ["scenario", action, str(path)]
        if action == "show":
            argv += ["--out", str(tmp_path / "x.png")]
        rc, _, err = _run(capsys, *argv)
        assert rc == 2
        assert err.startswith("error: ") and field in err
        assert err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "x.png").exists()


def test_station_on_the_real_coast_is_rejected(tmp_path, capsys):
    s = default_scenario().replace(area={"nx": 200, "ny": 200})
    land = build_world(s).land
    rows, cols = np.nonzero(~land.water)
    dx, dy = land.cell_size
    x, y = (cols[0] + 0.5) * dx, (rows[0] + 0.5) * dy
    text = (default_scenario_text().replace("nx = 1000", "nx = 200").replace("ny = 1000", "ny = 200")
            .replace("n_stations = 20", "n_stations = 2").replace("goal = 20", "goal = 2")
            .replace("stations = []", f"stations = [[{x}, {y}, 10.0, 0.0], [5000.0, 5000.0, 10.0, 0.0]]"))
    path = tmp_path / "land.toml"
    path.write_text(text)
    rc, _, err = _run(capsys, "scenario", "check", str(path))
    assert rc == 2 and "network.stations[0]" in err and "on land" in err


def test_missing_file_is_an_error_not_a_traceback(tmp_path, capsys):
    rc, _, err = _run(capsys, "scenario", "check", str(tmp_path / "none.toml"))
    assert rc == 2 and "not found" in err


def test_show_writes_a_png(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(default_scenario_text().replace("nx = 1000", "nx = 200").replace("ny = 1000", "ny = 200"))
    out_png = tmp_path / "fig" / "scenario.png"
    rc, _, _ = _run(capsys, "scenario", "show", str(path), "--seed", "3", "--t", "600",
                      "--out", str(out_png))
    assert rc == 0 and out_png.exists()
    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out_png.stat().st_size > 20_000  # a real figure, not an empty canvas


def test_show_rejects_a_negative_time(tmp_path, capsys):
    rc, _, err = _run(capsys, "scenario", "show", "--t", "-5", "--out", str(tmp_path / "x.png"))
    assert rc == 2 and "--t" in err
