"""Rebuild the world of a saved mission from its trace alone.

A :class:`~uuvplan.mission.result.MissionResult` records the scenario whose
world was flown (``scenario``: the text of its TOML file, with absolute file
paths) and the root ``seed`` (or, for an experiment's run, its root ``seed_sequence``);
the world is child 0 of ``SeedSequence(seed)``
(:func:`uuvplan.scenario.world_rng`), so the same world is built again, bit for
bit, on a machine that has the scenario's files.  Exports use it for the depth
limit of the seabed; checks use it to re-fly a trace against the truth, and
:func:`world_of` refuses a trace that crosses land in its own world unrecorded
(:func:`check_against_world`).
"""

from __future__ import annotations

from typing import Any

from uuvplan.errors import DataFormatError, UuvplanError
from uuvplan.mission.result import MissionResult

#: The fix named when a trace cannot be rebuilt.
FIX = "run the mission again with `uuvplan mission` (it records the scenario and the seed)"


def scenario_text(scenario: Any) -> str:
    """``scenario`` as the text of a TOML file (:func:`uuvplan.scenario.write_scenario`'s)."""
    import tomli_w

    return tomli_w.dumps(scenario.to_dict())


def scenario_of(result: MissionResult) -> Any:
    """The :class:`~uuvplan.scenario.Scenario` recorded in ``result``.

    Raises
    ------
    DataFormatError
        When the trace records no scenario (a mission flown in a given world, or a
        trace of an older version) or the recorded one does not validate.
    """
    import tomllib

    from uuvplan.scenario import Scenario

    if result.scenario is None:
        raise DataFormatError(f"the mission trace records no scenario (flown in a given world or "
                              f"written by an older version); {FIX}")
    try:
        return Scenario.from_dict(tomllib.loads(result.scenario))
    except tomllib.TOMLDecodeError as exc:
        raise DataFormatError(f"the mission trace's scenario is not TOML: {exc}") from None
    except UuvplanError as exc:
        raise DataFormatError(f"the mission trace's scenario does not load: {exc}") from None


def root_seed(result: MissionResult) -> Any:
    """The mission's root ``numpy.random.SeedSequence`` (from ``seed``, or from ``seed_sequence``
    for an experiment's run), or ``None`` when the trace records neither."""
    import numpy as np

    if result.seed is not None:
        return np.random.SeedSequence(int(result.seed))
    if result.seed_sequence is not None:
        return np.random.SeedSequence(int(result.seed_sequence["entropy"]),
                                      spawn_key=tuple(int(k) for k in result.seed_sequence["spawn_key"]))
    return None


def world_of(result: MissionResult) -> Any:
    """The world ``result`` was flown in, built again from its scenario and seed.

    Raises
    ------
    DataFormatError
        When the trace records no scenario or no seed, or a file the
        scenario names (chart, NetCDF current or seabed) cannot be read.
    """
    import numpy as np

    from uuvplan.scenario import build_world

    scenario = scenario_of(result)
    root = root_seed(result)
    if root is None:
        raise DataFormatError(f"the mission trace records no seed (written by an older version from a "
                              f"SeedSequence); {FIX}")
    try:
        # child 0 of the root sequence (uuvplan.scenario.world_rng for an integer seed)
        world = build_world(scenario, np.random.default_rng(root.spawn(1)[0]))
    except UuvplanError as exc:
        raise DataFormatError(f"the world of the mission trace cannot be rebuilt: {exc}") from None
    check_against_world(result, world)
    return world


def check_against_world(result: MissionResult, world: Any) -> None:
    """Refuse a trace whose trajectory crosses land in its own world without saying so.

    The flight recorder records every executed segment that is not clear of land as a
    ``land`` collision (with the same test, :meth:`LandMask.segment_is_clear`), so land
    crossed in the rebuilt world with no land contact recorded means the trajectory is not
    the one flown (edited, or another world).

    Raises
    ------
    DataFormatError
        Naming the first such sample and the fix.
    """
    import numpy as np

    traj = np.asarray(result.trajectory, dtype=float)
    if traj.ndim != 2 or traj.shape[0] < 2 or any(c.kind == "land" for c in result.collisions):
        return
    clear = np.asarray(world.land.segment_is_clear(traj[:-1, 1:3], traj[1:, 1:3]), dtype=bool)
    if not clear.all():
        i = int(np.flatnonzero(~clear)[0]) + 1
        x, y = traj[i, 1], traj[i, 2]
        raise DataFormatError(
            f"trajectory[{i}]: the track to ({x:.0f}, {y:.0f}) m crosses land in the mission's own world, "
            f"but the trace records no land contact{' and says success' if result.success else ''}: "
            f"the trajectory is not the one flown (edited or damaged); {FIX}")


def depth_limit_of(result: MissionResult) -> Any:
    """The depth limit (:class:`~uuvplan.env.bathymetry.DepthLimit`) the mission kept to, or
    ``None`` when it had no bathymetry; rebuilt with :func:`world_of` (a DataFormatError when
    the trace has a seabed that cannot be rebuilt: exports must not go out unchecked)."""
    if result.bathymetry is None:
        return None
    return world_of(result).depth_limit
