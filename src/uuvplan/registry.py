"""Registries of the planners of both layers: one place that names them.

The scenario validator, the CLI choices, ``uuvplan op solve``, the mission and
the parameter tables all read the planners from here, so adding a planner is
one module and one :func:`register` call.  The registry itself imports
nothing heavy: a :class:`PlannerSpec` names its plan function and its
parameter class by import path and loads them on first use, which keeps
``uuvplan --help`` fast.

A planner of the ``route`` layer is called as ``plan(problem, rng, params,
warm_start) -> RouteResult`` with a :class:`uuvplan.route.RouteProblem`; one of
the ``path`` layer as ``plan(problem, rng, params, warm_start) -> PathResult``
with a :class:`uuvplan.path.LegProblem` (the :class:`RoutePlanner` and
:class:`PathPlanner` protocols).  ``params`` is an instance of the spec's
parameter class or None for the planner's defaults.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any, Protocol

from uuvplan.errors import ScenarioError, UuvplanError

LAYERS = ("route", "path")


class RoutePlanner(Protocol):
    """Base-layer planner: ``(RouteProblem, rng, params, warm_start) -> RouteResult``."""

    def __call__(self, problem: Any, rng: Any, params: Any, warm_start: Any) -> Any: ...


class PathPlanner(Protocol):
    """Inner-layer planner: ``(LegProblem, rng, params, warm_start) -> PathResult``."""

    def __call__(self, problem: Any, rng: Any, params: Any, warm_start: Any) -> Any: ...


def _resolve(target: str | Callable[..., Any]) -> Any:
    if callable(target):
        return target
    module, _, name = target.partition(":")
    return getattr(importlib.import_module(module), name)


@dataclass(frozen=True)
class PlannerSpec:
    """One registered planner.

    Parameters
    ----------
    name : str
        The name users type (``--global NAME``, ``planner.local_method``).
    layer : {"route", "path"}
        Which layer it plans for.
    plan : str or callable
        ``"module:function"`` (loaded on first use) or the function itself.
    params : str, type or None
        ``"module:Class"`` or the class of its settings (a dataclass; the
        scenario's ``[planner.*_params]`` table is parsed into it), None when
        it has no settings.
    needs_rng : bool
        Whether it draws random numbers (then callers must pass a Generator).
    refines : bool
        Whether it can re-plan warm-started from a previous result (the
        mission's refinements use it then).
    summary : str
        One line for ``--help`` and the docs.
    """

    name: str
    layer: str
    plan: str | Callable[..., Any]
    params: str | type | None = None
    needs_rng: bool = True
    refines: bool = False
    summary: str = ""

    def planner(self) -> Callable[..., Any]:
        """The plan function (imported on first use)."""
        planner: Callable[..., Any] = _resolve(self.plan)
        return planner

    def params_type(self) -> type | None:
        """The settings class, or None."""
        cls: type | None = None if self.params is None else _resolve(self.params)
        return cls


_REGISTRY: dict[str, dict[str, PlannerSpec]] = {layer: {} for layer in LAYERS}


def register(spec: PlannerSpec, *, replace: bool = False) -> PlannerSpec:
    """Add ``spec`` to its layer's registry; a taken name is an error unless ``replace``."""
    if spec.layer not in LAYERS:
        raise UuvplanError(f"planner {spec.name!r}: layer must be one of {', '.join(LAYERS)}, got {spec.layer!r}")
    if not spec.name or not spec.name.replace("-", "").replace("_", "").isalnum():
        raise UuvplanError(f"planner name {spec.name!r}: use letters, digits, '-' or '_'")
    if spec.name in _REGISTRY[spec.layer] and not replace:
        raise UuvplanError(f"a {spec.layer} planner named {spec.name!r} is already registered")
    _REGISTRY[spec.layer][spec.name] = spec
    return spec


def unregister(layer: str, name: str) -> None:
    """Remove a planner (tests that register toy planners clean up with this)."""
    _REGISTRY.get(layer, {}).pop(name, None)


def planner_names(layer: str) -> list[str]:
    """Registered planner names of ``layer``, in registration order."""
    return list(_REGISTRY[layer])


def planner_spec(layer: str, name: str) -> PlannerSpec:
    """The spec of planner ``name`` of ``layer``; an unknown name is a one-line error."""
    try:
        return _REGISTRY[layer][name]
    except KeyError:
        raise UuvplanError(
            f"method {name!r} is not a {layer} planner; choose one of {', '.join(planner_names(layer))}"
        ) from None


def _nested(cls: type) -> dict[str, Any]:
    """Fields of ``cls`` whose default is a dataclass whose own keys the flat table sets (e.g. ``de``)."""
    try:
        default = cls()
    except TypeError:
        return {}
    return {f.name: getattr(default, f.name) for f in dataclasses.fields(cls)
            if dataclasses.is_dataclass(getattr(default, f.name)) and f.name == "de"}


def params_keys(layer: str, name: str) -> list[str]:
    """The keys a flat settings table of planner ``name`` takes (its own, then its DE engine's)."""
    cls = planner_spec(layer, name).params_type()
    if cls is None or not dataclasses.is_dataclass(cls):
        return []
    nested = _nested(cls)
    own = [f.name for f in dataclasses.fields(cls) if f.name not in nested]
    inner = [f.name for value in nested.values() for f in dataclasses.fields(value) if f.name not in own]
    return own + inner


def parse_params(layer: str, name: str, table: dict[str, Any], where: str = "params") -> Any:
    """The settings object of planner ``name`` from a flat table (None when the table is empty).

    The table holds the fields of the planner's params class and, flattened, those
    of its DE engine (a field ``de`` holding a :class:`~uuvplan.optim.de.DEParams`,
    updated from the class's own default engine: the path DE's tuned engine, the
    memetic planner's smaller population).  A key the class does not take is a
    one-line :class:`~uuvplan.errors.ScenarioError` listing the keys it does.
    """
    if not table:
        return None
    cls = planner_spec(layer, name).params_type()
    if cls is None:
        raise ScenarioError(f"{where}: the {name!r} planner takes no settings; leave the table empty")

    def build(make: Callable[[], Any]) -> Any:
        try:
            return make()
        except (TypeError, ValueError, UuvplanError) as exc:
            raise ScenarioError(f"{where}: {exc}") from None

    if not dataclasses.is_dataclass(cls):
        return build(lambda: cls(**table))
    keys = params_keys(layer, name)
    unknown = [k for k in table if k not in keys]
    if unknown:
        raise ScenarioError(f"{where}.{unknown[0]}: unknown parameter of the {name!r} {layer} planner "
                            f"(known: {', '.join(keys)})")
    from uuvplan.planner_tables import check_planner_table

    check_planner_table(cls, table, where)  # types and ranges of every key, before the class sees them
    nested = _nested(cls)
    own_names = {f.name for f in dataclasses.fields(cls)} - set(nested)
    own = {k: v for k, v in table.items() if k in own_names}
    for field_name, default in nested.items():
        inner = {k: v for k, v in table.items() if k not in own_names}
        if inner:
            own[field_name] = build(partial(dataclasses.replace, default, **inner))
    return build(lambda: cls(**own))


for _spec in (
    PlannerSpec("de", "route", "uuvplan.route.de_planner:plan_de", "uuvplan.optim.de:DEParams",
                refines=True, summary="the paper's DE over priority keys (eq. 17-19)"),
    PlannerSpec("de-ls", "route", "uuvplan.route.de_planner:plan_de_ls", "uuvplan.route.de_planner:DELSParams",
                refines=True, summary="memetic DE plus iterated local search"),
    PlannerSpec("exact", "route", "uuvplan.route.exact:plan_exact", "uuvplan.route.exact:ExactParams",
                needs_rng=False, summary="HiGHS MILP: the proven optimum (small networks)"),
    PlannerSpec("de", "path", "uuvplan.path:_run_de", "uuvplan.path.de_planner:DEPathParams",
                refines=True, summary="B-spline control points by DE (eq. 13-15)"),
    PlannerSpec("graph", "path", "uuvplan.path:_run_graph", "uuvplan.path.graph_planner:GraphParams",
                needs_rng=False, summary="Dijkstra on a current-aware lattice (reference)"),
):
    register(_spec)
