"""Argument types and checks shared by the sub-commands."""

from __future__ import annotations

import argparse
import difflib
import math
import re
import sys
import textwrap
import typing
import warnings
from pathlib import Path
from typing import Any, TextIO

from uuvplan.errors import UuvplanError, UuvplanWarning

#: Largest seed accepted on the command line (numpy seeds are unbounded; 64 bits is plenty).
MAX_SEED = 2**63 - 1


class HelpFormatter(argparse.HelpFormatter):
    """Help that states every default and keeps the line breaks of descriptions.

    An option's help gains ``(default: X)`` unless it already says what its default is
    (the word "default") or the default is nothing to state (``None``, ``False`` of a
    flag, the count of ``-v``).  Descriptions and epilogs keep their explicit line
    breaks (the exit-status list of ``mission --help``); each line is still wrapped.
    """

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text.lower() or _nothing_to_state(action.default):
            return text
        if isinstance(action, argparse._CountAction | argparse._StoreConstAction):
            return text  # -v and flags: "off unless given" is what a flag means
        if action.option_strings or action.nargs in (argparse.OPTIONAL, argparse.ZERO_OR_MORE):
            return f"{text} (default: %(default)s)".lstrip()
        return text

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        lines = []
        for line in text.strip("\n").splitlines():
            body = line.strip()
            if not body:
                lines.append("")
                continue
            # a line indented in the source (an item of a list: "  124  stopped ...") keeps
            # its indent, and its continuation lines align with the item's text
            item = re.match(r"(\s+)\S+\s+", line.rstrip())
            extra = item.group(1) if item else ""
            hang = " " * len(item.group(0)) if item else ""
            lines.append(textwrap.fill(body, width, initial_indent=indent + extra,
                                       subsequent_indent=indent + hang))
        return "\n".join(lines)


def _nothing_to_state(default: Any) -> bool:
    """``None``, a flag's ``False``, an empty string, no default at all (``0`` is a value:
    ``is``, not ``==``, because ``0 == False``)."""
    return default is None or default is False or default is argparse.SUPPRESS or default == ""


def suggestion(word: str, candidates: typing.Iterable[str]) -> str:
    """``"; did you mean X?"`` for the closest of ``candidates`` to ``word``, else ``""``."""
    close = difflib.get_close_matches(word, sorted(set(candidates)), n=1, cutoff=0.6)
    return f"; did you mean {close[0]}?" if close else ""


class _SubCommands(argparse._SubParsersAction):
    """Sub-command dispatch whose unrecognized arguments are answered by the sub-command
    itself (its usage, a "did you mean"), not by the top-level parser, which has lost track
    of where they came from."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        key = argparse._UNRECOGNIZED_ARGS_ATTR
        before = len(getattr(namespace, key, []))
        super().__call__(parser, namespace, values, option_string)
        extras = getattr(namespace, key, [])[before:]
        sub = self._name_parser_map[values[0]]
        if extras and isinstance(sub, Parser):
            sub.unrecognized(extras)


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose usage errors are one line ``error: ...`` (exit status 2),
    like every other user mistake; ``--help`` still shows the usage.

    A mistyped option or (sub-)command is answered with the usage of the command it was
    typed to, then the one ``error:`` line with a "did you mean" (:func:`suggestion`).
    Every parser of the CLI (sub-commands inherit the class) states its defaults
    (:class:`HelpFormatter`).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)
        self.register("action", "parsers", _SubCommands)
        self._usage_first = False

    def error(self, message: str) -> typing.NoReturn:
        if self._usage_first:
            self.print_usage(sys.stderr)
        self.exit(2, f"error: {self.prog}: {message} (see {self.prog} --help)\n")

    def _check_value(self, action: argparse.Action, value: Any) -> None:
        # the stock message lists the choices; add the closest one, and for a sub-command
        # name also the usage (a typo of the command, not of a value)
        if action.choices is None or value in action.choices:
            return
        choices = [str(c) for c in action.choices]
        hint = suggestion(str(value), choices)
        if isinstance(action, argparse._SubParsersAction):
            what = str(action.metavar or "command").lower()
            self._usage_first = True
            hint = hint or f" (choose from {', '.join(choices)})"
            raise argparse.ArgumentError(None, f"unknown {what} {str(value)[:60]!r}{hint}")
        raise argparse.ArgumentError(
            action, f"invalid choice: {str(value)[:60]!r} (choose from {', '.join(choices)}){hint}"
        )

    def parse_known_args(self, args: Any = None, namespace: Any = None) -> tuple[Any, list[str]]:
        self._usage_first = False
        return super().parse_known_args(args, namespace)

    def parse_args(self, args: Any = None, namespace: Any = None) -> Any:
        parsed, extras = self.parse_known_args(args, namespace)
        if extras:
            self.unrecognized(extras)
        return parsed

    def unrecognized(self, extras: list[str]) -> typing.NoReturn:
        """Refuse arguments this parser does not know: its usage, then one ``error:`` line
        naming the first unknown option and the closest known one."""
        options = [w for w in extras if w.startswith("-") and not _is_number(w)]
        word = options[0] if options else extras[0]
        hint = ""
        if options:
            known = [s for a in self._actions for s in a.option_strings]
            hint = suggestion(word.split("=", 1)[0], known)
        self._usage_first = True
        shown = word if options else repr(word[:60])
        self.error(f"unrecognized argument {shown[:60]}{hint}")


def _is_number(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True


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


def export_formats(option: str, spec: str | list[str]) -> list[str]:
    """The export format names of ``spec`` (``"kml,csv"``), checked before any work is done;
    a bad one is a one-line error naming ``option`` (``--export``, ``--format``)."""
    from uuvplan.export.formats import parse_formats

    try:
        return [f.name for f in parse_formats(spec)]
    except UuvplanError as exc:
        raise UuvplanError(f"{option}: {exc}") from None
