"""The demonstration file and ``DemoDataset``: lossless round trip, atomic writes, and clear
errors for every kind of malformed data (never a silent partial load)."""

from __future__ import annotations

import dataclasses
import zipfile
from pathlib import Path

import numpy as np
import pytest

from helpers import assert_same_dataset
from qcsac.demos import DemoDataset, DemoFormatError, Episode, concat, from_episodes, load, save
from qcsac.demos.storage import FORMAT_VERSION

OBS = 98


def episode(length: int, outcome: str, seed: int) -> Episode:
    rng = np.random.default_rng(seed)
    return Episode(
        observations=rng.normal(size=(length + 1, OBS)).astype(np.float32),
        actions=rng.uniform(-1, 1, size=(length, 2)).astype(np.float32),
        rewards=rng.normal(size=length).astype(np.float32),
        outcome=outcome,
    )


@pytest.fixture
def dataset() -> DemoDataset:
    episodes = [episode(5, "spin", 0), episode(3, "success", 1), episode(4, "timeout", 2)]
    return from_episodes(episodes, {"source": "test", "seed": 7, "nested": {"a": [1, 2]}})


def test_layout_of_a_dataset(dataset: DemoDataset) -> None:
    assert (dataset.num_steps, dataset.num_episodes) == (12, 3)
    np.testing.assert_array_equal(dataset.episode_starts, [0, 5, 8])
    np.testing.assert_array_equal(np.flatnonzero(dataset.terminated), [4, 7])
    np.testing.assert_array_equal(np.flatnonzero(dataset.truncated), [11])
    assert dataset.success_rate == pytest.approx(1 / 3)
    assert dataset.summary() == {
        "episodes": 3,
        "steps": 12,
        "success_rate": pytest.approx(1 / 3),
        "outcomes": {"success": 1, "collision": 0, "offroad": 0, "spin": 1, "timeout": 1, "stalled": 0},
    }
    np.testing.assert_array_equal(dataset.next_observations[:4], dataset.observations[1:5])
    assert dataset.episode_returns[1] == pytest.approx(float(dataset.rewards[5:8].sum()))


def test_round_trip_is_lossless(tmp_path: Path, dataset: DemoDataset) -> None:
    path = save(tmp_path / "demos.npz", dataset)
    assert_same_dataset(load(path), dataset)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demos.npz"]


def test_empty_dataset_round_trips(tmp_path: Path) -> None:
    empty = DemoDataset.empty({"source": "human"})
    loaded = load(save(tmp_path / "empty.npz", empty))
    assert (loaded.num_steps, loaded.num_episodes, loaded.success_rate) == (0, 0, 0.0)
    assert loaded.observations.shape == (0, OBS)


def test_append_and_concat(dataset: DemoDataset) -> None:
    grown = dataset.append_episode(episode(2, "collision", 3))
    assert grown.num_episodes == 4 and grown.num_steps == 14
    assert grown.settings == dataset.settings
    np.testing.assert_array_equal(grown.observations[:12], dataset.observations)
    assert_same_dataset(concat([dataset]), dataset)
    again = grown.episode(3)
    np.testing.assert_array_equal(again.observations, episode(2, "collision", 3).observations)


def test_save_replaces_atomically(tmp_path: Path, dataset: DemoDataset, monkeypatch: pytest.MonkeyPatch) -> None:
    path = save(tmp_path / "demos.npz", dataset)
    before = path.read_bytes()

    def broken(*args: object, **kwargs: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", broken)
    with pytest.raises(OSError, match="disk full"):
        save(path, dataset.append_episode(episode(2, "spin", 9)))
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demos.npz"]


def rewrite(path: Path, drop: str | None = None, **replace: np.ndarray) -> None:
    """Rewrites the npz at ``path`` without ``drop`` and with ``replace``d members."""
    with np.load(path) as archive:
        members = {k: archive[k] for k in archive.files if k != drop}
    members.update(replace)
    with path.open("wb") as file:
        np.savez(file, **members)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"drop": "rewards"}, "missing rewards"),
        ({"drop": "settings"}, "missing settings"),
        ({"rewards": np.zeros(12, dtype=np.float64)}, "rewards must be 1-D float32"),
        ({"actions": np.zeros((12, 3), dtype=np.float32)}, "actions must have 2 columns"),
        ({"observations": np.zeros((11, OBS), dtype=np.float32)}, "summing to the 11 steps"),
        ({"episode_starts": np.array([0, 4, 8])}, "episode 1 starts at 4, expected 5"),
        ({"episode_lengths": np.array([5, 3, 5])}, "episode_lengths"),
        ({"episode_outcomes": np.array(["spin", "success", "crash"])}, r"outcomes \['crash'\] that benchmark"),
        # A v2 set (it names no version) cannot hold v3's no_grip; a version it cannot be is refused.
        ({"episode_outcomes": np.array(["spin", "success", "no_grip"])}, r"\['no_grip'\] that benchmark v2 has not"),
        ({"settings": np.array('{"benchmark": "v9"}')}, "benchmark must be one of v2, v3"),
        ({"episode_outcomes": np.array(["spin", "timeout", "success"])}, "disagrees with its truncated flag"),
        ({"episode_returns": np.array([1.0, 2.0, 3.0])}, "its rewards sum to"),
        ({"terminated": np.zeros(12, dtype=bool)}, "exactly on each episode's last step"),
        ({"format_version": np.array(FORMAT_VERSION + 1)}, "format_version"),
        ({"format": np.array("something-else")}, "format is"),
        ({"settings": np.array("{not json")}, "not valid JSON"),
    ],
)
def test_schema_errors_name_the_problem(
    tmp_path: Path, dataset: DemoDataset, change: dict[str, object], message: str
) -> None:
    path = save(tmp_path / "demos.npz", dataset)
    change = dict(change)
    drop = change.pop("drop", None)
    rewrite(path, drop=drop if isinstance(drop, str) else None, **change)  # type: ignore[arg-type]
    with pytest.raises(DemoFormatError, match=message):
        load(path)


def test_inconsistent_next_observation_is_an_error(dataset: DemoDataset) -> None:
    nxt = dataset.next_observations.copy()
    nxt[2, 0] += 1.0
    with pytest.raises(DemoFormatError, match="step 2: next_observations differs"):
        dataclasses.replace(dataset, next_observations=nxt)


def test_non_finite_and_out_of_range_are_errors(dataset: DemoDataset) -> None:
    bad = dataset.observations.copy()
    bad[0, 3] = np.nan
    with pytest.raises(DemoFormatError, match="observations holds NaN"):
        dataclasses.replace(dataset, observations=bad)
    actions = dataset.actions.copy()
    actions[0, 0] = 1.5
    with pytest.raises(DemoFormatError, match=r"actions must lie in \[-1, 1\]"):
        dataclasses.replace(dataset, actions=actions)


def test_truncated_file_is_an_error(tmp_path: Path, dataset: DemoDataset) -> None:
    path = save(tmp_path / "demos.npz", dataset)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(DemoFormatError, match="truncated or corrupt"):
        load(path)


def test_corrupt_member_is_an_error(tmp_path: Path, dataset: DemoDataset) -> None:
    path = save(tmp_path / "demos.npz", dataset)
    with zipfile.ZipFile(path) as archive:
        info = archive.getinfo("observations.npy")
    data = bytearray(path.read_bytes())
    # Flip bytes inside the member's data: the zip's CRC check must catch it.
    middle = info.header_offset + 200 + info.compress_size // 2
    data[middle : middle + 8] = bytes(8)
    path.write_bytes(bytes(data))
    with pytest.raises(DemoFormatError, match="truncated or corrupt"):
        load(path)


def test_not_a_zip_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "demos.npz"
    path.write_text("hello")
    with pytest.raises(DemoFormatError):
        load(path)
    with pytest.raises(FileNotFoundError):
        load(tmp_path / "missing.npz")


def test_text_or_pickled_arrays_are_refused_without_numpys_advice_to_unpickle(
    tmp_path: Path, dataset: DemoDataset
) -> None:
    text = tmp_path / "text.npz"
    text.write_text("hello")
    with pytest.raises(DemoFormatError, match=r"not an \.npz archive") as caught:
        load(text)
    path = save(tmp_path / "demos.npz", dataset)
    with np.load(path) as archive:
        members = {name: archive[name] for name in archive.files}
    members["settings"] = np.array([{"unsafe": True}], dtype=object)
    np.savez(tmp_path / "pickled.npz", **members)
    with pytest.raises(DemoFormatError, match="holds pickled") as caught_too:
        load(tmp_path / "pickled.npz")
    assert "allow_pickle" not in str(caught.value) + str(caught_too.value)
