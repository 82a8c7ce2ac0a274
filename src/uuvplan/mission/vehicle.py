"""What the mission loop takes from a scenario: the world, the vehicle, the
budget and the random streams."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from uuvplan.mission.options import MissionOptions
from uuvplan.path import VehicleLimits


@dataclass(frozen=True)
class VehicleSpec:
    """Through-water speed [m/s] and kinematic limits (every flown segment is judged by them)."""

    speed: float
    limits: VehicleLimits


@dataclass(frozen=True)
class MissionSetup:
    """Everything a :class:`~uuvplan.mission.loop.Mission` derives from its scenario and seed."""

    world: Any
    vehicle: VehicleSpec
    seed: int | None
    #: ``{"entropy", "spawn_key"}`` of a root SeedSequence (``seed`` is then None), else None.
    seed_sequence: dict[str, Any] | None
    global_seeds: np.random.SeedSequence
    local_seeds: np.random.SeedSequence
    unflown_seeds: np.random.SeedSequence
    budget: float
    reserve: float
    capture_radius: float


def scenario_budget(scenario: Any) -> float:
    """Battery / mission time ``T_M`` [s] of a scenario."""
    return float(scenario.mission.time_budget)


def mission_setup(scenario: Any, seed: int | np.random.SeedSequence | None, world: Any = None) -> MissionSetup:
    """Build the world (unless given) and split the seed into independent streams.

    The root ``SeedSequence`` spawns four children: the world (when it is
    built here), the base layer, the inner layer's flown plans and its plans
    that are never flown (previews, departure tests, way-home estimates); each
    plan then spawns its own child, so results do not depend on how many random
    numbers an earlier plan drew in another layer, and a flown plan's seed does
    not depend on how many unflown plans were made before it.
    """
    if isinstance(seed, np.random.SeedSequence):
        # A copy: spawning from the caller's object would advance its child counter, so
        # the same SeedSequence passed twice would give two different missions.
        root = np.random.SeedSequence(seed.entropy, spawn_key=seed.spawn_key, pool_size=seed.pool_size)
        seed_value: int | None = None
        entropy = seed.entropy
        seed_record: dict[str, Any] | None = (
            {"entropy": int(entropy), "spawn_key": [int(k) for k in seed.spawn_key]}
            if isinstance(entropy, (int, np.integer)) and seed.pool_size == 4 else None)  # else not rebuildable
    else:
        seed_record = None
        seed_value = int(scenario.seed) if seed is None else int(seed)
        root = np.random.SeedSequence(seed_value)
    # Child 0 is the world: uuvplan.scenario.world_rng(seed) gives the same stream, so
    # `uuvplan scenario show` draws the world that `uuvplan mission` flies.
    # spawn(4) begins with the same three children as spawn(3) did before the fourth existed.
    world_seq, global_seq, local_seq, unflown_seq = root.spawn(4)
    if world is None:
        from uuvplan.scenario import build_world

        world = build_world(scenario, np.random.default_rng(world_seq))
    from uuvplan.vehicle.envelope import planned_vehicle

    v = planned_vehicle(scenario.vehicle)  # vehicle.model = "remus100": the model's envelope
    limits = VehicleLimits(surge_max=v.surge_max, sway_max=v.sway_max, yaw_rate_max=v.yaw_rate_max_rad,
                           body_frame=v.body_frame, pitch_max=v.pitch_max_rad)
    return MissionSetup(
        world=world,
        vehicle=VehicleSpec(speed=float(v.speed), limits=limits),
        seed=seed_value,
        seed_sequence=seed_record,
        global_seeds=global_seq,
        local_seeds=local_seq,
        unflown_seeds=unflown_seq,
        budget=scenario_budget(scenario),
        reserve=float(scenario.mission.reserve),
        capture_radius=float(scenario.mission.capture_radius),
    )


def options_from_scenario(scenario: Any, **overrides: Any) -> MissionOptions:
    """Mission options from the scenario's ``[planner]`` table, with overrides (e.g. from the CLI)."""
    p = scenario.planner
    base = {
        "global_method": p.global_method,
        "local_method": p.local_method,
        "global_params": dict(p.global_params),
        "local_params": dict(p.local_params),
    }
    for key in ("leg_time_estimate", "concurrent", "charge_compute_time", "exact_reference"):
        if hasattr(p, key):
            base[key] = getattr(p, key)
    base.update(overrides)
    return MissionOptions(**base)
