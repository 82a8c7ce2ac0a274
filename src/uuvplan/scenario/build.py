"""Building the world of a scenario: land, current, network, obstacles (same seed, same world).

:func:`build_world` splits its random stream into independent children for
the coast (k-means of a chart), the current, the network and the obstacles,
so changing one section (say, the obstacle count) leaves the others as they
were.  The current is built by its registered source
(:mod:`uuvplan.scenario.sources`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uuvplan.env.bathymetry import DepthLimit, FlatSeabed, Seabed, ShelfSeabed, load_seabed
from uuvplan.env.currents import CurrentField, CurrentSum
from uuvplan.env.gridded import GriddedCurrent
from uuvplan.env.landmask import LandMask
from uuvplan.env.obstacles import (
    NO_OBSTACLES,
    MovingObstacles,
    ObstacleField,
    UncertainStaticObstacles,
    water_points,
)
from uuvplan.env.stations import SensorNetwork
from uuvplan.env.world import World
from uuvplan.errors import DataFormatError, ScenarioError
from uuvplan.scenario._checks import check, warn
from uuvplan.scenario.schema import CHART_SUFFIXES, COAST_FILE_SUFFIX, OPEN_SEA, Scenario, horizon
from uuvplan.scenario.sources import current_source


def build_land(s: Scenario, rng: np.random.Generator) -> tuple[LandMask, Any]:
    """The land mask and geographic anchor of ``s`` (``rng`` only for k-means charts)."""
    from uuvplan.geo import GeoAnchor

    c = s.coast
    anchor = None if c.anchor_lon is None else GeoAnchor(c.anchor_lon, c.anchor_lat)  # type: ignore[arg-type]
    src = c.source
    if src == OPEN_SEA:
        return LandMask.all_water(s.area.bounds, s.area.shape), anchor
    if src.lower().endswith(CHART_SUFFIXES):
        from uuvplan.env.chart import landmask_from_chart

        if not Path(src).is_file():
            raise ScenarioError(f"coast.source: chart image {src} not found")
        land = landmask_from_chart(src, s.area.bounds, rng, shape=s.area.shape, k=c.kmeans_clusters)
        return land, anchor
    from uuvplan.env import coastline

    names = list(coastline.available_coasts())
    if src.lower().endswith(COAST_FILE_SUFFIX):
        # a coast file made by `uuvplan coast extract` (README, docs/coast.md)
        if not Path(src).is_file():
            raise ScenarioError(f"coast.source: coast file {src} not found; make one with "
                                "'uuvplan coast extract' or give a shipped coast name")
    elif src not in names:
        raise ScenarioError(
            f"coast.source: unknown coast {src!r}; choose one of {', '.join(['open', *names])}, "
            "a coast .json file (uuvplan coast extract) or a chart image path"
        )
    try:
        coast = coastline.load_coast(src, shape=s.area.shape)
    except DataFormatError as exc:  # a malformed coast file: name the key that led to it
        raise ScenarioError(f"coast.source: {exc}") from None
    width, height = coast.size
    for key, have, want in (("width", s.area.width, width), ("height", s.area.height, height)):
        if abs(have - want) > 1.0:
            raise ScenarioError(
                f"area.{key}: coast {src!r} is {want:g} m; set area.{key} = {want:g} or use coast 'open'"
            )
    return coast.mask, anchor if anchor is not None else coast.anchor


def check_land(s: Scenario, land: LandMask) -> None:
    """Check that explicit stations lie in water on ``land`` (raises :class:`ScenarioError`)."""
    if not s.network.stations:
        return
    xy = np.array([row[:2] for row in s.network.stations], dtype=float)
    bad = np.flatnonzero(~land.is_water(xy[:, 0], xy[:, 1]))
    if bad.size:
        i = int(bad[0])
        raise ScenarioError(
            f"network.stations[{i}]: station {i + 1} at ({xy[i, 0]:g}, {xy[i, 1]:g}) m is on land; "
            "move it into water"
        )


def water_bodies(land: LandMask) -> tuple[np.ndarray, int]:
    """Label every water cell of ``land`` with its body of water (0 on land) and count them
    (:meth:`LandMask.water_bodies`, 4-connectivity: the water the planners can cross)."""
    return land.water_bodies()


def check_reachable(s: Scenario, land: LandMask, xy: np.ndarray | None = None) -> None:
    """Check that explicit stations can be reached by water from the start station.

    The goal in another body of water than the start (a lagoon, the far side of a
    chart's land bridge) can never be reached: a :class:`ScenarioError` naming
    ``network.goal``.  Another station cut off from the start can never be visited:
    a one-line warning naming it; so is a goal farther than the battery reaches in
    still water (:func:`warn_goal_beyond_budget`).  ``xy`` (``(n, 2)`` [m]) gives the
    stations of a random network (``world.network.anchors``); None: the explicit
    stations of ``s``, if any.
    """
    if xy is None:
        if not s.network.stations:
            return
        xy = np.array([row[:2] for row in s.network.stations], dtype=float)
    xy = np.asarray(xy, dtype=float)[:, :2]
    warn_goal_beyond_budget(s, xy[s.start_index], xy[s.goal_index])
    if land.open_sea:
        return  # one body of water: nothing to label
    row, col, inside = land.cell_index(xy[:, 0], xy[:, 1])
    labels, n = water_bodies(land)
    if n <= 1 or not inside.all():
        return  # one body of water (or a station check_land refuses anyway)
    body = labels[row, col]
    start, goal = s.start_index, s.goal_index
    if body[start] == 0 or body[goal] == 0:
        return  # on land: check_land says so
    if body[goal] != body[start]:
        raise ScenarioError(
            f"network.goal: station {goal + 1} at ({xy[goal, 0]:g}, {xy[goal, 1]:g}) m lies in water "
            f"that no water route joins to the start station {start + 1} at ({xy[start, 0]:g}, "
            f"{xy[start, 1]:g}) m; move one of them, or choose another goal"
        )
    cut = [i for i in np.flatnonzero(body != body[start]) if body[i] != 0]
    if cut:
        i = int(cut[0])
        more = f" (and {len(cut) - 1} more)" if len(cut) > 1 else ""
        warn(f"network.stations[{i}]", f"station {i + 1} at ({xy[i, 0]:g}, {xy[i, 1]:g}) m lies in water "
             f"that no water route joins to the start station{more}; it can never be visited")


def warn_goal_beyond_budget(s: Scenario, start_xy: np.ndarray, goal_xy: np.ndarray) -> None:
    """Warn when the straight line from start to goal takes longer than the whole battery
    time ``mission.time_budget`` in still water.

    In still water the fastest ground speed is ``min(vehicle.speed, vehicle.surge_max)``
    (docs/path.md) and no water route is shorter than the straight line, so such a mission
    runs out of battery unless the current carries the vehicle: a warning, not an error.
    """
    d = float(np.hypot(*(np.asarray(goal_xy, dtype=float) - np.asarray(start_xy, dtype=float))))
    v = min(s.vehicle.speed, s.vehicle.surge_max)
    need = d / v
    if need > s.mission.time_budget:
        warn("mission.time_budget",
             f"{s.mission.time_budget:g} s is less than the {need:.0f} s the straight {d:.0f} m from the start "
             f"to the goal (station {s.network.goal}) take at {v:g} m/s in still water; unless the current "
             "carries the vehicle the battery runs out: raise mission.time_budget or move the goal")


def build_current(s: Scenario, rng: np.random.Generator, anchor: Any = None) -> CurrentField:
    """The true current field of ``s`` (``anchor`` geo-references a NetCDF file)."""
    return current_source(s.current.kind).build(s.current.active, s, rng, anchor)


def _current_land(current: CurrentField) -> LandMask | None:
    """The land a gridded current marks (NaN in the data), also inside a sum with a background."""
    if isinstance(current, GriddedCurrent):
        return current.land_mask()
    if isinstance(current, CurrentSum):
        for member in current.fields:
            if isinstance(member, GriddedCurrent):
                return member.land_mask()
    return None


def _with_current_land(land: LandMask, current: CurrentField) -> LandMask:
    """``land`` plus the cells a gridded current marks as land (NaN in the data)."""
    current_land = _current_land(current)
    if current_land is None:
        return land
    ny, nx = land.shape
    x0, y0, x1, y1 = land.bounds
    xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
    ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
    gx, gy = np.meshgrid(xs, ys)
    return LandMask(land.water & current_land.is_water(gx, gy), land.bounds)


def build_seabed(s: Scenario, land: LandMask, anchor: Any = None) -> Seabed | None:
    """The seabed of ``s`` (None for ``bathymetry.kind = "none"``); ``land`` shapes the shelf."""
    b = s.bathymetry
    if b.kind == "flat":
        return FlatSeabed(b.flat.depth)
    if b.kind == "shelf":
        return ShelfSeabed(land, b.shelf.shore_depth, b.shelf.max_depth, b.shelf.shelf_width)
    if b.kind == "netcdf":
        try:
            return load_seabed(b.netcdf.file, bounds=s.area.bounds, anchor=anchor, land=land)
        except DataFormatError as exc:  # the file's own message, with the key that named the file
            raise ScenarioError(f"bathymetry.netcdf.file: {exc}") from None
    return None


def depth_limit_of(s: Scenario, seabed: Seabed | None) -> DepthLimit | None:
    """``seabed - clearance`` of ``s`` as a :class:`DepthLimit` (None without a seabed)."""
    return None if seabed is None else DepthLimit(seabed, s.bathymetry.clearance)


#: Points on a drifting station's excursion circle at which its depth limit is also taken.
_RING = 8


def station_depth_limits(anchors: np.ndarray, bounds: np.ndarray, limit: DepthLimit, land: LandMask) -> np.ndarray:
    """The depth limit [m] over each station's reach: the least of the limit at the anchor
    and at :data:`_RING` points of its excursion circle (inside the area), so a drifting
    sensor stays above ``seabed - clearance`` wherever its mooring lets it drift."""
    x0, y0, x1, y1 = land.bounds
    ang = 2 * np.pi * np.arange(_RING) / _RING
    rx = np.clip(anchors[:, :1] + bounds[:, None] * np.cos(ang), x0, x1)
    ry = np.clip(anchors[:, 1:2] + bounds[:, None] * np.sin(ang), y0, y1)
    at_anchor = limit(anchors[:, 0], anchors[:, 1])
    return np.minimum(at_anchor, limit(rx, ry).min(axis=1))


def _check_station_depths(s: Scenario, anchors: np.ndarray, limit: DepthLimit) -> None:
    """Explicit stations must lie above ``seabed - clearance`` at their anchor."""
    allowed = limit(anchors[:, 0], anchors[:, 1])
    bad = np.flatnonzero(anchors[:, 2] > allowed + 1e-9)
    if bad.size:
        i = int(bad[0])
        seabed = float(limit.seabed.depth_at(anchors[i, 0], anchors[i, 1]))
        raise ScenarioError(
            f"network.stations[{i}]: station {i + 1} at depth {anchors[i, 2]:g} m is below the seabed less the "
            f"clearance at ({anchors[i, 0]:g}, {anchors[i, 1]:g}) m: allowed 0..{float(allowed[i]):.4g} m "
            f"(seabed {seabed:.4g} m, bathymetry.clearance {limit.clearance:g} m); raise the station"
        )


#: Room [m] kept between the start or goal and the largest extent of a static no-go zone.
ZONE_ROOM = 100.0


def build_obstacles(
    s: Scenario, rng: np.random.Generator, land: LandMask, current: CurrentField,
    keep_clear: Any = None,
) -> tuple[ObstacleField, ObstacleField]:
    """The (static, moving) obstacle fields of ``s``.

    ``keep_clear`` (points ``(k, >=2)`` [m], the start and the goal): a static
    no-go zone whose largest extent (:attr:`UncertainStaticObstacles.max_radius`)
    comes within :data:`ZONE_ROOM` of one of them is moved elsewhere in the water
    (drawn from a stream of its own, so that the other zones, and every world without
    such a zone, stay as they were): a mission that starts or ends inside a no-go
    zone has no safe plan at all.
    """
    o = s.obstacles
    span = horizon(s)
    r_static, r_moving = rng.spawn(2)
    static: ObstacleField = NO_OBSTACLES
    moving: ObstacleField = NO_OBSTACLES
    if o.static_count:
        zones = UncertainStaticObstacles.random(
            r_static, land, o.static_count,
            mean_radius=(o.static_radius_min, o.static_radius_max), sigma=o.static_sigma,
            time_scale=o.static_time_scale,
        )
        static = zones if keep_clear is None else _zones_clear_of(zones, np.asarray(keep_clear, dtype=float),
                                                                  land, r_static)
    if o.moving_count:
        moving = MovingObstacles.random(
            r_moving, land, o.moving_count,
            radius=(o.moving_radius_min, o.moving_radius_max), current=current, horizon=span,
            dt=o.moving_dt, speed_sigma=o.moving_speed_sigma, time_scale=o.moving_time_scale,
            current_uncertainty=o.current_uncertainty, confidence=o.confidence,
        )
    return static, moving


def build_network(
    s: Scenario, rng: np.random.Generator, land: LandMask, current: CurrentField | None,
    depth_limit: DepthLimit | None = None,
) -> SensorNetwork:
    """The sensor network of ``s`` (explicit stations or random, eq. 2-4).

    With a ``depth_limit`` (bathymetry), explicit stations deeper than it at their
    anchor are an error naming the station, and random stations, drawn
    ``z ~ U(0, area.depth)`` as without bathymetry, are scaled to
    ``z * limit / area.depth``, so ``z ~ U(0, limit)`` with ``limit`` the least
    depth limit over the station's reach (:func:`station_depth_limits`).
    """
    n = s.network
    common = dict(
        land=land, start=s.start_index, goal=s.goal_index, current=current, horizon=horizon(s),
        dt=n.drift_dt, mooring_time=n.mooring_time, mean_lifetime=n.mean_lifetime,
        sonar_sigma=n.sonar_sigma,
    )
    if n.stations:
        check_land(s, land)
        rows = np.array([[*list(r[:4]), r[4] if len(r) == 5 else np.nan] for r in n.stations])
        anchors, values, bounds = rows[:, :3], rows[:, 3].copy(), rows[:, 4].copy()
        if depth_limit is not None:
            _check_station_depths(s, anchors, depth_limit)
        missing = np.isnan(bounds)
        if missing.any():
            # Rows without a bound: drifting ones chosen like the random network's.
            others = [i for i in np.flatnonzero(missing) if i not in (s.start_index, s.goal_index)]
            k = round(n.drifting_fraction * len(others))
            pick = (rng.choice(np.asarray(others, dtype=int), size=k, replace=False) if k
                    else np.zeros(0, dtype=int))
            draws = np.abs(rng.normal(0.0, n.bound_sigma, rows.shape[0]))
            bounds[missing] = 0.0
            bounds[pick] = np.maximum(draws[pick], 1e-6)
        return SensorNetwork.from_anchors(rng, anchors, values, bounds, **common)  # type: ignore[arg-type]
    net = SensorNetwork.random(
        rng, n_stations=n.n_stations, depth_max=s.area.depth, drifting_fraction=n.drifting_fraction,
        bound_sigma=n.bound_sigma, value_range=(n.value_min, n.value_max), **common,  # type: ignore[arg-type]
    )
    if depth_limit is None:
        return net
    anchors = np.array(net.anchors, dtype=float)
    reach = station_depth_limits(anchors, np.asarray(net.bounds, dtype=float), depth_limit, land)
    anchors[:, 2] = np.clip(anchors[:, 2] / s.area.depth, 0.0, 1.0) * reach
    return dataclasses.replace(net, anchors=anchors)


def _zones_clear_of(zones: UncertainStaticObstacles, points: NDArray[np.float64], land: LandMask,
                    rng: np.random.Generator) -> UncertainStaticObstacles:
    """``zones`` with every zone that reaches within :data:`ZONE_ROOM` of ``points`` moved."""
    reach = zones.max_radius + ZONE_ROOM
    x, y = zones.x.copy(), zones.y.copy()

    def blocks(i: int) -> bool:
        return bool(np.any(np.hypot(points[:, 0] - x[i], points[:, 1] - y[i]) < reach[i]))

    bad = [i for i in range(x.size) if blocks(i)]
    if not bad:
        return zones
    redraw = rng.spawn(1)[0]  # a stream of its own: what was drawn stays
    for i in bad:
        for _ in range(200):
            x[i], y[i] = water_points(redraw, land, 1)[0]
            if not blocks(i):
                break
        else:
            warn("obstacles", f"static zone {i + 1} could not be moved off the start and goal "
                 "(little water): the mission may start or end inside it")
    return dataclasses.replace(zones, x=x, y=y)


def world_rng(seed: int) -> np.random.Generator:
    """The world's random stream for ``seed``: child 0 of ``SeedSequence(seed)``, the
    stream :func:`uuvplan.mission.run_mission` builds its world from (its children 1
    and 2 drive the two planning layers), so every command shows the same world."""
    return np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(1)[0])


def build_world(s: Scenario, rng: np.random.Generator | None = None) -> World:
    """The world of scenario ``s`` (the truth).

    ``rng`` defaults to :func:`world_rng` of ``s.seed`` (the mission's world).  It is split into
    independent streams for the coast, the current, the network and the
    obstacles, so e.g. adding an obstacle leaves the stations where they were.
    Same seed, same world.
    """
    if rng is None:
        rng = world_rng(s.seed)
    r_coast, r_current, r_network, r_obstacles = rng.spawn(4)
    land, anchor = build_land(s, r_coast)
    current = build_current(s, r_current, anchor)
    land = _with_current_land(land, current)
    if s.network.stations and _current_land(current) is not None:
        # The file's check saw the coast only; the current's land (NaN cells) may cut the water.
        check_reachable(s, land)
    check(land.water_fraction >= 0.01, "coast.source",
          f"only {100 * land.water_fraction:.2g} % of the area is water (with the current's land); "
          "stations and obstacles need water: choose another coast, chart or area")
    # The seabed draws no random numbers: kind "none" leaves every stream as it was.
    seabed = build_seabed(s, land, anchor)
    network = build_network(s, r_network, land, current, depth_limit_of(s, seabed))
    ends = np.asarray(network.anchors, dtype=float)[[network.start, network.goal], :2]
    static, moving = build_obstacles(s, r_obstacles, land, current, keep_clear=ends)
    return World(
        network=network, current=current, land=land, static_obstacles=static,
        moving_obstacles=moving, anchor=anchor, depth_max=s.area.depth,
        sonar_range=s.vehicle.sonar_range, current_knowledge=s.vehicle.current_knowledge,
        name=s.name, metadata={"coast": s.coast.source, "seed": s.seed},
        seabed=seabed, clearance=s.bathymetry.clearance if seabed is not None else 0.0,
    )
