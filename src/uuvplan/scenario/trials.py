"""Monte Carlo trials: the network's topology transformed by Gaussian noise (paper Table II)."""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from uuvplan.env.bathymetry import DepthLimit
from uuvplan.env.landmask import LandMask
from uuvplan.env.stations import SensorNetwork
from uuvplan.env.world import World
from uuvplan.errors import ScenarioError
from uuvplan.scenario.build import build_world
from uuvplan.scenario.schema import Scenario

log = logging.getLogger(__name__)


def _perturb_anchors(
    rng: np.random.Generator, anchors: np.ndarray, land: LandMask, sigma: float, sigma_z: float,
    depth: float, tries: int = 100, depth_limit: DepthLimit | None = None,
) -> np.ndarray:
    out = anchors.copy()
    todo = np.arange(anchors.shape[0])
    # A moved station stays in its own body of water (a jump across a spit into a lagoon
    # would make it unreachable).
    labels, n_bodies = land.water_bodies()
    r0, c0, in0 = land.cell_index(anchors[:, 0], anchors[:, 1])
    home = np.where(in0, labels[r0, c0], 0)
    for _ in range(tries):
        if todo.size == 0:
            break
        cand = anchors[todo] + rng.normal(0.0, 1.0, (todo.size, 3)) * [sigma, sigma, sigma_z]
        cand[:, 2] = np.clip(cand[:, 2], 0.0, depth)
        if depth_limit is not None:  # a moved station stays above the seabed less the clearance
            cand[:, 2] = np.minimum(cand[:, 2], depth_limit(cand[:, 0], cand[:, 1]))
        ok = land.is_water(cand[:, 0], cand[:, 1])
        if n_bodies > 1:
            r, c, _ = land.cell_index(cand[:, 0], cand[:, 1])
            ok &= (labels[r, c] == home[todo]) | (home[todo] == 0)
        out[todo[ok]] = cand[ok]
        todo = todo[~ok]
    if todo.size:
        log.info("perturb_network: %d station(s) kept in place (no water nearby)", todo.size)
    return out


def perturb_network(
    target: Scenario | World, rng: np.random.Generator, sigma: float, sigma_z: float | None = None
) -> Scenario | World:
    """The network's topology transformed by Gaussian noise (paper Table II trials).

    Every station is moved by ``N(0, sigma^2)`` [m] in x and y and
    ``N(0, sigma_z^2)`` in depth (default ``sigma * depth / max(width, height)``,
    so the shape of the volume is kept), re-drawn until it lies in water, in the
    same body of water as before; with
    bathymetry a moved station is raised to the depth limit where it lands.

    For a :class:`Scenario` the result is a scenario with explicit stations
    ``[x, y, z, value, bound]`` (serialisable: a trial is a file); for a
    :class:`World` it is a world with the moved network (drift re-simulated
    with ``rng``; current, land and obstacles unchanged).
    """
    if not sigma >= 0:
        raise ScenarioError(f"sigma: must be >= 0 m, got {sigma}")
    if isinstance(target, Scenario):
        world = build_world(target)
        depth = target.area.depth
    else:
        world = target
        depth = world.depth_max
    net = world.network
    x0, y0, x1, y1 = world.bounds
    sz = sigma * depth / max(x1 - x0, y1 - y0) if sigma_z is None else sigma_z
    anchors = _perturb_anchors(rng, net.anchors, world.land, sigma, sz, depth, depth_limit=world.depth_limit)
    if isinstance(target, Scenario):
        rows = [[*map(float, anchors[i]), float(net.values[i]), float(net.bounds[i])] for i in range(net.n)]
        return target.replace(network={"stations": rows, "n_stations": net.n})
    new_net = SensorNetwork.from_anchors(
        rng, anchors, net.values, net.bounds, land=world.land, start=net.start, goal=net.goal,
        current=world.current, horizon=net.horizon,
        dt=float(net.times[1] - net.times[0]) if net.times.size > 1 else 60.0,
        mooring_time=net.mooring_time, mean_lifetime=net.mean_lifetime, sonar_sigma=net.sonar_sigma,
    )
    return dataclasses.replace(world, network=new_net)
