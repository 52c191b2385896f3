"""A run directory: the whole config, the per-episode metrics CSV and TensorBoard events.

On resume the CSV is rewritten atomically up to the checkpoint's episode and TensorBoard
drops the events after it (``purge_step``), so a resumed run's logs equal an
uninterrupted one's. ``config.json`` records what produced the run: versions, the git
revision with a dirty flag, and digests of the simulator config and the demo set.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

METRICS = (
    "episode",
    "env_steps",
    "updates",
    "return",
    "length",
    "outcome",
    "demo_episodes",
    "demo_transitions",
    "demo_mean_return",
    "sddu_appended",
    "alpha",
    "critic_loss",
    "actor_loss",
    "mean_c",
    "nonzero_c",
    "wall_s",
)
"""Columns of ``metrics.csv``, one row per training episode."""


def _git(*args: str) -> str | None:
    try:
        return subprocess.run(
            ["git", *args], capture_output=True, text=True, check=True, cwd=Path(__file__).parent
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def versions() -> dict[str, Any]:
    """Versions of what produced a run, the git revision of the checkout and whether it
    had uncommitted changes (``git_dirty``; None outside a git checkout)."""
    import gymnasium
    import numpy
    import torch

    rev = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if rev is not None else None
    return {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "torch": torch.__version__,
        "numpy": numpy.__version__,
        "gymnasium": gymnasium.__version__,
        "git_revision": rev or "unknown",
        "git_dirty": None if status is None else bool(status),
    }


def json_digest(data: Any) -> str:
    """sha256 of the canonical JSON of ``data`` (sorted keys, no whitespace)."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def file_digest(path: Path) -> str:
    """sha256 of a file's bytes."""
    h = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def write_json_atomic(path: Path, data: Any) -> None:
    """Writes JSON through a temporary file and a rename."""
    tmp = path.with_name(f".{path.name}.tmp")
    with tmp.open("w") as f:
        f.write(json.dumps(data, indent=2, sort_keys=True) + "\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


class RunLog:
    """Appends metrics rows to ``metrics.csv`` and scalars to TensorBoard."""

    def __init__(self, out: Path, keep_rows: int | None) -> None:
        """``keep_rows``: on resume, the checkpoint's episode count (later rows and events are dropped)."""
        self.path = out / "metrics.csv"
        rows: list[dict[str, str]] = []
        if keep_rows is not None and self.path.exists():
            with self.path.open(newline="") as f:
                rows = list(csv.DictReader(f))[:keep_rows]
        tmp = self.path.with_name(".metrics.csv.tmp")
        with tmp.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=METRICS)
            writer.writeheader()
            writer.writerows(rows)
        os.replace(tmp, self.path)
        self.file = self.path.open("a", newline="")
        self.writer = csv.DictWriter(self.file, fieldnames=METRICS)
        try:
            from torch.utils.tensorboard import SummaryWriter

            # Steps are episode numbers: everything logged after the checkpoint goes.
            purge = None if keep_rows is None else keep_rows + 1
            self.tb: Any = SummaryWriter(str(out / "tb"), purge_step=purge)
        except ImportError:  # tensorboard is a dependency; a broken install should not stop training
            self.tb = None

    def episode(self, row: dict[str, Any]) -> None:
        """One training episode."""
        self.writer.writerow(row)
        if self.tb is not None:
            step = int(row["episode"])
            for key in (
                "return",
                "length",
                "alpha",
                "critic_loss",
                "actor_loss",
                "mean_c",
                "nonzero_c",
                "demo_mean_return",
            ):
                value = row[key]
                if isinstance(value, (int, float)):
                    self.tb.add_scalar(f"train/{key}", value, step)

    def evaluation(self, episode: int, summary: dict[str, Any]) -> None:
        """A periodic held-out evaluation."""
        if self.tb is not None:
            self.tb.add_scalar("eval/success_rate", summary["success_rate"], episode)
            for name, count in summary["outcomes"].items():
                self.tb.add_scalar(f"eval/{name}", count, episode)

    def flush(self) -> None:
        """Makes everything so far durable (before a checkpoint)."""
        self.file.flush()
        os.fsync(self.file.fileno())
        if self.tb is not None:
            self.tb.flush()

    def close(self) -> None:
        """Flushes and closes."""
        self.flush()
        self.file.close()
        if self.tb is not None:
            self.tb.close()
