"""OPLib's GEO and EXPLICIT edge weights (TSPLIB 95, sec. 1-2), checked against EA4OP's own lengths.

The reference is independent of the reader: EA4OP (Kobeaga, Merino & Lozano
2018) wrote every route's ``ROUTE_COST`` with its own distance code, so the
route's length on the matrix we build must be that number to the unit.  The
shipped instances are three small OPLib files (GEO, ``LOWER_DIAG_ROW`` and
``UPPER_ROW``); on all 344 OPLib instances the same check holds
(``benchmarks/oplib_benchmark.py`` applies it to every instance it runs).
"""

from __future__ import annotations

import importlib.util
import re
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from uuvplan.cli import main
from uuvplan.errors import DataFormatError
from uuvplan.route import plan_route, read_instance
from uuvplan.route.oplib_solutions import read_oplib_solution

HERE = Path(__file__).resolve().parent
OP = HERE.parents[0] / "data" / "op"
SOLS = HERE / "data"
SHIPPED = ["gr96-gen2-50", "gr48-gen1-50", "brazil58-gen2-50"]


@pytest.mark.parametrize("stem", SHIPPED)
def test_ea4op_route_measures_its_reported_cost(stem: str) -> None:
    p = read_instance(OP / f"{stem}.oplib").problem
    sol = read_oplib_solution(SOLS / f"{stem}.sol")
    assert p.n == sol.dimension and p.budget == sol.cost_limit
    assert p.check_route(sol.route) is None
    assert p.route_time(sol.route) == sol.cost  # to the unit: TSPLIB's integer distances
    assert p.route_value(sol.route) == sol.score
    tt = p.travel_time
    assert np.all(tt == np.round(tt)) and np.all(np.diag(tt) == 0) and np.all(tt == tt.T)


def _bench() -> object:
    path = HERE.parents[1] / "benchmarks" / "oplib_benchmark.py"
    spec = importlib.util.spec_from_file_location("oplib_benchmark_formats", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_benchmark_geo_length_is_its_own_scalar_formula() -> None:
    # the benchmark re-checks routes with a per-leg GEO distance written apart from the reader's
    bench = _bench()
    p = read_instance(OP / "gr96-gen2-50.oplib").problem
    sol = read_oplib_solution(SOLS / "gr96-gen2-50.sol")
    xy = p.positions[:, :2]
    assert bench.tsplib_length(xy, sol.route, "GEO") == sol.cost  # type: ignore[attr-defined]
    # Paris (48.51 N, 2.20 E) to Berlin (52.31 N, 13.24 E): the GEO formula's 877 km
    # (great circle ~878 km; TSPLIB reads DDD.MM, so 48.51 is 48 deg 51 min)
    paris_berlin = np.array([[48.51, 2.20], [52.31, 13.24]])
    d = bench.tsplib_length(paris_berlin, [0, 1], "GEO")  # type: ignore[attr-defined]
    assert 870 <= d <= 885


def _matrix_text(dim: int, fmt: str, m: np.ndarray) -> str:
    """A TSPLIB EDGE_WEIGHT_SECTION written from the manual's definitions, entry by entry."""
    out: list[float] = []
    for i in range(dim):
        for j in range(dim):
            row_major = {
                "FULL_MATRIX": True, "UPPER_ROW": j > i, "LOWER_ROW": j < i,
                "UPPER_DIAG_ROW": j >= i, "LOWER_DIAG_ROW": j <= i,
            }
            if row_major.get(fmt):
                out.append(m[i, j])
    for j in range(dim):  # column layouts: column by column
        for i in range(dim):
            col_major = {"UPPER_COL": i < j, "LOWER_COL": i > j, "UPPER_DIAG_COL": i <= j,
                         "LOWER_DIAG_COL": i >= j}
            if col_major.get(fmt):
                out.append(m[i, j])
    # lines broken at odd places: the section is a stream of numbers
    return "\n".join(" ".join(f"{v:g}" for v in out[k:k + 4]) for k in range(0, len(out), 4))


def _explicit_file(tmp_path: Path, fmt: str, section: str, extra: str = "") -> Path:
    f = tmp_path / f"x-{fmt}.oplib"
    scores = "\n".join(f"{k + 1} {k}" for k in range(5))
    f.write_text(f"NAME : x\nTYPE : OP\nDIMENSION : 5\nCOST_LIMIT : 30\nEDGE_WEIGHT_TYPE : EXPLICIT\n"
                 f"EDGE_WEIGHT_FORMAT : {fmt}\nEDGE_WEIGHT_SECTION\n{section}\n{extra}"
                 f"NODE_SCORE_SECTION\n{scores}\nDEPOT_SECTION\n1\n-1\nEOF\n")
    return f


SYM = np.array([[0, 3, 5, 9, 4],
                [3, 0, 2, 7, 6],
                [5, 2, 0, 8, 1],
                [9, 7, 8, 0, 2],
                [4, 6, 1, 2, 0]], dtype=float)


@pytest.mark.parametrize("fmt", ["FULL_MATRIX", "UPPER_ROW", "LOWER_ROW", "UPPER_DIAG_ROW",
                                 "LOWER_DIAG_ROW", "UPPER_COL", "LOWER_COL", "UPPER_DIAG_COL",
                                 "LOWER_DIAG_COL"])
def test_every_explicit_layout_gives_the_matrix(tmp_path: Path, fmt: str) -> None:
    p = read_instance(_explicit_file(tmp_path, fmt, _matrix_text(5, fmt, SYM))).problem
    assert np.array_equal(p.travel_time, SYM)
    assert np.all(p.positions == 0)  # no coordinates: positions are for plots only


def test_full_matrix_may_be_asymmetric_and_display_data_places_the_nodes(tmp_path: Path) -> None:
    asym = SYM.copy()
    asym[0, 3] = 1.0
    disp = "DISPLAY_DATA_SECTION\n" + "\n".join(f"{k + 1} {k}.5 {2 * k}" for k in range(5)) + "\n"
    p = read_instance(_explicit_file(tmp_path, "FULL_MATRIX", _matrix_text(5, "FULL_MATRIX", asym),
                                     disp)).problem
    assert np.array_equal(p.travel_time, asym)
    assert np.array_equal(p.positions[:, :2], [[k + 0.5, 2 * k] for k in range(5)])
    r = plan_route(p, "de-ls", np.random.default_rng(1))
    assert r.feasible and p.check_route(r.route) is None


@pytest.mark.parametrize(("fmt", "section", "extra", "match"), [
    ("UPPER_ROW", "1 2 3", "", r":7: EDGE_WEIGHT_SECTION \(UPPER_ROW, DIMENSION 5\) must hold 10 numbers, got 3"),
    ("UPPER_ROW", "1 2 3 4\n5 6 7\n8 -9 10", "", r":10: EDGE_WEIGHT_SECTION has a negative weight \(-9\)"),
    ("UPPER_ROW", "1 2 3 4 5 6 7 8 9 nan", "", ":8: expected numbers"),
    ("FUNCTION", "1 2 3 4 5 6 7 8 9 10", "", ":6: EDGE_WEIGHT_TYPE EXPLICIT needs an EDGE_WEIGHT_FORMAT"),
    ("UPPER_ROW", "1 2 3 4 5 6 7 8 9 10", "DISPLAY_DATA_SECTION\n1 0 0\n",
     "DISPLAY_DATA_SECTION must list node ids 1..5"),
])
def test_malformed_explicit_weights_name_the_line(tmp_path: Path, fmt: str, section: str, extra: str,
                                                  match: str) -> None:
    with pytest.raises(DataFormatError, match=match):
        read_instance(_explicit_file(tmp_path, fmt, section, extra))


def test_explicit_without_its_section_is_one_line_error(tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "nosec.oplib"
    f.write_text("NAME : x\nDIMENSION : 2\nCOST_LIMIT : 5\nEDGE_WEIGHT_TYPE : EXPLICIT\n"
                 "EDGE_WEIGHT_FORMAT : FULL_MATRIX\nNODE_SCORE_SECTION\n1 0\n2 1\n"
                 "DEPOT_SECTION\n1\n-1\nEOF\n")
    assert main(["op", "solve", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert "needs an EDGE_WEIGHT_SECTION" in err and len(err.splitlines()) == 1


def test_op_solve_runs_a_geo_instance(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["op", "solve", str(OP / "gr96-gen2-50.oplib"), "--seed", "1", "--json"])
    assert rc == 0
    import json

    out = json.loads(capsys.readouterr().out)
    p = read_instance(OP / "gr96-gen2-50.oplib").problem
    assert p.check_route(out["route"]) is None and out["length"] <= p.budget
    assert out["value"] == p.route_value(out["route"])


def test_weights_beside_coordinates_are_not_guessed(tmp_path: Path) -> None:
    f = tmp_path / "both.oplib"
    f.write_text("NAME : x\nDIMENSION : 2\nCOST_LIMIT : 5\nEDGE_WEIGHT_TYPE : EUC_2D\n"
                 "NODE_COORD_SECTION\n1 0 0\n2 3 4\nEDGE_WEIGHT_SECTION\n0 9\n9 0\n"
                 "NODE_SCORE_SECTION\n1 0\n2 1\nDEPOT_SECTION\n1\n-1\nEOF\n")
    with pytest.raises(DataFormatError, match=r":8: EDGE_WEIGHT_SECTION with EDGE_WEIGHT_TYPE EUC_2D"):
        read_instance(f)


def test_benchmark_runs_geo_and_explicit_and_checks_route_cost(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bench = _bench()
    for gen, stems in (("gen1", ["gr48-gen1-50"]), ("gen2", ["gr96-gen2-50", "brazil58-gen2-50"])):
        (tmp_path / "instances" / gen).mkdir(parents=True)
        (tmp_path / "solutions" / "ea4op" / gen).mkdir(parents=True)
        for stem in stems:
            shutil.copy(OP / f"{stem}.oplib", tmp_path / "instances" / gen)
            shutil.copy(SOLS / f"{stem}.sol", tmp_path / "solutions" / "ea4op" / gen)
    # a solution file whose ROUTE_COST disagrees with its route: the instance is left out, named
    bad = tmp_path / "solutions" / "ea4op" / "gen2" / "brazil58-gen2-50.sol"
    bad.write_text(re.sub(r"ROUTE_COST\s*:\s*\d+", "ROUTE_COST : 1", bad.read_text()))
    assert bench.main(["--oplib", str(tmp_path), "--gens", "1-2", "--seeds", "1",  # type: ignore[attr-defined]
                       "--param", "kicks=20"]) == 0
    out = capsys.readouterr().out
    assert "2 instances" in out and "brazil58-gen2-50 (EA4OP route does not check: length" in out
    assert re.search(r"^all +all +2 +\d/2 ", out, re.M)
    assert bench.main(["--oplib", str(tmp_path), "--weights", "GEO",  # type: ignore[attr-defined]
                       "--seeds", "1", "--param", "kicks=20"]) == 0
    assert "1 instances" in capsys.readouterr().out
    assert bench.main(["--oplib", str(tmp_path), "--weights", "SPHERE"]) == 2  # type: ignore[attr-defined]
    assert "--weights: unknown SPHERE" in capsys.readouterr().err
