"""`uuvplan op` sub-command (work in progress: registered so the CLI loads)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the `op` parser (not yet available)."""
    sub.add_parser("op", help="(not yet available)")
