"""Lossless export of a ``DemoDataset`` to a Minari dataset folder (HDF5 storage), and back.

Minari keeps an episode as L + 1 observations, L actions, rewards, terminations and
truncations, which is exactly what a ``DemoDataset`` episode holds. Each episode's
outcome and return go into its episode metadata, the dataset's ``settings`` into the
dataset metadata (``qcsac_settings``, JSON), so ``from_minari(to_minari(d, p))`` equals
``d`` array for array. Needs the optional ``minari`` and ``h5py`` packages.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import tempfile
from pathlib import Path

import gymnasium as gym
import numpy as np

from qcsac.demos.dataset import DemoDataset, DemoFormatError, Episode, from_episodes
from qcsac.envs import ENV_ID
from qcsac.envs.spaces import action_space, observation_space
from qcsac.sim import BatchSim

DEFAULT_DATASET_ID = "qcsac/OversteerAvoidance/demos-v0"
"""Minari id given to exported sets unless another is named."""

_SETTINGS_KEY = "qcsac_settings"


def to_minari(dataset: DemoDataset, path: str | os.PathLike[str], dataset_id: str = DEFAULT_DATASET_ID) -> Path:
    """Writes ``dataset`` as a Minari dataset folder at ``path`` (which must not exist); returns it.

    The folder is built beside ``path`` and renamed into place, so a failed export leaves nothing.
    ``minari.MinariDataset(path)`` opens it.
    """
    from minari import __version__ as minari_version  # type: ignore[import-untyped, unused-ignore]
    from minari.data_collector import EpisodeBuffer  # type: ignore[import-untyped, unused-ignore]
    from minari.dataset.minari_storage import MinariStorage  # type: ignore[import-untyped, unused-ignore]

    target = Path(path)
    if target.exists():
        raise FileExistsError(f"{target} exists; Minari export writes a new folder")
    target.parent.mkdir(parents=True, exist_ok=True)
    overrides = dataset.settings.get("config_overrides") or None
    sim = BatchSim(1, seed=0, config=overrides, threads=1)
    spec = dataclasses.replace(gym.spec(ENV_ID), kwargs={"config": overrides})
    building = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        storage = MinariStorage.new(
            building,
            observation_space=observation_space(sim),
            action_space=action_space(),
            env_spec=spec,
            data_format="hdf5",
            jpeg_encoding=False,
        )
        buffers = []
        for i in range(dataset.num_episodes):
            episode = dataset.episode(i)
            start, length = int(dataset.episode_starts[i]), int(dataset.episode_lengths[i])
            buffers.append(
                EpisodeBuffer(
                    id=i,
                    observations=episode.observations,
                    actions=episode.actions,
                    rewards=episode.rewards,
                    terminations=dataset.terminated[start : start + length],
                    truncations=dataset.truncated[start : start + length],
                    infos={},
                )
            )
        storage.update_episodes(buffers)
        storage.update_episode_metadata(
            [
                {"outcome": str(dataset.episode_outcomes[i]), "return": float(dataset.episode_returns[i])}
                for i in range(dataset.num_episodes)
            ]
        )
        storage.update_metadata(
            {
                "dataset_id": dataset_id,
                "minari_version": minari_version,
                "algorithm_name": str(dataset.settings.get("source", "unknown")),
                "description": "Oversteer control and collision avoidance demonstrations (qcsac).",
                _SETTINGS_KEY: json.dumps(dataset.settings, sort_keys=True),
            }
        )
        os.replace(building, target)
    except BaseException:
        shutil.rmtree(building, ignore_errors=True)
        raise
    return target


def from_minari(path: str | os.PathLike[str]) -> DemoDataset:
    """The ``DemoDataset`` of a Minari folder written by ``to_minari``."""
    from minari import MinariDataset  # type: ignore[import-untyped, unused-ignore]

    minari_set = MinariDataset(Path(path))
    metadata = minari_set.storage.metadata
    if _SETTINGS_KEY not in metadata:
        raise DemoFormatError(f"{path}: not a qcsac export (no {_SETTINGS_KEY} in its metadata)")
    settings = json.loads(metadata[_SETTINGS_KEY])
    indices = list(range(minari_set.total_episodes))
    extras = list(minari_set.storage.get_episode_metadata(indices))
    episodes: list[Episode] = []
    returns = np.zeros(len(indices), dtype=np.float64)
    for i, (data, extra) in enumerate(zip(minari_set.iterate_episodes(indices), extras)):
        episodes.append(
            Episode(
                observations=np.asarray(data.observations, dtype=np.float32),
                actions=np.asarray(data.actions, dtype=np.float32),
                rewards=np.asarray(data.rewards, dtype=np.float32),
                outcome=str(extra["outcome"]),
            )
        )
        returns[i] = float(extra["return"])
    rebuilt = from_episodes(episodes, settings, observation_size=minari_set.observation_space.shape[0])
    return dataclasses.replace(rebuilt, episode_returns=returns)


def minari_available() -> bool:
    """Whether the optional Minari export can run here."""
    try:
        import h5py  # type: ignore[import-untyped, unused-ignore]  # noqa: F401
        import minari  # type: ignore[import-untyped, unused-ignore]  # noqa: F401
    except ImportError:
        return False
    return True
