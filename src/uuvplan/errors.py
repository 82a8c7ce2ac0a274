"""User-facing errors and warnings.

Every ``UuvplanError`` carries a one-line message that names the offending
field (or file and line) and says how to fix it.  The CLI prints such errors
as ``error: <message>`` and exits with a non-zero status, never a traceback.
"""

from __future__ import annotations


class UuvplanError(Exception):
    """Base class of every error caused by user input or data."""


class ScenarioError(UuvplanError):
    """An invalid scenario value (the message names the field)."""


class DataFormatError(UuvplanError):
    """A malformed input file (the message names the file and line or key)."""


class InfeasibleProblemError(UuvplanError):
    """A problem that has no feasible solution (e.g. the goal is unreachable)."""


class UuvplanWarning(UserWarning):
    """Base class of the package's own warnings (errors under pytest)."""
