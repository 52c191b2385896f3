"""The demonstration file: one uncompressed ``.npz`` with a schema version (docs/demonstrations.md).

Members (T steps, E episodes, D = observation size):

- ``format`` () str ``"qcsac-demos"`` and ``format_version`` () int64 ``1``;
- ``observations`` (T, D) float32 s; ``final_observations`` (E, D) float32, each episode's
  last s' (the other s' are the next step's s, so they are not stored twice);
- ``actions`` (T, 2) float32; ``rewards`` (T,) float32; ``terminated``, ``truncated`` (T,) bool;
- ``episode_starts``, ``episode_lengths`` (E,) int64; ``episode_returns`` (E,) float64;
  ``episode_outcomes`` (E,) unicode;
- ``settings`` () str: the JSON provenance (driver settings, seed, simulator config, versions).

Nothing is pickled. ``save`` writes a temporary file beside the target and renames it
over the target, so a reader sees the old file or the new one, never half of one.
``load`` rebuilds the ``DemoDataset``, which validates itself: a missing member, a wrong
shape or dtype, an inconsistent episode index, a truncated or corrupt file all raise
``DemoFormatError`` naming what is wrong.

``load`` also reads a Minari dataset written by ``to_minari`` (given as its folder or
as a dataset id in Minari's local datasets folder), so every command that takes a
demonstration file (``qcsac.train --demos``) takes a Minari dataset too.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from qcsac.demos.dataset import DemoDataset, DemoFormatError

FORMAT_NAME = "qcsac-demos"
"""Value of the ``format`` member."""
FORMAT_VERSION = 1
"""Value of the ``format_version`` member; bump it when the members change meaning."""

_MEMBERS = (
    "format",
    "format_version",
    "observations",
    "final_observations",
    "actions",
    "rewards",
    "terminated",
    "truncated",
    "episode_starts",
    "episode_lengths",
    "episode_returns",
    "episode_outcomes",
    "settings",
)


def target_problem(out: Path, force: bool) -> str | None:
    """What is wrong with writing a demonstration file to ``out`` (a command's ``--out``,
    replaced only with ``--force``), or None."""
    if out.suffix != ".npz":
        return f"--out must be a .npz file, got {out.name!r}"
    if out.exists() and not force:
        return f"--out {out} exists; give --force to replace it"
    return None


def written(dataset: DemoDataset, out: Path) -> dict[str, Any]:
    """A command's summary of the demonstration file it wrote to ``out``."""
    return {
        **dataset.summary(),
        "mean_steps": dataset.num_steps / max(dataset.num_episodes, 1),
        "mean_return": dataset.mean_return,
        "out": str(out),
    }


def save(path: str | os.PathLike[str], dataset: DemoDataset) -> Path:
    """Writes ``dataset`` to ``path`` atomically; returns the path."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    ends = dataset.episode_starts + dataset.episode_lengths - 1
    members: dict[str, Any] = {
        "format": np.array(FORMAT_NAME),
        "format_version": np.array(FORMAT_VERSION, dtype=np.int64),
        "observations": dataset.observations,
        "final_observations": dataset.next_observations[ends],
        "actions": dataset.actions,
        "rewards": dataset.rewards,
        "terminated": dataset.terminated,
        "truncated": dataset.truncated,
        "episode_starts": dataset.episode_starts,
        "episode_lengths": dataset.episode_lengths,
        "episode_returns": dataset.episode_returns,
        "episode_outcomes": dataset.episode_outcomes,
        "settings": np.array(json.dumps(dataset.settings, allow_nan=False, sort_keys=True)),
    }
    handle, temporary = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(handle, "wb") as file:
            np.savez(file, **members)
            file.flush()
            os.fsync(file.fileno())
        # mkstemp makes the file private; give it the permissions a plain open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)
        os.replace(temporary, target)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return target


def load(path: str | os.PathLike[str]) -> DemoDataset:
    """Reads and validates the dataset at ``path``: a ``.npz`` file, a Minari folder or a Minari dataset id."""
    source = Path(path)
    if not source.is_file():
        from qcsac.demos import minari_export

        try:
            minari_export.minari_data_path(path)
        except FileNotFoundError:
            raise FileNotFoundError(
                f"no demonstration file at {source} (nor a Minari dataset folder or local dataset id)"
            ) from None
        return minari_export.from_minari(path)
    if not zipfile.is_zipfile(source):
        raise DemoFormatError(
            f"{source}: not a readable demonstration file (not an .npz archive, or truncated or corrupt)"
        )
    try:
        with np.load(source, allow_pickle=False) as archive:
            missing = [m for m in _MEMBERS if m not in archive.files]
            if missing:
                raise DemoFormatError(f"{source}: missing {', '.join(missing)}")
            members = {m: archive[m] for m in _MEMBERS}
    except DemoFormatError:
        raise
    except ValueError as err:
        if "pickle" not in str(err):
            raise DemoFormatError(f"{source}: not a readable demonstration file (truncated or corrupt)") from err
        # numpy's message invites loading it unsafely: a demonstration file never holds objects.
        raise DemoFormatError(f"{source}: holds pickled (object) arrays, which no demonstration file does") from err
    except (zipfile.BadZipFile, EOFError, OSError, KeyError) as err:
        raise DemoFormatError(f"{source}: not a readable demonstration file (truncated or corrupt)") from err
    try:
        return _from_members(members)
    except DemoFormatError as err:
        raise DemoFormatError(f"{source}: {err}") from err


def _from_members(members: dict[str, np.ndarray[Any, Any]]) -> DemoDataset:
    if members["format"].shape != () or str(members["format"]) != FORMAT_NAME:
        raise DemoFormatError(f"format is {members['format']!r}, expected {FORMAT_NAME!r}")
    version = members["format_version"]
    if version.shape != () or version.dtype.kind not in "iu" or int(version) != FORMAT_VERSION:
        raise DemoFormatError(f"format_version is {version!r}; this qcsac reads version {FORMAT_VERSION}")
    if members["settings"].shape != () or members["settings"].dtype.kind != "U":
        raise DemoFormatError("settings must be a JSON string")
    try:
        settings = json.loads(str(members["settings"]))
    except json.JSONDecodeError as err:
        raise DemoFormatError(f"settings is not valid JSON: {err}") from err
    observations, final = members["observations"], members["final_observations"]
    lengths, starts = members["episode_lengths"], members["episode_starts"]
    next_observations = _next_observations(observations, final, starts, lengths)
    return DemoDataset(
        observations=observations,
        actions=members["actions"],
        rewards=members["rewards"],
        next_observations=next_observations,
        terminated=members["terminated"],
        truncated=members["truncated"],
        episode_starts=starts,
        episode_lengths=lengths,
        episode_returns=members["episode_returns"],
        episode_outcomes=members["episode_outcomes"],
        settings=settings,
    )


def _next_observations(
    observations: np.ndarray[Any, Any],
    final: np.ndarray[Any, Any],
    starts: np.ndarray[Any, Any],
    lengths: np.ndarray[Any, Any],
) -> np.ndarray[Any, Any]:
    """s' from s and each episode's final observation; shapes are checked before indexing."""
    if observations.ndim != 2 or final.ndim != 2 or final.shape[1] != observations.shape[1]:
        raise DemoFormatError(
            f"observations {observations.shape} and final_observations {final.shape} must be 2-D of equal width"
        )
    if lengths.ndim != 1 or starts.shape != lengths.shape or final.shape[0] != lengths.shape[0]:
        raise DemoFormatError(
            f"episode_starts {starts.shape}, episode_lengths {lengths.shape} and final_observations "
            f"{final.shape} must have one row per episode"
        )
    if lengths.dtype.kind not in "iu" or (lengths <= 0).any() or int(lengths.sum()) != observations.shape[0]:
        raise DemoFormatError(f"episode_lengths must be positive integers summing to the {observations.shape[0]} steps")
    ends = np.cumsum(lengths) - 1
    next_observations = np.empty_like(observations)
    next_observations[:-1] = observations[1:]
    next_observations[ends] = final
    return next_observations
