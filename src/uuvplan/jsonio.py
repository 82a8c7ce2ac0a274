"""One validated JSON reader and one checked file writer for the package's own files.

Reading (:func:`read_json`): the file must be a regular file of at most ``max_bytes``,
UTF-8 (RFC 8259 Sec. 8.1; a UTF-16/32 byte-order mark or undecodable bytes are an error
that says so), strict JSON (RFC 8259: no ``NaN``/``Infinity`` tokens, integers of at most
:data:`MAX_INT_DIGITS` digits) nested at most ``max_depth`` deep.  Every problem is a
one-line :class:`~uuvplan.errors.DataFormatError` naming the file and the fix.

Writing (:func:`write_text`, :func:`write_json`): JSON output refuses non-finite numbers
(RFC 8259 has none; the message names where the first one sits), and every write goes to
a temporary file next to the target, ``fsync``-ed and renamed over it, so a full disk or
a crash never leaves half a file.  A parent that cannot be created (a regular file in the
way, no permission), a full device (``ENOSPC``; ``/dev/full`` simulates one) and a target
that is a directory are one-line :class:`~uuvplan.errors.UuvplanError` s.  A target that
exists and is not a regular file (a device, a FIFO) is written in place.
"""

from __future__ import annotations

import errno
import json
import math
import os
import stat
import tempfile
from pathlib import Path
from typing import Any

from uuvplan.errors import DataFormatError, UuvplanError

#: Largest integer literal read [digits]: beyond it a number is garbage, not a count or time.
MAX_INT_DIGITS = 40

#: Default largest nesting depth read (the package's files nest well under 16 levels).
DEFAULT_MAX_DEPTH = 64

#: Default largest file read [bytes].
DEFAULT_MAX_BYTES = 512 * 2**20

_BOMS = (
    (b"\x00\x00\xfe\xff", "UTF-32"),
    (b"\xff\xfe\x00\x00", "UTF-32"),
    (b"\xfe\xff", "UTF-16"),
    (b"\xff\xfe", "UTF-16"),
)


class OutputError(UuvplanError):
    """An output file that cannot be written (the message names the path and the fix)."""


# -- reading -------------------------------------------------------------------------------------
def _refuse_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number (RFC 8259)")


def _bounded_int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        raise ValueError(f"an integer of {len(text)} digits")
    return int(text)


def _depth_ok(value: Any, max_depth: int) -> bool:
    """Whether ``value`` nests at most ``max_depth`` containers deep (iterative)."""
    stack = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children: Any = item.values()
        elif isinstance(item, list):
            children = item
        else:
            continue
        if depth > max_depth:
            return False
        stack.extend((c, depth + 1) for c in children if isinstance(c, dict | list))
    return True


def decode_utf8(data: bytes, name: str, fix: str) -> str:
    """``data`` as UTF-8 text (a leading UTF-8 BOM dropped); DataFormatError otherwise."""
    for bom, encoding in _BOMS:
        if data.startswith(bom):
            raise DataFormatError(f"{name}: the file is {encoding}, not UTF-8; {fix}")
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    nul = data.find(b"\x00")
    if nul >= 0:  # valid UTF-8, but never in a JSON or text file: UTF-16/32 without a BOM
        raise DataFormatError(
            f"{name}: not UTF-8 text (a NUL byte at {nul}: it looks like UTF-16 or UTF-32); {fix}"
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DataFormatError(f"{name}: not UTF-8 text (byte {exc.start}); {fix}") from None


def parse_json(
    text: str, name: str, fix: str, max_depth: int = DEFAULT_MAX_DEPTH
) -> Any:
    """Strict RFC 8259 parse of ``text`` (see the module docstring)."""
    try:
        value = json.loads(text, parse_constant=_refuse_constant, parse_int=_bounded_int)
    except RecursionError:
        raise DataFormatError(f"{name}: nested deeper than {max_depth} levels; {fix}") from None
    except json.JSONDecodeError as exc:
        raise DataFormatError(
            f"{name}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg}); {fix}"
        ) from None
    except ValueError as exc:  # a NaN/Infinity token or an absurd integer
        raise DataFormatError(f"{name}: not valid JSON ({exc}); {fix}") from None
    if not _depth_ok(value, max_depth):
        raise DataFormatError(f"{name}: nested deeper than {max_depth} levels; {fix}")
    return value


def read_json(
    path: str | Path,
    *,
    fix: str,
    max_bytes: int = DEFAULT_MAX_BYTES,
    max_depth: int = DEFAULT_MAX_DEPTH,
) -> Any:
    """Read the JSON file ``path`` strictly (see the module docstring).

    Parameters
    ----------
    path : path
        The file.
    fix : str
        How to fix a bad file, appended to every message (e.g. "re-run uuvplan mission").
    max_bytes : int
        Largest file accepted [bytes].
    max_depth : int
        Largest nesting depth accepted.

    Raises
    ------
    DataFormatError
        The file is missing, not a regular file, too large, not UTF-8 or not strict JSON.
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise DataFormatError(f"{p}: no such file; {fix}") from None
    except OSError as exc:
        raise DataFormatError(f"{p}: cannot read it ({exc.strerror}); {fix}") from None
    if stat.S_ISDIR(st.st_mode):
        raise DataFormatError(f"{p}: is a directory, not a JSON file; give the file inside it")
    if not stat.S_ISREG(st.st_mode):
        raise DataFormatError(f"{p}: not a regular file; {fix}")
    if st.st_size > max_bytes:
        raise DataFormatError(
            f"{p}: {st.st_size / 2**20:.0f} MiB is larger than the {max_bytes / 2**20:.0f} MiB "
            f"accepted; {fix}"
        )
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise DataFormatError(f"{p}: cannot read it ({exc.strerror}); {fix}") from None
    return parse_json(decode_utf8(data, str(p), fix), str(p), fix, max_depth)


# -- writing -------------------------------------------------------------------------------------
def first_non_finite(value: Any, where: str = "") -> str | None:
    """JSON path of the first non-finite float in ``value`` (dicts, lists), or None."""
    stack: list[tuple[Any, str]] = [(value, where)]
    while stack:
        item, at = stack.pop()
        if isinstance(item, float):
            if not math.isfinite(item):
                return at or "(top level)"
        elif isinstance(item, dict):
            stack.extend((v, f"{at}.{k}" if at else str(k)) for k, v in reversed(item.items()))
        elif isinstance(item, list | tuple):
            stack.extend((v, f"{at}[{i}]") for i, v in reversed(list(enumerate(item))))
    return None


def dumps(value: Any, what: str, *, indent: int | None = None, **kwargs: Any) -> str:
    """``json.dumps`` that refuses NaN and infinities (RFC 8259) with a one-line error."""
    try:
        return json.dumps(value, indent=indent, allow_nan=False, **kwargs)
    except ValueError:
        at = first_non_finite(value)
        raise OutputError(
            f"{what}: refusing to write a non-finite number at {at} (JSON has no NaN or "
            "Infinity); the input holds an invalid value there"
        ) from None


def prepare_parent(target: Path) -> None:
    """Create the directory of ``target``; OutputError (one line) when it cannot be."""
    parent = target.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(
            f"{target}: cannot create its directory: {parent} (or a directory above it) exists "
            "and is not a directory; choose another --out"
        ) from None
    except OSError as exc:
        raise OutputError(
            f"{target}: cannot create its directory {parent} ({exc.strerror}); choose another --out"
        ) from None


def output_error(target: Path, exc: OSError) -> OutputError:
    """The one-line OutputError for an ``OSError`` while writing ``target``."""
    if exc.errno == errno.ENOSPC:
        return OutputError(f"{target}: no space left on the device; free some space or choose another --out")
    if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        return OutputError(f"{target}: not writable ({exc.strerror}); choose another --out")
    return OutputError(f"{target}: cannot write it ({exc.strerror}); choose another --out")


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` whole or not at all (see the module docstring)."""
    target = Path(path)
    try:
        st = os.stat(target)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise output_error(target, exc) from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputError(f"{target}: is a directory; give a file name")
    if st is not None and not stat.S_ISREG(st.st_mode):
        # A device or a FIFO: write into it (renaming over it would replace the node).
        try:
            with open(target, "wb") as fh:
                fh.write(data)
                fh.flush()
        except OSError as exc:
            raise output_error(target, exc) from None
        return target
    prepare_parent(target)
    fd, tmp = -1, ""
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
        os.fsync(fd)
        os.close(fd)
        fd = -1
        if st is not None:
            os.chmod(tmp, stat.S_IMODE(st.st_mode))
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
        tmp = ""
    except OSError as exc:
        raise output_error(target, exc) from None
    finally:
        if fd >= 0:
            os.close(fd)
        if tmp:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return target


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` as UTF-8 to ``path`` (see :func:`write_bytes`)."""
    return write_bytes(path, text.encode("utf-8"))


def write_json(path: str | Path, value: Any, *, indent: int | None = 1, **kwargs: Any) -> Path:
    """Write ``value`` as strict JSON (no NaN/Infinity) to ``path``; returns the path."""
    return write_text(path, dumps(value, str(path), indent=indent, **kwargs))


__all__ = [
    "DEFAULT_MAX_BYTES",
    "DEFAULT_MAX_DEPTH",
    "MAX_INT_DIGITS",
    "OutputError",
    "decode_utf8",
    "dumps",
    "first_non_finite",
    "output_error",
    "parse_json",
    "prepare_parent",
    "read_json",
    "write_bytes",
    "write_json",
    "write_text",
]
