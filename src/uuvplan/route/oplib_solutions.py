"""Reader of OPLib's solution files (``solutions/<solver>/genN/NAME.sol``).

OPLib (Kobeaga, Merino & Lozano; github bcamath-ds/OPLib) ships, beside its
instances, the routes its authors' EA4OP found, in a TSPLIB-like text file::

    NAME : a280
    TYPE : OP
    DIMENSION : 280
    COST_LIMIT : 1290
    ROUTE_NODES : 143
    ROUTE_SCORE : 143
    ROUTE_COST : 1288
    NODE_SEQUENCE_SECTION
    1
    280
    ...
    -1
    DEPOT_SECTION
    1
    -1
    EOF

Node ids are 1-based in the file; :class:`OPLibSolution` holds them 0-based,
as :func:`uuvplan.route.read_oplib` numbers the stations.  The sequence
starts at the depot and does not repeat it at the end (the tour closes
there).  Malformed files raise :class:`~uuvplan.errors.DataFormatError`
naming the file and line.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from uuvplan.errors import DataFormatError

__all__ = ["OPLibSolution", "read_oplib_solution"]

_INTEGER = re.compile(r"[+-]?[0-9]+")
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")


@dataclass(frozen=True)
class OPLibSolution:
    """A route from an OPLib solution file.

    Attributes
    ----------
    name : str
        The instance's ``NAME``.
    dimension : int
        Nodes of the instance.
    cost_limit : float
        The instance's length budget (TSPLIB distance units).
    score : float
        ``ROUTE_SCORE``: the collected score as the solver reported it.
    cost : float
        ``ROUTE_COST``: the tour length as the solver reported it.
    nodes : tuple of int
        The visited nodes in order, 0-based, depot first, not repeated at the end.
    depot : int
        The depot, 0-based.
    """

    name: str
    dimension: int
    cost_limit: float
    score: float
    cost: float
    nodes: tuple[int, ...]
    depot: int

    @property
    def route(self) -> list[int]:
        """The closed tour as a route of :mod:`uuvplan.route` (depot first and last)."""
        return [*self.nodes, self.depot]


def _int(path: Path, k: int, text: str, what: str) -> int:
    if not _INTEGER.fullmatch(text):
        raise DataFormatError(f"{path}:{k}: {what} must be an integer, got {text[:30]!r}")
    return int(text)


def read_oplib_solution(path: str | Path) -> OPLibSolution:
    """Read an OPLib ``.sol`` file (the format of the module docstring).

    Parameters
    ----------
    path : str or Path
        The solution file.

    Returns
    -------
    OPLibSolution
        Its route (0-based node ids) and reported score and length.

    Raises
    ------
    DataFormatError
        A missing header, a node id outside ``1..DIMENSION``, a repeated
        node, a sequence that does not start at the depot or is not closed
        by ``-1``, or an unreadable number (``file:line:`` in the message).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFormatError(f"{path}: cannot read: {exc}") from None
    header: dict[str, tuple[int, str]] = {}
    seq: list[tuple[int, int]] = []
    depots: list[tuple[int, int]] = []
    section = None
    closed = {"NODE_SEQUENCE_SECTION": False, "DEPOT_SECTION": False}
    last = 0
    for k, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        last = k
        if not line:
            continue
        up = line.upper()
        if up == "EOF":
            break
        if up in closed:
            section = up
            continue
        if section is None:
            key, colon, val = line.partition(":")
            if not colon:
                raise DataFormatError(f"{path}:{k}: expected 'KEY : value', got {line[:60]!r}")
            header[key.strip().upper()] = (k, val.strip())
            continue
        node = _int(path, k, line, "a node id")
        if node == -1:
            closed[section] = True
            section = None
            continue
        (seq if section == "NODE_SEQUENCE_SECTION" else depots).append((k, node))
    for key in ("DIMENSION", "COST_LIMIT", "ROUTE_SCORE", "ROUTE_COST"):
        if key not in header:
            raise DataFormatError(f"{path}:{last}: missing header '{key} : ...'")
    dline, dtext = header["DIMENSION"]
    dim = _int(path, dline, dtext, "DIMENSION")
    if dim < 1:
        raise DataFormatError(f"{path}:{dline}: DIMENSION must be >= 1, got {dim}")
    nums: dict[str, float] = {}
    for key in ("COST_LIMIT", "ROUTE_SCORE", "ROUTE_COST"):
        kline, ktext = header[key]
        if not _NUMBER.fullmatch(ktext):
            raise DataFormatError(f"{path}:{kline}: {key} must be a number, got {ktext[:30]!r}")
        nums[key] = float(ktext)
    if not closed["NODE_SEQUENCE_SECTION"] or not seq:
        raise DataFormatError(f"{path}:{last}: NODE_SEQUENCE_SECTION missing, empty or not "
                              "ended by -1")
    seen: set[int] = set()
    for k, node in seq:
        if not 1 <= node <= dim:
            raise DataFormatError(f"{path}:{k}: node id {node} outside 1..{dim}")
        if node in seen:
            raise DataFormatError(f"{path}:{k}: node {node} repeated")
        seen.add(node)
    depot = depots[0][1] if depots else seq[0][1]
    if len(depots) > 1 or not 1 <= depot <= dim:
        raise DataFormatError(f"{path}:{last}: DEPOT_SECTION must give one depot id in 1..{dim}")
    if seq[0][1] != depot:
        raise DataFormatError(f"{path}:{seq[0][0]}: the sequence must start at the depot {depot}")
    if "ROUTE_NODES" in header:
        rline, rtext = header["ROUTE_NODES"]
        if _int(path, rline, rtext, "ROUTE_NODES") != len(seq):
            raise DataFormatError(f"{path}:{rline}: ROUTE_NODES {rtext} but the sequence has "
                                  f"{len(seq)} nodes")
    name = header.get("NAME", (0, path.stem))[1] or path.stem
    return OPLibSolution(name=name, dimension=dim, cost_limit=nums["COST_LIMIT"],
                         score=nums["ROUTE_SCORE"], cost=nums["ROUTE_COST"],
                         nodes=tuple(node - 1 for _, node in seq), depot=depot - 1)
