"""The strict ``mission.json`` reader, kept under its old name: it lives in
:mod:`uuvplan.mission.trace_schema` (the trace's own layer), and the exports import it
from there."""

from uuvplan.mission.trace_schema import *  # noqa: F403
from uuvplan.mission.trace_schema import _RECORD_LISTS, RECORD_FIELDS, TOP_FIELDS  # noqa: F401
