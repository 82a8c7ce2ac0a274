"""Readers for orienteering benchmark files.

Two formats (see ``data/op/README.md`` of the shared data):

* Tsiligirides / Chao text: line 1 ``Tmax P`` (budget, number of paths: 1);
  line 2 the start node ``x y S``; line 3 the end node; further lines the
  stations, exactly three numbers each.  Whitespace separated, empty lines
  ignored; Euclidean distances, not rounded.  Node
  indices are 0-based in file order (0 = start, 1 = end).
* OPLib (TSPLIB extension): ``KEY : value`` header with ``DIMENSION``,
  ``COST_LIMIT``, ``EDGE_WEIGHT_TYPE`` (``EUC_2D``, ``CEIL_2D``, ``ATT``,
  ``GEO`` or ``EXPLICIT`` with an ``EDGE_WEIGHT_FORMAT``), then
  ``NODE_COORD_SECTION`` (or, for ``EXPLICIT``, ``EDGE_WEIGHT_SECTION`` and
  optionally ``DISPLAY_DATA_SECTION``), ``NODE_SCORE_SECTION``,
  ``DEPOT_SECTION``; a closed tour at the depot with TSPLIB integer
  distances (Reinelt 1991, "TSPLIB - a traveling salesman problem
  library", ORSA J. Comput. 3, and its TSPLIB 95 manual, sec. 2).  Node
  ``id`` maps to index ``id - 1``.

Both return an :class:`OPInstance` whose ``problem`` has travel times equal
to the distances (unit speed), so route time = route length.  Malformed
files raise :class:`~uuvplan.errors.DataFormatError` naming the file and line.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from uuvplan.errors import DataFormatError
from uuvplan.route.problem import RouteProblem

__all__ = ["WEIGHT_TYPES", "OPInstance", "read_instance", "read_oplib", "read_tsiligirides"]


@dataclass(frozen=True)
class OPInstance:
    """A benchmark instance: its name, format and route problem (unit speed)."""

    name: str
    format: str
    problem: RouteProblem


#: Largest instance (nodes): the distance matrix is nodes^2 doubles (8000: 512 MB; OPLib's
#: largest, pla7397, fits).
MAX_NODES = 8000
#: Largest |coordinate|, score or budget: squared distances stay far from overflow.
MAX_VALUE = 1e15
#: A decimal number as the formats write it (ASCII digits; no '_', 'inf', 'nan' or hex,
#: which Python's float() would accept).
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_INTEGER = re.compile(r"[+-]?[0-9]+")


def _lines(path: Path) -> list[tuple[int, str]]:
    try:
        if not path.is_file():
            raise DataFormatError(f"{path}: {'no such file' if not path.exists() else 'not a regular file'}")
        if path.stat().st_size > 50_000_000:
            raise DataFormatError(f"{path}: larger than 50 MB; not an orienteering instance")
        text = path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataFormatError(f"{path}: not UTF-8 text (offset {exc.start}); save it as UTF-8") from None
    except OSError as exc:
        raise DataFormatError(f"{path}: cannot read the file ({exc.strerror})") from exc
    return [(k + 1, ln.strip()) for k, ln in enumerate(text.splitlines()) if ln.strip()]


def _floats(path: Path, lineno: int, line: str, count: int, what: str) -> list[float]:
    """Exactly ``count`` decimal numbers (an extra column is a different format, not ignored)."""
    parts = line.split()
    if len(parts) < count:
        raise DataFormatError(f"{path}:{lineno}: expected {what}, got {line[:60]!r}")
    if len(parts) > count:
        raise DataFormatError(f"{path}:{lineno}: expected {what} ({count} numbers), got {len(parts)} "
                              f"columns in {line[:60]!r}; remove the extra column")
    if not all(_NUMBER.fullmatch(p) for p in parts):  # extra columns too: a data line is numbers
        raise DataFormatError(f"{path}:{lineno}: expected numbers ({what}), got {line[:60]!r}")
    vals = [float(p) for p in parts[:count]]
    if not all(math.isfinite(v) and abs(v) <= MAX_VALUE for v in vals):
        raise DataFormatError(f"{path}:{lineno}: numbers must be finite and within +-{MAX_VALUE:g}, "
                              f"got {line[:60]!r}")
    return vals


def _node_id(path: Path, lineno: int, line: str, value: float) -> int:
    if value != int(value):
        raise DataFormatError(f"{path}:{lineno}: node id must be an integer, got {line[:60]!r}")
    return int(value)


def read_tsiligirides(path: str | Path) -> OPInstance:
    """Read a Tsiligirides / Chao ``.txt`` instance."""
    path = Path(path)
    return _tsiligirides(path, _lines(path))


def _tsiligirides(path: Path, lines: list[tuple[int, str]]) -> OPInstance:
    if not lines:
        raise DataFormatError(f"{path}:1: empty file; expected 'Tmax P' on the first line")
    ln0, first = lines[0]
    tmax, paths = _floats(path, ln0, first, 2, "'Tmax P'")
    if tmax < 0:
        raise DataFormatError(f"{path}:{ln0}: Tmax must be >= 0, got {tmax}")
    # P is the number of paths (the team orienteering problem when > 1); not a node count.
    if paths != 1:
        raise DataFormatError(f"{path}:{ln0}: P (the number of paths) must be 1, got {first.split()[1][:20]!r}: "
                              "uuvplan solves the single-path orienteering problem")
    if len(lines) - 1 > MAX_NODES:
        raise DataFormatError(f"{path}:{lines[-1][0]}: {len(lines) - 1} nodes; at most {MAX_NODES}")
    rows = [_floats(path, k, line, 3, "'x y score'") for k, line in lines[1:]]
    if len(rows) < 2:
        raise DataFormatError(f"{path}:{lines[-1][0]}: expected a start and an end node line")
    arr = np.asarray(rows)
    for (k, _), s in zip(lines[1:], arr[:, 2], strict=True):
        if s < 0:
            raise DataFormatError(f"{path}:{k}: score must be >= 0, got {s}")
    xy = arr[:, :2]
    d = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1))
    pos = np.column_stack([xy, np.zeros(len(xy))])
    prob = RouteProblem(pos, arr[:, 2], d, 0, 1, tmax)
    return OPInstance(path.stem, "tsiligirides", prob)


#: ``EDGE_WEIGHT_TYPE`` values computed from ``NODE_COORD_SECTION``.
_COORD_KINDS = ("EUC_2D", "CEIL_2D", "ATT", "GEO")
#: Every ``EDGE_WEIGHT_TYPE`` :func:`read_oplib` reads.
WEIGHT_TYPES = (*_COORD_KINDS, "EXPLICIT")
#: TSPLIB's explicit matrix layouts (TSPLIB 95, sec. 1.1 ``EDGE_WEIGHT_FORMAT``).
_FORMATS = ("FULL_MATRIX", "UPPER_ROW", "LOWER_ROW", "UPPER_DIAG_ROW", "LOWER_DIAG_ROW",
            "UPPER_COL", "LOWER_COL", "UPPER_DIAG_COL", "LOWER_DIAG_COL")
#: TSPLIB's GEO constants: its truncated pi and the earth radius [km] (TSPLIB 95, sec. 2.4).
_GEO_PI = 3.141592
_GEO_RADIUS = 6378.388


def _geo_radians(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """TSPLIB GEO coordinates ``DDD.MM`` (degrees, then minutes as the decimals) in radians."""
    deg = np.trunc(v)  # TSPLIB's C cast: towards zero, for negative coordinates too
    return _GEO_PI * (deg + 5.0 * (v - deg) / 3.0) / 180.0


def _tsplib_dist(xy: NDArray[np.float64], kind: str) -> NDArray[np.float64]:
    if kind == "GEO":
        lat, lon = _geo_radians(xy[:, 0]), _geo_radians(xy[:, 1])
        q1 = np.cos(lon[:, None] - lon[None, :])
        q2 = np.cos(lat[:, None] - lat[None, :])
        q3 = np.cos(lat[:, None] + lat[None, :])
        # clipped: rounding can leave the cosine a hair outside [-1, 1] for near-equal points
        arc = np.arccos(np.clip(0.5 * ((1.0 + q1) * q2 - (1.0 - q1) * q3), -1.0, 1.0))
        d = np.floor(_GEO_RADIUS * arc + 1.0)
        np.fill_diagonal(d, 0.0)  # TSPLIB's formula gives 1 km from a node to itself
        return d
    dx = xy[:, None, 0] - xy[None, :, 0]
    dy = xy[:, None, 1] - xy[None, :, 1]
    if kind == "EUC_2D":
        return np.floor(np.sqrt(dx * dx + dy * dy) + 0.5)
    if kind == "CEIL_2D":
        return np.ceil(np.sqrt(dx * dx + dy * dy))
    # ATT pseudo-Euclidean
    r = np.sqrt((dx * dx + dy * dy) / 10.0)
    t = np.floor(r)
    return np.where(t < r, t + 1.0, t)


def _explicit_matrix(path: Path, line: int, fmt: str, weights: list[float], starts: list[tuple[int, int]],
                     dim: int) -> NDArray[np.float64]:
    """The ``dim`` x ``dim`` matrix of an ``EDGE_WEIGHT_SECTION`` in layout ``fmt``.

    The section is a stream of numbers (TSPLIB breaks its lines anywhere);
    ``starts`` holds (file line, index of its first number) for the error
    messages, ``line`` is the section's header line.  A column layout lists
    the same entries of a symmetric matrix as the opposite row layout
    (``UPPER_COL`` = ``LOWER_ROW``, ...).
    """
    if fmt == "FULL_MATRIX":
        need = dim * dim
    else:
        diag = "DIAG" in fmt
        lower = fmt.startswith("LOWER") == fmt.endswith("ROW")  # LOWER_ROW or UPPER_COL
        need = dim * (dim + 1) // 2 if diag else dim * (dim - 1) // 2
    if len(weights) != need:
        raise DataFormatError(f"{path}:{line}: EDGE_WEIGHT_SECTION ({fmt}, DIMENSION {dim}) must hold "
                              f"{need} numbers, got {len(weights)}")
    w = np.asarray(weights, dtype=float)
    if np.any(w < 0):
        first = int(np.flatnonzero(w < 0)[0])
        at = max((ln for ln, i in starts if i <= first), default=line)
        raise DataFormatError(f"{path}:{at}: EDGE_WEIGHT_SECTION has a negative weight "
                              f"({w[first]:g}); edge weights must be >= 0")
    if fmt == "FULL_MATRIX":
        d = w.reshape(dim, dim).copy()
    else:
        k = 0 if diag else (-1 if lower else 1)
        ii, jj = np.tril_indices(dim, k) if lower else np.triu_indices(dim, k)
        d = np.zeros((dim, dim))
        d[ii, jj] = w
        d[jj, ii] = w
    np.fill_diagonal(d, 0.0)
    return d


def read_oplib(path: str | Path) -> OPInstance:
    """Read an OPLib (TSPLIB-style) ``.oplib`` instance."""
    path = Path(path)
    return _oplib(path, _lines(path))


def _oplib(path: Path, lines: list[tuple[int, str]]) -> OPInstance:
    header: dict[str, tuple[int, str]] = {}
    coords: dict[int, tuple[float, float]] = {}
    display: dict[int, tuple[float, float]] = {}
    scores: dict[int, float] = {}
    depots: list[int] = []
    weights: list[float] = []
    weight_starts: list[tuple[int, int]] = []  # (line, index of its first weight)
    weight_line = 0
    section = None
    last = lines[-1][0] if lines else 1
    for k, line in lines:
        up = line.upper()
        if up == "EOF":
            break
        if up.endswith("_SECTION"):
            section = up
            if section not in ("NODE_COORD_SECTION", "NODE_SCORE_SECTION", "DEPOT_SECTION",
                               "EDGE_WEIGHT_SECTION", "DISPLAY_DATA_SECTION"):
                raise DataFormatError(f"{path}:{k}: unsupported section {line!r}")
            if section == "EDGE_WEIGHT_SECTION":
                weight_line = k
            continue
        if section is None or (":" in line and not line.split(":")[0].strip().lstrip("-").isdigit()):
            if ":" not in line:
                raise DataFormatError(f"{path}:{k}: expected 'KEY : value', got {line[:60]!r}")
            key, _, val = line.partition(":")
            header[key.strip().upper()] = (k, val.strip())
            section = None
            continue
        if section in ("NODE_COORD_SECTION", "DISPLAY_DATA_SECTION"):
            v = _floats(path, k, line, 3, "'id x y'")
            (coords if section == "NODE_COORD_SECTION" else display)[
                _node_id(path, k, line, v[0])] = (v[1], v[2])
        elif section == "EDGE_WEIGHT_SECTION":
            # a stream of numbers, broken into lines anywhere
            weight_starts.append((k, len(weights)))
            weights.extend(_floats(path, k, line, len(line.split()), "edge weights"))
        elif section == "NODE_SCORE_SECTION":
            v = _floats(path, k, line, 2, "'id score'")
            if v[1] < 0:
                raise DataFormatError(f"{path}:{k}: score must be >= 0, got {v[1]}")
            scores[_node_id(path, k, line, v[0])] = v[1]
        else:
            v = _floats(path, k, line, 1, "a depot id or -1")
            if v[0] != -1:
                depots.append(_node_id(path, k, line, v[0]))
    for key in ("DIMENSION", "COST_LIMIT"):
        if key not in header:
            raise DataFormatError(f"{path}:{last}: missing header '{key} : ...'")
    dline, dtext = header["DIMENSION"]
    if not _INTEGER.fullmatch(dtext) or not 2 <= int(dtext) <= MAX_NODES:
        raise DataFormatError(f"{path}:{dline}: DIMENSION must be an integer in 2..{MAX_NODES}, got {dtext[:30]!r}")
    dim = int(dtext)
    cline, ctext = header["COST_LIMIT"]
    if not _NUMBER.fullmatch(ctext) or not 0 <= float(ctext) <= MAX_VALUE:
        raise DataFormatError(f"{path}:{cline}: COST_LIMIT must be a number in 0..{MAX_VALUE:g}, got {ctext[:30]!r}")
    limit = float(ctext)
    kline, kind = header.get("EDGE_WEIGHT_TYPE", (last, "EUC_2D"))
    kind = kind.upper()
    if kind not in WEIGHT_TYPES:
        raise DataFormatError(f"{path}:{kline}: EDGE_WEIGHT_TYPE {kind[:30]} is not supported "
                              f"(use {', '.join(_COORD_KINDS)} or EXPLICIT)")
    fline, fmt = header.get("EDGE_WEIGHT_FORMAT", (kline, ""))
    fmt = fmt.upper()
    if kind == "EXPLICIT" and fmt not in _FORMATS:
        raise DataFormatError(f"{path}:{fline}: EDGE_WEIGHT_TYPE EXPLICIT needs an EDGE_WEIGHT_FORMAT "
                              f"of {', '.join(_FORMATS)}, got {fmt[:30] or 'none'!r}")
    if kind == "EXPLICIT" and not weight_line:
        raise DataFormatError(f"{path}:{last}: EDGE_WEIGHT_TYPE EXPLICIT needs an EDGE_WEIGHT_SECTION")
    if kind != "EXPLICIT" and weight_line:
        # two sources of distances: which one the file means is not ours to guess
        raise DataFormatError(f"{path}:{weight_line}: EDGE_WEIGHT_SECTION with EDGE_WEIGHT_TYPE {kind}; "
                              "set 'EDGE_WEIGHT_TYPE : EXPLICIT' and its EDGE_WEIGHT_FORMAT, or remove "
                              "the section")
    ids = list(range(1, dim + 1))
    tables: list[tuple[str, dict[int, float] | dict[int, tuple[float, float]]]] = [
        ("NODE_SCORE_SECTION", scores)]
    if kind != "EXPLICIT" or coords:
        tables.append(("NODE_COORD_SECTION", coords))
    if display:
        tables.append(("DISPLAY_DATA_SECTION", display))
    for name, table in tables:
        missing = [i for i in ids if i not in table]
        if missing or len(table) != dim:
            raise DataFormatError(f"{path}:{last}: {name} must list node ids 1..{dim} "
                                  f"(missing {missing[:3]}{'...' if len(missing) > 3 else ''})")
    if len(depots) != 1 or not 1 <= depots[0] <= dim:
        raise DataFormatError(f"{path}:{last}: DEPOT_SECTION must give one depot id in 1..{dim}")
    if kind == "EXPLICIT":
        d = _explicit_matrix(path, weight_line, fmt, weights, weight_starts, dim)
        # positions are for plots only: the node coordinates, else the display ones, else 0
        shown = coords or display
        xy = (np.array([shown[i] for i in ids], dtype=float) if shown else np.zeros((dim, 2)))
    else:
        xy = np.array([coords[i] for i in ids], dtype=float)
        d = _tsplib_dist(xy, kind)
    dep = depots[0] - 1
    name = header.get("NAME", (0, path.stem))[1] or path.stem
    pos = np.column_stack([xy, np.zeros(dim)])
    prob = RouteProblem(pos, np.array([scores[i] for i in ids]), d, dep, dep, limit)
    return OPInstance(name, "oplib", prob)


def read_instance(path: str | Path) -> OPInstance:
    """Read either format, chosen by content (a ``KEY :`` header means OPLib)."""
    path = Path(path)
    lines = _lines(path)  # read once: the first line tells the format
    if lines and ":" in lines[0][1]:
        return _oplib(path, lines)
    return _tsiligirides(path, lines)
