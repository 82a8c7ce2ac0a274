"""World and Snapshot: the truth, what the vehicle knows, immutability, reproducibility."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from uuvplan.env.currents import UniformCurrent
from uuvplan.env.landmask import LandMask
from uuvplan.env.obstacles import StaticCircles
from uuvplan.env.stations import SensorNetwork
from uuvplan.env.world import ObstacleSubset, World

BOUNDS = (0.0, 0.0, 10_000.0, 10_000.0)


class _Drifting(StaticCircles):
    """Circles moving east at 1 m/s (a stand-in for a moving obstacle field)."""

    def circles(self, t):
        cx, cy, r = super().circles(t)
        return cx + np.asarray(t, dtype=float)[..., None], cy, r


@pytest.fixture(scope="module")
def world() -> World:
    land = LandMask.all_water(BOUNDS, (100, 100))
    current = UniformCurrent(0.3, 0.0)
    net = SensorNetwork.random(np.random.default_rng(11), land, 20, current=current,
                               horizon=7200.0, mean_lifetime=3000.0, sonar_sigma=8.0)
    static = StaticCircles([2000.0], [2000.0], [150.0])
    moving = _Drifting([1000.0, 9000.0], [1000.0, 9000.0], [100.0, 100.0])
    return World(net, current, land, static, moving, sonar_range=1500.0)


def test_dead_stations_disappear_from_the_snapshot(world):
    net = world.network
    i = int(np.argmin(np.where(np.isfinite(net.death_times), net.death_times, np.inf)))
    t_death = net.death_times[i]
    before = world.snapshot(t_death - 1.0)
    after = world.snapshot(t_death + 1.0)
    assert before.alive[i] and not after.alive[i]
    assert i in after.dead and i not in after.alive_indices
    late = world.snapshot(1e7)
    assert set(late.alive_indices) == {net.start, net.goal}


def test_snapshot_carries_broadcast_not_truth(world):
    snap = world.snapshot(600.0)
    truth = world.true_positions(600.0)
    d = world.network.drifting & snap.alive
    assert np.all(np.linalg.norm(snap.positions - truth, axis=1)[d] > 0)
    np.testing.assert_array_equal(snap.positions[~world.network.drifting],
                                  truth[~world.network.drifting])
    np.testing.assert_array_equal(world.true_station_position(3, 600.0), truth[3])
    assert (snap.start, snap.goal) == (0, 19)


def test_snapshot_is_immutable(world):
    snap = world.snapshot(10.0)
    with pytest.raises(ValueError):
        snap.positions[0, 0] = 1.0
    with pytest.raises(ValueError):
        snap.alive[0] = False
    with pytest.raises(dataclasses.FrozenInstanceError):
        snap.t = 5.0  # type: ignore[misc]


def test_moving_obstacles_are_sensed_within_sonar_range_static_always_known(world):
    near_first = world.snapshot(0.0, vehicle_xyz=[1000.0, 2000.0, 50.0])
    assert near_first.obstacles.count == 2  # the static zone + the first moving obstacle
    nowhere = world.snapshot(0.0, vehicle_xyz=[5000.0, 5000.0, 0.0])
    assert nowhere.obstacles.count == 1
    omniscient = world.snapshot(0.0)
    assert omniscient.obstacles.count == 3
    # The sensed obstacle keeps moving in the prediction.
    cx, _, _ = near_first.obstacles.circles(100.0)
    assert 1100.0 in cx


def test_obstacle_subset_keeps_the_chosen_circles():
    field = StaticCircles([1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [1.0, 1.0, 2.0])
    sub = ObstacleSubset(field, np.array([2, 0]))
    cx, _, _ = sub.circles(np.zeros(4))
    assert cx.shape == (4, 2)
    np.testing.assert_array_equal(cx[0], [3.0, 1.0])
    assert sub.count == 2


def test_snapshot_to_dict_is_json(world):
    import json

    data = json.loads(json.dumps(world.snapshot(42.0).to_dict()))
    assert data["t"] == 42.0 and len(data["positions"]) == 20


def test_bad_current_knowledge_is_a_named_error(world):
    from uuvplan.errors import ScenarioError

    with pytest.raises(ScenarioError, match="current_knowledge"):
        dataclasses.replace(world, current_knowledge="psychic")
