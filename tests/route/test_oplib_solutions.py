"""OPLib's solution files (EA4OP's routes) and the OPLib benchmark that reads them."""

from __future__ import annotations

import importlib.util
import re
import shutil
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from uuvplan.errors import DataFormatError
from uuvplan.route import read_instance
from uuvplan.route.oplib_solutions import read_oplib_solution

HERE = Path(__file__).resolve().parent
SOL = HERE / "data" / "att48-gen1-50.sol"
INST = HERE.parents[0] / "data" / "op" / "att48-gen1-50.oplib"

GOOD = """NAME : tiny
TYPE : OP
DIMENSION : 5
COST_LIMIT : 100
ROUTE_NODES : 3
ROUTE_SCORE : 7
ROUTE_COST : 42
NODE_SEQUENCE_SECTION
2
4
5
-1
DEPOT_SECTION
2
-1
EOF
"""


def test_reads_ea4op_route_and_it_checks_on_the_instance() -> None:
    sol = read_oplib_solution(SOL)
    assert (sol.name, sol.dimension, sol.depot) == ("att48", 48, 0)
    p = read_instance(INST).problem
    route = sol.route
    assert route[0] == route[-1] == p.start
    # an independent check of the file's claims on the instance (TSPLIB ATT distances)
    assert p.check_route(route) is None
    assert p.route_value(route) == sol.score
    assert p.route_time(route) == sol.cost <= sol.cost_limit == p.budget


def test_node_ids_become_zero_based(tmp_path: Path) -> None:
    f = tmp_path / "tiny.sol"
    f.write_text(GOOD)
    sol = read_oplib_solution(f)
    assert sol.nodes == (1, 3, 4) and sol.depot == 1 and sol.route == [1, 3, 4, 1]
    assert (sol.score, sol.cost, sol.cost_limit) == (7.0, 42.0, 100.0)


@pytest.mark.parametrize(("change", "line", "words"), [
    (("5\n-1\nDEPOT", "6\n-1\nDEPOT"), 11, "outside 1..5"),
    (("4\n5\n-1", "4\n4\n-1"), 11, "repeated"),
    (("ROUTE_SCORE : 7\n", ""), 15, "ROUTE_SCORE"),
    (("5\n-1\nDEPOT", "5\nDEPOT"), 15, "not ended by -1"),
    (("2\n4\n5", "4\n2\n5"), 9, "start at the depot"),
    (("ROUTE_NODES : 3", "ROUTE_NODES : 4"), 5, "ROUTE_NODES"),
    (("COST_LIMIT : 100", "COST_LIMIT : lots"), 4, "COST_LIMIT"),
    (("4\n5\n-1", "4\nfive\n-1"), 11, "integer"),
])
def test_malformed_files_name_the_line(tmp_path: Path, change: tuple[str, str], line: int,
                                       words: str) -> None:
    f = tmp_path / "bad.sol"
    text = GOOD.replace(*change)
    assert text != GOOD
    f.write_text(text)
    with pytest.raises(DataFormatError, match=f"bad.sol:{line}: .*{words}"):
        read_oplib_solution(f)


def _benchmark() -> ModuleType:
    if "oplib_benchmark" in sys.modules:
        return sys.modules["oplib_benchmark"]
    path = HERE.parents[1] / "benchmarks" / "oplib_benchmark.py"
    spec = importlib.util.spec_from_file_location("oplib_benchmark", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["oplib_benchmark"] = module
    spec.loader.exec_module(module)
    return module


def test_tsplib_length_is_the_integer_distance_of_each_leg() -> None:
    bench = _benchmark()
    xy = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 4.6]])
    assert bench.tsplib_length(xy, [0, 1, 2, 0], "EUC_2D") == 5 + 1 + 5  # 0.6 -> 1, 5.49 -> 5
    assert bench.tsplib_length(xy, [0, 1, 2, 0], "CEIL_2D") == 5 + 1 + 6
    # ATT: sqrt(25 / 10) = 1.58 -> 2; sqrt(0.036) = 0.19 -> 1; sqrt(30.16 / 10) = 1.74 -> 2
    assert bench.tsplib_length(xy, [0, 1, 2, 0], "ATT") == 2 + 1 + 2


def test_benchmark_reads_oplib_layout_and_prints_the_bands(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bench = _benchmark()
    (tmp_path / "instances" / "gen1").mkdir(parents=True)
    (tmp_path / "solutions" / "ea4op" / "gen1").mkdir(parents=True)
    shutil.copy(INST, tmp_path / "instances" / "gen1")
    shutil.copy(SOL, tmp_path / "solutions" / "ea4op" / "gen1")
    # an instance without a solution is listed as not read, not a failure
    shutil.copy(INST, tmp_path / "instances" / "gen1" / "copy48-gen1-50.oplib")
    assert bench.main(["--oplib", str(tmp_path), "--gens", "1", "--seeds", "1",
                       "--param", "kicks=30", "--csv", str(tmp_path / "runs.csv")]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^gen1 +<=200 +1 +1/1 +1/1 ", out, re.M) and "kicks=30" in out
    assert "copy48-gen1-50 (no EA4OP solution)" in out
    assert (tmp_path / "runs.csv").read_text().count("\n") == 2
    # --names keeps the instances a file lists: the copy is left out, not listed as not read
    (tmp_path / "names.txt").write_text(f"\n{INST.stem}\n")
    assert bench.main(["--oplib", str(tmp_path), "--gens", "1", "--seeds", "1", "--names",
                       str(tmp_path / "names.txt"), "--param", "kicks=30"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^gen1 +<=200 +1 +1/1 +1/1 ", out, re.M) and "copy48" not in out
    assert bench.main(["--oplib", str(tmp_path), "--names", str(tmp_path / "absent.txt")]) == 2
    assert "--names: cannot read" in capsys.readouterr().err
    assert bench.main(["--oplib", str(tmp_path / "nothing")]) == 2
    assert bench.main(["--oplib", str(tmp_path), "--param", "colour=3"]) == 2
    assert bench.main(["--oplib", str(tmp_path), "--param", "kicks=many"]) == 2
    assert bench.main(["--oplib", str(tmp_path), "--param", "large_scale=2"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert "kicks takes a number" in err[-2] and "large_scale must be in [0, 1]" in err[-1]
