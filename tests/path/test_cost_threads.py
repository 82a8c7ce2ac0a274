"""A population's cost split over threads is the one-thread result, bit for bit."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest

from uuvplan.env.currents import VortexField
from uuvplan.env.landmask import LandMask
from uuvplan.env.obstacles import StaticCircles
from uuvplan.path import LegProblem, threads
from uuvplan.path.bspline import LegSpline
from uuvplan.path.cost import PathCost

BOUNDS = (0.0, 0.0, 6000.0, 4000.0)


@pytest.fixture(autouse=True)
def _default_threads():
    yield
    threads.set_cost_threads(None)


def _cost_and_population(pop: int) -> tuple[PathCost, np.ndarray]:
    field = VortexField.random(np.random.default_rng(3), BOUNDS, 4, peak_speed=(0.4, 1.0), time_scale=3600.0)
    land = LandMask.from_polygons([np.array([[2500, 1200], [3200, 1200], [3200, 2600], [2500, 2600]])], BOUNDS,
                                  (400, 600))
    obs = StaticCircles(np.array([1500.0, 4200.0]), np.array([800.0, 2800.0]), np.array([150.0, 200.0]))
    p = LegProblem([500, 500, 0], [5500, 3500, 0], current=field, land=land, obstacles=obs, bounds=BOUNDS)
    sp = LegSpline(p.start, p.goal, 6, 80)
    lo, hi = sp.corridor(0.4 * p.distance, 0.1 * p.distance)
    x = lo + np.random.default_rng(5).random((pop, sp.dim)) * (hi - lo)
    return PathCost(p, sp), x


@pytest.mark.parametrize("pop", [7, 30, 61])
def test_split_population_is_bit_identical(pop):
    results = []
    for n in (1, 2, 3):
        threads.set_cost_threads(n)
        cost, x = _cost_and_population(pop)  # a fresh cost: its tables widen the same way
        pts = np.ascontiguousarray(cost.spline.samples(x))
        results.append(cost.fused_cost(pts))
        assert cost.n_evaluations == pop
    for c, rows in results[1:]:
        assert np.array_equal(c, results[0][0]) and np.array_equal(rows, results[0][1])


def test_chunks_cover_the_rows_once():
    threads.set_cost_threads(3)
    for n in (0, 1, 7, 8, 16, 30, 31, 100):
        ranges = threads.chunks(n)
        assert ranges[0][0] == 0 and ranges[-1][1] == n
        assert all(a[1] == b[0] for a, b in itertools.pairwise(ranges))
        assert len(ranges) == max(1, min(3, n // threads.MIN_CHUNK))


def test_thread_count_from_environment(monkeypatch, caplog):
    threads.set_cost_threads(None)
    monkeypatch.setenv(threads.THREADS_ENV, "3")
    assert threads.cost_threads() == 3
    monkeypatch.setenv(threads.THREADS_ENV, "many")
    assert threads.cost_threads() == min(threads.DEFAULT_MAX_THREADS, threads.available_cores())
    assert threads.THREADS_ENV in caplog.text
    with pytest.raises(ValueError, match="threads"):
        threads.set_cost_threads(0)


def _probe(chooser: threads.SplitChooser, split_rate: float, unsplit_rate: float) -> None:
    """One probe's calls, split and unsplit as the chooser asks, at the given seconds per unit."""
    for _ in range(threads.PROBE_CALLS):
        split = chooser.want_split()
        chooser.record(split, (split_rate if split else unsplit_rate) * 1000.0, 1000.0)


def test_a_split_is_kept_only_where_it_is_measured_to_pay():
    faster = threads.SplitChooser()
    _probe(faster, split_rate=0.6, unsplit_rate=1.0)
    assert faster.want_split()
    same = threads.SplitChooser()
    _probe(same, split_rate=0.98, unsplit_rate=1.0)  # a 2 % gain does not pay for the second core
    assert not same.want_split()
    # the choice holds until the next probe, which may change it (the host's load changed)
    for _ in range(threads.REPROBE_EVERY - threads.PROBE_CALLS):
        assert not same.want_split()
        same.record(False, 1.0, 1.0)
    _probe(same, split_rate=0.5, unsplit_rate=1.0)
    assert same.want_split()


def test_the_default_probes_then_follows_the_measurement(monkeypatch):
    monkeypatch.delenv(threads.THREADS_ENV, raising=False)
    monkeypatch.setattr(threads, "available_cores", lambda: 2)
    monkeypatch.setattr(threads, "_chooser", threads.SplitChooser())
    threads.set_cost_threads(None)
    assert not threads.threads_forced() and threads.splittable(30) and not threads.splittable(15)
    seen = set()
    for _ in range(threads.PROBE_CALLS):
        ranges = threads.chunks(30)
        seen.add(len(ranges))
        # the split is slower here: the chooser must fall back to one thread
        delay = 0.002 if len(ranges) > 1 else 0.0
        threads.map_chunks(lambda a, b, delay=delay: time.sleep(delay), ranges, work=30.0)
    assert seen == {1, 2}
    assert threads.chunks(30) == [(0, 30)]
    threads.set_cost_threads(2)  # a fixed count is always used
    assert threads.threads_forced() and threads.chunks(30) == [(0, 15), (15, 30)]
    monkeypatch.setenv(threads.THREADS_ENV, "2")
    threads.set_cost_threads(None)
    assert threads.threads_forced()
    threads.set_cost_threads(2, measured=True)
    assert not threads.threads_forced()


def test_a_probe_leaves_out_each_way_s_first_call():
    # The process's first call loads the compiled kernel: slow, and unsplit.  It must not make
    # the split look faster than it is.
    chooser = threads.SplitChooser()
    for i in range(threads.PROBE_CALLS):
        split = chooser.want_split()
        slow = 50.0 if i == 0 else 1.0
        chooser.record(split, slow * (1.0 if split else 0.99), 1.0)
    assert not chooser.want_split()


def test_an_invalid_thread_count_is_warned_about_once(monkeypatch, caplog):
    threads.set_cost_threads(None)
    monkeypatch.setenv(threads.THREADS_ENV, "lots")
    for _ in range(5):
        threads.cost_threads()
        threads.threads_forced()
    assert caplog.text.count(threads.THREADS_ENV) == 1


def test_one_thread_here_holds_for_this_thread_only(monkeypatch):
    import threading

    monkeypatch.delenv(threads.THREADS_ENV, raising=False)
    threads.set_cost_threads(2)
    seen = []
    with threads.one_thread_here():
        assert threads.cost_threads() == 1 and threads.chunks(30) == [(0, 30)]
        other = threading.Thread(target=lambda: seen.append(threads.cost_threads()))
        other.start()
        other.join()
    assert seen == [2] and threads.cost_threads() == 2
