"""The Rust-backed simulator (docs/benchmark.md, interfaces): ``BatchSim``, its outcome codes and defaults.

Everything numeric about the benchmark lives in the Rust crate ``vehicle_sim``; this
module only names it for Python. ``default_config()`` is read from Rust, so no
benchmark number is written twice.
"""

from __future__ import annotations

import enum
import hashlib
import json
from collections.abc import Mapping
from typing import Any

from qcsac._sim import ACTION_SIZE, BENCHMARK_VERSION, BatchSim, BatchSnapshot, outcome_names

__all__ = [
    "ACTION_SIZE",
    "BENCHMARK_VERSION",
    "REWARD_TERMS",
    "BatchSim",
    "BatchSnapshot",
    "Outcome",
    "config_digest",
    "default_config",
    "full_config",
]

REWARD_TERMS: tuple[str, ...] = ("safe", "prog", "aux", "term")
"""Column names of ``info["reward_terms"]``: R_safe, R_prog, R_aux, R_term (docs/benchmark.md, reward and outcomes)."""


class Outcome(enum.IntEnum):
    """How an episode stands after a step; the codes are the simulator's ``info["outcome"]``."""

    RUNNING = 0
    SUCCESS = 1
    COLLISION = 2
    OFFROAD = 3
    SPIN = 4
    TIMEOUT = 5
    STALLED = 6

    @property
    def label(self) -> str:
        """The lower-case name the simulator uses (``"collision"``)."""
        return self.name.lower()


def default_config() -> dict[str, Any]:
    """The benchmark's full default settings (a fresh nested dict, safe to modify)."""
    return BatchSim.default_config()


def full_config(overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The full settings that ``overrides`` of :func:`default_config` make (validated by Rust)."""
    return BatchSim(1, seed=0, config=overrides, threads=1).config()


def config_digest(config: Mapping[str, Any] | None = None) -> str:
    """The one digest of what a simulator does: sha256 (hex) of the benchmark version and
    the full config (``config`` holds overrides, or is already full; None is the default).

    The version is in it because rules are not settings: the same config scores
    differently on v1 and v2. Run provenance, oracle labels, their cache and the
    built-in demonstrations all name a simulator by this digest.
    """
    body = {"benchmark": BENCHMARK_VERSION, "config": full_config(config)}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def _check_outcome_codes() -> None:
    """Fails the import if the Rust outcome codes and ``Outcome`` ever disagree."""
    names = outcome_names()
    ours = [o.label for o in sorted(Outcome)]
    if names != ours:
        raise ImportError(f"qcsac.sim.Outcome {ours} does not match the simulator's outcomes {names}")


_check_outcome_codes()
