"""Figure of a closed-loop flight: the plan's waypoints against the 6-DOF vehicle's track.

Top: the map (local frame, x east, y north, metres) with land, the waypoint
runs the vehicle was given and the track it flew, stations numbered; a zoom
on the leg with the largest cross-track error.  Bottom: the cross-track error
[m] along mission time, leg boundaries marked.  Matplotlib with the Agg
backend, one PNG at ``dpi`` dots per inch.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from uuvplan.report import mapplot
from uuvplan.report.mapplot import DEFAULT_DPI


def closed_loop_figure(flown: Any, world: Any = None) -> Any:
    """The figure of ``flown`` (:class:`uuvplan.closedloop.ClosedLoopResult`) in ``world`` (optional).

    Returns
    -------
    matplotlib.figure.Figure
    """
    tr = flown.track
    wp = np.asarray(flown.waypoints)
    fig = plt.figure(figsize=(11, 8.5))
    grid = fig.add_gridspec(2, 2, height_ratios=[2.2, 1.0])
    ax_map = fig.add_subplot(grid[0, 0])
    ax_zoom = fig.add_subplot(grid[0, 1])
    ax_xte = fig.add_subplot(grid[1, :])
    for ax in (ax_map, ax_zoom):
        if world is not None:
            x0, y0, x1, y1 = world.land.bounds
            ax.imshow(~world.land.water, origin="lower", extent=(x0, x1, y0, y1), cmap="Greys",
                      vmin=0, vmax=2.5, interpolation="nearest")
        ax.plot(wp[:, 0], wp[:, 1], "-", color="tab:blue", lw=1.0, label="plan (waypoint runs)")
        ax.plot(tr["x"], tr["y"], "-", color="tab:red", lw=0.8, label="flown (6-DOF REMUS 100)")
        ax.set_aspect("equal")
        ax.set_xlabel("x east [m]")
        ax.set_ylabel("y north [m]")
    rows = flown.station_rows
    labels = [flown.legs[0].from_station if flown.legs else 0] + [g.to_station for g in flown.legs]
    for row, station in zip(rows, labels, strict=False):
        ax_map.plot(wp[row, 0], wp[row, 1], "o", ms=4, color="k")
        ax_map.annotate(str(station + 1), (wp[row, 0], wp[row, 1]), textcoords="offset points",
                        xytext=(4, 4), fontsize=7)
    ax_map.set_title(f"closed loop: {flown.verdict}", fontsize=10)
    ax_map.legend(loc="best", fontsize=8, framealpha=0.8)
    legs = flown.legs
    if legs:
        worst = max(legs, key=lambda g: g.xte_max if np.isfinite(g.xte_max) else -1.0)
        seg = np.asarray(tr["segment"]).astype(int)
        a, b = rows[worst.index], rows[worst.index + 1]
        sel = (seg >= a) & (seg < b)
        if sel.any():
            xs, ys = np.asarray(tr["x"])[sel], np.asarray(tr["y"])[sel]
            k = int(np.argmax(np.abs(np.asarray(tr["xte"])[sel])))
            half = max(40.0, 4 * worst.xte_max)
            ax_zoom.set_xlim(xs[k] - half, xs[k] + half)
            ax_zoom.set_ylim(ys[k] - half, ys[k] + half)
            ax_zoom.set_title(f"leg {worst.index + 1}: largest cross-track error {worst.xte_max:.1f} m",
                              fontsize=10)
    t = np.asarray(tr["t"])
    ax_xte.plot(t, tr["xte"], color="tab:red", lw=0.7)
    ax_xte.axhline(0.0, color="0.5", lw=0.5)
    for g in legs:
        arrival = float(flown.waypoint_times[flown.station_rows[g.index + 1]]) + g.arrival_error
        if np.isfinite(arrival):
            ax_xte.axvline(arrival, color="0.8", lw=0.5)
    ax_xte.set_xlabel("mission time [s]")
    ax_xte.set_ylabel("cross-track error [m]\n(positive: right of the run)")
    fig.tight_layout()
    return fig


def plot_closed_loop(flown: Any, path: str | Path, world: Any = None, *, dpi: int = DEFAULT_DPI) -> Path:
    """Write :func:`closed_loop_figure` to ``path`` at ``dpi`` [dots per inch]; returns the path."""
    dpi = mapplot.check_dpi(dpi)
    fig = closed_loop_figure(flown, world)
    out = Path(path)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out
