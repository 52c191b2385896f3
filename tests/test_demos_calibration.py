"""The built-in demonstrator's calibration (SPEC §7, issue 4): 200 episodes of the default
benchmark average 100-160 steps and succeed in 10-20% (the paper's human set: 200
episodes, 25,567 steps, about 15% success)."""

from __future__ import annotations

import pytest

from qcsac.demos import BUILTIN_EPISODES, BUILTIN_SEED, generate


@pytest.mark.parametrize("seed", [BUILTIN_SEED, 1])
def test_two_hundred_episodes_are_within_both_ranges(seed: int) -> None:
    data = generate(BUILTIN_EPISODES, seed)
    summary = data.summary()
    mean_steps = data.num_steps / data.num_episodes
    assert 100.0 <= mean_steps <= 160.0, summary
    assert 0.10 <= data.success_rate <= 0.20, summary
    assert (
        summary["outcomes"]["success"] + sum(n for k, n in summary["outcomes"].items() if k != "success")
        == BUILTIN_EPISODES
    )
