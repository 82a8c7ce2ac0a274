"""``uuvplan mission``: a mission in which a planner raised is not reported as SUCCESS and exits
non-zero (issue 23, item 2)."""

from __future__ import annotations

from tests.mission.conftest import _small_scenario

from uuvplan.cli import main
from uuvplan.registry import PlannerSpec, register, unregister
from uuvplan.route.de_planner import plan_de
from uuvplan.scenario import write_scenario


def test_a_raising_route_planner_gives_exit_1_and_names_the_failure(tmp_path, capsys):
    calls = {"n": 0}

    def flaky(problem, rng, params, warm_start):
        calls["n"] += 1
        if calls["n"] >= 2:  # every re-plan
            raise TypeError("'float' object cannot be interpreted as an integer")
        return plan_de(problem, rng, params, warm_start)

    scenario = _small_scenario(
        network={"n_stations": 6, "goal": 6, "mean_lifetime": 3000.0},
        planner={"global_params": {"pop_size": 20, "max_generations": 40},
                 "local_params": {"pop_size": 16, "max_generations": 25}},
    )
    path = tmp_path / "s.toml"
    write_scenario(scenario, path)
    register(PlannerSpec("test-flaky-cli", "route", flaky, "uuvplan.optim.de:DEParams"))
    try:
        rc = main(["mission", "--scenario", str(path), "--global", "test-flaky-cli", "--seed", "3",
                   "--out", str(tmp_path / "run"), "--no-figures", "--quiet"])
    finally:
        unregister("route", "test-flaky-cli")
    out = capsys.readouterr().out
    assert calls["n"] >= 2, "the mission made no re-plan: the test proves nothing"
    assert rc == 1, out
    assert "PLANNER FAILURE" in out and "SUCCESS:" not in out
