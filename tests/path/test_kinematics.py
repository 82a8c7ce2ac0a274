"""Motion-in-current model: analytic cases, throttle, infeasibility, time marching."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uuvplan.env.currents import CurrentField, LambOseenVortex, UniformCurrent
from uuvplan.path import VehicleLimits, traverse
from uuvplan.path.kinematics import kinematic_series, segment_motion
from uuvplan.path.testflows import LinearShearCurrent, shear_time, uniform_time


def line(a, b, n=101):
    f = np.linspace(0.0, 1.0, n)[:, None]
    return np.asarray(a, float) + f * (np.asarray(b, float) - np.asarray(a, float))


def test_still_water_time_is_length_over_speed():
    pts = np.array([[0, 0, 0], [300, 400, 0], [300, 1400, 50], [0, 1400, 50]], dtype=float)
    times, ok = traverse(pts, 10.0, 2.0, UniformCurrent(0, 0))
    length = np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()
    assert ok.all()
    assert times[-1] - times[0] == pytest.approx(length / 2.0, rel=1e-12)
    assert times[0] == 10.0


def test_surge_throttle_in_still_water():
    # At V = 2.82 m/s the surge (= ground speed here) would exceed 2.7 m/s: the vehicle throttles.
    pts = line([0, 0, 0], [2700, 0, 0])
    times, _ok = traverse(pts, 0.0, 2.82, UniformCurrent(0, 0), VehicleLimits())
    assert times[-1] == pytest.approx(1000.0, rel=1e-9)
    m = segment_motion(pts, 0.0, 2.82, UniformCurrent(0.0, 0.4), VehicleLimits())
    assert np.all(m.surge <= 2.7 + 1e-9)
    assert np.all(m.water_speed <= 2.82 + 1e-12)


@pytest.mark.parametrize(
    ("b", "w", "expected"),
    [((0, 1), (0.5, 0), 1.154700538379), ((-1, 0), (0.5, 0), 2.0), ((3, 4), (0.3, -0.2), 5.246852317099)],
)
def test_uniform_current_straight_track_is_analytic(b, w, expected):
    pts = line([0, 0, 0], [b[0], b[1], 0], 7)
    times, ok = traverse(pts, 0.0, 1.0, UniformCurrent(*w))
    assert ok.all()
    assert times[-1] == pytest.approx(expected, rel=1e-11)
    assert uniform_time((0, 0), b, *w, 1.0) == pytest.approx(expected, rel=1e-11)


def test_shear_reference_solver_matches_table():
    assert shear_time((0, 0), (4, 1), 0.5, 1.0) == pytest.approx(3.129151300630, rel=1e-9)
    # A straight track along y = 1 in u = 0.3 y, heading west: a 0.3 m/s head current.
    pts = line([0, 1, 0], [-3, 1, 0], 5)
    times, _ = traverse(pts, 0.0, 1.0, LinearShearCurrent(0.3))
    assert times[-1] == pytest.approx(3.0 / 0.7, rel=1e-12)


def test_cannot_hold_track_is_infeasible_not_silent():
    pts = line([0, 0, 0], [1000, 0, 0], 11)
    times, ok = traverse(pts, 0.0, 1.0, UniformCurrent(0.0, 1.5))  # cross current > V
    assert not ok.any()
    assert np.isinf(times[1:]).all()
    times, ok = traverse(pts, 0.0, 1.0, UniformCurrent(-1.2, 0.0))  # head current > V
    assert not ok.any()


def test_vertical_component_enters_through_3d_tangent():
    # A 45 degree dive into a 0.5 m/s following current: c_par = 0.5 cos 45.
    pts = line([0, 0, 0], [100, 0, 100], 3)
    times, _ = traverse(pts, 0.0, 1.0, UniformCurrent(0.5, 0.0))
    c_par = 0.5 / math.sqrt(2)
    s = c_par + math.sqrt(1.0 - (0.25 - c_par**2))
    assert times[-1] == pytest.approx(math.sqrt(2) * 100 / s, rel=1e-12)
    m = segment_motion(pts, 0.0, 1.0, UniformCurrent(0.5, 0.0))
    assert np.all(m.pitch < 0)  # diving: nose down


class GrowingCurrent(CurrentField):
    """u = k t: a time-varying field with a closed-form passage time."""

    def __init__(self, k: float) -> None:
        self.k = k

    def velocity(self, t, x, y):
        t, _, _ = np.broadcast_arrays(np.asarray(t, float), np.asarray(x, float), np.asarray(y, float))
        return self.k * t, np.zeros(t.shape)


def test_current_is_taken_when_the_vehicle_is_there():
    k, v, length = 1e-3, 1.0, 2000.0
    pts = line([0, 0, 0], [length, 0, 0], 401)
    times, _ok = traverse(pts, 0.0, v, GrowingCurrent(k), tol=1e-9)
    # x(T) = V T + k T^2 / 2 = L
    expected = (-v + math.sqrt(v * v + 2 * k * length)) / k
    assert times[-1] == pytest.approx(expected, rel=1e-5)
    assert times[-1] < length / v


def test_series_and_yaw_rate():
    theta = np.linspace(0, np.pi / 2, 200)
    pts = np.column_stack([500 * np.cos(theta), 500 * np.sin(theta), np.zeros_like(theta)])
    m = segment_motion(pts, 0.0, 2.0, UniformCurrent(0, 0))
    series = kinematic_series(m)
    # Circle of radius 500 m at 2 m/s: yaw rate 2 / 500 rad/s.
    assert np.allclose(series["yaw_rate"][1:], 2.0 / 500.0, rtol=1e-3)
    assert series["yaw_rate"][0] == 0.0  # no segment flown before: no junction
    assert set(series) >= {"t", "heading", "pitch", "surge", "sway", "yaw_rate"}


def test_population_is_vectorised():
    rng = np.random.default_rng(0)
    pop = rng.normal(size=(5, 30, 3)) * 100
    field = LambOseenVortex(0, 0, 100, 300)
    m = segment_motion(pop, 0.0, 2.82, field, VehicleLimits())
    for i in range(5):
        one = segment_motion(pop[i], 0.0, 2.82, field, VehicleLimits())
        assert np.allclose(one.times, m.times[i])


# -- the water-referenced body frame (DESIGN.md "Motion in a current") -----------------------
def _independent_body(points, times, cu, cv):
    """Surge, sway of each segment from first principles: w = g - c in the track's frame."""
    d = np.diff(points, axis=0)
    g = d / np.diff(times)[:, None]
    w = g - np.column_stack([cu, cv, np.zeros_like(cu)])
    t = d / np.linalg.norm(d, axis=1)[:, None]
    th = np.hypot(t[:, 0], t[:, 1])
    n = np.column_stack([-t[:, 1] / th, t[:, 0] / th, np.zeros_like(th)])
    return np.einsum("ij,ij->i", w, t), np.einsum("ij,ij->i", w, n), np.linalg.norm(w, axis=1)


def test_following_current_helps_fully_in_the_track_frame():
    # 1 m/s behind the vehicle: surge 2.7 through the water, 3.7 m/s over ground.
    pts = line([0, 0, 0], [3700, 0, 0], 38)
    times, ok = traverse(pts, 0.0, 2.82, UniformCurrent(1.0, 0.0), VehicleLimits())
    assert ok.all()
    assert times[-1] == pytest.approx(3700 / 3.7, rel=1e-12)


@pytest.mark.parametrize("cross", [0.3, -0.45, 0.8])
def test_track_frame_surge_sway_are_water_referenced(cross):
    pts = line([0, 0, 0], [2000, 1000, 0], 31)
    cur = UniformCurrent(0.2, cross)
    m = segment_motion(pts, 0.0, 2.82, cur, VehicleLimits())
    u, v = cur.velocity(0.0, np.zeros(30), np.zeros(30))
    surge, sway, wmag = _independent_body(pts, m.times, u, v)
    assert np.allclose(m.surge, surge, rtol=1e-9)
    assert np.allclose(m.sway, sway, rtol=1e-9, atol=1e-12)
    assert np.allclose(m.water_speed, wmag, rtol=1e-9)
    assert np.all(m.water_speed <= 2.82 + 1e-12) and np.all(m.surge <= 2.7 + 1e-12)
    # The heading is the track's: sway is the cross current (to port positive), flown or not.
    t = np.array([2, 1]) / math.sqrt(5)
    assert np.allclose(m.sway, -(-0.2 * t[1] + cross * t[0]))
    assert np.allclose(m.heading, math.atan2(1, 2))


def test_crab_frame_has_no_sway_and_runs_at_the_surge_limit():
    pts = line([0, 0, 0], [0, 3000, 0], 31)
    lim = VehicleLimits(body_frame="crab")
    m = segment_motion(pts, 0.0, 2.82, UniformCurrent(0.6, 0.0), lim)
    assert np.allclose(m.sway, 0.0) and np.allclose(m.surge, 2.7) and np.allclose(m.water_speed, 2.7)
    # Ground speed: sqrt(2.7^2 - 0.6^2) along the track; the hull points up-current.
    assert np.allclose(m.ground_speed, math.sqrt(2.7**2 - 0.36))
    assert np.all(m.heading > math.pi / 2)
    track = segment_motion(pts, 0.0, 2.82, UniformCurrent(0.6, 0.0), VehicleLimits())
    assert np.allclose(np.abs(track.sway), 0.6)  # the track frame would break the 0.5 limit


def test_turn_rate_is_one_definition_with_the_junction():
    from uuvplan.path.kinematics import turn_rate, turn_rates
    from uuvplan.path.problem import Entry

    # A 30 deg kink between two 10 m segments at 2.7 m/s: 30 deg over 10 / 2.7 s.
    pts = np.array([[0, 0, 0], [10, 0, 0], [10 + 10 * math.cos(math.radians(30)), 5, 0]], float)
    m = segment_motion(pts, 0.0, 2.7, UniformCurrent(0, 0))
    series = kinematic_series(m)
    assert math.degrees(series["yaw_rate"][1]) == pytest.approx(30 * 2.7 / 10, rel=1e-9)
    assert turn_rate(0.0, math.radians(30), 10 / 2.7, 10 / 2.7) == pytest.approx(series["yaw_rate"][1])
    # The junction with the segment flown before counts the same way.
    e = Entry(track_heading=math.pi, heading=math.pi, segment_time=10 / 2.7)
    with_entry = kinematic_series(m, e)
    assert abs(math.degrees(with_entry["yaw_rate"][0])) == pytest.approx(180 * 2.7 / 10, rel=1e-9)
    assert np.allclose(turn_rates(m.heading, m.dt, e.heading, e.segment_time), with_entry["yaw_rate"])


@pytest.mark.parametrize("frame", ["track", "crab"])
@pytest.mark.parametrize("capped", [True, False])
def test_the_lean_track_motion_is_body_motion_bit_for_bit(frame: str, capped: bool) -> None:
    # Ground speed, surge, sway and holdability without the angles: the searches' lean kernels
    # (the lattices' edges, the flyable estimate's grid, the heading lattice's headings).
    from uuvplan.path._kernels import heading_mask_kernel
    from uuvplan.path.kinematics import body_motion, frame_of, track_motion

    rng = np.random.default_rng(7)
    n = 5000
    tangent = rng.normal(size=(n, 3))
    tangent[: n // 2, 2] = 0.0
    tangent /= np.linalg.norm(tangent, axis=1)[:, None]
    tangent[:10, :2] = 0.0  # vertical tracks
    tangent[:10, 2] = 1.0
    cu, cv = rng.normal(0.0, 1.2, n), rng.normal(0.0, 1.2, n)
    limits = VehicleLimits(surge_max=1.8 if capped else 50.0, sway_max=0.5, body_frame=frame)
    g, _, surge, sway, _, _, _, held = body_motion(tangent, cu, cv, 2.0, limits)
    g2, surge2, sway2, held2 = track_motion(tangent, cu, cv, 2.0, limits)
    for a, b in ((g, g2), (surge, surge2), (sway, sway2)):
        assert a.tobytes() == b.tobytes()
    assert np.array_equal(held, held2)
    theta = np.arange(72) * (2.0 * np.pi / 72)
    mask = np.empty((n, 72), dtype=bool)
    cap, crab = frame_of(limits)
    heading_mask_kernel(cu, cv, np.cos(theta), np.sin(theta), 2.0, cap, crab, 0.5, limits.surge_max + 1e-6, mask)
    tan = np.zeros((n, 72, 3))
    tan[..., 0], tan[..., 1] = np.cos(theta), np.sin(theta)
    _, _, s3, w3, _, _, _, h3 = body_motion(tan, np.repeat(cu[:, None], 72, 1), np.repeat(cv[:, None], 72, 1), 2.0,
                                            limits)
    assert np.array_equal(mask, h3 & (np.abs(w3) <= 0.5) & (s3 <= limits.surge_max + 1e-6))
