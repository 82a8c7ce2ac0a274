"""Planning CPU time is CPU time and wall-clock time is wall-clock time (issue 23, item 11).

The thread CPU clock is replaced by a fake one that advances exactly 1 s per reading, in
each thread on its own (as the real :func:`time.thread_time` does), so every timed planner
call costs exactly 1 s of "CPU" whatever the wall clock says: nothing here is timed.
"""

from __future__ import annotations

import threading
import time

import pytest

from uuvplan.mission import run_mission
from uuvplan.mission.base_layer import BaseLayer
from uuvplan.mission.inner_layer import InnerLayer


class _FakeThreadClock:
    """``time.thread_time`` stand-in: 1 s more at every reading, per thread."""

    def __init__(self) -> None:
        self._local = threading.local()

    def __call__(self) -> float:
        self._local.t = getattr(self._local, "t", 0.0) + 1.0
        return self._local.t


@pytest.fixture
def counted(monkeypatch):
    """Fake CPU clock, and a count of every planner call that is timed (a population's cost
    on the calling thread alone: the pool's share is tested on its own below)."""
    from uuvplan.path import threads

    monkeypatch.setattr(time, "thread_time", _FakeThreadClock())
    monkeypatch.setattr(threads, "_threads", 1)
    calls = {"route": 0, "path": 0}
    lock = threading.Lock()

    def counting(cls, name, layer):
        original = getattr(cls, name)

        def wrapper(self, *args, **kwargs):
            with lock:
                calls[layer] += 1
            return original(self, *args, **kwargs)

        monkeypatch.setattr(cls, name, wrapper)

    counting(BaseLayer, "plan_job", "route")  # own plans and background plans
    counting(InnerLayer, "_solve", "path")  # plans, refinements, previews
    counting(InnerLayer, "way_home", "path")
    return calls


def test_plan_records_hold_cpu_time_not_wall_time(small_scenario, fast, counted):
    result = run_mission(small_scenario(), seed=3, options=fast)
    assert result.global_plans and result.local_plans
    assert {p.cpu_time for p in result.global_plans} == {1.0}
    assert {p.cpu_time for p in result.local_plans} == {1.0}
    # every timed call counts once: previews and way-home plans too
    assert result.planning_cpu_time == counted["route"] + counted["path"]
    assert result.wall_time > 0.0


def test_concurrent_base_layer_sums_every_background_plan(small_scenario, fast, counted):
    result = run_mission(small_scenario(), seed=3, options=fast.replace(concurrent=True))
    assert counted["route"] > len(result.global_plans)  # background plans ran, some not adopted
    # each thread's CPU time counted once: the worker's plans, adopted or not, and the main thread's
    assert result.planning_cpu_time == counted["route"] + counted["path"]


def test_summary_labels_cpu_and_wall_time(small_scenario, fast):
    result = run_mission(small_scenario(), seed=3, options=fast)
    text = result.summary()
    assert f"planning CPU time {result.planning_cpu_time:.2f} s" in text
    assert f"run wall-clock time {result.wall_time:.2f} s" in text


def test_table1_and_table2_label_cpu_and_wall_time(small_scenario, fast):
    from uuvplan.experiments.protocols import trial_record
    from uuvplan.experiments.tables import table2
    from uuvplan.report.table1 import table1_values

    result = run_mission(small_scenario(), seed=3, options=fast)
    _, rows = table1_values(result)
    by_label = {r[0]: r[1:] for r in rows}
    assert by_label["CPU Time (sec)"][-1] == result.planning_cpu_time
    assert by_label["Wall-clock Time of the Run (sec)"][-1] == result.wall_time
    assert by_label["Wall-clock Time of the Run (sec)"][:-1] == [None] * len(result.global_plans)
    md = table2([trial_record(0, result), trial_record(1, result)]).to_markdown()
    header = md.splitlines()[0]
    assert "Planning CPU time (s)" in header and "Run wall-clock time (s)" in header


@pytest.mark.parametrize("parts", [2, 3])
def test_the_cost_pool_s_cpu_time_counts_for_the_thread_that_asked(monkeypatch, parts):
    # A population split over the pool (uuvplan.path.threads): the stopwatch of the calling
    # thread holds its own CPU time (1 s on the fake clock) and each pool task's (1 s each).
    from uuvplan.mission.clock import Stopwatch
    from uuvplan.path import threads

    monkeypatch.setattr(time, "thread_time", _FakeThreadClock())
    monkeypatch.setattr(threads, "_threads", parts)
    sw = Stopwatch()
    assert threads.map_chunks(lambda a, b: b - a, [(i, i + 1) for i in range(parts)]) == [1] * parts
    assert sw.cpu == pytest.approx(1.0 + (parts - 1))  # (earlier real CPU seconds in the sum)
