"""The tanh term of log π two ways, by hand: the exact one (the default) and
Stable-Baselines3's log(1 − a² + 10⁻⁶), which the SAC-baseline experiment swaps in; and the
actor options only the eager update computes, refused on the fused paths."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch

from qcsac.learn import update_check
from qcsac.learn.networks import SB3_SQUASH_EPSILON, Actor
from qcsac.learn.settings import TrainSettings
from qcsac.train import main as train_main

OBS, ACT = 98, 2


def actor_with_mean(correction: str, mean: float, log_std_raw: float = 0.0) -> Actor:
    """A clipped-σ actor (σ = e^log_std_raw) whose mean is ``mean`` in every state and dimension."""
    actor = Actor(OBS, ACT, 16, log_std_bound="clip", squash_correction=correction)
    with torch.no_grad():
        actor.head.weight.zero_()
        actor.head.bias.copy_(torch.tensor([mean] * ACT + [log_std_raw] * ACT))
    return actor


def test_the_two_corrections_agree_inside_and_part_where_the_action_saturates() -> None:
    """With σ = e^−20 a sample's u is μ: at μ = 0.3 the two terms differ by ~10⁻⁶; at μ = 12,
    where a rounds to 1 in float32, the exact term is 2·(log 2 − 12) per dimension and SB3's
    stops at log ε, so log π differs by their difference (the Gaussian terms are the same draw)."""
    obs = torch.rand(4, OBS) * 10
    for u in (0.3, 12.0):
        log_prob = {}
        for correction in ("exact", "epsilon"):
            actor = actor_with_mean(correction, u, -20.0)
            with torch.no_grad():
                log_prob[correction] = actor.sample(obs, torch.Generator().manual_seed(1))[1]
        gap = log_prob["exact"] - log_prob["epsilon"]
        if u < 1:
            assert float(gap.abs().max()) < 1e-5
        else:
            by_hand = ACT * (math.log(SB3_SQUASH_EPSILON) - 2.0 * (math.log(2.0) - u))
            assert torch.allclose(gap, torch.full_like(gap, by_hand), rtol=1e-4)


def test_only_the_exact_term_pulls_a_saturated_mean_back() -> None:
    """α·log π's gradient on μ at μ = 12: the exact term's d/du −log(1 − tanh²u) = 2·tanh u ≈ 2
    per dimension pushes μ down; SB3's has no gradient where tanh u is 1 in float32."""
    obs = torch.rand(8, OBS) * 10
    grads = {}
    for correction in ("exact", "epsilon"):
        actor = actor_with_mean(correction, 12.0, math.log(0.1))
        _, log_prob = actor.sample(obs, torch.Generator().manual_seed(0))
        log_prob.mean().backward()  # type: ignore[no-untyped-call]
        assert actor.head.bias.grad is not None
        grads[correction] = actor.head.bias.grad[:ACT]
    assert torch.allclose(grads["exact"], torch.full((ACT,), 2.0), atol=1e-4)
    assert torch.equal(grads["epsilon"], torch.zeros(ACT))


def test_exact_is_the_default_and_others_are_refused() -> None:
    assert TrainSettings().squash_correction == "exact" and Actor(OBS, ACT, 8).squash_correction == "exact"
    with pytest.raises(ValueError, match="squash_correction must be one of"):
        TrainSettings(squash_correction="sb3")


@pytest.mark.parametrize(
    ("flags", "words"),
    [
        (["--squash-correction", "epsilon", "--update-path", "fused"], ["squash_correction", "got fused"]),
        (["--log-std-bound", "clip", "--update-path", "compiled"], ["log_std_bound", "got compiled"]),
        (
            ["--log-std-bound", "clip", "--squash-correction", "epsilon", "--update-path", "fused"],
            ["log_std_bound, squash_correction are implemented on the eager update path only"],
        ),
    ],
)
def test_the_fused_paths_refuse_the_actor_options_they_do_not_compute(
    flags: list[str], words: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The fused step's hand-derived gradients are those of the squashed σ and the exact term."""
    out = tmp_path / "run"
    code = train_main(["--method", "sac", *flags, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert all(w in err for w in words), err
    assert not out.exists()


def test_update_path_auto_takes_eager_for_the_sb3_actor_options() -> None:
    for extra in ({"log_std_bound": "clip"}, {"squash_correction": "epsilon"}):
        check = update_check.measure(TrainSettings(method="sac", hidden=16, **extra))  # type: ignore[arg-type]
        assert check["chose"] == "eager" and next(iter(extra)) in check["reason"]


def test_epsilon_is_stable_baselines3s_own_log_density() -> None:
    """Against SB3's SquashedDiagGaussianDistribution, on the same μ and log σ: log π of our
    samples (from their pre-tanh values) and of given actions (SB3 clips only atanh's input
    to ±(1 − float32 ε)), saturated ones included."""
    distributions = pytest.importorskip("stable_baselines3.common.distributions")
    torch.manual_seed(3)
    actor = Actor(OBS, ACT, 32, log_std_bound="clip", squash_correction="epsilon")
    with torch.no_grad():
        actor.head.bias[:ACT] += 9.0  # means near 9 and σ near 1: many actions round to 1
        obs = torch.rand(256, OBS) * 10
        mean, log_std = actor.distribution(obs)
        sb3 = distributions.SquashedDiagGaussianDistribution(ACT).proba_distribution(mean, log_std)
        action, log_prob = actor.sample(obs, torch.Generator().manual_seed(4))
        pre = mean + log_std.exp() * torch.randn(mean.shape, generator=torch.Generator().manual_seed(4))
        assert int((action == 1.0).sum()) > 10
        torch.testing.assert_close(log_prob, sb3.log_prob(action, pre), atol=1e-4, rtol=1e-5)
        given = actor.log_prob(obs, action, clip=1.0 - torch.finfo(torch.float32).eps)
        torch.testing.assert_close(given, sb3.log_prob(action), atol=1e-4, rtol=1e-5)
