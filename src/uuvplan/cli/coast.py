"""`uuvplan coast` sub-command (work in progress: registered so the CLI loads)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the `coast` parser (not yet available)."""
    sub.add_parser("coast", help="(not yet available)")
