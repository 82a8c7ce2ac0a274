"""Shared checks of the scenario schema: typed coercion, ranges from field metadata, messages.

Every section field carries its unit, its meaning and its range as
``dataclasses.field`` metadata (:func:`setting`); :func:`check_ranges` turns
those ranges into the one-line errors of :class:`~uuvplan.errors.ScenarioError`,
so the range of a key is written once.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
import warnings
from typing import Any

from uuvplan.errors import ScenarioError, UuvplanWarning

#: Largest integer a scenario may hold (TOML integers are 64-bit).
MAX_INT = 2**63 - 1


def meta(
    *, unit: str = "", doc: str = "", gt: float | None = None, ge: float | None = None,
    lt: float | None = None, le: float | None = None, allow_inf: bool = False,
) -> dict[str, Any]:
    """Field metadata: ``unit``, one-line ``doc`` and range (``gt``/``ge``/``lt``/``le``).

    Numbers must be finite unless ``allow_inf`` (NaN is never accepted).
    """
    return {"unit": unit, "doc": doc, "gt": gt, "ge": ge, "lt": lt, "le": le, "allow_inf": allow_inf}


def setting(default: Any, **kwargs: Any) -> Any:
    """A section field with an immutable ``default`` and :func:`meta` metadata."""
    return dataclasses.field(default=default, metadata=meta(**kwargs))


def check(ok: bool, where: str, message: str) -> None:
    """Raise ``ScenarioError("where: message")`` unless ``ok``."""
    if not ok:
        raise ScenarioError(f"{where}: {message}")


def finite(where: str, value: float, *, allow_inf: bool = False) -> None:
    if allow_inf:
        check(not math.isnan(value), where, "must be a number, got nan")
    else:
        check(math.isfinite(value), where, f"must be finite, got {value}")


def positive(where: str, value: float, *, allow_inf: bool = False) -> None:
    finite(where, value, allow_inf=allow_inf)
    check(value > 0, where, f"must be > 0, got {value}")


def non_negative(where: str, value: float) -> None:
    finite(where, value)
    check(value >= 0, where, f"must be >= 0, got {value}")


def _range_text(meta: dict[str, Any], unit: str) -> str:
    lo, hi = meta["ge"] if meta["ge"] is not None else meta["gt"], meta["le"] if meta["le"] is not None else meta["lt"]
    u = f" {unit}" if unit and unit not in ("", "-") else ""
    if lo is not None and hi is not None:
        if meta["ge"] is not None and meta["le"] is not None:
            return f"in {lo:g}..{hi:g}{u}"
        return f"in {'[' if meta['ge'] is not None else '('}{lo:g}, {hi:g}{']' if meta['le'] is not None else ')'}{u}"
    if meta["gt"] is not None:
        return f"> {lo:g}"
    if meta["ge"] is not None:
        return f">= {lo:g}"
    return f"<= {hi:g}" if meta["le"] is not None else f"< {hi:g}"


def check_ranges(obj: Any, where: str) -> None:
    """Check every numeric field of the dataclass ``obj`` against its metadata range."""
    for f in dataclasses.fields(obj):
        meta = f.metadata
        value = getattr(obj, f.name)
        if not meta or value is None or isinstance(value, bool) or not isinstance(value, int | float):
            continue
        at = f"{where}.{f.name}"
        if isinstance(value, float):
            finite(at, value, allow_inf=meta["allow_inf"])
        bounds = [meta[k] for k in ("gt", "ge", "lt", "le")]
        if all(b is None for b in bounds):
            continue
        ok = ((meta["gt"] is None or value > meta["gt"]) and (meta["ge"] is None or value >= meta["ge"])
              and (meta["lt"] is None or value < meta["lt"]) and (meta["le"] is None or value <= meta["le"]))
        check(ok, at, f"must be {_range_text(dict(meta), meta['unit'])}, got {value}")


def describe_fields(cls: type) -> list[tuple[str, str, Any, str]]:
    """``(key, unit, default, doc)`` of every field of section class ``cls`` (docs, templates)."""
    rows = []
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else (
            f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
        rows.append((f.name, f.metadata.get("unit", ""), default, f.metadata.get("doc", "")))
    return rows


def type_name(value: Any) -> str:
    return {bool: "boolean", int: "integer", float: "float", str: "string", list: "array",
            dict: "table"}.get(type(value), type(value).__name__)


def short(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters (a message stays one short line)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 200:
        return f"an integer of {len(str(abs(value)))} digits"
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def plain_text(where: str, value: str) -> None:
    """Reject control characters (NUL, newlines...): no path or name holds them."""
    bad = next((ch for ch in value if ord(ch) < 32 or ord(ch) == 127), None)
    if bad is not None:
        raise ScenarioError(f"{where}: contains the control character {bad!r}; remove it")


def coerce(where: str, hint: Any, value: Any) -> Any:
    """Check ``value`` against the annotation ``hint``; ints are accepted for floats."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        return coerce(where, args[0], value)
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(f"{where}: expected a number, got {type_name(value)} {short(value)}")
        if isinstance(value, int) and abs(value) > MAX_INT:
            raise ScenarioError(f"{where}: {short(value)} is out of range; give a number of sensible size")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"{where}: expected an integer, got {type_name(value)} {short(value)}")
        if abs(value) > MAX_INT:
            raise ScenarioError(f"{where}: {short(value)} is out of the 64-bit integer range")
        return int(value)
    if hint is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{where}: expected a string, got {type_name(value)} {short(value)}")
        plain_text(where, value)
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{where}: expected true or false, got {type_name(value)} {short(value)}")
        return value
    if origin is dict:
        if not isinstance(value, dict):
            raise ScenarioError(f"{where}: expected a table, got {type_name(value)} {short(value)}")
        return dict(value)
    if origin is list:
        if not isinstance(value, list):
            raise ScenarioError(f"{where}: expected an array, got {type_name(value)} {short(value)}")
        (inner,) = typing.get_args(hint)
        return [coerce(f"{where}[{i}]", inner, v) for i, v in enumerate(value)]
    raise TypeError(f"unsupported annotation {hint!r}")  # a bug here, not a user error


def parse_table(name: str, cls: type, data: Any) -> Any:
    """An instance of section class ``cls`` from the TOML table ``data`` (keys checked, typed)."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{name}: expected a table [{name}], got {type_name(data)}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    for key in data:
        if key not in names:
            known = f"known: {', '.join(names)}" if names else f"[{name}] takes no keys; remove it"
            raise ScenarioError(f"{name}.{key}: unknown key ({known})")
    kwargs = {k: coerce(f"{name}.{k}", hints[k], v) for k, v in data.items()}
    return cls(**kwargs)


def warn(where: str, message: str) -> None:
    """A one-line :class:`UuvplanWarning` naming the key."""
    warnings.warn(f"{where}: {message}", UuvplanWarning, stacklevel=5)
