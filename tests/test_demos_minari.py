"""The Minari export is lossless: exporting and reading back gives the same dataset."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import assert_same_dataset
from qcsac.demos import from_minari, generate, to_minari

minari = pytest.importorskip("minari")
pytest.importorskip("h5py")


def test_round_trip_through_minari(tmp_path: Path) -> None:
    data = generate(5, seed=4)
    path = to_minari(data, tmp_path / "set")
    opened = minari.MinariDataset(path)
    assert opened.total_episodes == 5 and opened.total_steps == data.num_steps
    first = next(opened.iterate_episodes([0]))
    np.testing.assert_array_equal(first.observations[:-1], data.observations[: data.episode_lengths[0]])
    assert_same_dataset(data, from_minari(path))


def test_export_refuses_to_overwrite(tmp_path: Path) -> None:
    data = generate(1, seed=0)
    (tmp_path / "set").mkdir()
    with pytest.raises(FileExistsError):
        to_minari(data, tmp_path / "set")
    assert [p.name for p in tmp_path.iterdir()] == ["set"]
