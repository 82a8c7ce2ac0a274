"""Reusable map layers on a matplotlib Axes: coast, current, stations, obstacles.

Each ``draw_*`` function draws one layer in the local frame (x east, y north,
metres) and returns what it drew, so figures (the scenario view, the paper's
Fig. 9 mission map) compose them.  :func:`render_scenario` writes the scenario
figure.  Matplotlib runs with the Agg backend (no screen needed).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import PatchCollection
from matplotlib.colors import ListedColormap
from matplotlib.patches import Circle, Patch
from numpy.typing import NDArray

# kept apart so that their callers need no matplotlib; still reachable here as they were
from uuvplan.report.figure_basics import DEFAULT_DPI as DEFAULT_DPI
from uuvplan.report.figure_basics import PLACE_NAMES as PLACE_NAMES
from uuvplan.report.figure_basics import check_dpi, place_name

FloatArray = NDArray[np.float64]

#: Colours shared by the map figures (the paper draws drift bounds in purple).
LAND_COLOUR = "#d8c8a0"
WATER_COLOUR = "#eaf3fb"
FIXED_COLOUR = "tab:blue"
DRIFTING_COLOUR = "tab:purple"
START_COLOUR = "tab:green"
GOAL_COLOUR = "tab:red"

def _anchor_of(anchor: Any) -> Any:
    """A GeoAnchor from a GeoAnchor, a ``{"lon", "lat"}`` dict or None."""
    from uuvplan.geo import GeoAnchor

    if anchor is None or isinstance(anchor, GeoAnchor):
        return anchor
    return GeoAnchor.from_dict(dict(anchor))


def map_projection(anchor: Any) -> Any:
    """The :class:`~uuvplan.geo.LocalProjection` of ``anchor`` (a GeoAnchor or a
    ``{"lon", "lat"}`` dict) that the lon/lat ticks use, built once per anchor.

    Building pyproj's transformer takes 30 ms and the mission map and the leg's close-up
    share an anchor; built before a fork (:mod:`uuvplan.report.figure_worker`), it spares
    the child opening PROJ's database on a connection it inherited.
    """
    return _projection(_anchor_of(anchor))


@functools.lru_cache(maxsize=8)
def _projection(anchor: Any) -> Any:
    return anchor.projection()


def round_degree_ticks(lo: float, hi: float, max_ticks: int = 7) -> tuple[FloatArray, int]:
    """Tick values [deg] in ``lo..hi``: whole multiples of the smallest 1, 2 or 5 x 10^k degree
    step that gives at most ``max_ticks`` ticks, and the decimals that write them exactly.

    Round values in degrees (0.02 deg: 148.78, 148.80, 148.82), each placed where it lies,
    so equal steps read as equal; no label is a rounded, unequal-looking value.
    """
    lo, hi = min(lo, hi), max(lo, hi)
    span = max(hi - lo, 1e-9)
    k = int(np.floor(np.log10(span / max_ticks))) - 1
    while True:
        for m in (1, 2, 5):
            step = m * 10.0**k
            first, last = int(np.ceil(lo / step - 1e-9)), int(np.floor(hi / step + 1e-9))
            if last - first + 1 <= max_ticks:
                return np.arange(first, last + 1, dtype=np.float64) * step, max(0, -k)
        k += 1


def _deg_formatter(decimals: int, pos: str, neg: str) -> Any:
    from matplotlib.ticker import FuncFormatter

    def text(v: float, _: Any = None) -> str:
        r = round(float(v), decimals)
        return f"{abs(r):.{decimals}f}°{pos if r >= 0 else neg}"

    return FuncFormatter(text)


def _interp(x: Any, xp: FloatArray, fp: FloatArray) -> Any:
    """``np.interp`` extended linearly beyond the ends (a tick just outside the map must
    land outside it, not be clamped onto the edge)."""
    x = np.asarray(x, dtype=float)
    y = np.interp(x, xp, fp)
    lo_slope = (fp[1] - fp[0]) / (xp[1] - xp[0])
    hi_slope = (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
    y = np.where(x < xp[0], fp[0] + (x - xp[0]) * lo_slope, y)
    return np.where(x > xp[-1], fp[-1] + (x - xp[-1]) * hi_slope, y)


def map_colorbar(ax: Any, mappable: Any, label: str, *, pad: float = 0.1) -> Any:
    """A colourbar exactly as tall as the map, ``pad`` inches to its right."""
    from mpl_toolkits.axes_grid1 import make_axes_locatable

    cax = make_axes_locatable(ax).append_axes("right", size="3.5%", pad=pad)
    return ax.figure.colorbar(mappable, cax=cax, label=label)


def draw_lonlat_axes(ax: Any, anchor: Any, bounds: tuple[float, ...] | list[float]) -> tuple[Any, Any] | None:
    """Longitude ticks on the top edge and latitude ticks on the right edge of a local-metre map.

    ``anchor`` (:class:`~uuvplan.geo.GeoAnchor` or a ``{"lon", "lat"}`` dict)
    geo-references the frame; the conversion is the project's transverse
    Mercator projection (:class:`~uuvplan.geo.LocalProjection`, pyproj).  In
    that projection a meridian is not exactly a grid line, so each tick reads
    the longitude *along the top edge* (y = ymax) and the latitude *along the
    right edge* (x = xmax), as the axis labels say.  Returns the two secondary
    axes, or None without an anchor.
    """
    a = _anchor_of(anchor)
    if a is None:
        return None
    proj = _projection(a)
    x0, y0, x1, y1 = (float(v) for v in bounds)
    xs = np.linspace(x0, x1, 201)
    ys = np.linspace(y0, y1, 201)
    lon_top, _ = proj.to_lonlat(xs, np.full_like(xs, y1))
    _, lat_right = proj.to_lonlat(np.full_like(ys, x1), ys)

    def x_to_lon(x: Any) -> Any:
        return _interp(x, xs, lon_top)

    def lon_to_x(lon: Any) -> Any:
        return _interp(lon, lon_top, xs)

    def y_to_lat(y: Any) -> Any:
        return _interp(y, ys, lat_right)

    def lat_to_y(lat: Any) -> Any:
        return _interp(lat, lat_right, ys)

    from matplotlib.ticker import FixedLocator

    top = ax.secondary_xaxis("top", functions=(x_to_lon, lon_to_x))
    lons, lon_decimals = round_degree_ticks(float(lon_top.min()), float(lon_top.max()))
    top.xaxis.set_major_locator(FixedLocator(lons.tolist()))
    top.xaxis.set_major_formatter(_deg_formatter(lon_decimals, "E", "W"))
    top.set_xlabel("longitude along the top edge (WGS 84)", fontsize=8)
    top.tick_params(labelsize=7)
    right = ax.secondary_yaxis("right", functions=(y_to_lat, lat_to_y))
    lats, lat_decimals = round_degree_ticks(float(lat_right.min()), float(lat_right.max()))
    right.yaxis.set_major_locator(FixedLocator(lats.tolist()))
    right.yaxis.set_major_formatter(_deg_formatter(lat_decimals, "N", "S"))
    right.set_ylabel("latitude along the right edge (WGS 84)", fontsize=8)
    right.tick_params(labelsize=7)
    return top, right


def nice_length(target: float) -> float:
    """The largest 1, 2 or 5 x 10^k not above ``target`` [m] (a scale bar's length)."""
    if not target > 0:
        return 1.0
    k = 10.0 ** np.floor(np.log10(target))
    return float(max(m * k for m in (1.0, 2.0, 5.0) if m * k <= target + 1e-9 * k))


#: Where a scale bar may stand, in order of preference (matplotlib ``loc`` names).
SCALE_BAR_PLACES = ("lower left", "lower right", "upper left", "upper right", "lower center",
                    "upper center", "center left", "center right")


def _drawn_points(ax: Any) -> FloatArray:
    """What is drawn on a map, as points in axes fractions (0..1 inside the axes): the
    vertices of lines (densified, so a long straight route counts along its length),
    markers, circle outlines and the anchors of text labels.  Background layers (the
    coast image and its contour, the streamlines) are left out: a box may cover them."""
    from matplotlib.text import Annotation

    to_axes = ax.transData + ax.transAxes.inverted()
    chunks = []
    for line in ax.get_lines():
        xy = np.asarray(line.get_xydata(), dtype=float)
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if len(xy) == 0:
            continue
        a = to_axes.transform(xy)
        if len(a) > 1:  # a point every 0.5 % of the axes along the line
            d = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(a, axis=0).T))])
            u = np.arange(0.0, d[-1] + 0.005, 0.005)
            a = np.column_stack([np.interp(u, d, a[:, 0]), np.interp(u, d, a[:, 1])])
        chunks.append(a)
    for coll in ax.collections:
        if isinstance(coll, PatchCollection):
            for path in coll.get_paths():
                chunks.append(to_axes.transform(np.asarray(path.vertices, dtype=float)))
        elif type(coll).__name__ == "PathCollection":  # scatter markers
            offsets = np.asarray(coll.get_offsets(), dtype=float).reshape(-1, 2)
            if len(offsets):
                chunks.append(to_axes.transform(offsets))
    for text in ax.texts:
        if isinstance(text, Annotation) and isinstance(text.xy, tuple | list | np.ndarray):
            chunks.append(to_axes.transform(np.asarray([text.xy], dtype=float)))
    return np.vstack(chunks) if chunks else np.zeros((0, 2))


def free_place(ax: Any, width: float, height: float, places: tuple[str, ...] = SCALE_BAR_PLACES,
               margin: float = 0.03) -> str:
    """The first of ``places`` whose box (``width`` x ``height`` in axes fractions, at that
    corner or edge) covers the fewest drawn points (:func:`_drawn_points`, ``margin`` around
    the box for the labels beside markers)."""
    pts = _drawn_points(ax)
    best, fewest = places[0], None
    for place in places:
        v, h = place.split()
        x0 = {"left": 0.0, "right": 1.0 - width, "center": 0.5 - width / 2}[h]
        y0 = {"lower": 0.0, "upper": 1.0 - height, "center": 0.5 - height / 2}[v]
        inside = ((pts[:, 0] > x0 - margin) & (pts[:, 0] < x0 + width + margin)
                  & (pts[:, 1] > y0 - margin) & (pts[:, 1] < y0 + height + margin))
        n = int(inside.sum())
        if fewest is None or n < fewest:
            best, fewest = place, n
        if n == 0:
            break
    return best


def draw_scale_bar(ax: Any, bounds: tuple[float, ...] | list[float], *, fraction: float = 0.2,
                   loc: str | None = None) -> Any:
    """A scale bar about ``fraction`` of the map's width long (a round 1/2/5 length, m or km).

    ``loc`` (a matplotlib location) places it; by default it goes where nothing is drawn yet
    (:func:`free_place`: draw it after the stations, paths and labels), the lower left when
    that is free.  The chosen place is kept as ``bar.uuvplan_loc``.
    """
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    length = nice_length(fraction * (float(bounds[2]) - float(bounds[0])))
    label = f"{length / 1000:g} km" if length >= 1000 else f"{length:g} m"
    if loc is None:
        # the box: the bar plus its padding, and a line of 8-point text over it [axes fractions]
        w_in, h_in = ax.get_position().width * ax.figure.get_figwidth(), \
            ax.get_position().height * ax.figure.get_figheight()
        width = length / (float(bounds[2]) - float(bounds[0])) + 0.35 / max(w_in, 1e-3)
        height = 0.45 / max(h_in, 1e-3)
        loc = free_place(ax, width + 0.012, height + 0.012)
    bar = AnchoredSizeBar(ax.transData, length, label, loc, pad=0.4, borderpad=0.6, sep=3,
                          color="black", frameon=True, size_vertical=0, fontproperties={"size": 8})
    bar.patch.set_alpha(0.8)
    bar.set_zorder(9)
    ax.add_artist(bar)
    bar.uuvplan_length = length  # for checks: the length the bar stands for [m]
    bar.uuvplan_loc = loc
    return bar


def place_line(place: str | None, anchor: Any = None) -> str:
    """One title line naming the place and the origin's lon/lat ("" when neither is known)."""
    a = _anchor_of(anchor)
    origin = "" if a is None else (
        f"origin {abs(a.lat):.3f}°{'N' if a.lat >= 0 else 'S'} {abs(a.lon):.3f}°{'E' if a.lon >= 0 else 'W'}")
    if place and origin:
        return f"{place} ({origin})"
    return place or origin


def decorate_map(ax: Any, bounds: tuple[float, ...] | list[float], title: str, *, anchor: Any = None,
                 place: str | None = None, fontsize: float = 10) -> None:
    """Metre axis labels, a scale bar, lon/lat ticks (when geo-referenced) and the title,
    whose first line names the place (:func:`place_line`) when it is known."""
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    draw_scale_bar(ax, bounds)
    draw_lonlat_axes(ax, anchor, bounds)
    head = place_line(place, anchor)
    ax.set_title(f"{head}\n{title}" if head else title, fontsize=fontsize)


def obstacle_legend_handles(obstacles: Any, t: float, growth: tuple[float, ...] = (600.0, 1200.0)) -> list[Any]:
    """Legend entries for what :func:`draw_obstacles` draws (none without obstacles)."""
    if obstacles is None or obstacles.count == 0:
        return []
    grown = ", ".join(f"+{g:g} s" for g in growth)
    return [
        Patch(facecolor="black", edgecolor="black", alpha=0.35, label=f"obstacle at t = {t:.0f} s"),
        Patch(facecolor="none", edgecolor="black", ls="--", lw=0.7,
              label=f"uncertainty circle ({grown})"),
    ]


def drift_legend_handle() -> Any:
    """Legend entry of a drifting sensor's motion bound."""
    return Patch(facecolor=DRIFTING_COLOUR, edgecolor=DRIFTING_COLOUR, alpha=0.18, label="drift bound")


def legend_below(ax: Any, handles: list[Any], ncol: int = 3) -> Any:
    """The legend under the map (outside the axes), so it hides nothing drawn."""
    return ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=ncol,
                     fontsize=7, frameon=False)


def draw_coast(ax: Any, land: Any, box: tuple[float, float, float, float] | None = None) -> Any:
    """Land (sand) and water (pale blue) of a :class:`~uuvplan.env.landmask.LandMask`.

    Returns the image.  Row 0 of the mask is south, so it is drawn with
    ``origin="lower"`` over the mask's bounds.  ``box`` (xmin, ymin, xmax, ymax [m]):
    only the cells that cover it are drawn (a leg's close-up: the image resampled and
    the coastline traced on a ninth of the mask, not all of it); the axes keep the
    mask's bounds either way.
    """
    xmin, ymin, xmax, ymax = land.bounds
    water = np.asarray(land.water, dtype=float)
    ny, nx = water.shape
    xs = np.linspace(xmin, xmax, nx)  # the coastline's grid (as ever: the cells' corners)
    ys = np.linspace(ymin, ymax, ny)
    c0, c1, r0, r1 = 0, nx, 0, ny
    if box is not None:
        dx, dy = (xmax - xmin) / nx, (ymax - ymin) / ny
        # a cell of margin, so that the edge of the box is drawn as before
        c0 = int(np.clip(np.floor((box[0] - xmin) / dx) - 1, 0, nx - 1))
        c1 = int(np.clip(np.ceil((box[2] - xmin) / dx) + 2, c0 + 1, nx))
        r0 = int(np.clip(np.floor((box[1] - ymin) / dy) - 1, 0, ny - 1))
        r1 = int(np.clip(np.ceil((box[3] - ymin) / dy) + 2, r0 + 1, ny))
    part = water[r0:r1, c0:c1]
    cmap = ListedColormap([LAND_COLOUR, WATER_COLOUR])
    x0, x1 = xmin + c0 * (xmax - xmin) / nx, xmin + c1 * (xmax - xmin) / nx
    y0, y1 = ymin + r0 * (ymax - ymin) / ny, ymin + r1 * (ymax - ymin) / ny
    img = ax.imshow(part, origin="lower", extent=(x0, x1, y0, y1), cmap=cmap, vmin=0.0, vmax=1.0,
                    interpolation="nearest", zorder=0)
    if min(part.shape) > 1 and part.min() < 0.5 < part.max():  # a coastline: land and water
        ax.contour(xs[c0:c1], ys[r0:r1], part, levels=[0.5], colors="#8a7a50", linewidths=0.6, zorder=1)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    return img


def draw_current(
    ax: Any,
    field: Any,
    t: float,
    bounds: tuple[float, float, float, float],
    *,
    land: Any = None,
    n: int = 60,
    style: str = "streamlines",
    colorbar: bool = True,
    cmap: str = "viridis",
) -> Any:
    """The current at time ``t`` [s] as streamlines (or ``style="quiver"``) coloured by speed.

    ``field`` is a :class:`~uuvplan.env.currents.CurrentField`; it is sampled on
    an ``n`` x ``n`` grid over ``bounds`` [m] (cells on ``land`` are left out).
    Adds a colourbar labelled in m/s unless ``colorbar=False``.  Returns the
    mappable (for a shared colourbar).
    """
    if style not in ("streamlines", "quiver"):
        raise ValueError(f"style must be 'streamlines' or 'quiver', got {style!r}")
    xmin, ymin, xmax, ymax = bounds
    sample = sampled_current(field, t, bounds, land=land, n=n, lines=style == "streamlines")
    gx, gy, u, v, speed = sample.gx, sample.gy, sample.u, sample.v, sample.speed
    vmax = float(np.nanmax(speed)) if np.isfinite(speed).any() and np.nanmax(speed) > 0 else 1.0
    norm = matplotlib.colors.Normalize(0.0, vmax)
    if style == "quiver":
        step = max(1, n // 25)
        sl = (slice(None, None, step), slice(None, None, step))
        mappable = ax.quiver(gx[sl], gy[sl], u[sl], v[sl], speed[sl], cmap=cmap, norm=norm,
                             zorder=2, alpha=0.9)
    elif style == "streamlines":
        if np.nanmax(np.nan_to_num(speed)) > 0:
            mappable = _draw_streamlines(ax, (xmin, ymin, xmax, ymax), sample.lines, speed, cmap, norm)
        else:
            mappable = matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)
    if colorbar:
        map_colorbar(ax, mappable, f"current speed at t = {float(t):.0f} s [m/s]")
    return mappable


#: Spacing of the current's streamlines (``streamplot``'s density: 30 x this lines a side).
STREAMLINE_DENSITY = 1.4


@dataclass(frozen=True)
class CurrentSample:
    """A current sampled on an ``n`` x ``n`` grid (:func:`sampled_current`); arrays not to be changed.

    ``gx, gy`` the grid [m], ``u, v`` the velocity [m/s] (NaN on land), ``speed`` its
    magnitude [m/s]; ``lines`` the streamlines in map fractions
    (:func:`uuvplan.report.streamlines.trace_streamlines`), None when not traced.
    """

    gx: FloatArray
    gy: FloatArray
    u: FloatArray
    v: FloatArray
    speed: FloatArray
    lines: list[FloatArray] | None


#: The last samples of :func:`sampled_current`: key -> (field, land, sample).
_SAMPLES: dict[tuple[Any, ...], tuple[Any, Any, CurrentSample]] = {}
#: How many samples are kept (a report draws two maps of one world).
SAMPLES_KEPT = 4


def sampled_current(field: Any, t: float, bounds: tuple[float, float, float, float], *, land: Any = None,
                    n: int = 60, lines: bool = True) -> CurrentSample:
    """``field`` at time ``t`` [s] on an ``n`` x ``n`` grid over ``bounds`` [m], cells on
    ``land`` left out (NaN), with its streamlines when ``lines``.

    The last :data:`SAMPLES_KEPT` samples are kept, by field, time, bounds, land and ``n``:
    the figure standby (:mod:`uuvplan.report.figure_standby`) samples the mission map's
    current while the vehicle flies, and the map then draws from it.  A field or mask is
    never changed once built, so the same objects give the same sample.
    """
    key = (id(field), float(t), tuple(float(b) for b in bounds), id(land), int(n))
    hit = _SAMPLES.get(key)
    if hit is not None and hit[0] is field and hit[1] is land and (hit[2].lines is not None or not lines):
        return hit[2]
    xmin, ymin, xmax, ymax = bounds
    gx, gy = np.meshgrid(np.linspace(xmin, xmax, n), np.linspace(ymin, ymax, n))
    u, v = field.velocity(float(t), gx, gy)
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    if land is not None:
        wet = land.is_water(gx, gy)
        u = np.where(wet, u, np.nan)
        v = np.where(wet, v, np.nan)
    speed = np.hypot(u, v)
    traced = None
    if lines and np.nanmax(np.nan_to_num(speed)) > 0:
        from uuvplan.report.streamlines import trace_streamlines

        # in map fractions, so that the spacing and the step are the same along x and y
        traced = trace_streamlines(u / (xmax - xmin), v / (ymax - ymin), density=STREAMLINE_DENSITY)
    elif lines:
        traced = []
    sample = CurrentSample(gx, gy, u, v, speed, traced)
    while len(_SAMPLES) >= SAMPLES_KEPT:
        del _SAMPLES[next(iter(_SAMPLES))]
    _SAMPLES[key] = (field, land, sample)
    return sample


def _draw_streamlines(ax: Any, bounds: tuple[float, float, float, float], lines: Any, speed: FloatArray,
                      cmap: str, norm: Any) -> Any:
    """Streamlines ``lines`` (in map fractions of ``bounds``; they stop on land), coloured
    by ``speed`` (sampled on a grid over ``bounds``), with an arrowhead halfway along each;
    returns the lines' LineCollection (the mappable for a colourbar).

    Traced by :func:`uuvplan.report.streamlines.trace_streamlines` (all seeds at once,
    :func:`sampled_current`) rather than ``Axes.streamplot`` (one seed at a time in Python,
    five times slower), with ``streamplot``'s spacing rule and look: line width 0.8, small
    filled arrowheads.
    """
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.transforms import Affine2D

    from uuvplan.report.streamlines import bilinear

    xmin, ymin, xmax, ymax = bounds
    wx, wy = xmax - xmin, ymax - ymin
    ny, nx = speed.shape
    segments, colours, heads, head_colour, angles = [], [], [], [], []
    for line in lines:
        xy = np.column_stack([xmin + line[:, 0] * wx, ymin + line[:, 1] * wy])
        s = bilinear(speed, line[:, 0] * (nx - 1), line[:, 1] * (ny - 1))
        segments.append(np.stack([xy[:-1], xy[1:]], axis=1))
        colours.append(0.5 * (s[:-1] + s[1:]))
        mid = len(xy) // 2  # halfway along: the points are one step apart
        d = xy[min(mid + 1, len(xy) - 1)] - xy[max(mid - 1, 0)]
        heads.append(xy[mid])
        head_colour.append(s[mid])
        angles.append(np.arctan2(d[1], d[0]))  # the maps are drawn at equal aspect
    segs: Any = np.concatenate(segments) if segments else np.zeros((0, 2, 2))  # (k, 2, 2): one per step
    lc = LineCollection(segs, cmap=cmap, norm=norm, linewidths=0.8, zorder=2, capstyle="round")
    lc.set_array(np.concatenate(colours) if colours else np.zeros(0))
    ax.add_collection(lc, autolim=False)
    if heads:
        # one triangle per line, 4.4 x 4 points (as streamplot's arrowsize 0.8 looks), along it
        tri = np.array([[2.6, 0.0], [-1.8, 2.0], [-1.8, -2.0]])
        a = np.asarray(angles)
        c, s_ = np.cos(a)[:, None], np.sin(a)[:, None]
        verts: Any = np.stack([c * tri[:, 0] - s_ * tri[:, 1], s_ * tri[:, 0] + c * tri[:, 1]], axis=-1)
        arrows = PolyCollection(verts, offsets=np.asarray(heads), offset_transform=ax.transData,
                                transform=Affine2D().scale(1 / 72) + ax.figure.dpi_scale_trans,
                                cmap=cmap, norm=norm, edgecolors="none", zorder=2)
        arrows.set_array(np.asarray(head_colour))
        ax.add_collection(arrows, autolim=False)
    return lc


def _station_data(source: Any, t: float | None) -> dict[str, Any]:
    """Positions and attributes from a Snapshot (broadcast) or a SensorNetwork (truth)."""
    if hasattr(source, "broadcast_positions"):  # a SensorNetwork
        tt = 0.0 if t is None else float(t)
        return {"positions": source.true_positions(tt), "alive": source.alive(tt),
                "drifting": source.drifting, "anchors": source.anchors, "bounds": source.bounds,
                "start": source.start, "goal": source.goal, "values": source.values}
    return {"positions": source.positions, "alive": source.alive, "drifting": source.drifting,
            "anchors": source.anchors, "bounds": source.bounds, "start": source.start,
            "goal": source.goal, "values": source.values}


def draw_stations(
    ax: Any, source: Any, t: float | None = None, *, labels: bool = True, show_dead: bool = True
) -> dict[str, Any]:
    """Stations: fixed (circles), drifting (diamonds, their motion bound in purple),
    start and goal marked, dead ones as grey crosses; labels 1-based as in the paper.

    ``source`` is a :class:`~uuvplan.env.world.Snapshot` (broadcast positions)
    or a :class:`~uuvplan.env.stations.SensorNetwork` (true positions at ``t``,
    default 0).  Returns the drawn artists by kind.
    """
    d = _station_data(source, t)
    pos = np.asarray(d["positions"], dtype=float)
    alive = np.asarray(d["alive"], dtype=bool)
    drifting = np.asarray(d["drifting"], dtype=bool)
    anchors = np.asarray(d["anchors"], dtype=float)
    bounds = np.asarray(d["bounds"], dtype=float)
    start, goal = int(d["start"]), int(d["goal"])
    special = np.zeros(pos.shape[0], dtype=bool)
    special[[start, goal]] = True
    out: dict[str, Any] = {}
    circles = [Circle((anchors[i, 0], anchors[i, 1]), bounds[i]) for i in np.flatnonzero(drifting)]
    if circles:
        out["bounds"] = ax.add_collection(PatchCollection(
            circles, facecolor=DRIFTING_COLOUR, edgecolor=DRIFTING_COLOUR, alpha=0.18, lw=0.8,
            zorder=3))
    fixed = ~drifting & alive & ~special
    drift = drifting & alive & ~special
    out["fixed"] = ax.scatter(pos[fixed, 0], pos[fixed, 1], s=28, marker="o", color=FIXED_COLOUR,
                              edgecolor="white", lw=0.5, zorder=6, label="fixed station")
    out["drifting"] = ax.scatter(pos[drift, 0], pos[drift, 1], s=30, marker="D", color=DRIFTING_COLOUR,
                                 edgecolor="white", lw=0.5, zorder=6,
                                 label="drifting sensor (motion bound)")
    if show_dead and (~alive).any():
        out["dead"] = ax.scatter(pos[~alive, 0], pos[~alive, 1], s=30, marker="x", color="grey",
                                 zorder=6, label="dead station")
    out["start"] = ax.scatter(*pos[start, :2], s=110, marker="*", color=START_COLOUR, edgecolor="black",
                              lw=0.6, zorder=7, label=f"start (station {start + 1})")
    out["goal"] = ax.scatter(*pos[goal, :2], s=70, marker="s", color=GOAL_COLOUR, edgecolor="black",
                             lw=0.6, zorder=7, label=f"goal (station {goal + 1})")
    if labels:
        out["labels"] = [
            ax.annotate(str(i + 1), pos[i, :2], xytext=(4, 4), textcoords="offset points", fontsize=7,
                        zorder=8, color="black" if alive[i] else "grey")
            for i in range(pos.shape[0])
        ]
    return out


def draw_obstacles(
    ax: Any, obstacles: Any, t: float, *, growth: tuple[float, ...] = (600.0, 1200.0)
) -> dict[str, Any]:
    """Obstacles at time ``t`` [s]: collision circles (with their uncertainty) filled
    translucent black, and dashed rings where the prediction from ``t`` puts them
    ``growth`` seconds later (the uncertainty propagation).  Returns the artists."""
    out: dict[str, Any] = {}
    if obstacles is None or obstacles.count == 0:
        return out
    cx, cy, r = (np.asarray(a, dtype=float) for a in obstacles.circles(float(t)))
    patches = [Circle((x, y), rr) for x, y, rr in zip(cx, cy, r, strict=True)]
    out["now"] = ax.add_collection(PatchCollection(
        patches, facecolor="black", edgecolor="black", alpha=0.35, lw=1.0, zorder=4))
    predicted = obstacles.predicted(float(t)) if hasattr(obstacles, "predicted") else obstacles
    rings = []
    for dt in growth:
        px, py, pr = (np.asarray(a, dtype=float) for a in predicted.circles(float(t) + dt))
        rings += [Circle((x, y), rr) for x, y, rr in zip(px, py, pr, strict=True)]
    if rings:
        out["predicted"] = ax.add_collection(PatchCollection(
            rings, facecolor="none", edgecolor="black", alpha=0.5, lw=0.7, linestyle="--", zorder=4))
    return out


def render_scenario(world: Any, path: str | Path, t: float = 0.0, *, title: str | None = None,
                    dpi: int = 150) -> Path:
    """Write the scenario figure of ``world`` at time ``t`` [s] to ``path`` (PNG).

    Coast, current (streamlines coloured by speed), stations as the vehicle
    hears them (fixed vs drifting with their motion bounds, start and goal) and
    obstacles with their uncertainty circles.
    """
    path = Path(path)
    fig, ax = plt.subplots(figsize=(9, 8.5))
    try:
        bounds = world.land.bounds
        draw_coast(ax, world.land)
        cm = draw_current(ax, world.current, t, bounds, land=world.land, colorbar=False)
        # lon/lat ticks on the right edge push the colourbar further off [inches]
        map_colorbar(ax, cm, f"current speed at t = {float(t):.0f} s [m/s]",
                     pad=0.95 if getattr(world, "anchor", None) is not None else 0.1)
        draw_obstacles(ax, world.obstacles, t)
        draw_stations(ax, world.snapshot(t))
        handles, _ = ax.get_legend_handles_labels()
        if world.network.drifting.any():
            handles.append(drift_legend_handle())
        handles += obstacle_legend_handles(world.obstacles, t)
        legend_below(ax, handles)
        ax.set_xlim(bounds[0], bounds[2])
        ax.set_ylim(bounds[1], bounds[3])
        n = world.network.n
        decorate_map(ax, bounds, title or f"{world.name}: {n} stations "
                     f"({int(world.network.drifting.sum())} drifting), t = {t:g} s",
                     anchor=getattr(world, "anchor", None), place=place_name(world))
        fig.tight_layout()
        path.parent.mkdir(parents=True, exist_ok=True)
        save_png_atomic(fig, path, dpi=check_dpi(dpi), bbox_inches="tight")
    finally:
        plt.close(fig)
    return path


def save_png_atomic(fig: Any, path: str | Path, dpi: int = 150, *, trim: bool = False, **kwargs: Any) -> Path:
    """Save ``fig`` as a PNG at ``path`` (whatever its suffix) without ever leaving half a file.

    The figure goes to a temporary file beside ``path`` and replaces it only
    once written, so a failure (full disk, interrupted run) keeps the previous
    figure intact.  ``trim``: drawn once and cut to what is drawn
    (:func:`write_trimmed_png`, what ``bbox_inches="tight"`` gives in one render
    instead of two; no other ``kwargs`` then).  Raises :class:`OSError` when the
    folder is not writable.
    """
    import os
    import threading

    from uuvplan.report.figure_basics import PARTIAL_FILES

    path = Path(path)
    # A hidden name unique to this process and thread, opened normally (the umask applies).
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    PARTIAL_FILES.add(tmp)  # a figure child stopped mid-file removes it (figure_worker.end_child)
    try:
        with open(tmp, "wb") as fh:
            if trim:
                write_trimmed_png(fig, fh, dpi, **kwargs)
            else:
                fig.savefig(fh, format="png", dpi=dpi, **kwargs)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        PARTIAL_FILES.discard(tmp)
    return path


def write_trimmed_png(fig: Any, fh: Any, dpi: int) -> None:
    """Write ``fig`` as a PNG to the binary file ``fh``, cut to the box of what it draws plus
    :rc:`savefig.pad_inches`: the image ``savefig(bbox_inches="tight")`` writes.

    ``bbox_inches="tight"`` draws the figure twice (once to measure it, once to render
    it: 0.1-0.3 s each for a map).  Here it is drawn once on its own canvas, measured
    with that draw's renderer (``Figure.get_tightbbox``) and the canvas cut to the box.
    A drawing that reaches beyond the canvas (a title wider than the figure, a legend
    below it) cannot be cut from it: it is then saved the measured way, in a second
    render, so nothing is ever left out.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import to_rgba
    from matplotlib.image import imsave

    pad_inches = float(matplotlib.rcParams["savefig.pad_inches"])
    if not isinstance(fig.canvas, FigureCanvasAgg):  # a figure of another backend: measured
        fig.savefig(fh, format="png", dpi=dpi, bbox_inches="tight", pad_inches=pad_inches)
        return
    fig.set_dpi(dpi)
    fig.canvas.draw()
    box = fig.get_tightbbox(fig.canvas.get_renderer())  # inches, from the bottom left
    width, height = fig.get_size_inches()
    if box.x0 < 0 or box.y0 < 0 or box.x1 > width or box.y1 > height:
        fig.savefig(fh, format="png", dpi=dpi, bbox_inches=box.padded(pad_inches))
        return
    rgba = np.asarray(fig.canvas.buffer_rgba())
    h, w = rgba.shape[:2]
    box = box.padded(pad_inches)
    # rows count from the top of the canvas; a margin beyond the canvas is background
    # (sized as savefig sizes a canvas: the box's size in pixels, truncated)
    c0, r0 = round(box.x0 * dpi), round(h - box.y1 * dpi)
    c1, r1 = c0 + int(box.width * dpi), r0 + int(box.height * dpi)
    out = np.empty((r1 - r0, c1 - c0, 4), dtype=np.uint8)
    out[...] = np.round(np.asarray(to_rgba(fig.get_facecolor())) * 255).astype(np.uint8)
    src = rgba[max(r0, 0):min(r1, h), max(c0, 0):min(c1, w)]
    out[max(r0, 0) - r0:max(r0, 0) - r0 + src.shape[0], max(c0, 0) - c0:max(c0, 0) - c0 + src.shape[1]] = src
    # zlib level 3, not 6: a third less time for files 3-10 % larger
    imsave(fh, out, format="png", origin="upper", dpi=dpi, pil_kwargs={"compress_level": 3})
