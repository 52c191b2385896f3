"""The built-in demonstrator's calibration (docs/demonstrations.md): 200 episodes of the
default benchmark succeed in 10-20% (the paper's human set: 200 episodes, 25,567 steps,
about 15% success). On benchmarks v1 and v2 the obstacle stands 13-43 m ahead, so a
failure ends within about two seconds and episodes average 44-58 steps on v2 (seeds
0-9), short of the paper's 128: the step bound below is only a sanity range."""

from __future__ import annotations

import pytest

from qcsac.demos import BUILTIN_EPISODES, BUILTIN_SEED, generate


@pytest.mark.slow
@pytest.mark.parametrize("seed", [BUILTIN_SEED, 1])
def test_two_hundred_episodes_are_within_both_ranges(seed: int) -> None:
    data = generate(BUILTIN_EPISODES, seed)
    summary = data.summary()
    mean_steps = data.num_steps / data.num_episodes
    assert 40.0 <= mean_steps <= 160.0, summary
    assert 0.10 <= data.success_rate <= 0.20, summary
    assert (
        summary["outcomes"]["success"] + sum(n for k, n in summary["outcomes"].items() if k != "success")
        == BUILTIN_EPISODES
    )
