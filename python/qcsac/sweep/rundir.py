"""What a run folder says about its run, read without torch: the sweep's only record.

A run is *finished* as ``qcsac.run_folder.finished`` says (train's final summary reports
at least the target episodes; train writes it only after its last checkpoint). It is
*unfinished* when it has a checkpoint (``--resume`` continues it exactly) and *new*
otherwise (a run killed before its first checkpoint starts over). Progress comes from
``metrics.csv``, read incrementally (``qcsac.run_folder.MetricsFollower``), and the
held-out success from ``eval.jsonl``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Literal

from qcsac.run_folder import (
    CHECKPOINT,
    EVALS,
    LOG,
    POLICY,
    PREVIOUS_CHECKPOINT,
    finished,
    read_jsonl,
    read_summary,
)

Begin = Literal["new", "unfinished", "finished", "stranded"]


def begin_state(out: Path, target_episodes: int) -> Begin:
    """How a run must start: ``finished`` (skip), ``unfinished`` (resume), ``new``, or
    ``stranded``: a trained run (its policy or final summary is there) short of the
    target whose checkpoints are gone, so it can neither be extended nor, since nothing
    saved is ever thrown away, trained again from the start."""
    if finished(out, target_episodes):
        return "finished"
    if (out / CHECKPOINT).is_file() or (out / PREVIOUS_CHECKPOINT).is_file():
        return "unfinished"
    if read_summary(out) is not None or (out / POLICY).is_file():
        return "stranded"
    return "new"


def held_out(out: Path) -> dict[str, Any] | None:
    """The last periodic held-out evaluation: episode, success_rate, scenarios; None if none."""
    try:
        rows = read_jsonl(out / EVALS, quiet=True)  # a live run may be writing the last line
    except (OSError, ValueError):
        return None
    if not rows:
        return None
    row = rows[-1]
    return {"episode": row["episode"], "success_rate": row["success_rate"], "scenarios": row["episodes"]}


def log_tail(out: Path, lines: int = 8) -> list[str]:
    """The last lines of the run's log (what a broken run said before it stopped)."""
    try:
        with (out / LOG).open("rb") as f:
            f.seek(max(0, f.seek(0, os.SEEK_END) - 16_384))
            text = f.read().decode(errors="replace")
    except OSError:
        return []
    return [line for line in text.splitlines() if line.strip()][-lines:]
