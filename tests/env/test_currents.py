"""Vortex current field (paper eq. 5) and its time variation."""

import json

import numpy as np
import pytest

from uuvplan.env.currents import (
    PEAK_FACTOR,
    CurrentSum,
    LambOseenVortex,
    VortexField,
    lamb_oseen_velocity,
)
from uuvplan.errors import DataFormatError

BOUNDS = (0.0, 0.0, 10_000.0, 10_000.0)


def test_lamb_oseen_hand_computed_points():
    # S = 2 pi * 100 m^2/s, l = 100 m: v_theta(r) = 100 (1 - exp(-r^2/l^2)) / r.
    s = 2 * np.pi * 100.0
    u, v = lamb_oseen_velocity(np.array([100.0, 0.0]), np.array([0.0, 200.0]), 0.0, 0.0, 100.0, s)
    assert u[0] == pytest.approx(0.0, abs=1e-12)
    assert v[0] == pytest.approx(1 - np.exp(-1.0), rel=1e-12)  # counter-clockwise: +y at +x
    assert u[1] == pytest.approx(-0.5 * (1 - np.exp(-4.0)), rel=1e-12)
    assert v[1] == pytest.approx(0.0, abs=1e-12)
    # Centre: zero velocity, no NaN.
    u0, v0 = lamb_oseen_velocity(0.0, 0.0, 0.0, 0.0, 100.0, s)
    assert (u0, v0) == (0.0, 0.0)


def test_static_vortex_field_is_eq5_sum():
    f = VortexField(
        [1000.0, 6000.0], [2000.0, 7000.0], [500.0, 800.0], [3000.0, -5000.0], [0.0, 0.0],
        np.zeros((2, 4, 3)), np.zeros((2, 4, 3)),
    )
    ref = LambOseenVortex(1000.0, 2000.0, 500.0, 3000.0) + LambOseenVortex(6000.0, 7000.0, 800.0, -5000.0)
    x = np.array([1500.0, 5000.0, 1000.0, 9000.0])
    y = np.array([2000.0, 6500.0, 2600.0, 100.0])
    for t in (0.0, 1234.5):
        np.testing.assert_allclose(f.velocity(t, x, y), ref.velocity(t, x, y), rtol=1e-12, atol=1e-15)


def test_peak_speed_factor():
    vortex = LambOseenVortex(0.0, 0.0, 1000.0, 5000.0)
    r = np.linspace(1.0, 5000.0, 20001)
    assert vortex.speed(0.0, r, 0.0 * r).max() == pytest.approx(PEAK_FACTOR * 5000.0 / 1000.0, rel=1e-4)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_divergence_free(seed):
    f = VortexField.random(np.random.default_rng(seed), BOUNDS)
    h = 1.0
    rng = np.random.default_rng(100 + seed)
    x, y = rng.uniform(0, 10_000, 500), rng.uniform(0, 10_000, 500)
    t = 2000.0
    du = (f.velocity(t, x + h, y)[0] - f.velocity(t, x - h, y)[0]) / (2 * h)
    dv = (f.velocity(t, x, y + h)[1] - f.velocity(t, x, y - h)[1]) / (2 * h)
    grad = np.abs(f.velocity(t, x + h, y)[1] - f.velocity(t, x - h, y)[1]) / (2 * h)
    assert np.max(np.abs(du + dv)) < 1e-6 * max(grad.max(), 1e-9) + 1e-9


def test_reproducible_and_order_independent():
    a = VortexField.random(np.random.default_rng(42), BOUNDS)
    b = VortexField.random(np.random.default_rng(42), BOUNDS)
    c = VortexField.random(np.random.default_rng(43), BOUNDS)
    assert a.to_dict() == b.to_dict()
    assert a.to_dict() != c.to_dict()
    x = np.linspace(0, 10_000, 7)
    ts = np.array([9000.0, 10.0, 4000.0])
    batch = a.velocity(ts[:, None], x[None, :], x[None, ::-1])
    for i, t in enumerate(ts):
        single = a.velocity(t, x, x[::-1])
        np.testing.assert_allclose(batch[0][i], single[0], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(batch[1][i], single[1], rtol=1e-12, atol=1e-15)


def test_time_variation_continuous_and_present():
    f = VortexField.random(np.random.default_rng(7), BOUNDS, n_vortices=3)
    x, y = np.meshgrid(np.linspace(0, 10_000, 41), np.linspace(0, 10_000, 41))
    ts = np.arange(0.0, 14_400.0, 60.0)
    u, v = f.velocity(ts[:, None, None], x[None], y[None])
    step = np.hypot(np.diff(u, axis=0), np.diff(v, axis=0)).max()
    assert step < 0.1  # one minute never jumps by more than 0.1 m/s
    change = np.hypot(u[-1] - u[0], v[-1] - v[0]).max()
    assert change > 0.05  # the field does change over a mission
    _, _, rad, strength = f.parameters(ts)
    assert np.all(rad > 0)
    assert np.all(np.sign(strength) == np.sign(f.strength))
    assert np.all(np.abs(rad - f.radius) <= f.noise * f.radius + 1e-9)


def test_random_defaults():
    counts = set()
    for seed in range(40):
        f = VortexField.random(np.random.default_rng(seed), BOUNDS)
        counts.add(f.count)
        assert np.all((f.noise >= 0.1) & (f.noise <= 0.8))
        peak = PEAK_FACTOR * np.abs(f.strength) / f.radius
        assert np.all((peak >= 0.1 - 1e-12) & (peak <= 0.3 + 1e-12))  # coastal eddies (docs/currents.md)
    assert counts == {2, 3, 4, 5}
    f = VortexField.random(np.random.default_rng(0), BOUNDS, n_vortices=4)
    x, y = np.meshgrid(np.linspace(0, 10_000, 101), np.linspace(0, 10_000, 101))
    assert f.speed(np.arange(0, 14_400, 1800.0)[:, None, None], x, y).max() <= f.max_speed_bound() + 1e-12


def test_at_time_and_broadcast():
    f = VortexField.random(np.random.default_rng(3), BOUNDS)
    snap = f.at_time(777.0)
    assert isinstance(snap, CurrentSum)
    x = np.random.default_rng(0).uniform(0, 10_000, (5, 9))
    np.testing.assert_allclose(snap.velocity(0.0, x, x[::-1]), f.velocity(777.0, x, x[::-1]))
    u, v = f.velocity(np.zeros((5, 1)), x, x)
    assert u.shape == v.shape == (5, 9)


def test_serialisation_roundtrip():
    f = VortexField.random(np.random.default_rng(5), BOUNDS)
    g = VortexField.from_dict(json.loads(json.dumps(f.to_dict())))
    x = np.linspace(0, 10_000, 11)
    np.testing.assert_array_equal(f.velocity(1e3, x, x), g.velocity(1e3, x, x))
    with pytest.raises(DataFormatError):
        VortexField.from_dict({"x": [1.0]})


def test_perturbed_estimate():
    f = VortexField.random(np.random.default_rng(5), BOUNDS)
    same = f.perturbed(np.random.default_rng(0), error=0.0, phase_error=0.0)
    assert same.to_dict() == f.to_dict()
    est = f.perturbed(np.random.default_rng(0), error=0.05)
    x, y = np.meshgrid(np.linspace(0, 10_000, 51), np.linspace(0, 10_000, 51))
    diff = np.hypot(*np.subtract(est.velocity(0.0, x, y), f.velocity(0.0, x, y)))
    assert 0 < diff.mean() < 0.5 * f.speed(0.0, x, y).mean()


def test_invalid_parameters():
    with pytest.raises(ValueError):
        VortexField([0.0], [0.0], [-1.0], [1.0], [0.1], np.zeros((1, 4, 1)), np.zeros((1, 4, 1)))
    with pytest.raises(ValueError):
        VortexField([0.0], [0.0], [1.0], [1.0], [1.5], np.zeros((1, 4, 1)), np.zeros((1, 4, 1)))


def test_current_from_dict_all_types():
    from uuvplan.env.currents import UniformCurrent, current_from_dict
    from uuvplan.env.gridded import GriddedCurrent

    vf = VortexField.random(np.random.default_rng(1), BOUNDS)
    fields = [
        UniformCurrent(0.1, -0.2),
        LambOseenVortex(10.0, 20.0, 300.0, 500.0),
        UniformCurrent(0.1, 0.0) + LambOseenVortex(1.0, 2.0, 300.0, 500.0),
        vf,
        GriddedCurrent.from_field(vf, BOUNDS, (11, 11)),
    ]
    x = np.linspace(0, 10_000, 13)
    for f in fields:
        g = current_from_dict(json.loads(json.dumps(f.to_dict())))
        np.testing.assert_allclose(g.velocity(50.0, x, x[::-1]), f.velocity(50.0, x, x[::-1]))
    with pytest.raises(DataFormatError):
        current_from_dict({"type": "tide"})


def test_fields_declare_steadiness_and_freeze_member_by_member():
    from uuvplan.env.currents import CurrentSum, FrozenCurrent, UniformCurrent

    vf = VortexField.random(np.random.default_rng(1), BOUNDS, n_vortices=3)
    total = CurrentSum((vf, UniformCurrent(0.1, 0.0)))
    assert not total.is_steady() and UniformCurrent().is_steady()
    frozen = total.at_time(500.0)
    # A uniform background no longer hides the vortices from the nowcast (issue 10).
    assert frozen is not total and frozen.is_steady()
    x, y = np.array([2000.0, 7000.0]), np.array([3000.0, 6000.0])
    for t in (0.0, 9000.0):
        assert np.allclose(frozen.velocity(t, x, y), total.velocity(500.0, x, y))

    class Odd(UniformCurrent.__mro__[1]):  # a user's field with only velocity()
        def velocity(self, t, x, y):
            t = np.broadcast_to(np.asarray(t, float), np.shape(x))
            return 0.001 * t, np.zeros(np.shape(x))

    f = Odd().at_time(100.0)
    assert isinstance(f, FrozenCurrent) and f.is_steady()
    assert np.allclose(f.velocity(5000.0, x, y)[0], 0.1)
    with pytest.raises(Exception, match="cannot be serialised"):
        Odd().to_dict()


def _knot_reference(field: VortexField, t: np.ndarray) -> np.ndarray:
    """``h(t)`` from the docstring's formula: the mean of cosines at the two knots around
    every time, linearly interpolated (no table, no batching)."""
    knot = 30.0  # NOISE_KNOT [s]
    k0 = np.floor(t / knot)

    def h(k: np.ndarray) -> np.ndarray:
        return np.cos((k * knot)[..., None, None, None] * field.omega + field.phase).mean(axis=-1)

    w = (t / knot - k0)[..., None, None]
    return h(k0) + w * (h(k0 + 1.0) - h(k0))


def test_the_knot_table_gives_every_batch_the_values_of_its_own_knots():
    # The field tabulates its knots as batches reach them (earlier, later, far apart, back
    # again); every batch must read what its own knots give, whatever the table held before.
    field = VortexField.random(np.random.default_rng(5), BOUNDS, n_vortices=4)
    rng = np.random.default_rng(0)
    for lo, span in [(1000.0, 600.0), (90_000.0, 50.0), (10.0, 20_000.0), (-400.0, 100.0),
                     (500_000.0, 3.0), (1000.0, 600.0), (0.0, 2.0e6)]:
        t = lo + rng.uniform(0.0, span, size=(7, 13))
        np.testing.assert_array_equal(field._noise(t), _knot_reference(field, t))
    _start, table = field._knots
    assert table.shape[0] <= 20_000  # the week-long batch took the per-batch knots
    t = np.array([0.0, np.nan, 50.0, np.inf])
    with np.errstate(invalid="ignore"):  # cos(inf) is NaN, as it should be
        got = field._noise(t)
    assert np.isnan(got[1]).all() and np.isfinite(got[[0, 2]]).all()
