"""A saved mission rebuilds its world from mission.json alone, and the flight re-checks in it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from uuvplan.errors import DataFormatError
from uuvplan.mission import MissionResult, run_mission
from uuvplan.mission.rebuild import depth_limit_of, scenario_of, world_of
from uuvplan.mission.vehicle import mission_setup


@pytest.fixture(scope="module")
def saved(tmp_path_factory, request):
    from tests.mission.conftest import FAST, _small_scenario

    scenario = _small_scenario(
        obstacles={"static_count": 1, "moving_count": 2},
        bathymetry={"kind": "flat", "clearance": 5.0, "flat": {"depth": 150.0}},
    )
    result = run_mission(scenario, 4, options=FAST)
    path = tmp_path_factory.mktemp("rebuild") / "mission.json"
    result.save(path)
    return scenario, result, path


def test_the_trace_records_the_scenario_and_rebuilds_the_same_world(saved):
    scenario, _, path = saved
    loaded = MissionResult.load(path)
    assert scenario_of(loaded) == scenario
    flown = mission_setup(scenario, 4, None).world
    again = world_of(loaded)
    for t in (0.0, 900.0, 2500.0):
        np.testing.assert_array_equal(np.asarray(again.snapshot(t).positions), np.asarray(flown.snapshot(t).positions))
        np.testing.assert_array_equal(
            np.asarray(again.moving_obstacles.circles(t)), np.asarray(flown.moving_obstacles.circles(t)))
    xs = np.linspace(100.0, 2900.0, 7)
    np.testing.assert_array_equal(np.asarray(again.current.velocity(1234.0, xs, xs)),
                                  np.asarray(flown.current.velocity(1234.0, xs, xs)))


def test_the_flight_re_checks_in_the_rebuilt_world(saved):
    """An independent check of the verdict: every flown sample (and points 5 m apart between
    samples) is in water, clear of the obstacles' true circles and above the seabed limit."""
    _, result, path = saved
    loaded = MissionResult.load(path)
    world = world_of(loaded)
    traj = np.asarray(loaded.trajectory, dtype=float)
    t, p = traj[:, 0], traj[:, 1:]
    seg = np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1)
    pts, times = [p[:1]], [t[:1]]
    for k in range(len(seg)):
        m = max(1, int(np.ceil(seg[k] / 5.0)))
        f = np.arange(1, m + 1)[:, None] / m
        pts.append(p[k] + f * (p[k + 1] - p[k]))
        times.append(t[k] + f[:, 0] * (t[k + 1] - t[k]))
    pts, times = np.vstack(pts), np.concatenate(times)
    assert bool(np.all(world.land.is_water(pts[:, 0], pts[:, 1])))
    if world.moving_obstacles.count:
        clear = np.asarray(world.moving_obstacles.clearance(times, pts[:, 0], pts[:, 1]))
        assert (not loaded.collisions) == bool(np.all(clear >= -1e-6))
    limit = depth_limit_of(loaded)
    assert loaded.bathymetry == {"seabed": {"kind": "flat", "depth": 150.0}, "clearance": 5.0}
    assert bool(np.all(pts[:, 2] <= limit(pts[:, 0], pts[:, 1]) + 1e-6))
    assert loaded.success == result.success


def test_a_trace_without_a_scenario_says_so_in_one_line(saved, tmp_path):
    _, _, path = saved
    data = json.loads(path.read_text())
    data.pop("scenario")
    bare = tmp_path / "bare.json"
    bare.write_text(json.dumps(data))
    loaded = MissionResult.load(bare)  # older traces have no scenario: they still load
    with pytest.raises(DataFormatError, match="records no scenario") as err:
        world_of(loaded)
    assert "\n" not in str(err.value)
    data["scenario"] = "name = [unclosed"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    with pytest.raises(DataFormatError, match="not TOML") as err:
        scenario_of(MissionResult.load(bad))
    assert "\n" not in str(err.value)
    data["scenario"] = 'name = "x"\n[vehicle]\nspeed = -3.0\n'
    bad.write_text(json.dumps(data))
    with pytest.raises(DataFormatError, match=r"vehicle\.speed"):
        scenario_of(MissionResult.load(bad))


def test_report_rebuilds_a_non_default_world_from_the_trace(saved, tmp_path, capsys):
    """`uuvplan report mission.json` needs no --scenario: the trace names its world."""
    from uuvplan.cli import main

    _, result, path = saved
    out = tmp_path / "report"
    assert main(["report", str(path), "--out", str(out), "--no-html", "--export", "csv-local"]) == 0
    assert (out / "fig9_mission_map.png").is_file() and (out / "table1.csv").is_file()
    assert result.summary().splitlines()[0] in capsys.readouterr().out


def test_the_network_record_is_the_truths(saved):
    scenario, _, path = saved
    net = MissionResult.load(path).network
    truth = mission_setup(scenario, 4, None).world
    np.testing.assert_array_equal(np.asarray(net.anchors), np.asarray(truth.snapshot(0.0).anchors))
    np.testing.assert_array_equal(np.asarray(net.death_times), np.asarray(truth.network.death_times))
    assert (net.start, net.goal) == (0, len(net.anchors) - 1)
    assert len(net.values) == len(net.drifting) == len(net.drift_bounds) == len(net.anchors)


def test_an_experiment_run_seeded_by_a_seed_sequence_rebuilds_its_world(tmp_path):
    """An experiment flies each run from a child SeedSequence (no integer seed): the trace
    records that sequence, so its world is rebuilt too (the reachability check of a Monte
    Carlo run needs it)."""
    from tests.mission.conftest import FAST, _small_scenario

    scenario = _small_scenario(obstacles={"static_count": 1, "moving_count": 1})
    child = np.random.SeedSequence(7).spawn(3)[2].spawn(2)[1]
    result = run_mission(scenario, child, options=FAST)
    assert result.seed is None
    assert result.seed_sequence == {"entropy": 7, "spawn_key": [2, 1]}
    path = tmp_path / "run.json"
    result.save(path)
    loaded = MissionResult.load(path)
    assert loaded.seed_sequence == result.seed_sequence
    flown = mission_setup(scenario, child, None).world
    again = world_of(loaded)
    for t in (0.0, 1500.0):
        np.testing.assert_array_equal(np.asarray(again.snapshot(t).positions), np.asarray(flown.snapshot(t).positions))
        np.testing.assert_array_equal(
            np.asarray(again.moving_obstacles.circles(t)), np.asarray(flown.moving_obstacles.circles(t)))
    # the report's rebuild (figures, exports) takes the same world
    from uuvplan.report.mission_report import rebuild_world

    reported, _ = rebuild_world(loaded)
    np.testing.assert_array_equal(np.asarray(reported.snapshot(0.0).anchors), np.asarray(flown.snapshot(0.0).anchors))
    # a different spawn key is another world: the stations differ
    other = mission_setup(scenario, np.random.SeedSequence(7).spawn(3)[1].spawn(2)[1], None).world
    assert not np.array_equal(np.asarray(other.snapshot(0.0).anchors), np.asarray(again.snapshot(0.0).anchors))


@pytest.mark.parametrize("bad, says", [
    ({"entropy": -1, "spawn_key": []}, "seed_sequence.entropy"),
    ({"entropy": 1}, "exactly 'entropy' and 'spawn_key'"),
    ({"entropy": 1, "spawn_key": ["a"]}, "seed_sequence.spawn_key"),
    ("12", "seed_sequence"),
])
def test_a_malformed_seed_sequence_is_one_line_naming_it(saved, tmp_path, bad, says):
    _, _, path = saved
    data = json.loads(path.read_text())
    data["seed_sequence"] = bad
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps(data))
    with pytest.raises(DataFormatError, match=says) as err:
        MissionResult.load(broken)
    assert "\n" not in str(err.value)
