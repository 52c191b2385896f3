"""Files written so that nothing a user saved is half-written or silently lost.

Every rewrite goes through a temporary file in the same folder and ``os.replace``, so a
reader (or a crash) sees the old file or the new one, never a torn mix. Torch-free.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from pathlib import Path
from typing import Any


def write_atomic(path: Path, data: str | bytes) -> Path:
    """Writes ``data`` to ``path`` atomically (parents made); returns ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with tmp.open("wb") as f:
            f.write(data if isinstance(data, bytes) else data.encode())
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def write_json(path: Path, data: Any, indent: int | None = 2) -> Path:
    """Writes ``data`` as JSON (one trailing newline) atomically; returns ``path``."""
    return write_atomic(path, json.dumps(data, indent=indent) + "\n")


def file_digest(path: Path) -> str:
    """sha256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with Path(path).open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def warn(message: str) -> None:
    """One warning line on stderr (``warning: …``)."""
    print(f"warning: {message}", file=sys.stderr, flush=True)
