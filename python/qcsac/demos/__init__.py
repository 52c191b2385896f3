"""Demonstrations (docs/demonstrations.md): a human-like demonstrator, the dataset it writes, its file format.

- ``generate(episodes, seed, settings, config)`` drives the benchmark with the demonstrator;
- ``DemoDataset`` holds (s, a, r, s', terminated, truncated) with episode boundaries, returns,
  outcomes and the settings that made it; ``save``/``load`` write and read it
  (docs/demonstrations.md describes the file), ``to_minari``/``from_minari`` convert it;
- ``builtin_path(benchmark)`` is a version's built-in set the other commands use by default;
- ``python -m qcsac.demos`` is the command line.
"""

from qcsac.demos.builtin import BUILTIN_EPISODES, BUILTIN_SEED, builtin_path
from qcsac.demos.dataset import DemoDataset, DemoFormatError, Episode, concat, from_episodes
from qcsac.demos.demonstrator import Demonstrator
from qcsac.demos.generate import generate
from qcsac.demos.minari_export import from_minari, to_minari
from qcsac.demos.settings import DemonstratorSettings
from qcsac.demos.storage import FORMAT_VERSION, load, save

__all__ = [
    "BUILTIN_EPISODES",
    "BUILTIN_SEED",
    "FORMAT_VERSION",
    "DemoDataset",
    "DemoFormatError",
    "Demonstrator",
    "DemonstratorSettings",
    "Episode",
    "builtin_path",
    "concat",
    "from_episodes",
    "from_minari",
    "generate",
    "load",
    "save",
    "to_minari",
]
