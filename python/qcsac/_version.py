"""The installed package's version, read once from its metadata."""

from __future__ import annotations

import importlib.metadata

try:
    __version__ = importlib.metadata.version("qcsac")
except importlib.metadata.PackageNotFoundError:  # a source tree on sys.path, never installed
    __version__ = "0+unknown"
