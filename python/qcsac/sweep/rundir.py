"""What a run folder says about its run, read without torch: the sweep's only record.

A run is *finished* when train's final summary (``summary.json``, train's ``--json``)
reports at least the target episodes: train writes it only after its last checkpoint.
It is *unfinished* when it has a checkpoint (``--resume`` continues it exactly) and
*new* otherwise (a run killed before its first checkpoint starts over). Progress comes
from ``metrics.csv``, read incrementally, and the held-out success from ``eval.jsonl``.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from qcsac.run_folder import (
    CHECKPOINT,
    EVALS,
    LOG,
    METRICS_FILE,
    POLICY,
    PREVIOUS_CHECKPOINT,
    read_jsonl,
    read_summary,
)

Begin = Literal["new", "unfinished", "finished", "stranded"]


def begin_state(out: Path, target_episodes: int) -> Begin:
    """How a run must start: ``finished`` (skip), ``unfinished`` (resume), ``new``, or
    ``stranded``: a trained run (its policy or final summary is there) short of the
    target whose checkpoints are gone, so it can neither be extended nor, since nothing
    saved is ever thrown away, trained again from the start."""
    done = read_summary(out)
    if done is not None and int(done.get("episodes", 0)) >= target_episodes:
        return "finished"
    if (out / CHECKPOINT).is_file() or (out / PREVIOUS_CHECKPOINT).is_file():
        return "unfinished"
    if done is not None or (out / POLICY).is_file():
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


@dataclass
class Progress:
    """A run's last logged episode."""

    episodes: int = 0
    env_steps: int = 0
    wall_s: float = 0.0

    @property
    def steps_per_s(self) -> float | None:
        """Env steps per second over the run's whole training time (resumes included)."""
        return self.env_steps / self.wall_s if self.wall_s > 0 else None


class MetricsReader:
    """Follows a run's ``metrics.csv`` by reading only what was appended since the last call;
    a rewritten file (a resume cuts it back to the checkpoint) is read again from the start."""

    def __init__(self, out: Path) -> None:
        """Nothing is read before the first :meth:`read`."""
        self.path = out / METRICS_FILE
        self._inode: int | None = None
        self._offset = 0
        self._columns: list[str] = []
        self.progress = Progress()

    def read(self) -> Progress:
        """The progress as of now."""
        try:
            stat = self.path.stat()
        except OSError:
            return self.progress
        if stat.st_ino != self._inode or stat.st_size < self._offset:
            self._inode, self._offset, self._columns, self.progress = stat.st_ino, 0, [], Progress()
        if stat.st_size == self._offset:
            return self.progress
        with self.path.open("rb") as f:
            f.seek(self._offset)
            chunk = f.read(stat.st_size - self._offset)
        complete = chunk[: chunk.rfind(b"\n") + 1]
        self._offset += len(complete)
        lines = complete.decode().splitlines()
        if not self._columns and lines:
            self._columns = next(csv.reader([lines.pop(0)]))
        if lines:
            last = dict(zip(self._columns, next(csv.reader([lines[-1]]))))
            self.progress = Progress(
                episodes=self.progress.episodes + len(lines),
                env_steps=int(last.get("env_steps", 0)),
                wall_s=float(last.get("wall_s", 0.0)),
            )
        return self.progress
