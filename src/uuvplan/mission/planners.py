"""Planner parameters from plain dictionaries (scenario ``[planner]`` tables, options).

The scenario file holds flat tables such as ``pop_size = 40``; each planner
has its own parameter dataclass, registered in :mod:`uuvplan.registry`, which
parses the table (:func:`uuvplan.registry.parse_params`): a key the chosen
planner does not take is an error naming the key and listing those it takes.
"""

from __future__ import annotations

from typing import Any

from uuvplan.registry import parse_params


def route_params(method: str, params: dict[str, Any]) -> Any:
    """Parameter object for route planner ``method`` from a flat dict (``None``: defaults).

    Parsed by the planner's own params class (:func:`uuvplan.registry.parse_params`).
    """
    return parse_params("route", method, params, "planner.global_params")


def path_params(method: str, params: dict[str, Any]) -> Any:
    """Parameter object for path planner ``method`` from a flat dict (``None``: defaults)."""
    return parse_params("path", method, params, "planner.local_params")
