"""The ``options`` that ``reset`` accepts, checked with errors that say what is allowed."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

_KNOWN = ("scenario",)


def scenario_option(options: Mapping[str, Any] | None) -> Any:
    """The ``options["scenario"]`` entry (None when absent); rejects unknown options."""
    if options is None:
        return None
    if not isinstance(options, Mapping):
        raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
    unknown = sorted(set(options) - set(_KNOWN))
    if unknown:
        raise ValueError(f"unknown reset options {unknown}; known: {list(_KNOWN)}")
    return options.get("scenario")
