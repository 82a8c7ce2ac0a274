"""Type and range checks of the planners' parameter tables (``[planner.*_params]``).

A table is flat: the keys of the chosen planner's parameter dataclass and,
flattened, those of its DE engine (:func:`uuvplan.registry.params_keys`).
Every key is checked against the type its dataclass field declares (a boolean
is ``true``/``false``, never ``0`` or ``"no"``; an integer is never ``5.0`` or
``1e20``; a number is finite) and every numeric key against its closed range
in :data:`PLANNER_RANGES`, before the dataclass is built: the planners
themselves would take ``lp_rounds = 5.0`` and fail in the middle of a mission.
:func:`uuvplan.registry.parse_params` calls :func:`check_planner_table`, so a
scenario file, the CLI and :class:`~uuvplan.mission.MissionOptions` share it.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import types
import typing
from collections.abc import Callable
from typing import Any

from uuvplan.errors import ScenarioError

#: Planner-table keys with their kind and closed range (a run outside cannot be meaningful or
#: would not fit in memory: e.g. a population of 1e9, a sample spacing of 1 um).  Every numeric
#: field of every registered planner's table has an entry (a test keeps it so).
PLANNER_RANGES: dict[str, tuple[str, float, float]] = {
    "pop_size": ("int", 4, 5_000),
    "max_generations": ("int", 1, 100_000),
    "stall_generations": ("int", 1, 100_000),
    "scale": ("float", 1e-6, 2.0),
    "crossover": ("float", 0.0, 1.0),
    "tol": ("float", 0.0, 1e6),
    "time_limit": ("float", 1e-3, 1e6),
    "mip_rel_gap": ("float", 0.0, 1.0),
    "lp_rounds": ("int", 0, 100_000),
    "node_rounds": ("int", 0, 100_000),
    "n_ctrl": ("int", 1, 64),
    "sample_spacing": ("float", 1.0, 1e5),
    "half_width": ("float", 1.0, 1e6),
    "along_margin": ("float", 0.0, 1e6),
    "final_spacing": ("float", 1.0, 1e4),
    "rel_tol": ("float", 0.0, 1.0),
    "window": ("int", 1, 100_000),
    "window_tol": ("float", 0.0, 1.0),
    "window_tol_infeasible": ("float", 0.0, 1.0),
    "arrive_by": ("float", 0.0, 1e9),
    "spacing": ("float", 1.0, 1e5),
    "radius": ("int", 1, 5),
    "n_sub": ("int", 1, 64),
    "starts": ("int", 1, 1_000),
    "large_starts": ("int", 1, 1_000),
    "large_scale": ("float", 0.0, 1.0),
    "kicks": ("int", 0, 1_000_000),
    "stall": ("int", 1, 1_000_000),
    "restart": ("int", 1, 1_000_000),
    "race": ("int", 0, 1_000),
    "race_kicks": ("int", 0, 1_000_000),
    "strength": ("float", 1e-6, 1.0),
    "accept": ("float", 0.0, 0.999),
    "tour_start": ("int", 0, 1_000_000),
    "tour_kicks": ("int", 0, 1_000_000),
    "tour_seg": ("int", 1, 100_000),
    "coarse_starts": ("int", 0, 1_000),
    "large_kicks": ("int", 1, 1_000_000),
    "tour_cover": ("float", 0.0, 1.0),
}
#: Planner-table keys that are nested objects in Python and cannot be set from a file.
PLANNER_OBJECTS = ("de", "weights")


def short(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters (a message stays one line)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _kinds(annotation: Any) -> set[Any]:
    """The plain types an annotation admits: ``int | None`` -> {int, NoneType}."""
    if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
        out: set[Any] = set()
        for arg in typing.get_args(annotation):
            out |= _kinds(arg)
        return out
    origin = typing.get_origin(annotation)
    return {origin if origin is not None else annotation}


def field_kinds(cls: type) -> dict[str, set[Any]]:
    """Each key a flat table of params class ``cls`` takes, with the plain types it admits.

    The class's own fields first, then those of its DE engine (a field ``de`` holding a
    dataclass), as :func:`uuvplan.registry.params_keys` flattens them.
    """
    if not dataclasses.is_dataclass(cls):
        return {}
    hints = typing.get_type_hints(cls)
    out: dict[str, set[Any]] = {}
    nested: list[type] = []
    for f in dataclasses.fields(cls):
        kinds = _kinds(hints[f.name])
        if f.name == "de" and len(kinds) == 1 and dataclasses.is_dataclass(next(iter(kinds))):
            nested.append(next(iter(kinds)))
        else:
            out[f.name] = kinds
    for inner in nested:
        for key, kinds in field_kinds(inner).items():
            out.setdefault(key, kinds)
    return out


def _type_text(kinds: set[Any]) -> str:
    names = []
    for kind, name in ((bool, "a boolean (true or false)"), (int, "an integer"), (float, "a number"),
                       (str, "a string")):
        if kind in kinds and not (kind is int and float in kinds):
            names.append(name)
    return " or ".join(names) or "a " + "/".join(sorted(getattr(k, "__name__", str(k)) for k in kinds))


def check_value(at: str, key: str, value: Any, kinds: set[Any]) -> None:
    """One value against the types its field admits and its :data:`PLANNER_RANGES` range.

    Raises
    ------
    ScenarioError
        ``"<at>: expected an integer, got 5.0"`` and the like, one line naming the field.
    """
    if value is None:
        if type(None) not in kinds:
            raise ScenarioError(f"{at}: expected {_type_text(kinds)}, got None")
        return
    if key in PLANNER_OBJECTS:
        raise ScenarioError(f"{at}: cannot be set in a scenario file; set its keys "
                            "(pop_size, max_generations, ...) directly in the table")
    boolean = isinstance(value, bool) or type(value).__name__ == "bool_"  # numpy's too
    if boolean or bool in kinds:
        if not (bool in kinds and boolean):
            raise ScenarioError(f"{at}: expected {_type_text(kinds)}, got {short(value)}")
        return
    numeric = isinstance(value, numbers.Real)
    if int in kinds and float not in kinds:
        if not isinstance(value, numbers.Integral):
            extra = " (write it without a decimal point or exponent)" if numeric else ""
            raise ScenarioError(f"{at}: expected an integer, got {short(value)}{extra}")
    elif float in kinds:
        if not numeric:
            raise ScenarioError(f"{at}: expected a number, got {short(value)}")
        if not math.isfinite(value):
            raise ScenarioError(f"{at}: must be finite, got {value}")
    elif str in kinds:
        if isinstance(value, str):
            return
        if Callable in kinds and callable(value):
            return
        raise ScenarioError(f"{at}: expected {_type_text(kinds)}, got {short(value)}")
    else:
        return  # a nested object set from Python (weights=CostWeights(...)): its class checks it
    if key in PLANNER_RANGES:
        _, lo, hi = PLANNER_RANGES[key]
        if not lo <= value <= hi:
            raise ScenarioError(f"{at}: must be in {lo:g}..{hi:g}, got {short(value)}")


def check_planner_table(cls: type | None, table: dict[str, Any], where: str) -> None:
    """Check every key of a flat planner table against params class ``cls``.

    Parameters
    ----------
    cls : type or None
        The planner's parameter dataclass (None: a planner without settings; nothing to check).
    table : dict
        The flat table (file or Python values).
    where : str
        Its dotted name in messages, e.g. ``planner.global_params``.

    Keys the class does not take are left to the caller (it lists the keys it does).
    """
    if cls is None:
        return
    kinds = field_kinds(cls)
    for key, value in table.items():
        if key in PLANNER_OBJECTS and not isinstance(value, dict | list | str | int | float | bool):
            continue  # a nested object from Python (de=DEParams(...)): its own class checks it
        if key in kinds or key in PLANNER_OBJECTS:
            check_value(f"{where}.{key}", key, value, kinds.get(key, set()))


def check_file_table(where: str, table: dict[str, Any]) -> None:
    """The planner-independent part for a scenario file: nested objects cannot be set there,
    and a key with a known range is in it whichever planner reads the table."""
    for key, value in table.items():
        at = f"{where}.{key}"
        if key in PLANNER_OBJECTS:
            raise ScenarioError(f"{at}: cannot be set in a scenario file; set its keys "
                                "(pop_size, max_generations, ...) directly in the table")
        if key not in PLANNER_RANGES or value is None:
            continue
        kind = PLANNER_RANGES[key][0]
        check_value(at, key, value, {int} if kind == "int" else {float, int})
