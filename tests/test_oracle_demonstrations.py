"""The oracle's demonstrations: every episode succeeds, on the demonstrator's own scenarios,
and is the oracle's action sequence played back."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from qcsac import demos
from qcsac.oracle.demos import main, oracle_demos


@pytest.mark.slow
def test_oracle_demos_succeed_on_the_demonstrators_scenarios(tmp_path: Path) -> None:
    data = oracle_demos(3, seed=0, threads=1)
    assert data.num_episodes == 3 and data.success_rate == 1.0
    assert set(data.episode_outcomes) == {"success"} and data.terminated.sum() == 3 and not data.truncated.any()
    picked = data.settings["scenario_indices"]
    assert picked == sorted(picked) and data.settings["not_found"] == picked[-1] + 1 - 3
    # Scenario e of the stream is the demonstrator's episode e: both start from its observation.
    scripted = demos.generate(picked[-1] + 1, 0, threads=1)
    for j, e in enumerate(picked):
        np.testing.assert_array_equal(data.episode(j).observations[0], scripted.episode(e).observations[0])
    # Each step's next observation is the following step's observation, within an episode.
    for j in range(3):
        start, length = data.episode_starts[j], data.episode_lengths[j]
        np.testing.assert_array_equal(
            data.next_observations[start : start + length - 1], data.observations[start + 1 : start + length]
        )
    # Saved, it loads as a demonstration set, and the command refuses to write over it.
    out = tmp_path / "o.npz"
    demos.save(out, data)
    assert demos.load(out).content_digest() == data.content_digest()
    assert main(["--episodes", "3", "--out", str(out)]) == 2
