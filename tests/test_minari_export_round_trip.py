"""Minari: the export is lossless, lands where ``minari.load_dataset`` and ``minari list local``
look, takes relative paths, and every demonstration loader (``qcsac.demos.load``, so
``train --demos``) reads it back by id or folder."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from helpers import assert_same_dataset
from qcsac.demos import from_minari, generate, load, to_minari
from qcsac.demos.__main__ import main as demos_main

minari = pytest.importorskip("minari")
pytest.importorskip("h5py")


@pytest.fixture
def minari_root(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    root = tmp_path / "minari-datasets"
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return root


def test_round_trip_through_minari(tmp_path: Path) -> None:
    data = generate(5, seed=4)
    path = to_minari(data, tmp_path / "set")
    opened = minari.MinariDataset(path / "data")
    assert opened.total_episodes == 5 and opened.total_steps == data.num_steps
    first = next(opened.iterate_episodes([0]))
    np.testing.assert_array_equal(first.observations[:-1], data.observations[: data.episode_lengths[0]])
    assert_same_dataset(data, from_minari(path))
    assert_same_dataset(data, from_minari(path / "data"))
    # The dataset describes itself: author, description, benchmark version, and each
    # episode's outcome on its last step's info.
    meta = opened.storage.metadata
    assert meta["author"] and "kick plate" in meta["description"] and meta["benchmark_version"] == "v3"
    # Its env spec is the set's own version's, so Minari's recovered env plays by its rules.
    assert opened.spec.env_spec.id == "qcsac/OversteerAvoidance-v3"
    assert opened.spec.env_spec.kwargs["benchmark"] == "v3"
    v2 = to_minari(generate(2, seed=4, benchmark="v2"), tmp_path / "set-v2")
    assert minari.MinariDataset(v2 / "data").storage.metadata["benchmark_version"] == "v2"
    labels = meta["outcome_labels"]
    for k, episode in enumerate(opened.iterate_episodes()):
        codes = np.asarray(episode.infos["outcome"])
        assert len(codes) == len(episode.observations) and (codes[:-1] == 0).all()
        assert labels[int(codes[-1])] == data.episode_outcomes[k]


def test_export_by_id_is_found_by_minari_and_by_load(minari_root: Path) -> None:
    data = generate(2, seed=1)
    folder = to_minari(data, dataset_id="qcsac/test/demos-v3")
    assert folder == minari_root / "qcsac" / "test" / "demos-v3"
    assert minari.load_dataset("qcsac/test/demos-v3").total_episodes == 2
    assert "qcsac/test/demos-v3" in minari.list_local_datasets()
    assert_same_dataset(data, load("qcsac/test/demos-v3"))
    assert_same_dataset(data, load(folder))


def test_relative_paths(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert demos_main(["--episodes", "2", "--out", "runs/d.npz", "--minari", "runs/x"]) == 0
    assert_same_dataset(load("runs/d.npz"), load("runs/x"))


def test_cli_exports_into_minaris_folder(minari_root: Path, tmp_path: Path) -> None:
    args = ["--episodes", "1", "--out", str(tmp_path / "d.npz"), "--minari-id", "qcsac/cli/demos-v0"]
    assert demos_main(args) == 0
    assert minari.load_dataset("qcsac/cli/demos-v0").total_episodes == 1


def test_existing_target_or_bad_id_fail_before_anything_is_written(
    minari_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "taken").mkdir()
    assert demos_main(["--episodes", "1", "--out", str(tmp_path / "d.npz"), "--minari", str(tmp_path / "taken")]) == 2
    assert "taken exists" in capsys.readouterr().err
    assert demos_main(["--episodes", "1", "--out", str(tmp_path / "d.npz"), "--minari-id", "no version"]) == 2
    assert "Malformed dataset ID" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]


def test_export_refuses_to_overwrite(tmp_path: Path) -> None:
    data = generate(1, seed=0)
    (tmp_path / "set").mkdir()
    with pytest.raises(FileExistsError):
        to_minari(data, tmp_path / "set")
    assert [p.name for p in tmp_path.iterdir()] == ["set"]


def test_load_names_what_it_looked_for(minari_root: Path) -> None:
    with pytest.raises(FileNotFoundError, match="nor a Minari dataset"):
        load("qcsac/absent/demos-v0")
