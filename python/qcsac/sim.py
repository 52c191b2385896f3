"""The Rust-backed simulator (docs/benchmark.md, interfaces): ``BatchSim``, its outcome codes and defaults.

Everything numeric about the benchmark lives in the Rust crate ``vehicle_sim``; this
module only names it for Python. ``default_config()`` is read from Rust, so no
benchmark number is written twice.
"""

from __future__ import annotations

import enum
from typing import Any

from qcsac._sim import ACTION_SIZE, BatchSim, BatchSnapshot, outcome_names

__all__ = [
    "ACTION_SIZE",
    "REWARD_TERMS",
    "BatchSim",
    "BatchSnapshot",
    "Outcome",
    "default_config",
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


def _check_outcome_codes() -> None:
    """Fails the import if the Rust outcome codes and ``Outcome`` ever disagree."""
    names = outcome_names()
    ours = [o.label for o in sorted(Outcome)]
    if names != ours:
        raise ImportError(f"qcsac.sim.Outcome {ours} does not match the simulator's outcomes {names}")


_check_outcome_codes()
