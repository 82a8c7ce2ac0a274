"""The underwater wireless sensor network: fixed and drifting stations (paper eq. 2-4).

Two kinds of station share one index space ``0 .. n-1`` (the paper numbers them
``1 .. n``; labels are 1-based only at the user edge):

* **fixed stations** ``fS`` (eq. 2): drawn once, uniformly in the volume
  ``x ~ U(xmin, xmax)``, ``y ~ U(ymin, ymax)``, ``z ~ U(0, depth_max)`` and
  resampled until they lie in water;
* **drifting moored sensors** ``dS`` (eq. 3-4): a mooring anchor plus a
  horizontal excursion bounded by a radius ``Bound^max ~ |N(0, sigma^2)|``.
  The sensor is pushed by the local current ``v_c`` plus a random velocity
  whose scale equals the current magnitude (the paper's ``U_R^C = |v_c|``), is
  pulled back towards its anchor by its mooring (relaxation time
  ``mooring_time``) and is projected back onto its disc whenever it would
  leave it, so its position stays a (truncated) distribution inside the bound.
  The bound is also clipped to the anchor's clearance from land, so the whole
  disc lies in water and the sensor can never run aground.  The excursion is
  horizontal because the current model is 2-D (paper Sec. II-B); the depth
  stays the anchor's.

The drift is integrated once, on a regular time grid over the mission horizon,
and positions at any time are linear interpolations (a disc is convex, so the
interpolated position is inside the bound too).  Before ``t = 0`` the network
is at its ``t = 0`` state, after the horizon it stays at its last state.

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
from dataclasses import dataclass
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
        ``x, y, z`` [m], every ``(x, y)`` in water.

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
        ok = np.flatnonzero(land.is_water(x, y))[: todo.size]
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
    from scipy.ndimage import distance_transform_edt

    dx, dy = land.cell_size
    water = np.pad(land.water, 1, constant_values=False)
    dist = distance_transform_edt(water, sampling=(dy, dx))[1:-1, 1:-1]
    row, col, inside = land.cell_index(x, y)
    d = np.where(inside, dist[row, col] - np.hypot(dx, dy), 0.0)
    return np.maximum(d, 0.0)


def simulate_drift(
    rng: np.random.Generator,
    anchors_xy: ArrayLike,
    bounds: ArrayLike,
    times: ArrayLike,
    current: CurrentField | None = None,
    mooring_time: float = 1800.0,
) -> FloatArray:
    """Integrate the horizontal excursion of drifting moored sensors (eq. 3-4).

    Parameters
    ----------
    rng : numpy.random.Generator
        Random stream (initial offsets and the motion uncertainty).
    anchors_xy : array, shape (k, 2)
        Mooring anchors [m].
    bounds : array, shape (k,)
        Excursion radii [m].
    times : array, shape (m,)
        Increasing time grid [s].
    current : CurrentField or None
        The true current that pushes the sensors (None: still water).
    mooring_time : float
        Relaxation time [s] of the mooring's pull towards the anchor
        (``inf``: no pull).

    Returns
    -------
    ndarray, shape (m, k, 2)
        Offsets ``(dx, dy)`` [m] from the anchors, each of norm <= its bound.
    """
    a = np.asarray(anchors_xy, dtype=float).reshape(-1, 2)
    b = np.asarray(bounds, dtype=float).reshape(-1)
    tt = np.asarray(times, dtype=float)
    k = a.shape[0]
    out = np.zeros((tt.size, k, 2))
    if k == 0 or tt.size == 0:
        return out

    def project(d: FloatArray) -> FloatArray:
        norm = np.hypot(d[:, 0], d[:, 1])
        scale = np.where(norm > b, b / np.maximum(norm, 1e-300), 1.0)
        return d * scale[:, None]

    # Initial state: the truncated normal of eq. (4), centred on the anchor.
    d = project(rng.normal(0.0, 1.0, (k, 2)) * (0.5 * b)[:, None])
    out[0] = d
    pull = 0.0 if not np.isfinite(mooring_time) else 1.0 / mooring_time
    for i in range(1, tt.size):
        step = tt[i] - tt[i - 1]
        x = a[:, 0] + d[:, 0]
        y = a[:, 1] + d[:, 1]
        if current is None:
            u = np.zeros(k)
            v = np.zeros(k)
        else:
            u, v = current.velocity(tt[i - 1], x, y)
        speed = np.hypot(u, v)
        # eq. (3): motion uncertainty of the same scale as the local current speed.
        noise = speed[:, None] * rng.normal(0.0, 1.0, (k, 2))
        vel = np.column_stack([u, v]) + noise - pull * d
        d = project(d + vel * step)
        out[i] = d
    return out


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
        the noise seed, in that order.  Raises :class:`ScenarioError` when a
        station is on land or outside the area.
        """
        a = np.asarray(anchors, dtype=float).reshape(-1, 3)
        n = a.shape[0]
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
        times = np.arange(0.0, horizon + dt, dt)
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
        times = np.minimum(t, self.death_times)
        pos = np.empty((self.n, 3))
        for tt in np.unique(times):
            sel = times == tt
            pos[sel] = self.true_positions(tt)[sel]
        if self.sonar_sigma > 0:
            for i in np.flatnonzero(self.drifting):
                if rng is not None:
                    noise = rng.normal(0.0, self.sonar_sigma, 3)
                else:
                    tick = max(0, round(float(times[i]) * 1000.0))
                    noise = np.random.default_rng([self.noise_seed, int(i), tick]).normal(
                        0.0, self.sonar_sigma, 3
                    )
                pos[i] += noise
        pos[:, 2] = np.maximum(pos[:, 2], 0.0)  # depth noise cannot lift a sensor out of the sea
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
