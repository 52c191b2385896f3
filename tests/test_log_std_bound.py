"""The actor's two log-σ bounds, by hand: the smooth squash (the default, CleanRL's) and
Stable-Baselines3's hard clip, which the SAC-baseline experiment swaps in."""

from __future__ import annotations

import math

import pytest
import torch

from qcsac.learn.networks import CLIP_LOG_STD_MIN, LOG_STD_MAX, LOG_STD_MIN, Actor
from qcsac.learn.settings import TrainSettings

OBS, ACT = 98, 2


def actor_with_head_bias(bound: str, log_std_raw: list[float]) -> Actor:
    """An actor whose head gives mean 0 and the raw log-std ``log_std_raw`` for every state."""
    actor = Actor(OBS, ACT, 16, log_std_bound=bound)
    with torch.no_grad():
        actor.head.weight.zero_()
        actor.head.bias.copy_(torch.tensor([0.0] * ACT + log_std_raw))
    return actor


@pytest.mark.parametrize("raw", [0.0, 3.0, -25.0, -1.0])
def test_each_bound_maps_the_head_as_written(raw: float) -> None:
    obs = torch.rand(5, OBS) * 10
    _, squashed = actor_with_head_bias("squash", [raw, raw]).distribution(obs)
    _, clipped = actor_with_head_bias("clip", [raw, raw]).distribution(obs)
    assert torch.allclose(squashed, torch.full_like(squashed, -5.0 + 3.5 * (math.tanh(raw) + 1.0)))
    assert torch.equal(clipped, torch.full_like(clipped, min(max(raw, CLIP_LOG_STD_MIN), LOG_STD_MAX)))


def test_an_untrained_actor_starts_narrow_when_squashed_and_wide_when_clipped() -> None:
    """The head's output starts near 0: σ ≈ e^−1.5 ≈ 0.22 squashed, ≈ 1 clipped."""
    obs = torch.rand(256, OBS, generator=torch.Generator().manual_seed(0)) * 10
    sigma = {}
    for bound in ("squash", "clip"):
        torch.manual_seed(0)
        with torch.no_grad():
            sigma[bound] = float(Actor(OBS, ACT, 128, log_std_bound=bound).distribution(obs)[1].exp().median())
    # Squashed, a head output of 0 is log σ = −1.5 (σ ≈ 0.22); clipped, it is log σ = 0 (σ = 1).
    assert 0.1 < sigma["squash"] < 0.4 and 0.6 < sigma["clip"] < 1.6
    assert math.exp(LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN)) == pytest.approx(0.2231, abs=1e-4)


def test_the_clipped_actor_scores_its_own_samples() -> None:
    """log π of a sampled action, recomputed from the action, is the sample's own log π."""
    torch.manual_seed(1)
    actor = Actor(OBS, ACT, 32, log_std_bound="clip")
    obs = torch.rand(64, OBS) * 10
    action, log_prob = actor.sample(obs, torch.Generator().manual_seed(2))
    again = actor.log_prob(obs, action, clip=1.0 - 1e-7)
    inside = action.abs().max(dim=-1).values < 0.999  # atanh near ±1 loses float32 digits
    torch.testing.assert_close(again[inside], log_prob[inside], atol=2e-3, rtol=0)


def test_the_squash_is_the_default_and_others_are_refused() -> None:
    assert TrainSettings().log_std_bound == "squash" and Actor(OBS, ACT, 8).log_std_bound == "squash"
    with pytest.raises(ValueError, match="log_std_bound must be one of"):
        TrainSettings(log_std_bound="tanh")
