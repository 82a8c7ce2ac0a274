"""Mission figures: the paper's Fig. 8 (a leg in the current), Fig. 9 (mission
map), Fig. 10 (surge, sway, yaw rate with limits) and Fig. 11 (cost
convergence).  Matplotlib with the Agg backend; every function writes one PNG
at ``dpi`` dots per inch (default :data:`~uuvplan.report.mapplot.DEFAULT_DPI`;
200 for a paper).

The maps are drawn in the local frame (x east, y north, metres) with a scale
bar where nothing else is drawn; a geo-referenced mission (a shipped coast, or
a scenario anchor) adds longitude/latitude ticks at round degree values and
the place name.  Every layer drawn has a legend
entry, and the legend sits under the map so it hides nothing.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from uuvplan.mission.result import MissionResult
from uuvplan.report import mapplot
from uuvplan.report.mapplot import DEFAULT_DPI

#: Subplot margins of each figure (``Figure.subplots_adjust``), what ``tight_layout`` chose for
#: the default mission's figures: fixed, since ``tight_layout`` measured every label again
#: for each figure (0.15-0.4 s); the saved PNG is trimmed to what is drawn all the same.
MAP_LAYOUT = {"left": 0.1, "right": 0.926, "bottom": 0.042, "top": 0.985}
#: (Fig. 10's title is wider than its panels: its figure is 9.6 inches wide, not 9, and the
#: panels keep their size, so that the title lies on the canvas and one render is trimmed.)
KINEMATICS_LAYOUT = {"left": 0.0847, "right": 0.9153, "bottom": 0.065, "top": 0.95, "hspace": 0.108}
CONVERGENCE_LAYOUT = {"left": 0.058, "right": 0.988, "bottom": 0.156, "top": 0.907, "wspace": 0.214}
LEG_LAYOUT = {"left": 0.101, "right": 0.905, "bottom": 0.114, "top": 0.926}


def _anchor(result: MissionResult, world: Any) -> Any:
    return getattr(world, "anchor", None) or (result.anchor or None)


def prepare_maps(result: MissionResult, world: Any) -> None:
    """Build what the map figures of ``result`` share and would otherwise build each: the
    projection of their lon/lat ticks (:func:`~uuvplan.report.mapplot.map_projection`).
    The report calls it before forking its figure worker, which then inherits it."""
    anchor = _anchor(result, world)
    if anchor is not None:
        mapplot.map_projection(anchor)


#: Fig. 9's current grid (points a side).
MAP_CURRENT_GRID = 80


def prepare_world_map(world: Any) -> None:
    """Sample what Fig. 9 draws of ``world`` alone, before any trace exists: its current at
    the default ``t_current`` (0 s) and streamlines (:func:`~uuvplan.report.mapplot.sampled_current`).
    The figure standby calls it while the vehicle flies; the map then draws from the sample."""
    mapplot.sampled_current(world.current, 0.0, tuple(world.land.bounds), land=world.land, n=MAP_CURRENT_GRID)


def _colorbar(ax: Any, mappable: Any, t: float, geo: bool) -> Any:
    # with lon/lat ticks on the right edge the colourbar stands further off [inches]
    return mapplot.map_colorbar(ax, mappable, f"current speed at t = {t:.0f} s [m/s]",
                                pad=0.95 if geo else 0.1)


def _number_handle(colour: str, label: str) -> Line2D:
    """A legend entry showing a number (the labels drawn beside stations)."""
    return Line2D([], [], ls="none", marker=_glyph_marker("7"), markersize=7, color=colour, label=label)


def _glyph_marker(text: str) -> Any:
    """``text`` as a marker path, centred and scaled as a ``"$7$"`` marker is, from the text
    font's outline: a ``$...$`` marker starts matplotlib's mathtext parser (0.1 s) for one digit."""
    from matplotlib.path import Path as MplPath
    from matplotlib.textpath import TextPath

    glyph = TextPath((0.0, 0.0), text, size=1.0)
    lo, hi = glyph.vertices.min(axis=0), glyph.vertices.max(axis=0)
    return MplPath((glyph.vertices - (lo + hi) / 2) / float(np.max(hi - lo)), glyph.codes)


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _log_ticks(ax: Any) -> None:
    """Tick labels of a logarithmic x axis in plain text (10⁰, 10¹, ...), which look as
    matplotlib's default ones but need no mathtext parser (0.1 s for a few labels)."""
    from matplotlib.ticker import FuncFormatter, LogFormatter

    def label(v: float, _: Any = None) -> str:
        k = np.log10(v) if v > 0 else np.nan
        if np.isfinite(k) and abs(k - round(k)) < 1e-9:
            return "10" + str(round(float(k))).translate(_SUPERSCRIPT)
        return f"{v:g}"

    ax.xaxis.set_major_formatter(FuncFormatter(label))
    # minor ticks labelled when the axis spans less than a decade, as by default
    ax.xaxis.set_minor_formatter(LogFormatter(labelOnlyBase=False))


def plot_mission_map(result: MissionResult, world: Any, path: str | Path, t: float | None = None,
                     *, t_current: float = 0.0, dpi: int = DEFAULT_DPI) -> Path:
    """Write Fig. 9 (:func:`mission_map_figure`) to ``path`` at ``dpi`` [dots per inch]."""
    dpi = mapplot.check_dpi(dpi)
    return _save(mission_map_figure(result, world, t, t_current=t_current), path, dpi)


def mission_map_figure(result: MissionResult, world: Any, t: float | None = None,
                       *, t_current: float = 0.0) -> Any:
    """Fig. 9: coast, current, stations with drift bounds, global routes (valid
    black dashed, discarded orange dashed), local paths (black), refinements
    (green), obstacles with their uncertainty circles, visit order.

    Parameters
    ----------
    result : MissionResult
        The mission trace.
    world : World
        The world it flew in (coast, current, obstacles, anchor).
    t : float, optional
        Time [s] of the obstacles drawn (default: the end of the mission).
    t_current : float
        Time [s] of the current snapshot (default 0, when the stations were
        broadcast and the first route planned); stated on the colourbar.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (close it with ``matplotlib.pyplot.close``).
    """
    t_show = result.mission_time if t is None else t
    anchor = _anchor(result, world)
    fig, ax = plt.subplots(figsize=(9, 10))
    fig.subplots_adjust(**MAP_LAYOUT)
    bounds = list(world.land.bounds)
    mapplot.draw_coast(ax, world.land)
    cm = mapplot.draw_current(ax, world.current, t_current, tuple(bounds), land=world.land, n=MAP_CURRENT_GRID,
                              colorbar=False)
    _colorbar(ax, cm, t_current, anchor is not None)
    mapplot.draw_obstacles(ax, world.obstacles, t_show)
    snap = world.snapshot(0.0)
    mapplot.draw_stations(ax, snap)
    # Global routes over the initially broadcast positions; the last one is the valid one.
    pos = np.asarray(result.stations["positions"], dtype=float)
    for k, plan in enumerate(result.global_plans):
        route = [s for s in plan.route if s >= 0]
        if len(route) < 2:
            continue
        xy = pos[route, :2]
        last = k == len(result.global_plans) - 1
        ax.plot(
            xy[:, 0], xy[:, 1], ls="--", lw=1.2 if last else 1.0,
            color="black" if last else "tab:orange", alpha=0.9 if last else 0.7,
            label="valid global path" if last else ("discarded global path" if k == 0 else None),
            zorder=4,
        )
    drew_plan = drew_refine = False
    for lp in result.local_plans:
        pts = np.asarray(lp.points, dtype=float)
        if pts.size == 0:
            continue
        refine = lp.kind == "refine"
        ax.plot(
            pts[:, 0], pts[:, 1], color="tab:green" if refine else "black", lw=1.8 if refine else 1.4,
            alpha=0.85, zorder=5,
            label=("refined local path" if refine and not drew_refine else
                   "local path" if not refine and not drew_plan else None),
        )
        drew_refine |= refine
        drew_plan |= not refine
    traj = np.asarray(result.trajectory, dtype=float)
    if traj.size:
        ax.plot(traj[:, 1], traj[:, 2], color="tab:red", lw=0.8, alpha=0.8, zorder=6, label="executed")
    for order, visit in enumerate(result.visits):
        ax.annotate(
            f"{order + 1}", (visit.position[0], visit.position[1]), xytext=(6, -10), textcoords="offset points",
            fontsize=7, color="tab:red", zorder=7,
        )
    ax.set_xlim(bounds[0], bounds[2])
    ax.set_ylim(bounds[1], bounds[3])
    ax.set_aspect("equal")
    mapplot.decorate_map(
        ax, bounds,
        f"Mission map: visited {'-'.join(str(s + 1) for s in result.visited_stations)}\n"
        f"value {result.total_value:g}, residual {result.residual_time:.0f} s, "
        f"{result.n_global_replans} global re-plans, {result.n_local_refinements} refinements",
        anchor=anchor, place=mapplot.place_name(world),
    )
    handles, _ = ax.get_legend_handles_labels()
    if np.asarray(snap.drifting, bool).any():
        handles.append(mapplot.drift_legend_handle())
    handles += mapplot.obstacle_legend_handles(world.obstacles, t_show)
    handles.append(_number_handle("black", "station number"))
    if result.visits:
        handles.append(_number_handle("tab:red", "visit order"))
    mapplot.legend_below(ax, handles, ncol=4)
    return fig


def plot_kinematics(result: MissionResult, limits: Any, path: str | Path, *, dpi: int = DEFAULT_DPI) -> Path:
    """Write Fig. 10 (:func:`kinematics_figure`) to ``path`` at ``dpi`` [dots per inch]."""
    dpi = mapplot.check_dpi(dpi)
    return _save(kinematics_figure(result, limits), path, dpi)


def kinematics_figure(result: MissionResult, limits: Any) -> Any:
    """Fig. 10: what was flown, against the limits the verdict is judged by.

    The executed series of the mission trace (``result.executed``: the
    water-referenced surge and sway, the turn rate at every vertex and
    junction, the through-water speed, all from the one kinematic model in
    the true current) are exactly the quantities the flown-violation check
    uses.  Limits are dashed red; every flown violation gets a red band and a
    red triangle on its panel (:func:`_mark_violations`: a violation of one
    second shows too).  A trace without executed series (schema version 1)
    falls back to the planned paths' series.  Dotted vertical lines mark the
    leg boundaries (each leg's start and the last leg's end), numbered over the
    top panel in as many rows as keep the numbers apart
    (:func:`leg_label_rows`); the lines carry the gid ``"leg-boundary"``.
    Returns the figure.
    """
    lim = dict(result.limits) if result.limits else (limits.to_dict() if limits is not None else {})
    panels = [
        ("surge", "surge [m/s]", 1.0, (None, lim.get("surge_max"))),
        ("sway", "sway [m/s]", 1.0, (-lim["sway_max"], lim["sway_max"]) if "sway_max" in lim else (None, None)),
        ("yaw_rate", "yaw rate [deg/s]", 180.0 / np.pi,
         tuple(np.degrees([-lim["yaw_rate_max"], lim["yaw_rate_max"]])) if "yaw_rate_max" in lim else (None, None)),
        ("water_speed", "through-water speed [m/s]", 1.0, (None, lim.get("speed"))),
    ]
    fig, axes = plt.subplots(len(panels), 1, figsize=(9.6, 9), sharex=True)
    fig.subplots_adjust(**KINEMATICS_LAYOUT)
    ex = result.executed
    if ex.get("t"):
        for ax, (key, _, scale, _) in zip(axes, panels, strict=True):
            tkey = "t_turn" if key == "yaw_rate" else "t"
            ax.plot(np.asarray(ex[tkey]), np.asarray(ex[key]) * scale, lw=0.7, color="black")
        title = "Flown: water-referenced surge, sway, yaw rate (red dashed: limits; red ▼ and band: flown violations)"
    else:
        for lp in result.local_plans:
            if not lp.kinematics or not lp.times:
                continue
            for ax, (key, _, scale, _) in zip(axes, panels, strict=True):
                series = np.asarray(lp.kinematics.get(key, []), dtype=float) * scale
                tt = np.asarray(lp.kinematics.get("t", []), dtype=float)
                if series.size and series.size == tt.size:
                    ax.plot(tt, series, lw=0.8, color="tab:green" if lp.kind == "refine" else "black")
        title = "Planned local paths (this trace has no flown kinematics)"
    for ax, (_, label, _, bounds) in zip(axes, panels, strict=True):
        for v in bounds:
            if v is not None:
                ax.axhline(float(v), color="tab:red", ls="--", lw=1)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    _mark_violations(axes, [p[0] for p in panels], result)
    rows = _leg_boundaries(axes, result)
    # from 0, with room above the speed limit: a dashed limit on the axes' top edge hides
    # under the frame
    axes[-1].set_ylim(0.0, 1.04 * axes[-1].get_ylim()[1])
    axes[-1].set_xlabel("mission time [s]")
    n = len(result.violations)
    axes[0].set_title(f"{title}; {n} flown violation{'s' if n != 1 else ''}; dotted: leg boundaries",
                      fontsize=9, pad=(14 + LEG_LABEL_ROW * (rows - 1)) if result.legs else 6)
    return fig


def leg_boundary_times(result: MissionResult) -> list[float]:
    """Times [s] where legs begin, and where the last one ends (sorted, distinct)."""
    legs = sorted(result.legs, key=lambda leg: leg.t_start)
    times = [float(leg.t_start) for leg in legs] + ([float(legs[-1].t_end)] if legs else [])
    return sorted(set(times))


#: Height of one row of leg numbers over Fig. 10 [points].
LEG_LABEL_ROW = 7.0

#: A flown violation's band is at least this share of the time axis wide (a one-second
#: violation in a four-hour mission would be a fraction of a pixel).
MIN_VIOLATION_WIDTH = 0.005


def _mark_violations(axes: Any, keys: list[str], result: MissionResult) -> None:
    """Each flown violation: a red band over its time (at least :data:`MIN_VIOLATION_WIDTH` of
    the axis wide, centred on it) and a red triangle at the panel's top (gid
    ``"flown-violation"``), so a violation of one second is as visible as a long one."""
    from matplotlib.transforms import blended_transform_factory

    t_all = [float(leg.t_end) for leg in result.legs] + [float(result.mission_time or 0.0)]
    span = max(max(t_all), max((r.t_end for r in result.violations), default=0.0), 1.0)
    wide = MIN_VIOLATION_WIDTH * span
    for ax, key in zip(axes, keys, strict=True):
        tr = blended_transform_factory(ax.transData, ax.transAxes)
        mine = [r for r in result.violations
                if r.quantity == key or (key == "water_speed" and r.quantity == "holding")]
        for rec in mine:
            t0, t1 = float(rec.t_start), float(max(rec.t_end, rec.t_start))
            mid = 0.5 * (t0 + t1)
            if t1 - t0 < wide:
                t0, t1 = mid - wide / 2, mid + wide / 2
            ax.axvspan(t0, t1, color="tab:red", alpha=0.25, lw=0)
        if mine:
            ax.plot([0.5 * (r.t_start + max(r.t_end, r.t_start)) for r in mine], [0.97] * len(mine),
                    transform=tr, ls="none", marker="v", markersize=5, color="tab:red", clip_on=False,
                    zorder=5, gid="flown-violation")


def leg_label_rows(centres: list[float], widths: list[float]) -> list[int]:
    """Row (0 = lowest) of each label, in order, so that no two labels of a row overlap.

    ``centres`` and ``widths`` in one unit (a label spans ``centre +- width / 2``); each
    label takes the lowest row whose last label ends before it begins.
    """
    ends: list[float] = []
    rows = []
    for c, w in zip(centres, widths, strict=True):
        left = c - w / 2
        row = next((r for r, end in enumerate(ends) if end <= left), len(ends))
        if row == len(ends):
            ends.append(c + w / 2)
        else:
            ends[row] = c + w / 2
        rows.append(row)
    return rows


def _leg_boundaries(axes: Any, result: MissionResult) -> int:
    """Dotted leg boundaries on every panel, leg numbers over the top one (staggered in
    rows where neighbours would overlap); returns the number of rows."""
    from matplotlib.transforms import blended_transform_factory

    for ax in axes:
        for tb in leg_boundary_times(result):
            ax.axvline(tb, color="0.45", ls=":", lw=0.8, zorder=0, gid="leg-boundary")
    # leg numbers (1-based, as in Table I) centred over each leg, above the top panel
    top = axes[0]
    legs = list(result.legs)  # in flight order
    if not legs:
        return 1
    top.set_xlim(*top.get_xlim())  # fixed now, so the label widths below hold
    x0, x1 = top.get_xlim()
    width_pt = top.get_position().width * top.figure.get_figwidth() * 72.0
    per_pt = (x1 - x0) / max(width_pt, 1.0)  # seconds of mission time per point
    centres = [0.5 * (leg.t_start + leg.t_end) for leg in legs]
    # 6-point digits are about 3.4 points wide; 2 points of air between labels
    widths = [(3.4 * len(str(leg.index + 1)) + 2.0) * per_pt for leg in legs]
    rows = leg_label_rows(centres, widths)
    tr = blended_transform_factory(top.transData, top.transAxes)
    for leg, c, row in zip(legs, centres, rows, strict=True):
        top.annotate(str(leg.index + 1), (c, 1.0), xycoords=tr, xytext=(0, 1.5 + LEG_LABEL_ROW * row),
                     textcoords="offset points", ha="center", va="bottom", fontsize=6, color="0.3",
                     annotation_clip=False)
    return max(rows) + 1


def _normalised(history: list[float]) -> np.ndarray:
    h = np.asarray(history, dtype=float)
    h = h[np.isfinite(h)]
    if h.size == 0:
        return h
    return h / h[-1] if h[-1] != 0 else h


def _stack(histories: list[np.ndarray]) -> np.ndarray:
    n = max(h.size for h in histories)
    return np.vstack([np.pad(h, (0, n - h.size), mode="edge") for h in histories])


def _no_history(plans: list[Any]) -> str:
    """What a panel says when its planner kept no DE history, e.g. 'graph planner: no DE history'."""
    def name(p: Any) -> str:
        return str(getattr(p, "method", "") or "?")

    methods = sorted({name(p) for p in plans if not p.history}) or sorted({name(p) for p in plans})
    if not plans:
        return "no plans in this mission"
    return f"{', '.join(methods)} planner: no DE history"


def plot_convergence(result: MissionResult, path: str | Path, *, dpi: int = DEFAULT_DPI) -> Path:
    """Write Fig. 11 (:func:`convergence_figure`) to ``path`` at ``dpi`` [dots per inch]."""
    dpi = mapplot.check_dpi(dpi)
    return _save(convergence_figure(result), path, dpi)


def convergence_figure(result: MissionResult) -> Any:
    """Fig. 11: best cost per DE generation for the local planner, the global
    planner and the whole mission (mean normalised local + global cost).

    Generation 1 is the initial population; the x-axis is logarithmic (DE
    gains most in its first generations).  Each history is divided by its
    final value, so every curve ends at 1.  A layer whose planner keeps no
    DE history (the graph or exact planner) gets a panel that says so
    instead of empty axes.  Returns the figure.
    """
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.9))
    fig.subplots_adjust(**CONVERGENCE_LAYOUT)
    local = [h for h in (_normalised(p.history) for p in result.local_plans if p.history) if h.size]
    glob = [h for h in (_normalised(p.history) for p in result.global_plans if p.history) if h.size]
    panels = (
        (axes[0], local, result.local_plans, "local planner (C_p / final)", "best C_p / final C_p"),
        (axes[1], glob, result.global_plans, "global planner (C_R / final)", "best C_R / final C_R"),
    )
    for ax, hs, plans, title, ylabel in panels:
        if hs:
            for h in hs:
                ax.plot(np.arange(1, h.size + 1), h, color="0.6", lw=0.6)
            mean = _stack(hs).mean(axis=0)
            ax.plot(np.arange(1, mean.size + 1), mean, color="black", lw=2, label=f"mean of {len(hs)} plans")
            ax.legend(fontsize=8)
            ax.set_xscale("log")
            _log_ticks(ax)
        else:
            _empty(ax, _no_history(plans))
        ax.set_title(title)
        ax.set_ylabel(ylabel)
    ax = axes[2]
    if local and glob:
        lm = _stack(local).mean(axis=0)
        gm = _stack(glob).mean(axis=0)
        n = max(lm.size, gm.size)
        lm = np.pad(lm, (0, n - lm.size), mode="edge")
        gm = np.pad(gm, (0, n - gm.size), mode="edge")
        ax.plot(np.arange(1, n + 1), lm + gm, color="tab:blue", lw=2)
        ax.set_xscale("log")
        _log_ticks(ax)
    else:
        missing = [_no_history(p) for h, p in ((local, result.local_plans), (glob, result.global_plans)) if not h]
        _empty(ax, "\n".join(missing))
    ax.set_title("whole mission (local + global, normalised)")
    ax.set_ylabel("sum of the normalised means")
    for ax in axes:
        ax.set_xlabel("generation (log scale)")
        ax.grid(alpha=0.3, which="both")
    return fig


def _empty(ax: Any, message: str) -> None:
    ax.text(0.5, 0.5, message, ha="center", va="center", transform=ax.transAxes, fontsize=10,
            color="0.3", gid="no-history")
    ax.set_xticks([])
    ax.set_yticks([])


def _station_name(i: int) -> str:
    return "the vehicle's position" if i < 0 else f"station {i + 1}"


def plot_leg_in_current(result: MissionResult, world: Any, path: str | Path, leg: int | None = None,
                        *, dpi: int = DEFAULT_DPI) -> Path:
    """Write Fig. 8 (:func:`leg_in_current_figure`) to ``path`` at ``dpi`` [dots per inch]."""
    dpi = mapplot.check_dpi(dpi)
    return _save(leg_in_current_figure(result, world, leg), path, dpi)


def leg_in_current_figure(result: MissionResult, world: Any, leg: int | None = None) -> Any:
    """Fig. 8: one leg's local path(s) over the current field at the leg's start time.

    The leg's start (a station, or the vehicle's position for a re-plan
    made between stations) and goal are marked; the title names both.
    ``leg`` (0-based) defaults to the leg whose path deviates most from the
    straight line.  Returns the figure.
    """
    plans = result.local_plans
    if not plans:
        fig, ax = plt.subplots()
        ax.text(0.5, 0.5, "no local plans", ha="center")
        return fig
    if leg is None:
        # The leg whose path deviates most from the straight line shows the current's effect best.
        def detour(lp: Any) -> float:
            pts = np.asarray(lp.points, dtype=float)
            straight = np.linalg.norm(pts[-1] - pts[0])
            return float(lp.length / straight) if straight > 0 else 1.0
        leg = max((lp for lp in plans if lp.kind == "plan"), key=detour, default=plans[0]).leg
    chosen = [lp for lp in plans if lp.leg == leg]
    if not chosen:
        from uuvplan.errors import ScenarioError

        raise ScenarioError(f"leg: the mission has no local plan for leg {leg} (0-based)")
    pts = np.vstack([np.asarray(lp.points, dtype=float) for lp in chosen])
    lo = pts[:, :2].min(axis=0)
    hi = pts[:, :2].max(axis=0)
    pad = max(600.0, 0.25 * float(np.max(hi - lo)))
    b = list(world.land.bounds)
    box = (max(b[0], lo[0] - pad), max(b[1], lo[1] - pad), min(b[2], hi[0] + pad), min(b[3], hi[1] + pad))
    anchor = _anchor(result, world)
    first = chosen[0]
    fig, ax = plt.subplots(figsize=(8, 8))
    fig.subplots_adjust(**LEG_LAYOUT)
    mapplot.draw_coast(ax, world.land, box)
    cm = mapplot.draw_current(ax, world.current, first.t0, box, land=world.land, n=70, colorbar=False)
    _colorbar(ax, cm, first.t0, anchor is not None)
    mapplot.draw_obstacles(ax, world.obstacles, first.t0)
    for lp in chosen:
        p = np.asarray(lp.points, dtype=float)
        ax.plot(p[:, 0], p[:, 1], color="tab:green" if lp.kind == "refine" else "black", lw=2,
                label=f"{lp.kind} ({lp.reason}) T = {lp.time:.0f} s", zorder=5)
    a, z = first.points[0], first.points[-1]
    ax.plot([a[0], z[0]], [a[1], z[1]], color="0.4", ls=":", label="straight line", zorder=5)
    ax.scatter([a[0]], [a[1]], s=130, marker="*", color=mapplot.START_COLOUR, edgecolor="black", lw=0.6,
               zorder=7, label=f"start: {_station_name(first.from_station)}", gid="leg-start")
    ax.scatter([z[0]], [z[1]], s=80, marker="s", color=mapplot.GOAL_COLOUR, edgecolor="black", lw=0.6,
               zorder=7, label=f"goal: {_station_name(first.to_station)}", gid="leg-goal")
    ax.set_xlim(box[0], box[2])
    ax.set_ylim(box[1], box[3])
    ax.set_aspect("equal")
    mapplot.decorate_map(
        ax, box, f"Leg {leg + 1}: {_station_name(first.from_station)} → {_station_name(first.to_station)}, "
        f"in the current at t = {first.t0:.0f} s", anchor=anchor, place=mapplot.place_name(world))
    handles, _ = ax.get_legend_handles_labels()
    handles += mapplot.obstacle_legend_handles(world.obstacles, first.t0)
    mapplot.legend_below(ax, handles, ncol=2)
    return fig


def _save(fig: Any, path: str | Path, dpi: int = DEFAULT_DPI) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    try:
        # trimmed as bbox_inches="tight" (the legend under the map stays inside the image) in
        # one render; each figure's layout is fixed when it is built, not by tight_layout
        mapplot.save_png_atomic(fig, p, dpi=dpi, trim=True)
    finally:
        plt.close(fig)
    return p
