"""Fault injection (issue 13, item 3): whatever goes wrong, the mission ends with an honest
verdict, no traceback and a complete trace.

The faults and the independent re-check of the executed trace live in
``benchmarks/fault_benchmark.py`` (which prints the same as a table); these tests run
each fault for two seeds and assert the targets: no false success, no crash, no hang,
a trace that reads back through the strict mission.json reader.  Slow (about a minute):
``python -m pytest -m slow tests/mission/test_faults.py``.
"""

from __future__ import annotations

import pytest
from tests.mission.conftest import load_fault_benchmark

pytestmark = pytest.mark.slow

fb = load_fault_benchmark()

SEEDS = (1, 2)

#: Faults the loop does not yet survive (none: a planner that raises is a planner-failed
#: event and a stand-in since issue 13); strict, so a regression of a fix shows up.
LOOP_BUGS: dict[str, str] = {}


def _cases():
    for name in fb.FAULTS:
        marks = [pytest.mark.xfail(reason=LOOP_BUGS[name], strict=True)] if name in LOOP_BUGS else []
        yield pytest.param(name, marks=marks, id=name)


@pytest.mark.parametrize("name", list(_cases()))
@pytest.mark.parametrize("seed", SEEDS)
def test_the_mission_ends_honestly(name, seed):
    outcome = fb.run_fault(name, seed, limit=120.0)
    assert not outcome.crashed, f"{outcome.kind}: {outcome.detail}"
    assert not outcome.false_success, f"SUCCESS although the re-check finds {outcome.problems}"
    assert not outcome.incomplete, outcome.incomplete
    if outcome.kind == "flown":
        # the verdict agrees with the re-check in both directions
        assert outcome.success == (not outcome.problems), (outcome.verdict, outcome.problems)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", ["death-on-route", "death-at-target", "goal-dies"])
def test_a_dead_station_is_never_visited_after_its_death(name, seed):
    outcome = fb.run_fault(name, seed)
    assert outcome.result is not None, outcome.detail
    victim, t_death = outcome.injected["station"], outcome.injected["t"]
    late = [v for v in outcome.result.visits if v.station == victim and v.t >= t_death]
    assert not late, f"station {victim} 'visited' at t = {late[0].t:.0f} s, after its death at {t_death:.0f} s"
    if name == "goal-dies":
        assert not outcome.result.success and not outcome.result.reached_goal


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", ["obstacle-on-path", "obstacle-close-ahead"])
def test_an_obstacle_that_appears_ahead_is_not_hit(name, seed):
    """The sonar scans between checks see it in time (the re-check finds no contact)."""
    outcome = fb.run_fault(name, seed)
    assert outcome.kind == "flown", outcome.detail
    assert not outcome.problems, outcome.problems
    assert outcome.result is not None and not outcome.result.collisions


def test_the_faults_are_real():
    """The injected pieces do what they claim (independent of the loop)."""
    import numpy as np

    from uuvplan.env.currents import UniformCurrent

    spike = fb.SpikeCurrent(UniformCurrent(0.1, 0.0), 0.0, 3.0, 100.0, 200.0)
    u, v = spike.velocity(np.array([50.0, 150.0, 250.0]), 0.0, 0.0)
    assert u.tolist() == [0.1, 0.1, 0.1] and v.tolist() == [0.0, 3.0, 0.0]
    popup = fb.PopUpObstacle(10.0, 20.0, 5.0, 100.0)
    assert popup.clearance(99.0, 10.0, 20.0) == 0.0 and popup.clearance(100.0, 10.0, 20.0) == -5.0
    _, world, _ = fb._clean(1)
    dead = fb._kill(world, 3, 10.0)
    assert dead.alive(9.0)[3] and not dead.alive(11.0)[3] and world.alive(11.0)[3]
