"""Lossless export of a ``DemoDataset`` to a Minari dataset (HDF5 storage), and back.

A Minari dataset is a folder holding ``data/`` (``metadata.json``, ``main_data.hdf5``).
``to_minari(d)`` writes it into Minari's own datasets folder (``$MINARI_DATASETS_PATH``,
else ``~/.minari/datasets``) under its id, so ``minari.load_dataset(id)`` and
``minari list local`` find it; ``to_minari(d, path)`` writes it at ``path`` instead
(relative paths are fine). ``from_minari`` reads either: a dataset id, a dataset folder
or its ``data/`` folder.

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
from qcsac.envs import env_id
from qcsac.envs.spaces import action_space, observation_space
from qcsac.extras import require
from qcsac.sim import OUTCOME_LABELS, BatchSim


def default_dataset_id(benchmark: str) -> str:
    """Minari id given to an exported set of version ``benchmark`` unless another is named."""
    return f"qcsac/OversteerAvoidance/demos-{benchmark}"


_SETTINGS_KEY = "qcsac_settings"
AUTHOR = "qcsac contributors"
DESCRIPTION = (
    "Demonstrations of oversteer control and collision avoidance (Lee & Kong's benchmark, qcsac "
    "benchmark {version}): a car at 70 km/h crosses a kick plate on a half-grip road, starts to slide, "
    "and must regain grip while steering around obstacles. Observation: side slip, speed, accelerations, "
    "cross-track and heading error, yaw rate, steering-wheel angle and 90 ray distances; action: pedal "
    "and steering-wheel rate. Per step, infos['outcome'] is the outcome code (metadata outcome_labels)."
)


def minari_root() -> Path:
    """Minari's local datasets folder (``$MINARI_DATASETS_PATH``, else ``~/.minari/datasets``)."""
    root = os.environ.get("MINARI_DATASETS_PATH")
    return Path(root) if root else Path.home() / ".minari" / "datasets"


def check_dataset_id(dataset_id: str) -> str:
    """``dataset_id`` if Minari accepts it (``namespace/name-vN``), else a ValueError saying the form."""
    minari_dataset = require("minari.dataset.minari_dataset", "minari", "Minari export")
    minari_dataset.parse_dataset_id(dataset_id)
    return dataset_id


def to_minari(dataset: DemoDataset, path: str | os.PathLike[str] | None = None, dataset_id: str | None = None) -> Path:
    """Writes ``dataset`` as the Minari dataset ``dataset_id``; returns its folder.

    The folder is ``path`` (which must not exist) or, without one, ``dataset_id`` in
    Minari's datasets folder. It is built beside its target and renamed into place, so a
    failed export leaves nothing. ``minari.MinariDataset(folder / "data")`` opens it, and
    ``minari.load_dataset(dataset_id)`` too when it is in Minari's folder.
    """
    require("h5py", "minari", "Minari export")
    minari = require("minari", "minari", "Minari export")
    from minari.data_collector import EpisodeBuffer  # type: ignore[import-untyped, unused-ignore]
    from minari.dataset.minari_storage import MinariStorage  # type: ignore[import-untyped, unused-ignore]

    dataset_id = check_dataset_id(dataset_id or default_dataset_id(dataset.benchmark))
    # Minari mishandles relative paths (it joins them twice), so every path it sees is absolute.
    target = (minari_root() / dataset_id if path is None else Path(path)).absolute()
    if target.exists():
        raise FileExistsError(f"{target} exists; Minari export writes a new dataset")
    target.parent.mkdir(parents=True, exist_ok=True)
    overrides = dataset.settings.get("config_overrides") or None
    sim = BatchSim(1, seed=0, config=overrides, threads=1, benchmark=dataset.benchmark)
    spec = gym.spec(env_id(dataset.benchmark))
    spec = dataclasses.replace(spec, kwargs={**spec.kwargs, "config": overrides})
    building = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    try:
        storage = MinariStorage.new(
            building / "data",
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
                    # Each step's outcome code (qcsac.sim.Outcome; 0 while running): the
                    # episode's outcome sits on its last step, as info["outcome"] has it.
                    infos={"outcome": _outcome_codes(len(episode.observations), str(dataset.episode_outcomes[i]))},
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
                "minari_version": minari.__version__,
                "algorithm_name": str(dataset.settings.get("source", "unknown")),
                "author": {AUTHOR},
                "description": DESCRIPTION.format(version=dataset.benchmark),
                "benchmark_version": dataset.benchmark,
                "outcome_labels": list(OUTCOME_LABELS),
                _SETTINGS_KEY: json.dumps(dataset.settings, sort_keys=True),
            }
        )
        os.replace(building, target)
    except BaseException:
        shutil.rmtree(building, ignore_errors=True)
        raise
    return target


def _outcome_codes(length: int, outcome: str) -> np.ndarray:
    codes = np.zeros(length, dtype=np.int64)
    codes[-1] = OUTCOME_LABELS.index(outcome)
    return codes


def minari_data_path(source: str | os.PathLike[str]) -> Path:
    """The ``data/`` folder of a Minari dataset given as a folder, its ``data/`` or a local dataset id."""
    path = Path(source)
    for candidate in (path / "data", path, minari_root() / str(source) / "data"):
        if (candidate / "metadata.json").is_file():
            return candidate.absolute()
    raise FileNotFoundError(
        f"no Minari dataset at {source} (neither a folder with data/metadata.json nor a dataset in {minari_root()})"
    )


def from_minari(source: str | os.PathLike[str]) -> DemoDataset:
    """The ``DemoDataset`` of a Minari dataset written by ``to_minari``: its id, folder or ``data/`` folder."""
    minari = require("minari", "minari", "Reading a Minari dataset")
    require("h5py", "minari", "Reading a Minari dataset")
    path = minari_data_path(source)
    minari_set = minari.MinariDataset(path)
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
