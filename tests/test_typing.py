"""The gates: mypy over ``src/uuvplan`` and ruff (numpy docstring rules included) over
``src``, ``tests`` and ``benchmarks``, each with the project's own configuration.

A gate, not a style preference: the annotations are the public contract of the
planners and results, and an error here has meant a real bug before (one
variable holding two result types).  Runs in the default suite (about 15 s
without mypy's cache); skipped where mypy is not installed.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_mypy_is_clean(tmp_path):
    pytest.importorskip("mypy")
    if not (ROOT / "pyproject.toml").is_file() or not (ROOT / "src" / "uuvplan").is_dir():
        pytest.skip("needs the source tree")
    proc = subprocess.run(
        [sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "mypy_cache")],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]


def test_ruff_is_clean():
    pytest.importorskip("ruff")
    if not (ROOT / "pyproject.toml").is_file() or not (ROOT / "src" / "uuvplan").is_dir():
        pytest.skip("needs the source tree")
    proc = subprocess.run(
        [sys.executable, "-m", "ruff", "check", "--no-cache", "src", "tests", "benchmarks"],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
