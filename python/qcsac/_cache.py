"""Where qcsac caches what it can remake (the built-in demonstrations, oracle labels)."""

from __future__ import annotations

import os
from pathlib import Path

CACHE_ENV = "QCSAC_CACHE"
"""Environment variable naming the cache folder."""


def cache_dir() -> Path:
    """``$QCSAC_CACHE``, else ``data/cache`` of the source checkout, else ``~/.cache/qcsac``."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    checkout = Path(__file__).resolve().parents[2]
    if (checkout / "pyproject.toml").is_file():
        return checkout / "data" / "cache"
    return Path.home() / ".cache" / "qcsac"
