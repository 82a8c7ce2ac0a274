"""Mission figures: the paper's Fig. 8 (a leg in the current), Fig. 9 (mission
map), Fig. 10 (surge, sway, yaw rate with limits) and Fig. 11 (cost
convergence).  Matplotlib with the Agg backend; every function writes one PNG.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from uuvplan.mission.result import MissionResult
from uuvplan.report import mapplot

_KM = 1000.0


def _km_axes(ax: Any, bounds: list[float] | tuple[float, ...]) -> None:
    ax.set_xlim(bounds[0], bounds[2])
    ax.set_ylim(bounds[1], bounds[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")


def plot_mission_map(result: MissionResult, world: Any, path: str | Path, t: float | None = None) -> Path:
    """Fig. 9: coast, current, stations with drift bounds, global routes (valid
    black dashed, discarded orange dashed), local paths (black), refinements
    (green), obstacles with their uncertainty circles, visit order."""
    t_show = result.mission_time if t is None else t
    fig, ax = plt.subplots(figsize=(9, 8.5))
    bounds = list(world.land.bounds)
    mapplot.draw_coast(ax, world.land)
    mapplot.draw_current(ax, world.current, 0.0, tuple(bounds), colorbar=True)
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
    _km_axes(ax, bounds)
    ax.set_title(
        f"Mission map: visited {'-'.join(str(s + 1) for s in result.visited_stations)}\n"
        f"value {result.total_value:g}, residual {result.residual_time:.0f} s, "
        f"{result.n_global_replans} global re-plans, {result.n_local_refinements} refinements"
    )
    ax.legend(loc="upper right", fontsize=7, framealpha=0.85)
    return _save(fig, path)


def plot_kinematics(result: MissionResult, limits: Any, path: str | Path) -> Path:
    """Fig. 10: what was flown, against the limits the verdict is judged by.

    The executed series of the mission trace (``result.executed``: the
    water-referenced surge and sway, the turn rate at every vertex and
    junction, the through-water speed, all from the one kinematic model in
    the true current) are exactly the quantities the flown-violation check
    uses.  Limits are dashed red; every flown violation is shaded.  A trace
    without executed series (schema version 1) falls back to the planned
    paths' series.
    """
    lim = dict(result.limits) if result.limits else (limits.to_dict() if limits is not None else {})
    panels = [
        ("surge", "surge [m/s]", 1.0, (None, lim.get("surge_max"))),
        ("sway", "sway [m/s]", 1.0, (-lim["sway_max"], lim["sway_max"]) if "sway_max" in lim else (None, None)),
        ("yaw_rate", "yaw rate [deg/s]", 180.0 / np.pi,
         tuple(np.degrees([-lim["yaw_rate_max"], lim["yaw_rate_max"]])) if "yaw_rate_max" in lim else (None, None)),
        ("water_speed", "through-water speed [m/s]", 1.0, (None, lim.get("speed"))),
    ]
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 9), sharex=True)
    ex = result.executed
    if ex.get("t"):
        for ax, (key, _, scale, _) in zip(axes, panels, strict=True):
            tkey = "t_turn" if key == "yaw_rate" else "t"
            ax.plot(np.asarray(ex[tkey]), np.asarray(ex[key]) * scale, lw=0.7, color="black")
        title = "Flown: water-referenced surge, sway, yaw rate (red dashed: limits; shaded: flown violations)"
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
    for ax, (key, label, _, bounds) in zip(axes, panels, strict=True):
        for v in bounds:
            if v is not None:
                ax.axhline(float(v), color="tab:red", ls="--", lw=1)
        for rec in result.violations:
            if rec.quantity == key or (key == "water_speed" and rec.quantity == "holding"):
                ax.axvspan(rec.t_start, max(rec.t_end, rec.t_start + 1.0), color="tab:red", alpha=0.25, lw=0)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[-1].set_ylim(bottom=0.0)
    axes[-1].set_xlabel("mission time [s]")
    n = len(result.violations)
    axes[0].set_title(f"{title}; {n} flown violation{'s' if n != 1 else ''}", fontsize=9)
    return _save(fig, path)


def _normalised(history: list[float]) -> np.ndarray:
    h = np.asarray(history, dtype=float)
    h = h[np.isfinite(h)]
    if h.size == 0:
        return h
    return h / h[-1] if h[-1] != 0 else h


def _stack(histories: list[np.ndarray]) -> np.ndarray:
    n = max(h.size for h in histories)
    return np.vstack([np.pad(h, (0, n - h.size), mode="edge") for h in histories])


def plot_convergence(result: MissionResult, path: str | Path) -> Path:
    """Fig. 11: best cost per DE generation for the local planner, the global
    planner and the whole mission (mean normalised local + global cost)."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    local = [_normalised(p.history) for p in result.local_plans if p.history]
    glob = [_normalised(p.history) for p in result.global_plans if p.history]
    local = [h for h in local if h.size]
    glob = [h for h in glob if h.size]
    for ax, hs, title in ((axes[0], local, "local planner (C_p / final)"), (axes[1], glob, "global planner (C_R / final)")):
        for h in hs:
            ax.plot(h, color="0.6", lw=0.6)
        if hs:
            ax.plot(_stack(hs).mean(axis=0), color="black", lw=2, label="mean")
            ax.legend()
        ax.set_title(title)
        ax.set_xlabel("generation")
        ax.grid(alpha=0.3)
    if local and glob:
        lm = _stack(local).mean(axis=0)
        gm = _stack(glob).mean(axis=0)
        n = max(lm.size, gm.size)
        lm = np.pad(lm, (0, n - lm.size), mode="edge")
        gm = np.pad(gm, (0, n - gm.size), mode="edge")
        axes[2].plot(lm + gm, color="tab:blue", lw=2)
    axes[2].set_title("whole mission (local + global, normalised)")
    axes[2].set_xlabel("generation")
    axes[2].grid(alpha=0.3)
    axes[0].set_ylabel("normalised best cost")
    return _save(fig, path)


def plot_leg_in_current(result: MissionResult, world: Any, path: str | Path, leg: int | None = None) -> Path:
    """Fig. 8: one leg's local path(s) over the current field at the leg's start time."""
    plans = result.local_plans
    if not plans:
        fig, ax = plt.subplots()
        ax.text(0.5, 0.5, "no local plans", ha="center")
        return _save(fig, path)
    if leg is None:
        # The leg whose path deviates most from the straight line shows the current's effect best.
        def detour(lp: Any) -> float:
            pts = np.asarray(lp.points, dtype=float)
            straight = np.linalg.norm(pts[-1] - pts[0])
            return float(lp.length / straight) if straight > 0 else 1.0
        leg = max((lp for lp in plans if lp.kind == "plan"), key=detour, default=plans[0]).leg
    chosen = [lp for lp in plans if lp.leg == leg]
    pts = np.vstack([np.asarray(lp.points, dtype=float) for lp in chosen])
    lo = pts[:, :2].min(axis=0)
    hi = pts[:, :2].max(axis=0)
    pad = max(600.0, 0.25 * float(np.max(hi - lo)))
    b = list(world.land.bounds)
    box = (max(b[0], lo[0] - pad), max(b[1], lo[1] - pad), min(b[2], hi[0] + pad), min(b[3], hi[1] + pad))
    fig, ax = plt.subplots(figsize=(8, 7))
    mapplot.draw_coast(ax, world.land)
    mapplot.draw_current(ax, world.current, chosen[0].t0, box, colorbar=True)
    mapplot.draw_obstacles(ax, world.obstacles, chosen[0].t0)
    for lp in chosen:
        p = np.asarray(lp.points, dtype=float)
        ax.plot(p[:, 0], p[:, 1], color="tab:green" if lp.kind == "refine" else "black", lw=2,
                label=f"{lp.kind} ({lp.reason}) T={lp.time:.0f} s")
    a, z = chosen[0].points[0], chosen[0].points[-1]
    ax.plot([a[0], z[0]], [a[1], z[1]], color="0.4", ls=":", label="straight line")
    ax.set_xlim(box[0], box[2])
    ax.set_ylim(box[1], box[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    first = chosen[0]
    ax.set_title(f"Leg {leg + 1}: station {first.from_station + 1 if first.from_station >= 0 else 'v'} "
                 f"→ {first.to_station + 1} in the current at t = {first.t0:.0f} s")
    ax.legend(fontsize=7, loc="best")
    return _save(fig, path)


def _save(fig: Any, path: str | Path) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p
