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
import os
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
    "fly",
)

#: One line per sub-command for ``uuvplan --help``: listing the commands imports none of
#: their modules (numpy, matplotlib...), so the top-level help stays fast.  Each module's
#: ``add_parser(help=...)`` says the same (tests/cli/test_help.py checks it).
COMMAND_HELP: dict[str, str] = {
    "mission": "run a whole mission (default: the paper's embedded scenario) and write the report",
    "scenario": "write, check and render scenario files",
    "coast": "real coastal areas: list the shipped ones, show one, extract a new one",
    "op": "orienteering benchmark instances (solve one file)",
    "path": "local path planning of one leg (inner layer)",
    "experiment": "statistical evaluation: Table II trials, Fig. 12 Monte Carlo (resumable, parallel)",
    "export": "export a mission result (waypoints for QGC/ArduSub, MOOS-IvP, GeoJSON, KML, CSV)",
    "report": "rebuild the figures, Table I, the exports and the viewer from a saved mission.json",
    "fly": "fly a saved mission.json with the 6-DOF REMUS 100 model and its autopilot (closed loop)",
}


def build_parser(only: str | None = None, *, stubs: bool = False) -> argparse.ArgumentParser:
    """Build the top-level parser with every registered sub-command (or ``only`` that one).

    With ``stubs``, the other sub-commands are still listed (name and help line, from
    :data:`COMMAND_HELP`) without importing their modules: ``uuvplan --help`` and a
    mistyped command name ("did you mean") need nothing more.
    """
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
        if (only is None and not stubs) or name == only:
            importlib.import_module(f"uuvplan.cli.{name}").register(sub)
        elif stubs:
            sub.add_parser(name, help=COMMAND_HELP[name])
    return parser


def console_main() -> None:
    """The ``uuvplan`` console script: :func:`main`, then a quick exit.

    When a command has returned, its files are written and closed; what a normal exit
    adds is the interpreter tearing down every module and object, about 0.5 s after a
    mission (numba's compiled kernels, matplotlib, the mission's arrays), 0.15 s after a
    command that only imported the planner.  So the exit handlers run as at a normal exit
    (logging's flush, multiprocessing's and Dask's clean-up), the output streams are
    flushed, and the process ends there.  Where a thread other than the main one is still
    running (a library's), or a profiler or tracer watches the process, the normal exit is
    taken.  ``python -m uuvplan`` keeps the normal exit: it may run under another program
    (``python -m cProfile -m uuvplan``, ``runpy``) that still has work after it.
    """
    rc = main()
    _exit_now(rc)


def _exit_now(rc: int) -> None:
    import atexit
    import threading

    pool = sys.modules.get("uuvplan.path.threads")  # (not imported by every command)
    if pool is not None:
        pool.release()  # the idle cost pool's threads, which a normal exit would join
    watched = sys.getprofile() is not None or sys.gettrace() is not None
    if watched or any(t.is_alive() and not t.daemon for t in threading.enumerate()
                      if t is not threading.main_thread()):
        raise SystemExit(rc)
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        if stream is None:  # started with the descriptor closed (`uuvplan ... >&-`)
            continue
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing more can be shown
            pass
    os._exit(rc)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``uuvplan`` console script; returns the exit status."""
    # a sub-command's run imports only its own module (start-up time of `uuvplan op solve`)
    words = list(sys.argv[1:] if argv is None else argv)
    first = next((w for w in words if not w.startswith("-")), None)
    parser = build_parser(first if first in COMMAND_MODULES else None, stubs=True)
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
    except BrokenPipeError:
        # stdout closed early (`uuvplan ... | head`): stop quietly, as a Unix filter does;
        # point stdout at /dev/null so the flush at exit does not fail again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, what a shell reports for a filter killed by a closed pipe
