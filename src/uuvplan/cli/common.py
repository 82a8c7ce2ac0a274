"""Argument types and checks shared by the sub-commands."""

from __future__ import annotations

import argparse
from pathlib import Path

from uuvplan.errors import UuvplanError


def seed(text: str) -> int:
    """An ``argparse`` type for random seeds: integers >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def output_dir(path: Path, option: str = "--out") -> Path:
    """``path`` as an output directory: fine if missing or a directory, an error if a file."""
    if path.exists() and not path.is_dir():
        raise UuvplanError(f"{option}: {path} is a file; give a directory (it is created if missing)")
    return path
