"""The underwater wireless sensor network: fixed and drifting stations (paper eq. 2-4).

Two kinds of station share one index space ``0 .. n-1`` (the paper numbers them
``1 .. n``; labels are 1-based only at the user edge):

* **fixed stations** ``fS`` (eq. 2): drawn once, uniformly in the volume
  ``x ~ U(xmin, xmax)``, ``y ~ U(ymin, ymax)``, ``z ~ U(0, depth_max)`` and
  resampled until they lie in water;
* **drifting moored sensors** ``dS`` (eq. 3-4): a mooring anchor plus a
  horizontal offset bounded by a radius ``Bound^max ~ |N(0, sigma^2)|``,
  clipped to the anchor's clearance from land so the whole disc lies in water
  and the sensor can never run aground.  The offset is horizontal because the
  current model is 2-D (paper Sec. II-B); the depth stays the anchor's.

Drift model
-----------
Eq. (3)-(4) state *where* a drifting sensor is (a truncated normal around its
anchor, shifted by the current: ``f = (dS + U_R^C) / |2 Bound^max|``) but not
how it moves.  Here the offset of a sensor with bound ``B`` is

    ``d(t) = T_B(z(t))``,

where ``z(t)`` is a dimensionless 2-D Ornstein-Uhlenbeck process, one per
axis, with unit stationary variance, correlation time ``tau =
mooring_time`` and mean ``m(t)`` (the current's bias, below), and ``T_B``
maps the plane onto the open disc of radius ``B``:

    ``T_B(z) = s * r(|z|) * z / |z|``,  ``s = B``,
    ``r(rho) = sqrt(-2 ln(1 - (1 - exp(-B^2 / 2 s^2)) (1 - exp(-rho^2 / 2))))``.

``T_B`` keeps the direction and sends the radius's Rayleigh quantile to the
same quantile of the radius of ``N(0, s^2 I)`` truncated to ``|d| <= B``, so for
``m = 0`` the offset is *exactly* eq. (4)'s truncated normal (radius CDF
``(1 - exp(-r^2 / 2 s^2)) / (1 - exp(-B^2 / 2 s^2))``, direction uniform) at
every time.  ``z`` is sampled with the exact OU transition over a step
``h`` (``a = exp(-h / tau)``)::

    z' = a z + (1 - a) m_0 + (1 - tau (1 - a) / h) (m_1 - m_0) + sqrt(1 - a^2) xi,

``xi ~ N(0, I)``, exact for a mean that varies linearly over the step
(``m_0``, ``m_1``: its values at both ends), and the process starts from its
stationary law ``N(m(0), I)``.  The law of the offsets at the grid times
therefore does not depend on the time step ``dt`` (``network.drift_dt``): the
step only sets how finely one realisation is resolved.  Positions between
grid times are linear interpolations (inside the disc, which is convex).
``mooring_time = inf`` freezes each sensor at its initial draw.

The current enters as a bounded bias of the OU mean: ``m = 0.5 tanh(|v_c| /
0.3 m/s) v_c / |v_c|`` with ``v_c`` the true current at the anchor.  A
current shifts a sensor downstream (the mean offset is at most about
``0.23 B``, in the direction of the current) and makes the downstream half
likelier, but never pins it against its bound: a sensor spends 1.5 % of the
time within 1 % of the rim in still water and at most 2.4 % in any current
(a uniform disc: 2 %).

Where this departs from the paper, and why:

* the paper gives no dynamics; the OU process is the simplest stationary
  Gaussian motion with a given law and correlation time, and the exact
  transition makes the results independent of the time step;
* eq. (4)'s ``sigma`` is the sigma of the bound draw; the normal here has
  ``s = B``, the sensor's own (clipped) bound, so every sensor's distribution
  has the same shape within its disc (the bounds average ``0.8 sigma``), a
  sensor whose disc is clipped by land also moves less, and a network given
  by explicit anchors and bounds needs no further parameter;
* the bound is a disc ``|d| <= B``, not a bound per axis, since the land
  clearance guarantees a disc;
* the paper's ``f`` adds the current's speed ``U_R^C = |v_c| ~ N(0, 0.3)`` to
  the offset (read: the distribution is shifted along the current); here the
  shift is bounded (saturating ``tanh``, at most half a standard deviation
  of ``z``), with the paper's 0.3 m/s as the speed scale, because a shift
  of the offset itself by a speed-sized amount would push sensors onto their
  bound in any current of note.

Each station broadcasts its position.  What the vehicle hears for a drifting
sensor carries sonar noise ``N(0, sonar_sigma^2)`` per axis, reproducible per
``(station, time)`` from ``noise_seed``; fixed stations are surveyed, so their
broadcast is exact.  The simulation uses the truth.  Stations may die (leave the
network) after exponential lifetimes with mean ``mean_lifetime``; the start and
goal stations never die.

Frame: local metres, x east, y north, z depth positive down; time in seconds
since mission start.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.env.currents import CurrentField
from uuvplan.env.landmask import LandMask
from uuvplan.errors import ScenarioError

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Maximum rejection-sampling rounds before the land mask is declared unusable.
_MAX_REJECTION_ROUNDS = 200
#: Largest shift of the drift's OU mean by the current [OU standard deviations]; it keeps
#: the time a sensor spends within 1 % of its bound below 2.4 % in any current.
_MAX_BIAS = 0.5
#: Speed scale [m/s] of the bias: the paper's ``U_R^C = |v_c| ~ N(0, 0.3)`` (eq. 3).
_BIAS_SPEED = 0.3
#: The bound ``B`` in standard deviations of the untruncated normal (``s = B``).
_BOUND_IN_SIGMAS = 1.0
#: Most drift time steps, and most steps x stations (offsets of 320 MB), of one network; the
#: scenario's own limits (``uuvplan.scenario``) are within these, so they only guard direct use.
_MAX_DRIFT_STEPS = 1_000_000
_MAX_DRIFT_STATION_STEPS = 20_000_000


def _readonly(a: ArrayLike, dtype: Any = float) -> NDArray[Any]:
    arr = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


# -- sampling (eq. 2) -------------------------------------------------------------------------
def sample_fixed_positions(
    rng: np.random.Generator, land: LandMask, n: int, depth_max: float = 1000.0
) -> FloatArray:
    """Draw ``n`` station positions uniformly in the volume, in water (paper eq. 2).

    Parameters
    ----------
    rng : numpy.random.Generator
        Random stream.
    land : LandMask
        Water/land mask; its ``bounds`` are the horizontal extent [m].
    n : int
        Number of positions.
    depth_max : float
        Deepest position [m]; depth is ``U(0, depth_max)``.

    Returns
    -------
    ndarray, shape (n, 3)
        ``x, y, z`` [m], every ``(x, y)`` in the largest body of water
        (:meth:`LandMask.in_main_water`), so every station can be reached.

    Raises
    ------
    ScenarioError
        When the mask has (almost) no water.
    """
    if land.water_fraction == 0.0:
        raise ScenarioError("coast: the operating area has no water; stations cannot be placed")
    xmin, ymin, xmax, ymax = land.bounds
    out = np.empty((n, 3))
    todo = np.arange(n)
    # Oversample by the water fraction so a mostly-land map needs few rounds.
    factor = 1.5 / max(land.water_fraction, 1e-4)
    for _ in range(_MAX_REJECTION_ROUNDS):
        if todo.size == 0:
            break
        m = int(min(np.ceil(todo.size * factor) + 8, 1_000_000))
        x = rng.uniform(xmin, xmax, m)
        y = rng.uniform(ymin, ymax, m)
        z = rng.uniform(0.0, depth_max, m)
        # Only the largest body of water: a station in a cut-off pocket could never be visited.
        ok = np.flatnonzero(land.in_main_water(x, y))[: todo.size]
        out[todo[: ok.size]] = np.column_stack([x[ok], y[ok], z[ok]])
        todo = todo[ok.size :]
    if todo.size:
        raise ScenarioError(
            "coast: too little water to place the stations; choose another coast or area"
        )
    return out


def land_clearance(land: LandMask, x: ArrayLike, y: ArrayLike) -> FloatArray:
    """A lower bound of the distance [m] from ``(x, y)`` to land or the area edge.

    A disc of this radius around the point lies entirely in water.  Computed
    with a Euclidean distance transform of the mask (land outside the area),
    less one cell diagonal so the bound is safe at any position inside a cell;
    0 on land.
    """
    dx, dy = land.cell_size
    # The padded transform (outside is land), computed once per mask and shared.
    dist = land.distance_to_land(outside_is_land=True)
    row, col, inside = land.cell_index(x, y)
    d = np.where(inside, dist[row, col] - np.hypot(dx, dy), 0.0)
    return np.maximum(d, 0.0)


def drift_bias(current: CurrentField | None, t: ArrayLike, anchors_xy: ArrayLike) -> FloatArray:
    """The current's bias ``m`` of the drift's OU mean, in OU standard deviations.

    ``m = 0.5 tanh(|v_c| / 0.3 m/s) v_c / |v_c|`` with ``v_c`` the current at
    the anchors (see the module docstring); a non-finite current counts as
    none.

    Parameters
    ----------
    current : CurrentField or None
        The true current (None: still water).
    t : array, shape (m,)
        Times [s].
    anchors_xy : array, shape (k, 2)
        Mooring anchors [m].

    Returns
    -------
    ndarray, shape (m, k, 2)
        The bias (dimensionless), of norm below ``0.5``.
    """
    tt = np.asarray(t, dtype=float).reshape(-1)
    a = np.asarray(anchors_xy, dtype=float).reshape(-1, 2)
    out = np.zeros((tt.size, a.shape[0], 2))
    if current is None or out.size == 0:
        return out
    u, v = current.velocity(tt[:, None], a[None, :, 0], a[None, :, 1])
    u = np.broadcast_to(u, out.shape[:2])
    v = np.broadcast_to(v, out.shape[:2])
    with np.errstate(invalid="ignore", over="ignore"):
        speed = np.hypot(u, v)
        ok = np.isfinite(speed) & (speed > 0)
        gain = np.where(ok, _MAX_BIAS * np.tanh(speed / _BIAS_SPEED) / np.where(ok, speed, 1.0), 0.0)
        out[..., 0] = np.where(ok, u * gain, 0.0)
        out[..., 1] = np.where(ok, v * gain, 0.0)
    return out


def _to_disc(z: FloatArray, bounds: FloatArray) -> FloatArray:
    """The map ``T_B`` of the module docstring, in place: latent ``z`` (..., k, 2) -> offsets [m]."""
    rho2 = z[..., 0] ** 2 + z[..., 1] ** 2
    c = -np.expm1(-0.5 * _BOUND_IN_SIGMAS**2)
    # Radius in units of s: the truncated normal's radius quantile of the Rayleigh quantile of rho.
    r2 = -2.0 * np.log1p(c * np.expm1(-0.5 * rho2))
    tiny = rho2 < 1e-24
    # r / rho -> sqrt(c) as rho -> 0 (the map is smooth through the anchor).
    ratio = np.where(tiny, np.sqrt(c), np.sqrt(r2 / np.where(tiny, 1.0, rho2)))
    scale = bounds / _BOUND_IN_SIGMAS
    z *= (ratio * scale)[..., None]
    # Round-off only: the radius is below B by construction.
    norm = np.hypot(z[..., 0], z[..., 1])
    over = norm > bounds
    if np.any(over):
        z *= np.where(over, bounds / np.maximum(norm, 1e-300), 1.0)[..., None]
    return z


def simulate_drift(
    rng: np.random.Generator,
    anchors_xy: ArrayLike,
    bounds: ArrayLike,
    times: ArrayLike,
    current: CurrentField | None = None,
    mooring_time: float = 1800.0,
) -> FloatArray:
    """The horizontal offsets of drifting moored sensors on a time grid (eq. 3-4).

    The bounded Ornstein-Uhlenbeck model of the module docstring: the law of
    the offsets at the grid times does not depend on the grid's spacing.

    Parameters
    ----------
    rng : numpy.random.Generator
        Random stream (initial state and the OU innovations).
    anchors_xy : array, shape (k, 2)
        Mooring anchors [m].
    bounds : array, shape (k,)
        Bound radii ``B`` [m] (> 0).
    times : array, shape (m,)
        Strictly increasing time grid [s].
    current : CurrentField or None
        The true current, which biases the offsets downstream (None: still water).
    mooring_time : float
        Correlation time ``tau`` [s] of the offsets (> 0; ``inf``: each sensor
        keeps its initial draw).

    Returns
    -------
    ndarray, shape (m, k, 2)
        Offsets ``(dx, dy)`` [m] from the anchors, each of norm < its bound.
    """
    a = np.asarray(anchors_xy, dtype=float).reshape(-1, 2)
    b = np.asarray(bounds, dtype=float).reshape(-1)
    tt = np.asarray(times, dtype=float).reshape(-1)
    tau = float(mooring_time)
    if not tau > 0:
        raise ValueError(f"mooring_time must be > 0 s, got {mooring_time}")
    if tt.size > 1 and not np.all(np.diff(tt) > 0):
        raise ValueError("drift time grid must be strictly increasing")
    k = a.shape[0]
    z = np.zeros((tt.size, k, 2))
    if k == 0 or tt.size == 0:
        return z
    # The bias and the innovations in blocks of times, so no array beyond the result scales
    # with the grid; only the recursion itself is a Python loop.
    block = max(1, 1_000_000 // k)
    m_prev = drift_bias(current, tt[:1], a)[0]
    z[0] = m_prev + rng.normal(0.0, 1.0, (k, 2))
    for i0 in range(1, tt.size, block):
        i1 = min(i0 + block, tt.size)
        m = drift_bias(current, tt[i0:i1], a)
        x = ((tt[i0:i1] - tt[i0 - 1 : i1 - 1]) / tau)[:, None, None]
        keep = np.exp(-x)
        pull = -np.expm1(-x)  # 1 - a, accurate for short steps
        # Weight of the mean's change over a step (exact for a linear change): x/2 - x^2/6 + ...
        with np.errstate(invalid="ignore", divide="ignore"):
            ramp = np.where(x < 1e-4, x / 2.0 - x * x / 6.0, 1.0 - pull / x)
        spread = np.sqrt(-np.expm1(-2.0 * x))
        m_before = np.concatenate([m_prev[None], m[:-1]])
        z[i0:i1] = (pull * m_before + ramp * (m - m_before)
                    + spread * rng.normal(0.0, 1.0, (i1 - i0, k, 2)))
        keep = keep[:, 0]
        for j in range(i1 - i0):
            z[i0 + j] += keep[j] * z[i0 + j - 1]
        m_prev = m[-1]
    return _to_disc(z, b)


def drift_grid(horizon: float, dt: float, n_stations: int = 1) -> FloatArray:
    """The drift's time grid ``0, dt, 2 dt, ...`` [s] up to (at least) ``horizon``.

    Raises :class:`ScenarioError` naming ``network.drift_dt`` when ``dt`` is not
    a positive finite number or when the grid would have more than ``10^6``
    steps or ``2 * 10^7`` steps x ``n_stations`` (the exact drift's law does
    not depend on ``dt``, so a coarser step loses nothing but resolution), and
    naming ``mission.time_budget`` when the horizon is not finite and >= 0.
    """
    dt = float(dt)
    horizon = float(horizon)
    if not (np.isfinite(dt) and dt > 0):
        raise ScenarioError(f"network.drift_dt: must be a finite time step > 0 s, got {dt:g}")
    if not (np.isfinite(horizon) and horizon >= 0):
        raise ScenarioError(
            f"mission.time_budget: the drift horizon must be finite and >= 0 s, got {horizon:g} s"
        )
    steps = np.ceil(horizon / dt - 1e-9)
    limit = min(_MAX_DRIFT_STEPS, _MAX_DRIFT_STATION_STEPS // max(int(n_stations), 1))
    if not steps <= limit:
        dt_min = horizon / max(limit, 1)
        raise ScenarioError(
            f"network.drift_dt: {dt:g} s makes {steps:.3g} drift steps over the {horizon:g} s "
            f"horizon for {n_stations} stations, more than {limit}; choose network.drift_dt "
            f">= {dt_min:.3g} s (the drift's law does not depend on it) or a shorter "
            "mission.time_budget"
        )
    return dt * np.arange(int(steps) + 1, dtype=float)


def sample_lifetimes(
    rng: np.random.Generator, n: int, mean_lifetime: float, protected: Sequence[int] = ()
) -> FloatArray:
    """Exponential station lifetimes [s] with mean ``mean_lifetime`` (``inf``: immortal).

    Stations listed in ``protected`` (start and goal) never die.
    """
    if np.isfinite(mean_lifetime):
        life = rng.exponential(mean_lifetime, n)
    else:
        life = np.full(n, np.inf)
    life[list(protected)] = np.inf
    return life


# -- the network ------------------------------------------------------------------------------
#: Broadcasts kept per network (the latest times asked for).
_HEARD_CACHE = 8
#: Sonar noise draws kept per network before the store is emptied.
_NOISE_CACHE = 100_000


@dataclass(frozen=True, eq=False)
class SensorNetwork:
    """Fixed stations and drifting moored sensors with values, lifetimes and drift.

    Build one with :meth:`random` (paper eq. 2-4) or :meth:`from_anchors`
    (explicit positions); the constructor takes the precomputed state.

    Parameters
    ----------
    anchors : ndarray, shape (n, 3)
        Fixed positions / mooring anchors ``x, y, z`` [m].
    values : ndarray, shape (n,)
        Station value (priority) for the route planner; start and goal 0.
    drifting : ndarray of bool, shape (n,)
        True for drifting moored sensors.
    bounds : ndarray, shape (n,)
        Horizontal excursion radius [m] (0 for fixed stations).
    start, goal : int
        0-based indices of the start and goal stations.
    death_times : ndarray, shape (n,)
        Time [s] each station leaves the network (``inf``: never).
    times : ndarray, shape (m,)
        Time grid [s] of the precomputed drift.
    offsets : ndarray, shape (m, n, 2)
        Horizontal offsets [m] from the anchors on ``times`` (0 for fixed).
    sonar_sigma : float
        Standard deviation [m] per axis of the broadcast position noise of
        drifting sensors as heard by the vehicle.
    noise_seed : int
        Seed of the deterministic per-(station, time) broadcast noise.
    mooring_time, mean_lifetime : float
        The generation parameters [s] (recorded so the network can be
        re-generated, e.g. by ``perturb_network``).
    """

    anchors: FloatArray
    values: FloatArray
    drifting: BoolArray
    bounds: FloatArray
    start: int
    goal: int
    death_times: FloatArray
    times: FloatArray
    offsets: FloatArray
    sonar_sigma: float = 0.0
    noise_seed: int = 0
    mooring_time: float = 1800.0
    mean_lifetime: float = float("inf")
    # Deterministic broadcasts already heard, by time (several snapshots share a time), and
    # the sonar noise per (station, millisecond tick); both are pure functions of their keys.
    _heard: dict[float, FloatArray] = field(default_factory=dict, init=False, repr=False, compare=False)
    _noise: dict[tuple[int, int], FloatArray] = field(default_factory=dict, init=False, repr=False,
                                                      compare=False)

    def __post_init__(self) -> None:
        anchors = _readonly(self.anchors).reshape(-1, 3)
        n = anchors.shape[0]
        object.__setattr__(self, "anchors", anchors)
        for name, dtype in (("values", float), ("drifting", bool), ("bounds", float),
                            ("death_times", float)):
            arr = _readonly(getattr(self, name), dtype).reshape(-1)
            if arr.shape != (n,):
                raise ValueError(f"{name} must have one entry per station ({n}), got {arr.shape}")
            object.__setattr__(self, name, arr)
        times = _readonly(self.times).reshape(-1)
        offsets = _readonly(self.offsets).reshape(times.size, n, 2)
        if times.size == 0 or np.any(np.diff(times) <= 0):
            raise ValueError("drift time grid must be non-empty and strictly increasing")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "offsets", offsets)
        if not (0 <= self.start < n and 0 <= self.goal < n):
            raise ValueError(f"start/goal must be station indices in 0..{n - 1}")
        if self.start == self.goal:
            raise ValueError("start and goal must be different stations")
        object.__setattr__(self, "start", int(self.start))
        object.__setattr__(self, "goal", int(self.goal))
        object.__setattr__(self, "sonar_sigma", float(self.sonar_sigma))
        object.__setattr__(self, "noise_seed", int(self.noise_seed))
        object.__setattr__(self, "mooring_time", float(self.mooring_time))
        object.__setattr__(self, "mean_lifetime", float(self.mean_lifetime))

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_anchors(
        cls,
        rng: np.random.Generator,
        anchors: ArrayLike,
        values: ArrayLike,
        drift_bounds: ArrayLike,
        *,
        land: LandMask,
        start: int = 0,
        goal: int | None = None,
        current: CurrentField | None = None,
        horizon: float = 14_400.0,
        dt: float = 60.0,
        mooring_time: float = 1800.0,
        mean_lifetime: float = float("inf"),
        sonar_sigma: float = 5.0,
    ) -> SensorNetwork:
        """A network from explicit anchors; ``drift_bounds > 0`` marks drifting sensors.

        The bounds are clipped to each anchor's land clearance (so a drifting
        sensor never reaches land).  ``rng`` draws the drift, the lifetimes and
        the noise seed, in that order.  ``dt`` [s] is the spacing of the drift's
        time grid over ``horizon`` [s]; the drift's law does not depend on it
        (see the module docstring).  ``mooring_time`` [s] is the drift's
        correlation time.  Raises :class:`ScenarioError` when a station is on
        land or outside the area, when ``mooring_time`` is not > 0, or when
        the grid is unusable or too large (see :func:`drift_grid`).
        """
        a = np.asarray(anchors, dtype=float).reshape(-1, 3)
        n = a.shape[0]
        if not float(mooring_time) > 0:
            raise ScenarioError(f"network.mooring_time: must be > 0 s (or inf), got {mooring_time}")
        # Before anything is drawn or allocated: a tiny step or a huge horizon fails here, clearly.
        times = drift_grid(horizon, dt, n)
        goal = n - 1 if goal is None else goal
        on_land = np.flatnonzero(~land.is_water(a[:, 0], a[:, 1]))
        if on_land.size:
            i = int(on_land[0])
            raise ScenarioError(
                f"network.stations[{i}]: station {i + 1} at ({a[i, 0]:.0f}, {a[i, 1]:.0f}) m "
                "is on land or outside the area; move it into water"
            )
        b = np.maximum(np.asarray(drift_bounds, dtype=float).reshape(n), 0.0)
        drifting = b > 0
        b = np.where(drifting, np.minimum(b, land_clearance(land, a[:, 0], a[:, 1])), 0.0)
        offsets = np.zeros((times.size, n, 2))
        idx = np.flatnonzero(drifting)
        offsets[:, idx] = simulate_drift(rng, a[idx, :2], b[idx], times, current, mooring_time)
        death = sample_lifetimes(rng, n, mean_lifetime, protected=(start, goal))
        noise_seed = int(rng.integers(0, 2**31 - 1))
        return cls(a, np.asarray(values, dtype=float), drifting, b, start, goal, death, times,
                   offsets, sonar_sigma, noise_seed, mooring_time, mean_lifetime)

    @classmethod
    def random(
        cls,
        rng: np.random.Generator,
        land: LandMask,
        n_stations: int = 20,
        *,
        depth_max: float = 1000.0,
        drifting_fraction: float = 0.5,
        bound_sigma: float = 250.0,
        value_range: tuple[int, int] = (1, 10),
        start: int = 0,
        goal: int | None = None,
        current: CurrentField | None = None,
        horizon: float = 14_400.0,
        dt: float = 60.0,
        mooring_time: float = 1800.0,
        mean_lifetime: float = float("inf"),
        sonar_sigma: float = 5.0,
    ) -> SensorNetwork:
        """A random network (paper eq. 2-4).

        Positions uniform in the volume and in water (eq. 2); values are
        integers uniform in ``value_range`` (inclusive; the paper gives no
        distribution: its Table I routes average about 5 per station, which
        ``1..10`` matches), 0 for start and goal.  A share ``drifting_fraction``
        of the other stations (rounded) are drifting moored sensors with bounds
        ``|N(0, bound_sigma^2)|`` [m]; start and goal are fixed.

        Parameters are in SI units: ``depth_max``, ``bound_sigma``,
        ``sonar_sigma`` [m]; ``horizon``, ``dt``, ``mooring_time``,
        ``mean_lifetime`` [s].
        """
        goal = n_stations - 1 if goal is None else goal
        anchors = sample_fixed_positions(rng, land, n_stations, depth_max)
        lo, hi = value_range
        values = rng.integers(lo, hi + 1, n_stations).astype(float)
        values[[start, goal]] = 0.0
        others = np.array([i for i in range(n_stations) if i not in (start, goal)], dtype=int)
        n_drift = round(drifting_fraction * others.size)
        drift_idx = rng.choice(others, size=n_drift, replace=False) if n_drift else others[:0]
        raw = np.abs(rng.normal(0.0, bound_sigma, n_stations)) if bound_sigma > 0 else np.zeros(n_stations)
        bounds = np.zeros(n_stations)
        bounds[drift_idx] = raw[drift_idx]
        # A zero draw would silently turn a drifting sensor into a fixed one.
        bounds[drift_idx] = np.maximum(bounds[drift_idx], 1e-6)
        log.debug("network: %d stations, %d drifting", n_stations, n_drift)
        return cls.from_anchors(
            rng, anchors, values, bounds, land=land, start=start, goal=goal, current=current,
            horizon=horizon, dt=dt, mooring_time=mooring_time, mean_lifetime=mean_lifetime,
            sonar_sigma=sonar_sigma,
        )

    # -- queries ------------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of stations."""
        return int(self.anchors.shape[0])

    @property
    def horizon(self) -> float:
        """Last time [s] of the precomputed drift."""
        return float(self.times[-1])

    def _offsets_at(self, t: ArrayLike) -> FloatArray:
        ta = np.clip(np.asarray(t, dtype=float), self.times[0], self.times[-1])
        j = np.clip(np.searchsorted(self.times, ta, side="right") - 1, 0, self.times.size - 1)
        j1 = np.minimum(j + 1, self.times.size - 1)
        span = self.times[j1] - self.times[j]
        w = np.where(span > 0, (ta - self.times[j]) / np.where(span > 0, span, 1.0), 0.0)
        w = w[..., None, None]
        return (1.0 - w) * self.offsets[j] + w * self.offsets[j1]

    def _positions_each_at(self, times: FloatArray) -> FloatArray:
        """True position [m] of each station ``i`` at its own time ``times[i]`` [s], shape (n, 3).

        The interpolation of :meth:`_offsets_at`, element for element (the same
        numbers as ``true_positions(times[i])[i]``), without evaluating every
        station at every distinct time.
        """
        ta = np.clip(np.asarray(times, dtype=float), self.times[0], self.times[-1])
        j = np.clip(np.searchsorted(self.times, ta, side="right") - 1, 0, self.times.size - 1)
        j1 = np.minimum(j + 1, self.times.size - 1)
        span = self.times[j1] - self.times[j]
        w = np.where(span > 0, (ta - self.times[j]) / np.where(span > 0, span, 1.0), 0.0)[:, None]
        idx = np.arange(self.n)
        off = (1.0 - w) * self.offsets[j, idx] + w * self.offsets[j1, idx]
        pos = np.array(self.anchors, dtype=float)
        pos[:, :2] += off
        return pos

    def true_positions(self, t: ArrayLike) -> FloatArray:
        """True positions [m] at time(s) ``t`` [s]: shape ``np.shape(t) + (n, 3)``."""
        off = self._offsets_at(t)
        pos = np.broadcast_to(self.anchors, (*off.shape[:-1], 3)).copy()
        pos[..., :2] += off
        return pos

    def true_position(self, i: int, t: float) -> FloatArray:
        """True position ``(x, y, z)`` [m] of station ``i`` (0-based) at time ``t`` [s]."""
        return self.true_positions(t)[..., i, :]

    def alive(self, t: ArrayLike) -> BoolArray:
        """True for stations still in the network at time(s) ``t``: ``np.shape(t) + (n,)``."""
        return np.asarray(t, dtype=float)[..., None] < self.death_times

    def broadcast_positions(self, t: float, rng: np.random.Generator | None = None) -> FloatArray:
        """Positions [m] as the vehicle hears them at time ``t`` [s], shape (n, 3).

        Drifting sensors carry sonar noise ``N(0, sonar_sigma^2)`` per axis;
        fixed stations are exact.  With ``rng`` the noise comes from that
        stream; without, it is deterministic per ``(station, time)`` (time
        rounded to the millisecond) from ``noise_seed``, so two snapshots at the
        same time agree.  A dead station reports its last broadcast, at its
        death time.
        """
        t = float(t)
        if rng is None:
            hit = self._heard.get(t)
            if hit is not None:
                return hit.copy()
        times = np.minimum(t, self.death_times)
        pos = self._positions_each_at(times)
        if self.sonar_sigma > 0:
            for i in np.flatnonzero(self.drifting):
                if rng is not None:
                    noise = rng.normal(0.0, self.sonar_sigma, 3)
                else:
                    tick = max(0, round(float(times[i]) * 1000.0))
                    key = (int(i), tick)
                    known = self._noise.get(key)
                    if known is None:
                        if len(self._noise) >= _NOISE_CACHE:
                            self._noise.clear()
                        known = self._noise[key] = np.random.default_rng([self.noise_seed, int(i), tick]).normal(
                            0.0, self.sonar_sigma, 3
                        )
                    noise = known
                pos[i] += noise
        pos[:, 2] = np.maximum(pos[:, 2], 0.0)  # depth noise cannot lift a sensor out of the sea
        if rng is None:
            if len(self._heard) >= _HEARD_CACHE:
                self._heard.clear()  # (atomic: a speculative plan may ask from another thread)
            self._heard[t] = pos.copy()
        return pos

    # -- serialisation ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form (``inf`` lifetimes as ``null``)."""
        return {
            "anchors": self.anchors.tolist(),
            "values": self.values.tolist(),
            "drifting": self.drifting.tolist(),
            "bounds": self.bounds.tolist(),
            "start": self.start,
            "goal": self.goal,
            "death_times": [None if not np.isfinite(v) else float(v) for v in self.death_times],
            "times": self.times.tolist(),
            "offsets": self.offsets.tolist(),
            "sonar_sigma": self.sonar_sigma,
            "noise_seed": self.noise_seed,
            "mooring_time": self.mooring_time if np.isfinite(self.mooring_time) else None,
            "mean_lifetime": self.mean_lifetime if np.isfinite(self.mean_lifetime) else None,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SensorNetwork:
        """Inverse of :meth:`to_dict`."""
        death = [np.inf if v is None else float(v) for v in data["death_times"]]
        return cls(
            anchors=np.asarray(data["anchors"], dtype=float),
            values=np.asarray(data["values"], dtype=float),
            drifting=np.asarray(data["drifting"], dtype=bool),
            bounds=np.asarray(data["bounds"], dtype=float),
            start=int(data["start"]),
            goal=int(data["goal"]),
            death_times=np.asarray(death, dtype=float),
            times=np.asarray(data["times"], dtype=float),
            offsets=np.asarray(data["offsets"], dtype=float),
            sonar_sigma=float(data.get("sonar_sigma", 0.0)),
            noise_seed=int(data.get("noise_seed", 0)),
            mooring_time=_inf_if_none(data.get("mooring_time", 1800.0)),
            mean_lifetime=_inf_if_none(data.get("mean_lifetime")),
        )


def _inf_if_none(v: Any) -> float:
    return float("inf") if v is None else float(v)
