"""A mission trace as tables: one :class:`pandas.DataFrame` per kind of record.

:meth:`MissionResult.to_dataframe(kind) <uuvplan.mission.result.MissionResult.to_dataframe>`
calls :func:`to_dataframe`.  pandas is optional (it is not a dependency of uuvplan);
without it the call fails with one line naming ``pip install pandas``.

The frames hold the trace's own values, unconverted: SI units (s, m, m/s, rad, rad/s)
and 0-based station indices, as in ``mission.json`` (reports add 1 for the paper's
labels; ``from_station`` -1 is the vehicle's own position, for a leg or plan that
starts between stations).  Positions ``[x, y, z]`` become columns ``x``, ``y``, ``z`` [m] (x east,
y north, z depth positive down); list-valued fields that are not one number per row
(DE histories, planned path samples) are left out: they stay in the records.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

from uuvplan.errors import UuvplanError

if TYPE_CHECKING:
    import pandas as pd

    from uuvplan.mission.result import MissionResult

#: What a position list becomes.
XYZ = ("x", "y", "z")


def _split_position(row: dict[str, Any], key: str = "position") -> dict[str, Any]:
    """``row`` with its ``[x, y, z]`` under ``key`` as three columns."""
    out = {k: v for k, v in row.items() if k != key}
    out.update(zip(XYZ, row[key], strict=True))
    return out


def _legs(r: MissionResult) -> list[dict[str, Any]]:
    return [asdict(leg) for leg in r.legs]


def _visits(r: MissionResult) -> list[dict[str, Any]]:
    return [_split_position(asdict(v)) for v in r.visits]


def _trajectory(r: MissionResult) -> list[dict[str, Any]]:
    return [dict(zip(("t", *XYZ), row, strict=True)) for row in r.trajectory]


def _global_plans(r: MissionResult) -> list[dict[str, Any]]:
    rows = []
    for plan in r.global_plans:
        row = asdict(plan)
        row.pop("history")  # one list per plan: a series, not a column
        row["route"] = tuple(row["route"])  # hashable: frames can group and compare by it
        rows.append(row)
    return rows


def _local_plans(r: MissionResult) -> list[dict[str, Any]]:
    rows = []
    for plan in r.local_plans:
        row = {k: v for k, v in asdict(plan).items()
               if k not in ("points", "times", "kinematics", "history", "penalties")}
        # one column per penalty term of the path cost (0: the term was not violated)
        row.update({f"penalty_{k}": v for k, v in plan.penalties.items()})
        rows.append(row)
    return rows


def _violations(r: MissionResult) -> list[dict[str, Any]]:
    return [_split_position(asdict(v)) for v in r.violations]


def _collisions(r: MissionResult) -> list[dict[str, Any]]:
    return [_split_position(asdict(c)) for c in r.collisions]


def _events(r: MissionResult) -> list[dict[str, Any]]:
    # str: a live trace holds EventKind members, a loaded one their values
    return [{**e, "event": str(e["event"])} if "event" in e else dict(e) for e in r.events]


def _stations(r: MissionResult) -> list[dict[str, Any]]:
    s = r.stations or {}
    anchors = s.get("anchors", [])
    rows = []
    for i, anchor in enumerate(anchors):
        row: dict[str, Any] = {"station": i}
        row.update(zip(("anchor_x", "anchor_y", "anchor_z"), anchor, strict=True))
        if "positions" in s:
            row.update(zip(XYZ, s["positions"][i], strict=True))
        for key, column in (("values", "value"), ("drifting", "drifting"),
                            ("drift_bounds", "drift_bound"), ("death_times", "death_time")):
            if key in s:
                row[column] = s[key][i]
        row["start"] = i == s.get("start")
        row["goal"] = i == s.get("goal")
        rows.append(row)
    return rows


#: kind -> (rows of the trace, the columns of an empty frame, one-line description).
KINDS: dict[str, tuple[Callable[[MissionResult], list[dict[str, Any]]], tuple[str, ...], str]] = {
    "legs": (_legs, ("index", "from_station", "to_station", "t_start", "t_end", "expected_time",
                     "actual_time", "refinements", "reached", "outcome"),
             "one row per executed leg: expected T_ij and actual T_p [s], outcome"),
    "visits": (_visits, ("station", "t", "distance", "value", *XYZ),
               "one row per station reached (the start first): time [s], true position, miss [m]"),
    "trajectory": (_trajectory, ("t", *XYZ), "the executed samples: t [s], x, y, z [m]"),
    "global_plans": (_global_plans, ("index", "t", "from_station", "route", "route_time",
                                     "available_time", "value", "n_stations", "cost", "cpu_time",
                                     "method", "reason", "exact_value", "exact_gap", "executed_legs"),
                     "one row per global plan: the columns of Table I"),
    "local_plans": (_local_plans, ("leg", "from_station", "to_station", "t0", "kind", "reason",
                                   "time", "length", "feasible", "cpu_time", "method"),
                    "one row per local plan or refinement (penalty_* columns: the cost's terms)"),
    "executed": (lambda r: [], (), "one row per executed segment: the flown kinematics "
                 "(water-referenced surge, sway [m/s], turn rate [rad/s], ...), as result.executed"),
    "violations": (_violations, ("quantity", "t_start", "t_end", "value", "limit", "leg",
                                 "segments", *XYZ),
                   "one row per flown limit violation (the worst value against the limit)"),
    "collisions": (_collisions, ("t", "kind", "depth", *XYZ),
                   "one row per trajectory sample inside land or an obstacle"),
    "events": (_events, ("t", "event"), "one row per event of the mission log (t [s], event, details)"),
    "stations": (_stations, ("station", "anchor_x", "anchor_y", "anchor_z", *XYZ, "value"),
                 "one row per station of the network as first broadcast"),
}


def _pandas() -> Any:
    try:
        import pandas
    except ImportError:
        raise UuvplanError("MissionResult.to_dataframe needs pandas, which is not installed: "
                           "pip install pandas") from None
    return pandas


def to_dataframe(result: MissionResult, kind: str = "legs") -> pd.DataFrame:
    """One kind of record of ``result`` as a :class:`pandas.DataFrame`.

    Parameters
    ----------
    result : MissionResult
        The mission trace (finished or not).
    kind : str
        One of :data:`KINDS`: ``legs``, ``visits``, ``trajectory``, ``global_plans``,
        ``local_plans``, ``executed``, ``violations``, ``collisions``, ``events``,
        ``stations``.

    Returns
    -------
    pandas.DataFrame
        One row per record, in the trace's order, with the trace's values (SI units,
        0-based stations); an empty frame with the kind's columns when there are no
        records.

    Raises
    ------
    UuvplanError
        ``kind`` is unknown (the message lists the kinds), or pandas is not installed.
    """
    if kind not in KINDS:
        raise UuvplanError(f"to_dataframe: unknown kind {str(kind)[:40]!r}; choose one of {', '.join(KINDS)}")
    pd = _pandas()
    if kind == "executed":
        # already columns of equal length (the trace's reader checks it)
        return pd.DataFrame({k: list(v) for k, v in result.executed.items()})
    rows_of, columns, _ = KINDS[kind]
    rows = rows_of(result)
    if not rows:
        return pd.DataFrame(columns=list(columns))
    return pd.DataFrame(rows)


__all__ = ["KINDS", "to_dataframe"]
