"""`uuvplan scenario` sub-command (work in progress: registered so the CLI loads)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the `scenario` parser (not yet available)."""
    sub.add_parser("scenario", help="(not yet available)")
