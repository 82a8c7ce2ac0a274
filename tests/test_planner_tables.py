"""The planners' parameter tables are type-checked where they are parsed (issue 23, item 2).

A value a planner would take and then fail on in the middle of a mission (``lp_rounds =
5.0``, ``warm_start = 0``, ``graph_fallback = "no"``) is a one-line ScenarioError naming
the key, from a scenario file, the CLI and :class:`~uuvplan.mission.MissionOptions` alike.
Property-based: random types and magnitudes for every key of every registered planner.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import typing

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uuvplan.errors import ScenarioError
from uuvplan.planner_tables import PLANNER_OBJECTS, PLANNER_RANGES, field_kinds
from uuvplan.registry import params_keys, parse_params, planner_names, planner_spec
from uuvplan.scenario import default_scenario

PLANNERS = [(layer, name) for layer in ("route", "path") for name in planner_names(layer)
            if planner_spec(layer, name).params_type() is not None]
#: Every (layer, planner, key) a flat table can hold, nested objects (set from Python only) aside.
KEYS = [(layer, name, key) for layer, name in PLANNERS for key in params_keys(layer, name)
        if key not in PLANNER_OBJECTS]

ODD = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**25), max_value=10**25),
    st.sampled_from([0, 1, -1, 2, 3, 4, 5, 10, 200, 5000, 10**6, 2**63, 10**20]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, 0.5, 1.0, 5.0, 1e20, 1e-300, -1.0, 1e308, float("nan"), float("inf")]),
    st.text(max_size=6),
    st.sampled_from(["yes", "no", "true", "0", "5", "paper", "reflect", "x"]),
    st.lists(st.integers(-3, 3), max_size=2),
    st.dictionaries(st.sampled_from(["a", "pop_size"]), st.integers(-3, 3), max_size=1),
)
PROPS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _kinds(layer: str, name: str) -> dict[str, set]:
    cls = planner_spec(layer, name).params_type()
    assert cls is not None
    return field_kinds(cls)


def _stored(obj: object, key: str) -> object:
    """The value of ``key`` in a parsed params object (own field or its DE engine's)."""
    if any(f.name == key for f in dataclasses.fields(obj)):  # type: ignore[arg-type]
        return getattr(obj, key)
    return getattr(obj.de, key)  # type: ignore[attr-defined]


def check_one(layer: str, name: str, key: str, value: object) -> None:
    """Accepted: stored as given, of its declared type, within its range.  Else one line naming it."""
    where = "planner.params"
    try:
        obj = parse_params(layer, name, {key: value}, where)
    except ScenarioError as exc:
        msg = str(exc)
        assert "\n" not in msg and len(msg) < 400, msg
        assert f"{where}.{key}" in msg or where in msg, msg
        return
    stored = _stored(obj, key)
    kinds = _kinds(layer, name)[key]
    if value is None:
        assert type(None) in kinds and stored is None
        return
    if bool in kinds:
        assert isinstance(value, bool) and stored is value
    elif int in kinds and float not in kinds:
        assert isinstance(stored, numbers.Integral) and not isinstance(stored, bool), (key, value)
    elif float in kinds:
        assert isinstance(stored, numbers.Real) and not isinstance(stored, bool) and math.isfinite(stored)
    elif str in kinds:
        assert isinstance(stored, str) or callable(stored)
    if key in PLANNER_RANGES and isinstance(stored, numbers.Real):
        _, lo, hi = PLANNER_RANGES[key]
        assert lo <= stored <= hi, (key, stored)


@PROPS
@given(st.sampled_from(KEYS), ODD)
def test_every_key_of_every_planner_is_typed_or_a_one_line_error(lkk, value):
    layer, name, key = lkk
    check_one(layer, name, key, value)


@PROPS
@given(st.sampled_from(KEYS), st.lists(ODD, min_size=1, max_size=1))
def test_scenario_file_tables_are_typed_or_one_line_errors(lkk, values):
    """The same through the scenario (``Scenario.replace`` validates like the file reader)."""
    layer, name, key = lkk
    section = "global" if layer == "route" else "local"
    try:
        s = default_scenario().replace(planner={f"{section}_method": name, f"{section}_params": {key: values[0]}})
    except ScenarioError as exc:
        assert "\n" not in str(exc) and f"planner.{section}_params" in str(exc)
        return
    table = getattr(s.planner, f"{section}_params")
    check_one(layer, name, key, table[key])


def test_every_numeric_key_has_a_range():
    """A new planner's numeric setting needs its plausible range in PLANNER_RANGES."""
    missing = []
    for layer, name in PLANNERS:
        for key, kinds in _kinds(layer, name).items():
            if key in PLANNER_OBJECTS:
                continue
            if (int in kinds or float in kinds) and bool not in kinds and key not in PLANNER_RANGES:
                missing.append(f"{layer}:{name}.{key}")
    assert not missing, missing


def test_the_declared_types_are_plain():
    """Every field annotation resolves to plain types the checker knows."""
    known = {bool, int, float, str, type(None)}
    for layer, name in PLANNERS:
        cls = planner_spec(layer, name).params_type()
        for key, kinds in _kinds(layer, name).items():
            if key in PLANNER_OBJECTS:
                continue
            odd = {k for k in kinds if k not in known and typing.get_origin(k) is None
                   and getattr(k, "__name__", "") != "Callable"}
            assert not odd, (cls, key, odd)


@pytest.mark.parametrize(("layer", "name", "key", "value", "said"), [
    ("route", "exact", "lp_rounds", 5.0, "expected an integer, got 5.0"),
    ("route", "exact", "node_rounds", 1e20, "expected an integer, got 1e+20"),
    ("route", "exact", "node_rounds", 10**20, "must be in 0..100000"),
    ("route", "exact", "mtz", "yes", "expected a boolean (true or false), got 'yes'"),
    ("route", "exact", "warm_start", 0, "expected a boolean (true or false), got 0"),
    ("path", "de", "graph_fallback", "no", "expected a boolean (true or false), got 'no'"),
    ("path", "graph", "hard_limits", "x", "expected a boolean (true or false), got 'x'"),
    ("path", "graph", "smooth", -1, "expected a boolean (true or false), got -1"),
    ("route", "de-ls", "race", 2.5, "expected an integer, got 2.5"),
    ("route", "de", "pop_size", True, "expected an integer, got True"),
    ("route", "de", "scale", "0.7", "expected a number, got '0.7'"),
    ("route", "de", "tol", float("nan"), "must be finite, got nan"),
    ("path", "de", "time_limit", float("inf"), "must be finite, got inf"),
])
def test_the_issue_cases(layer, name, key, value, said):
    with pytest.raises(ScenarioError) as info:
        parse_params(layer, name, {key: value}, "planner.x")
    assert str(info.value).startswith(f"planner.x.{key}: ") and said in str(info.value)


def test_mission_options_tables_are_checked_too():
    """MissionOptions from Python goes through the same parser when a layer is built."""
    from uuvplan.mission.planners import route_params

    with pytest.raises(ScenarioError, match=r"planner\.global_params\.lp_rounds: expected an integer"):
        route_params("exact", {"lp_rounds": 5.0})
    assert route_params("exact", {"lp_rounds": 5}).lp_rounds == 5


def test_a_planner_that_raises_is_not_a_success(tmp_path):
    """A mission whose route planner raises flies a stand-in: the verdict names the failure and
    ``uuvplan mission`` exits non-zero (a toy planner registered for the test)."""
    import numpy as np
    from tests.mission.conftest import FAST, _small_scenario

    from uuvplan.mission import run_mission
    from uuvplan.registry import PlannerSpec, register, unregister
    from uuvplan.route.de_planner import plan_de

    calls = {"n": 0}

    def flaky(problem, rng, params, warm_start):
        calls["n"] += 1
        if calls["n"] >= 2:  # every re-plan
            raise TypeError("'float' object cannot be interpreted as an integer")
        return plan_de(problem, rng, params, warm_start)

    register(PlannerSpec("test-flaky", "route", flaky, "uuvplan.optim.de:DEParams"))
    try:
        scenario = _small_scenario(network={"n_stations": 6, "goal": 6, "mean_lifetime": 3000.0})
        result = run_mission(scenario, 3, options=FAST.replace(global_method="test-flaky"))
    finally:
        unregister("route", "test-flaky")
    if result.planner_failures == 0:
        pytest.skip("no re-plan happened for this seed")  # pragma: no cover
    assert not result.success
    assert result.verdict != "SUCCESS" and "PLANNER FAILURE" in result.verdict
    assert not result.summary().startswith("SUCCESS")
    assert np.isfinite(result.residual_time)
