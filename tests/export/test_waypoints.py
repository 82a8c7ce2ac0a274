import numpy as np
import pytest

from uuvplan.errors import DataFormatError, ScenarioError
from uuvplan.export.waypoints import max_deviation, mission_waypoints, rdp_indices


def test_rdp_straight_line_keeps_ends():
    pts = np.column_stack([np.linspace(0, 100, 50), np.zeros(50), np.zeros(50)])
    assert rdp_indices(pts, 1.0).tolist() == [0, 49]


def test_rdp_uses_depth():
    # A dive in z only: a planar simplification would drop it.
    pts = np.column_stack([np.linspace(0, 100, 51), np.zeros(51), np.r_[np.zeros(25), 50, np.zeros(25)]])
    assert 25 in rdp_indices(pts, 10.0)


@pytest.mark.parametrize("tol", [1.0, 10.0, 50.0])
def test_thinning_within_tolerance(result, tol):
    traj = np.asarray(result.trajectory)
    wp = mission_waypoints(result, tol)
    assert len(wp) < len(traj)
    assert max_deviation(traj[:, 1:], wp.xyz) <= tol + 1e-9
    assert np.all(np.diff(wp.t) > 0)


def test_visits_are_mandatory_waypoints(result):
    wp = mission_waypoints(result, 1e6)  # huge tolerance: only mandatory points survive
    assert wp.station.tolist() == [v.station for v in result.visits]
    for v in result.visits:
        k = int(np.flatnonzero(wp.station == v.station)[0])
        assert wp.t[k] == pytest.approx(v.t)
        assert np.linalg.norm(wp.xyz[k] - v.position) < 1e-6


def test_zero_tolerance_keeps_everything(result):
    assert len(mission_waypoints(result, 0.0)) == len(result.trajectory)


def test_bad_inputs(result):
    with pytest.raises(ScenarioError, match="tolerance"):
        mission_waypoints(result, -1.0)
    result.trajectory = []
    with pytest.raises(DataFormatError, match="trajectory"):
        mission_waypoints(result)
