"""Planner parameters from plain dictionaries (scenario ``[planner]`` tables, options).

The scenario file holds flat tables such as ``pop_size = 40``; each planner
has its own parameter dataclass.  Keys that a planner does not know are an
error naming the key, never silently dropped, except that DE keys are
ignored by the non-DE planners (``exact``, ``graph``) so one table serves a
switch of method.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from uuvplan.errors import ScenarioError, UuvplanError
from uuvplan.optim.de import DEParams

_DE_KEYS = {f.name for f in dataclasses.fields(DEParams)}


def _split(params: dict[str, Any], cls: type, where: str, extra_ok: set[str]) -> dict[str, Any]:
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = set(params) - names - extra_ok
    if unknown:
        raise ScenarioError(
            f"{where}.{sorted(unknown)[0]}: unknown parameter (known: {', '.join(sorted(names | extra_ok))})"
        )
    return {k: v for k, v in params.items() if k in names}


def _build(where: str, make: Callable[[], Any]) -> Any:
    """``make()``, with a bad value reported as a ScenarioError naming the table."""
    try:
        return make()
    except (TypeError, ValueError, UuvplanError) as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def _de_params(params: dict[str, Any], where: str, base: DEParams | None = None) -> DEParams:
    kwargs = {k: v for k, v in params.items() if k in _DE_KEYS}
    if base is not None:
        return _build(where, lambda: dataclasses.replace(base, **kwargs))
    return _build(where, lambda: DEParams(**kwargs))


def _registered_params(layer: str, method: str, params: dict[str, Any], where: str) -> Any:
    """Settings of a planner registered beyond the built-in ones: its own params class."""
    from uuvplan.registry import planner_spec

    cls = planner_spec(layer, method).params_type()
    if cls is None:
        raise ScenarioError(f"{where}: the {method!r} planner takes no settings; leave the table empty")
    if not dataclasses.is_dataclass(cls):
        return _build(where, lambda: cls(**params))
    own = _split(params, cls, where, set())
    return _build(where, lambda: cls(**own))


def route_params(method: str, params: dict[str, Any]) -> Any:
    """Parameter object for route planner ``method`` from a flat dict (``None``: defaults)."""
    if not params:
        return None
    where = "planner.global_params"
    if method not in ("de", "de-ls", "exact"):
        return _registered_params("route", method, params, where)
    if method == "exact":
        from uuvplan.route import ExactParams

        own = _split(params, ExactParams, where, _DE_KEYS)
        return _build(where, lambda: ExactParams(**own)) if own else None
    _split(params, DEParams, where, set())
    return _de_params(params, where)


def path_params(method: str, params: dict[str, Any]) -> Any:
    """Parameter object for path planner ``method`` from a flat dict (``None``: defaults)."""
    if not params:
        return None
    where = "planner.local_params"
    if method not in ("de", "graph"):
        return _registered_params("path", method, params, where)
    if method == "graph":
        from uuvplan.path import GraphParams

        own = _split(params, GraphParams, where, _DE_KEYS)
        return _build(where, lambda: GraphParams(**own)) if own else None
    from uuvplan.path import DEPathParams

    own = _split(params, DEPathParams, where, _DE_KEYS)
    own.pop("de", None)
    de = _de_params(params, where, DEPathParams().de)
    return _build(where, lambda: DEPathParams(de=de, **own))
