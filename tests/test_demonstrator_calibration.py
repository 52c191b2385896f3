"""The built-in demonstrator's calibration (docs/demonstrations.md): 200 episodes of the
benchmark's v2 rule succeed in 10-20% (the paper's human set: 200 episodes, 25,567 steps,
about 15% success). On benchmarks v1 and v2 the obstacle stands 13-43 m ahead, so a
failure ends within about two seconds and episodes average 44-58 steps on v2 (seeds
0-9), short of the paper's 128: the step bound below is only a sanity range.

The demonstrator was calibrated on v2 and is the same on v3. v3's grip window ends the
episodes in which it regains grip late: those are ``no_grip`` there (7% success on seed 0
against v2's 12%), and every other episode ends as on v2."""

from __future__ import annotations

import pytest

from qcsac.demos import BUILTIN_EPISODES, BUILTIN_SEED, generate


@pytest.mark.slow
@pytest.mark.parametrize("seed", [BUILTIN_SEED, 1])
def test_two_hundred_episodes_are_within_both_ranges(seed: int) -> None:
    data = generate(BUILTIN_EPISODES, seed, benchmark="v2")
    summary = data.summary()
    mean_steps = data.num_steps / data.num_episodes
    assert 40.0 <= mean_steps <= 160.0, summary
    assert 0.10 <= data.success_rate <= 0.20, summary
    assert (
        summary["outcomes"]["success"] + sum(n for k, n in summary["outcomes"].items() if k != "success")
        == BUILTIN_EPISODES
    )


@pytest.mark.slow
def test_v3_ends_the_late_recoveries_and_nothing_else() -> None:
    v2 = generate(BUILTIN_EPISODES, BUILTIN_SEED, benchmark="v2")
    v3 = generate(BUILTIN_EPISODES, BUILTIN_SEED, benchmark="v3")
    assert v2.benchmark == "v2" and v3.benchmark == "v3"
    changed = 0
    for k in range(BUILTIN_EPISODES):
        a, b = str(v2.episode_outcomes[k]), str(v3.episode_outcomes[k])
        if b == "no_grip":
            # A success that came too late, or a timeout past the obstacles, on v2; shorter on v3.
            assert a in ("success", "timeout") and v3.episode_lengths[k] < v2.episode_lengths[k], k
            changed += 1
        else:
            assert a == b and v3.episode_lengths[k] == v2.episode_lengths[k], k
    assert changed == v3.summary()["outcomes"]["no_grip"] > 0
    assert "no_grip" not in v2.summary()["outcomes"]
