"""Argument types and checks shared by the sub-commands."""

from __future__ import annotations

import argparse
import math
import sys
import typing
import warnings
from pathlib import Path
from typing import Any, TextIO

from uuvplan.errors import UuvplanError, UuvplanWarning

#: Largest seed accepted on the command line (numpy seeds are unbounded; 64 bits is plenty).
MAX_SEED = 2**63 - 1


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose usage errors are one line ``error: ...`` (exit status 2),
    like every other user mistake; ``--help`` still shows the usage."""

    def error(self, message: str) -> typing.NoReturn:
        self.exit(2, f"error: {self.prog}: {message} (see {self.prog} --help)\n")


def seed(text: str) -> int:
    """An ``argparse`` type for random seeds: integers >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    if value > MAX_SEED:
        raise argparse.ArgumentTypeError(f"must be < 2**63, got {text[:30]}")
    return value


def finite_float(text: str) -> float:
    """An ``argparse`` type for a finite number (``nan``/``inf`` are refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text[:40]!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text[:40]}")
    return value


def int_range(lo: int, hi: int) -> Any:
    """An ``argparse`` type for an integer in ``lo..hi``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text[:40]!r} is not an integer") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be in {lo}..{hi}, got {text[:40]}")
        return value

    return parse


def png_output(text: str) -> Path:
    """An ``argparse`` type for a PNG to write: the name must end in ``.png``.

    The figures are PNG only; refusing ``x.txt`` or a name without a suffix
    keeps "wrote FILE" true (matplotlib would otherwise fail, or add ``.png``).
    """
    path = Path(text)
    if path.suffix.lower() != ".png":
        raise argparse.ArgumentTypeError(f"{text[:80]!r} must end in .png (the figure is a PNG)")
    return path


def show_warnings_as_lines(stream: TextIO | None = None) -> None:
    """Print the package's own warnings as one line ``warning: ...`` (not Python's two)."""
    default = warnings.showwarning
    if getattr(default, "_uuvplan_lines", False):
        return  # installed already (main() called again in one process)

    def show(message: Any, category: type[Warning], filename: str, lineno: int,
             file: TextIO | None = None, line: str | None = None) -> None:
        if issubclass(category, UuvplanWarning):
            print(f"warning: {message}", file=stream or sys.stderr)
        else:
            default(message, category, filename, lineno, file, line)

    show._uuvplan_lines = True  # type: ignore[attr-defined]
    warnings.showwarning = show


def output_dir(path: Path, option: str = "--out") -> Path:
    """``path`` as an output directory: fine if missing or a directory, an error if a file."""
    if path.exists() and not path.is_dir():
        raise UuvplanError(f"{option}: {path} is a file; give a directory (it is created if missing)")
    return path
