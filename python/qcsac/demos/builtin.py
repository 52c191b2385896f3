"""The built-in demonstration set: made by ``generate`` with a fixed seed, cached on first use.

No data file is shipped; the set is rebuilt (a few seconds) wherever it is missing. The
cache name carries a digest of everything that shapes the data (driver settings, the
simulator's defaults and benchmark version, the episode count, seed, file format and ``DEMONSTRATOR_REVISION``),
so a change to any of them makes a fresh set rather than reusing a stale one.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from qcsac._cache import cache_dir
from qcsac.demos.dataset import DemoFormatError
from qcsac.demos.generate import generate
from qcsac.demos.settings import DemonstratorSettings
from qcsac.demos.storage import FORMAT_VERSION, load, save
from qcsac.sim import config_digest

BUILTIN_EPISODES = 200
"""Episodes in the built-in set, as many as the paper's human set."""
BUILTIN_SEED = 0
"""Seed of the built-in set."""
DEMONSTRATOR_REVISION = 1
"""Bump when the demonstrator's code changes what it does, so cached sets are remade."""


def builtin_key(benchmark: str) -> str:
    """A digest of everything that makes benchmark ``benchmark``'s built-in set."""
    recipe = {
        "episodes": BUILTIN_EPISODES,
        "seed": BUILTIN_SEED,
        "settings": DemonstratorSettings().to_dict(),
        "sim": config_digest(benchmark=benchmark),
        "format_version": FORMAT_VERSION,
        "revision": DEMONSTRATOR_REVISION,
    }
    return hashlib.sha256(json.dumps(recipe, sort_keys=True).encode()).hexdigest()[:16]


def builtin_path(benchmark: str) -> Path:
    """Benchmark ``benchmark``'s built-in set's file, made now if it is missing or unreadable:
    the same demonstrator on the same scenarios, recorded under that version's rules."""
    path = cache_dir() / f"demos-builtin-{builtin_key(benchmark)}.npz"
    if path.is_file():
        try:
            load(path)
            return path
        except DemoFormatError:
            pass  # a damaged cache is remade below
    return save(path, generate(BUILTIN_EPISODES, BUILTIN_SEED, benchmark=benchmark))
