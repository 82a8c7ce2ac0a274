"""Planner registries: adding a planner is one module and one register() call."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from uuvplan.errors import UuvplanError
from uuvplan.mission import run_mission
from uuvplan.path import LegProblem, PathResult, path_planners, plan_path
from uuvplan.path.evaluate import evaluate_path
from uuvplan.registry import PlannerSpec, planner_names, planner_spec, register, unregister
from uuvplan.route import route_planners


@dataclasses.dataclass(frozen=True)
class StraightParams:
    """Settings of the toy planner: sample spacing [m]."""

    spacing: float = 10.0


def straight_planner(problem: LegProblem, rng, params, warm_start) -> PathResult:
    """A toy inner-layer planner: the straight leg, judged like every plan."""
    spacing = (params or StraightParams()).spacing
    n = max(2, int(problem.distance // spacing) + 2)
    return evaluate_path(problem, np.linspace(problem.start, problem.goal, n), method="straight")


def my_de(problem, rng, params, warm_start):
    """A toy base-layer planner: the paper's DE under another name."""
    from uuvplan.route.de_planner import plan_de

    return plan_de(problem, rng, params, warm_start)


@pytest.fixture
def toy_planners():
    register(PlannerSpec("straight", "path", straight_planner, StraightParams, needs_rng=False))
    register(PlannerSpec("my-de", "route", my_de, "uuvplan.optim.de:DEParams"))
    yield
    unregister("path", "straight")
    unregister("route", "my-de")


def test_built_in_planners_are_registered():
    assert planner_names("route") == route_planners() == ["de", "de-ls", "exact"]
    assert planner_names("path") == path_planners() == ["de", "graph"]
    assert planner_spec("path", "graph").params_type().__name__ == "GraphParams"
    with pytest.raises(UuvplanError, match="not a path planner"):
        planner_spec("path", "nope")
    with pytest.raises(UuvplanError, match="already registered"):
        register(PlannerSpec("de", "path", straight_planner))


def test_a_registered_planner_flies_a_mission(toy_planners, small_scenario, fast):
    assert "straight" in path_planners() and "my-de" in route_planners()
    r = plan_path(LegProblem([0, 0, 0], [1000, 0, 0]), "straight", params=StraightParams(spacing=5.0))
    assert r.feasible and len(r.points) == 202
    options = dataclasses.replace(fast, global_method="my-de", local_method="straight",
                                  local_params={"spacing": 10.0})
    result = run_mission(small_scenario(), seed=3, options=options)
    assert result.reached_goal
    assert {p.method for p in result.local_plans} <= {"straight", "graph", "de", "heading-lattice"}
    assert any(p.method == "straight" for p in result.local_plans)
    # The scenario validator and the CLI read the same registry.
    from uuvplan.scenario import validate

    validate(small_scenario(planner={"global_method": "my-de", "local_method": "straight"}))


def test_unknown_planner_table_key_is_a_one_line_error(toy_planners, small_scenario, fast):
    options = dataclasses.replace(fast, local_method="straight", local_params={"bogus": 1})
    with pytest.raises(UuvplanError, match="bogus"):
        run_mission(small_scenario(), seed=1, options=options)
