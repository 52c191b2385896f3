""":class:`TrainSettings` on the command line: each field's flag and how its value is spelled.

The one mapping between settings and ``python -m qcsac.train`` options: train's parser
reads flags into settings with :func:`argument`, and the sweep writes settings as flags
with :func:`to_flags` and reads its ``--set KEY=VALUE`` and run files with
:func:`from_text` and :func:`check_value`, so what the sweep starts is what train reads.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from collections.abc import Mapping
from typing import Any

from qcsac._cli import json_object
from qcsac.learn.settings import (
    ABLATIONS,
    LOG_STD_BOUNDS,
    METHODS,
    PRECISIONS,
    SQUASH_CORRECTIONS,
    UPDATE_PATHS,
    TrainSettings,
)
from qcsac.sim import BENCHMARKS

DEFAULTS = TrainSettings()
FIELDS = tuple(f.name for f in dataclasses.fields(TrainSettings))
SWITCHES = ("qnfd", "sddu", "fer", "grad_norms")
"""Settings given as ``--x`` / ``--no-x``."""
CHOICES: dict[str, tuple[str, ...]] = {
    "benchmark": BENCHMARKS,
    "method": METHODS,
    "ablation": ABLATIONS,
    "device": ("cpu", "cuda"),
    "precision": PRECISIONS,
    "log_std_bound": LOG_STD_BOUNDS,
    "squash_correction": SQUASH_CORRECTIONS,
    "update_path": UPDATE_PATHS,
}
"""Settings whose value is one of a few words."""
JSON = ("config",)
"""Settings given as a JSON object."""
PATHS = ("demos",)
"""Settings given as a path (kept as the text given)."""


def flag(name: str) -> str:
    """A setting's option: ``num_envs`` → ``--num-envs``."""
    return "--" + name.replace("_", "-")


def argument(name: str) -> dict[str, Any]:
    """``argparse`` keywords that read setting ``name`` as train's command line spells it
    (``type``, ``action``, ``choices`` or ``metavar``; the caller adds help and default)."""
    if name in SWITCHES:
        return {"action": argparse.BooleanOptionalAction}
    if name in JSON:
        return {"type": json_object, "metavar": "JSON"}
    if name in CHOICES:
        return {"choices": CHOICES[name]}
    if name in PATHS:
        return {"metavar": "PATH"}
    return {"type": type(getattr(DEFAULTS, name))}


def to_flags(settings: Mapping[str, Any]) -> list[str]:
    """``settings`` as train's options, sorted by name (what :func:`argument` reads back)."""
    flags = []
    for name, value in sorted(settings.items()):
        if name in SWITCHES:
            flags.append(flag(name) if value else f"--no-{flag(name)[2:]}")
        elif name in JSON:
            flags += [flag(name), json.dumps(value, sort_keys=True)]
        else:
            flags += [flag(name), str(value)]
    return flags


def from_text(name: str, text: str) -> Any:
    """Setting ``name``'s value from ``text`` (``true``/``false`` for a switch, JSON for
    ``config``); a :class:`ValueError` saying what it takes otherwise."""
    if name in SWITCHES:
        if text.lower() not in ("true", "false"):
            raise ValueError(f"takes true or false, got {text!r}")
        return text.lower() == "true"
    if name in JSON:
        try:
            return json.loads(text)
        except json.JSONDecodeError as err:
            raise ValueError(f"takes a JSON object ({err.msg}): {text!r}") from err
    if name in CHOICES and text not in CHOICES[name]:
        raise ValueError(f"takes one of {', '.join(CHOICES[name])}, got {text!r}")
    if name in PATHS or name in CHOICES:
        return text
    kind = type(getattr(DEFAULTS, name))
    try:
        return kind(text)
    except ValueError as err:
        raise ValueError(f"takes {kind.__name__} values, got {text!r}") from err


def check_value(name: str, value: Any) -> bool:
    """Whether ``value`` is what train's command line would parse for ``name``: its type,
    and for a word one of its choices (so a file's ``hidden = 32.0``, ``fer = "no"`` or
    ``device = "gpu"`` is refused)."""
    if name in SWITCHES:
        return isinstance(value, bool)
    if name in JSON:
        return isinstance(value, dict)
    if name in CHOICES:
        return value in CHOICES[name]
    if name in PATHS:
        return isinstance(value, str)
    if isinstance(getattr(DEFAULTS, name), float):
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    return isinstance(value, type(getattr(DEFAULTS, name))) and not isinstance(value, bool)
