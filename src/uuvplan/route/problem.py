"""Route problem and route result of the base layer (paper Sec. III-A, eq. 7-10, 16).

The base layer solves an orienteering problem with a fixed start and a fixed
goal (the paper's DKTSP): choose and order stations so that the collected
value is as high as possible while the route time stays within the remaining
battery time ``T_M``.

Route cost ``C_R`` (our reading of eq. 10/16)
----------------------------------------------
The paper writes ``C_R = |T_R - T_M| + (sum l_ij rho_ij)^-1 + max(0, T_R / T_M)``
with the constraint ``T_R < T_M``.  Taken literally the three terms are on
unrelated scales (seconds against an inverse score), so that DE would trade
value for a route time closer to ``T_M``.  We keep the paper's ingredients
but normalise them so that value always dominates::

    C_R = rho_max / max(rho_R, rho_min / 2)           inverse value, eq. 10
        + w * T_R / T_M                                time tie-break
        + P * (1 + max(0, T_R / T_M - 1))   if T_R > T_M   budget violation

with ``rho_max`` the value of every station still available (an upper bound
of ``rho_R``), ``rho_min`` the smallest positive station value and
``w = 0.5 * rho_min / rho_max``; this makes any value gain of ``rho_min``
outweigh the whole time term, so ``C_R`` orders routes by value first.  The
time term is read as a tie-break in favour of the *shorter* route of equal
value (the spare battery time absorbs current disturbances in the inner
layer; for ``T_R <= T_M`` the paper's ``|T_R - T_M|`` would reward the
longer one instead - a deliberate deviation).  ``P`` exceeds the cost of any
feasible route, so a route over budget is never preferred; the planners'
decoder only ever produces feasible routes, the penalty exists for
evaluating arbitrary routes.

The value of a route is the sum of the values of the distinct stations on it
that are not in ``visited`` (start and goal included: in OPLib instances the
depot's score counts; in the paper's missions the start is normally visited).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uuvplan.errors import UuvplanError

__all__ = ["RouteProblem", "RouteResult"]

FloatArray = NDArray[np.float64]


def _as_index_set(name: str, items: Iterable[int] | None, n: int) -> frozenset[int]:
    out: set[int] = set()
    for i in items or ():
        if int(i) != i or not 0 <= int(i) < n:
            raise UuvplanError(f"{name} contains {i!r}; station indices must be in 0..{n - 1}")
        out.add(int(i))
    return frozenset(out)


@dataclass(frozen=True, eq=False)
class RouteProblem:
    """An s-t orienteering problem (immutable).

    Parameters
    ----------
    positions : array_like (n, 3)
        Station positions [m] (x east, y north, z depth down); used for
        plots and by :meth:`from_positions`, not by the planners.
    values : array_like (n,)
        Station values ``rho`` (>= 0, any unit).
    travel_time : array_like (n, n)
        ``T_ij`` [s] from station ``i`` to ``j``; may be asymmetric; ``inf``
        marks an impossible leg; the diagonal is ignored.
    start, goal : int
        Start and goal station indices (equal for a closed tour).
    budget : float
        Time budget ``T_M`` [s] (remaining battery time).
    excluded : iterable of int
        Stations that must not be visited (dead sensors).
    visited : iterable of int
        Stations already served: not visited again, no value (the start
        may be one of them).
    """

    positions: FloatArray
    values: FloatArray
    travel_time: FloatArray
    start: int
    goal: int
    budget: float
    excluded: frozenset[int] = field(default_factory=frozenset)
    visited: frozenset[int] = field(default_factory=frozenset)

    def __post_init__(self) -> None:
        pos = np.array(self.positions, dtype=float)
        if pos.ndim == 2 and pos.shape[1] == 2:
            pos = np.column_stack([pos, np.zeros(len(pos))])
        if pos.ndim != 2 or pos.shape[1] != 3 or pos.shape[0] < 1:
            raise UuvplanError(f"positions must have shape (n, 3), got {np.shape(self.positions)}")
        n = pos.shape[0]
        val = np.array(self.values, dtype=float).reshape(-1)
        if val.shape != (n,):
            raise UuvplanError(f"values must have one entry per station ({n}), got {val.size}")
        if not np.all(np.isfinite(val)) or np.any(val < 0):
            raise UuvplanError("values must be finite and >= 0")
        tt = np.array(self.travel_time, dtype=float)
        if tt.shape != (n, n):
            raise UuvplanError(f"travel_time must have shape ({n}, {n}), got {tt.shape}")
        np.fill_diagonal(tt, 0.0)
        if np.any(np.isnan(tt)) or np.any(tt < 0):
            raise UuvplanError("travel_time must be >= 0 (inf for an impossible leg), no NaN")
        for name in ("start", "goal"):
            v = getattr(self, name)
            if int(v) != v or not 0 <= int(v) < n:
                raise UuvplanError(f"{name} must be a station index in 0..{n - 1}, got {v!r}")
        b = float(self.budget)
        if not (math.isfinite(b) and b >= 0):
            raise UuvplanError(f"budget must be a finite time >= 0 s, got {self.budget!r}")
        exc = _as_index_set("excluded", self.excluded, n)
        vis = _as_index_set("visited", self.visited, n)
        for name in ("start", "goal"):
            if int(getattr(self, name)) in exc:
                raise UuvplanError(f"the {name} station {getattr(self, name)} is in excluded")
        if int(self.goal) in vis and int(self.goal) != int(self.start):
            raise UuvplanError(f"the goal station {self.goal} is in visited; remove it from visited")
        for arr in (pos, val, tt):
            arr.setflags(write=False)
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "values", val)
        object.__setattr__(self, "travel_time", tt)
        object.__setattr__(self, "start", int(self.start))
        object.__setattr__(self, "goal", int(self.goal))
        object.__setattr__(self, "budget", b)
        object.__setattr__(self, "excluded", exc)
        object.__setattr__(self, "visited", vis)

    # ------------------------------------------------------------------ constructors

    @classmethod
    def from_positions(
        cls,
        positions: ArrayLike,
        values: ArrayLike,
        speed: float,
        start: int,
        goal: int,
        budget: float,
        excluded: Iterable[int] = (),
        visited: Iterable[int] = (),
    ) -> RouteProblem:
        """Problem with eq. (8) travel times: 3-D straight-line distance / speed.

        ``positions`` in metres (n, 3) (or (n, 2), depth 0), ``speed`` in m/s.
        """
        if not (math.isfinite(speed) and speed > 0):
            raise UuvplanError(f"speed must be > 0 m/s, got {speed!r}")
        pos = np.asarray(positions, dtype=float)
        if pos.ndim == 2 and pos.shape[1] == 2:
            pos = np.column_stack([pos, np.zeros(len(pos))])
        if pos.ndim != 2 or pos.shape[1] != 3:
            raise UuvplanError(f"positions must have shape (n, 3), got {pos.shape}")
        d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
        return cls(pos, np.asarray(values, dtype=float), d / speed, start, goal, budget,
                   frozenset(excluded), frozenset(visited))

    # ------------------------------------------------------------------ derived data

    @property
    def n(self) -> int:
        """Number of stations."""
        return int(self.values.shape[0])

    @property
    def candidates(self) -> NDArray[np.int64]:
        """Stations a route may add between start and goal (sorted indices)."""
        bad = set(self.excluded) | set(self.visited) | {self.start, self.goal}
        return np.array([i for i in range(self.n) if i not in bad], dtype=np.int64)

    @property
    def effective_values(self) -> FloatArray:
        """Values with visited and excluded stations set to 0."""
        v = self.values.copy()
        for i in self.visited | self.excluded:
            v[i] = 0.0
        return v

    @property
    def max_value(self) -> float:
        """``rho_max``: value of start, goal and every candidate (upper bound)."""
        v = self.effective_values
        idx = set(self.candidates.tolist()) | {self.start, self.goal}
        return float(sum(v[i] for i in idx))

    def _cost_constants(self) -> tuple[float, float, float]:
        return self._cost_terms

    @functools.cached_property
    def _cost_terms(self) -> tuple[float, float, float]:
        # Once per problem (it is immutable): the route planners ask for every population.
        v = self.effective_values
        pos = v[v > 0]
        rho_max = self.max_value
        if pos.size == 0 or rho_max <= 0:
            return 1.0, 1.0, 0.5  # value-free problem: only the time term matters
        rho_min = float(pos.min())
        return rho_max, 0.5 * rho_min, 0.5 * rho_min / rho_max

    # ------------------------------------------------------------------ evaluation

    def cost_terms(self) -> tuple[float, float, float, float, float]:
        """The constants of ``C_R`` (module docstring) as :func:`uuvplan.route.decode.decode_costs`
        reads them: ``(rho_max, rho_min / 2, w, T_M, P)``, ``T_M`` 1 s for a zero budget."""
        rho_max, floor, w = self._cost_constants()
        tm = self.budget if self.budget > 0 else 1.0
        return rho_max, floor, w, tm, rho_max / floor + 1.0 + w * 10.0

    def route_time(self, route: Sequence[int]) -> float:
        """Sum of leg times ``T_R`` [s] along ``route`` (eq. 9/16)."""
        r = np.asarray(route, dtype=np.int64)
        if r.size < 2:
            return 0.0
        return float(np.sum(self.travel_time[r[:-1], r[1:]]))

    def route_value(self, route: Sequence[int]) -> float:
        """Collected value: distinct stations on the route not in ``visited``."""
        v = self.effective_values
        return float(sum(v[i] for i in set(int(i) for i in route)))

    def cost_of(self, value: ArrayLike, time: ArrayLike) -> FloatArray:
        """``C_R`` (see the module docstring) for route values and times, vectorised."""
        rho_max, floor, w, tm, big = self.cost_terms()
        value = np.asarray(value, dtype=float)
        time = np.asarray(time, dtype=float)
        c = rho_max / np.maximum(value, floor) + w * time / tm
        over = time > self.budget
        return np.where(over, c + big * (1.0 + np.maximum(0.0, time / tm - 1.0)), c)

    def route_cost(self, route: Sequence[int]) -> float:
        """``C_R`` of one route."""
        return float(self.cost_of(self.route_value(route), self.route_time(route)))

    def check_route(self, route: Sequence[int]) -> str | None:
        """``None`` if ``route`` is feasible, else why not (one line)."""
        r = [int(i) for i in route]
        if len(r) < 2 and not (len(r) == 1 and self.start == self.goal):
            return "a route needs at least the start and the goal"
        if r[0] != self.start:
            return f"route starts at {r[0]}, not at the start {self.start}"
        if r[-1] != self.goal:
            return f"route ends at {r[-1]}, not at the goal {self.goal}"
        inner = r[1:-1] if len(r) >= 2 else []
        seen = {self.start, self.goal}
        for i in inner:
            if not 0 <= i < self.n:
                return f"station {i} does not exist"
            if i in seen:
                return f"station {i} appears twice"
            if i in self.excluded:
                return f"station {i} is excluded"
            if i in self.visited:
                return f"station {i} was already visited"
            seen.add(i)
        t = self.route_time(r)
        if not t <= self.budget:
            return f"route time {t:.6g} s exceeds the budget {self.budget:.6g} s"
        return None

    def shortest_path(self) -> tuple[list[int], float]:
        """Fastest start -> goal route through allowed stations and its time [s].

        Usually the direct leg; shorter when travel times break the triangle
        inequality.  Time ``inf`` if the goal cannot be reached.
        """
        if self.start == self.goal:
            return [self.start, self.goal], 0.0
        allowed = np.ones(self.n, bool)
        for i in self.excluded | self.visited:
            allowed[i] = False
        allowed[[self.start, self.goal]] = True
        dist = np.full(self.n, np.inf)
        prev = np.full(self.n, -1)
        dist[self.start] = 0.0
        done = np.zeros(self.n, bool)
        tt = self.travel_time
        for _ in range(self.n):
            cand = np.where(~done & allowed, dist, np.inf)
            u = int(np.argmin(cand))
            if not np.isfinite(cand[u]):
                break
            done[u] = True
            if u == self.goal:
                break
            nd = dist[u] + tt[u]
            upd = allowed & ~done & (nd < dist)
            dist[upd] = nd[upd]
            prev[upd] = u
        if not np.isfinite(dist[self.goal]):
            return [self.start, self.goal], math.inf
        path = [self.goal]
        while path[-1] != self.start:
            path.append(int(prev[path[-1]]))
        path.reverse()
        # the direct leg wins ties (fewer stations used up by the base route)
        direct = float(tt[self.start, self.goal])
        if direct <= dist[self.goal]:
            return [self.start, self.goal], direct
        return path, float(self.route_time(path))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        tt = self.travel_time
        return {
            "positions": self.positions.tolist(),
            "values": self.values.tolist(),
            "travel_time": [[None if not math.isfinite(x) else x for x in row] for row in tt.tolist()],
            "start": self.start,
            "goal": self.goal,
            "budget": self.budget,
            "excluded": sorted(self.excluded),
            "visited": sorted(self.visited),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RouteProblem:
        """Inverse of :meth:`to_dict` (``null`` travel time = impossible leg)."""
        tt = np.array([[np.inf if x is None else x for x in row] for row in d["travel_time"]],
                      dtype=float)
        return cls(np.asarray(d["positions"], float), np.asarray(d["values"], float), tt,
                   int(d["start"]), int(d["goal"]), float(d["budget"]),
                   frozenset(d.get("excluded", ())), frozenset(d.get("visited", ())))


@dataclass
class RouteResult:
    """Outcome of a route planner.

    Attributes
    ----------
    route : list of int
        Station indices from start to goal (empty when infeasible).
    value : float
        Collected value ``rho_R``.
    time : float
        Route time ``T_R`` [s]; for an infeasible problem the minimum time
        the goal needs.
    cost : float
        ``C_R`` (see the module docstring).
    feasible : bool
        Whether ``route`` satisfies every constraint.
    history : list of float
        Best ``C_R`` after every generation (DE methods).
    n_evaluations : int
        Route evaluations (decodes).
    wall_time : float
        Seconds spent planning.
    method : str
        Planner name.
    bound : float or None
        Proven upper bound of the value (``exact``), else ``None``.
    gap : float or None
        ``(bound - value) / bound`` (``exact``), else ``None``.
    message : str
        Human-readable status.
    population : ndarray (pop, m) or None
        Final DE keys, for warm starts; columns follow ``population_stations``.
    population_stations : list of int
        Station index of every population column.
    """

    route: list[int]
    value: float
    time: float
    cost: float
    feasible: bool
    history: list[float] = field(default_factory=list)
    n_evaluations: int = 0
    wall_time: float = 0.0
    method: str = ""
    bound: float | None = None
    gap: float | None = None
    message: str = ""
    population: FloatArray | None = None
    population_stations: list[int] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        def num(x: float | None) -> float | None:
            return None if x is None or not math.isfinite(x) else float(x)

        return {
            "route": [int(i) for i in self.route],
            "value": float(self.value),
            "time": num(self.time),
            "cost": num(self.cost),
            "feasible": bool(self.feasible),
            "history": [float(h) for h in self.history],
            "n_evaluations": int(self.n_evaluations),
            "wall_time": float(self.wall_time),
            "method": self.method,
            "bound": num(self.bound),
            "gap": num(self.gap),
            "message": self.message,
            "population": None if self.population is None else np.asarray(self.population).tolist(),
            "population_stations": [int(i) for i in self.population_stations],
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RouteResult:
        """Inverse of :meth:`to_dict`."""
        pop = d.get("population")
        return cls(
            route=[int(i) for i in d["route"]],
            value=float(d["value"]),
            time=math.inf if d.get("time") is None else float(d["time"]),
            cost=math.inf if d.get("cost") is None else float(d["cost"]),
            feasible=bool(d["feasible"]),
            history=[float(h) for h in d.get("history", [])],
            n_evaluations=int(d.get("n_evaluations", 0)),
            wall_time=float(d.get("wall_time", 0.0)),
            method=str(d.get("method", "")),
            bound=None if d.get("bound") is None else float(d["bound"]),
            gap=None if d.get("gap") is None else float(d["gap"]),
            message=str(d.get("message", "")),
            population=None if pop is None else np.asarray(pop, dtype=float),
            population_stations=[int(i) for i in d.get("population_stations", [])],
        )
