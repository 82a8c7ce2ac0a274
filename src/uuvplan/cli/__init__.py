"""Command-line interface: a thin shell over the library.

Each sub-command lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` to a
callable ``func(args) -> int``.  User mistakes surface as
:class:`uuvplan.errors.UuvplanError` and are printed as one line on stderr
with exit status 2; nothing a user can type produces a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from uuvplan import __version__
from uuvplan.errors import UuvplanError

#: Sub-command modules, in the order ``uuvplan --help`` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "mission",
    "scenario",
    "coast",
    "op",
    "path",
    "experiment",
    "export",
    "report",
)


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every registered sub-command."""
    from uuvplan.cli.common import Parser  # one-line usage errors, in every sub-command

    parser = Parser(
        prog="uuvplan",
        description="Hierarchical DE-based mission and motion planning for a UUV "
        "collecting data from an underwater wireless sensor network.",
    )
    parser.add_argument("--version", action="version", version=f"uuvplan {__version__}")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        module = importlib.import_module(f"uuvplan.cli.{name}")
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``uuvplan`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    level = {0: logging.WARNING, 1: logging.INFO}.get(args.verbose, logging.DEBUG)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    from uuvplan.cli.common import show_warnings_as_lines

    show_warnings_as_lines()
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except UuvplanError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
