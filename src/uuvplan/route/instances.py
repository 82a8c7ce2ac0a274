"""Readers for orienteering benchmark files.

Two formats (see ``data/op/README.md`` of the shared data):

* Tsiligirides / Chao text: line 1 ``Tmax P``; line 2 the start node
  ``x y S``; line 3 the end node; further lines the stations.  Whitespace
  separated, empty lines ignored; Euclidean distances, not rounded.  Node
  indices are 0-based in file order (0 = start, 1 = end).
* OPLib (TSPLIB extension): ``KEY : value`` header with ``DIMENSION``,
  ``COST_LIMIT``, ``EDGE_WEIGHT_TYPE`` (``EUC_2D``, ``CEIL_2D``, ``ATT``),
  then ``NODE_COORD_SECTION``, ``NODE_SCORE_SECTION``, ``DEPOT_SECTION``;
  a closed tour at the depot with TSPLIB integer distances.  Node ``id``
  maps to index ``id - 1``.

Both return an :class:`OPInstance` whose ``problem`` has travel times equal
to the distances (unit speed), so route time = route length.  Malformed
files raise :class:`~uuvplan.errors.DataFormatError` naming the file and line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from uuvplan.errors import DataFormatError
from uuvplan.route.problem import RouteProblem

__all__ = ["OPInstance", "read_instance", "read_oplib", "read_tsiligirides"]


@dataclass(frozen=True)
class OPInstance:
    """A benchmark instance: its name, format and route problem (unit speed)."""

    name: str
    format: str
    problem: RouteProblem


def _lines(path: Path) -> list[tuple[int, str]]:
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise DataFormatError(f"{path}: cannot read the file ({exc.strerror})") from exc
    return [(k + 1, ln.strip()) for k, ln in enumerate(text.splitlines()) if ln.strip()]


def _floats(path: Path, lineno: int, line: str, count: int, what: str) -> list[float]:
    parts = line.split()
    if len(parts) < count:
        raise DataFormatError(f"{path}:{lineno}: expected {what}, got {line[:60]!r}")
    try:
        vals = [float(p) for p in parts[:count]]
    except ValueError:
        raise DataFormatError(f"{path}:{lineno}: expected numbers ({what}), got {line[:60]!r}") from None
    if not all(math.isfinite(v) for v in vals):
        raise DataFormatError(f"{path}:{lineno}: numbers must be finite, got {line[:60]!r}")
    return vals


def read_tsiligirides(path: str | Path) -> OPInstance:
    """Read a Tsiligirides / Chao ``.txt`` instance."""
    path = Path(path)
    lines = _lines(path)
    if not lines:
        raise DataFormatError(f"{path}:1: empty file; expected 'Tmax P' on the first line")
    ln0, first = lines[0]
    tmax = _floats(path, ln0, first, 1, "'Tmax P'")[0]
    if tmax < 0:
        raise DataFormatError(f"{path}:{ln0}: Tmax must be >= 0, got {tmax}")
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


def _tsplib_dist(xy: NDArray[np.float64], kind: str) -> NDArray[np.float64]:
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


def read_oplib(path: str | Path) -> OPInstance:
    """Read an OPLib (TSPLIB-style) ``.oplib`` instance."""
    path = Path(path)
    lines = _lines(path)
    header: dict[str, tuple[int, str]] = {}
    coords: dict[int, tuple[float, float]] = {}
    scores: dict[int, float] = {}
    depots: list[int] = []
    section = None
    last = lines[-1][0] if lines else 1
    for k, line in lines:
        up = line.upper()
        if up == "EOF":
            break
        if up.endswith("_SECTION"):
            section = up
            if section not in ("NODE_COORD_SECTION", "NODE_SCORE_SECTION", "DEPOT_SECTION"):
                raise DataFormatError(f"{path}:{k}: unsupported section {line!r}")
            continue
        if section is None or (":" in line and not line.split(":")[0].strip().lstrip("-").isdigit()):
            if ":" not in line:
                raise DataFormatError(f"{path}:{k}: expected 'KEY : value', got {line[:60]!r}")
            key, _, val = line.partition(":")
            header[key.strip().upper()] = (k, val.strip())
            section = None
            continue
        if section == "NODE_COORD_SECTION":
            v = _floats(path, k, line, 3, "'id x y'")
            if v[0] != int(v[0]):
                raise DataFormatError(f"{path}:{k}: node id must be an integer, got {line[:60]!r}")
            coords[int(v[0])] = (v[1], v[2])
        elif section == "NODE_SCORE_SECTION":
            v = _floats(path, k, line, 2, "'id score'")
            if v[1] < 0:
                raise DataFormatError(f"{path}:{k}: score must be >= 0, got {v[1]}")
            scores[int(v[0])] = v[1]
        else:
            v = _floats(path, k, line, 1, "a depot id or -1")
            if v[0] != -1:
                depots.append(int(v[0]))
    for key in ("DIMENSION", "COST_LIMIT"):
        if key not in header:
            raise DataFormatError(f"{path}:{last}: missing header '{key} : ...'")
    try:
        dim = int(header["DIMENSION"][1])
    except ValueError:
        raise DataFormatError(f"{path}:{header['DIMENSION'][0]}: DIMENSION must be an integer") from None
    try:
        limit = float(header["COST_LIMIT"][1])
    except ValueError:
        raise DataFormatError(f"{path}:{header['COST_LIMIT'][0]}: COST_LIMIT must be a number") from None
    kline, kind = header.get("EDGE_WEIGHT_TYPE", (last, "EUC_2D"))
    kind = kind.upper()
    if kind not in ("EUC_2D", "CEIL_2D", "ATT"):
        raise DataFormatError(f"{path}:{kline}: EDGE_WEIGHT_TYPE {kind} is not supported "
                              "(use EUC_2D, CEIL_2D or ATT)")
    ids = list(range(1, dim + 1))
    for name, table in (("NODE_COORD_SECTION", coords), ("NODE_SCORE_SECTION", scores)):
        missing = [i for i in ids if i not in table]
        if missing or len(table) != dim:
            raise DataFormatError(f"{path}:{last}: {name} must list node ids 1..{dim} "
                                  f"(missing {missing[:3]}{'...' if len(missing) > 3 else ''})")
    if len(depots) != 1 or not 1 <= depots[0] <= dim:
        raise DataFormatError(f"{path}:{last}: DEPOT_SECTION must give one depot id in 1..{dim}")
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
    lines = _lines(path)
    if lines and ":" in lines[0][1]:
        return read_oplib(path)
    return read_tsiligirides(path)
