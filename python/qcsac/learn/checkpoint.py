"""Checkpoint files that survive a crash at any moment.

A checkpoint is written to a temporary file, flushed to disk, and renamed over the
last one, which first moves aside to ``*.prev.pt`` if it reads back intact (so a damaged
latest never pushes out the good previous one); the folder is fsynced after the renames
so they persist too. A kill mid-write leaves at most a temporary file, which the next run
removes, and a latest checkpoint that cannot be read falls back to the previous one.
"""

from __future__ import annotations

import os
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import torch

from qcsac.run_folder import previous_path

TEMPORARY_SUFFIX = ".tmp"


def fsync_dir(folder: Path) -> None:
    """Makes renames and new names in ``folder`` durable."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def save_atomic(path: Path, state: dict[str, Any], keep_previous: bool = False) -> None:
    """Writes ``state`` to ``path`` through a temporary file in the same folder."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=TEMPORARY_SUFFIX)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(state, f)
            f.flush()
            os.fsync(f.fileno())
        if keep_previous and path.exists() and intact(path):
            os.replace(path, previous_path(path))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    fsync_dir(path.parent)


def intact(path: Path) -> bool:
    """Whether the checkpoint at ``path`` reads back whole: torch's zip archive opens and every
    member passes its CRC (what a truncated or damaged file fails), without unpickling it."""
    try:
        with zipfile.ZipFile(path) as archive:
            return archive.testzip() is None
    except (OSError, zipfile.BadZipFile, EOFError, ValueError):
        return False


def remove_temporaries(folder: Path) -> list[Path]:
    """Deletes the temporary files a killed write left in ``folder``; returns them."""
    stale = sorted(p for p in folder.glob(f".*{TEMPORARY_SUFFIX}") if p.is_file())
    for p in stale:
        p.unlink()
    return stale


def load(path: Path) -> dict[str, Any]:
    """Reads a checkpoint written by :func:`save_atomic` (trusted input: it unpickles)."""
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {path}")
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # torch raises several types, with paragraphs of text, for a damaged file
        raise ValueError(f"{path} is truncated or corrupt (not a readable checkpoint)") from e
    if not isinstance(state, dict) or "format" not in state:
        raise ValueError(f"{path} is not a qcsac checkpoint")
    return state


def load_latest(path: Path) -> dict[str, Any]:
    """The checkpoint at ``path``, or the previous one (saying so) when it is unreadable."""
    try:
        return load(path)
    except (FileNotFoundError, ValueError) as latest_error:
        previous = previous_path(path)
        if not previous.is_file():
            raise
        try:
            state = load(previous)
        except ValueError as previous_error:
            raise ValueError(f"{latest_error}, and {previous_error}: no checkpoint of this run can be read") from None
        episodes = state.get("counters", {}).get("episodes", "?")
        print(
            f"warning: {latest_error}; resuming from the previous checkpoint {previous.name} (episode {episodes})",
            file=sys.stderr,
        )
        return state
