"""`uuvplan mission` sub-command (work in progress: registered so the CLI loads)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the `mission` parser (not yet available)."""
    sub.add_parser("mission", help="(not yet available)")
