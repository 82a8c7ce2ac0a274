"""``uuvplan experiment``: bad input is one line on stderr and exit status 2."""

from __future__ import annotations

import pytest

from uuvplan.cli import main


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["experiment", "montecarlo", "--stations", "50-20"], "--stations 50-20"),
        (["experiment", "montecarlo", "--stations", "lots"], "--stations 'lots'"),
        (["experiment", "trials", "--n", "0"], "--n 0"),
        (["experiment", "montecarlo", "--n", "-3"], "--n -3"),
        (["experiment", "trials", "--scheduler", "nowhere"], "--scheduler 'nowhere'"),
        (["experiment", "trials", "--scheduler", "local:0"], "--scheduler 'local:0'"),
        (["experiment", "trials", "--workers", "0"], "--workers 0"),
        (
            ["experiment", "trials", "--workers", "2", "--scheduler", "local:2"],
            "exclude each other",
        ),
        (["experiment", "trials", "--sigma", "-5"], "--sigma -5"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(argv, message, capsys, tmp_path):
    assert main([*argv, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and message in err and "\n" not in err
    assert not (tmp_path / "x").exists()  # nothing started


def test_a_different_experiment_in_the_same_out_is_refused(tmp_path, capsys):
    from uuvplan.experiments.runner import RunStore

    RunStore(tmp_path).open({"name": "trials", "seed": 99, "params": {}})
    assert main(["experiment", "trials", "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "new --out" in err and err.count("\n") == 1


def test_experiment_without_protocol_prints_help(capsys):
    assert main(["experiment"]) == 2
    assert "trials" in capsys.readouterr().out
