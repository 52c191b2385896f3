"""Atomic checkpoint files: a crash mid-write never replaces the last good one."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import torch


def save_atomic(path: Path, state: dict[str, Any]) -> None:
    """Writes ``state`` to ``path`` through a temporary file in the same folder."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(state, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load(path: Path) -> dict[str, Any]:
    """Reads a checkpoint written by :func:`save_atomic` (trusted input: it unpickles)."""
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {path}")
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # torch raises several types for a damaged file
        raise ValueError(f"{path} is not a readable checkpoint: {e}") from e
    if not isinstance(state, dict) or "format" not in state:
        raise ValueError(f"{path} is not a qcsac checkpoint")
    return state
