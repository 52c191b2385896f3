"""QC-SAC's elements and the baselines' losses against hand-computed numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from qcsac.learn.fer import recency_ages, recency_pmf
from qcsac.learn.learner import Learner
from qcsac.learn.networks import Actor
from qcsac.learn.qco import l1_per_row, q_compared_weight, qco_bc_loss
from qcsac.learn.qnfd import critic_batch
from qcsac.learn.sddu import initial_mean_return, offer_episode
from qcsac.learn.settings import TrainSettings
from qcsac.learn.transitions import Batch, DemoSet, ReplayBuffer


def batch(n: int, obs_size: int = 98, fill: float = 0.0) -> Batch:
    return Batch(
        torch.full((n, obs_size), fill),
        torch.zeros(n, 2),
        torch.full((n,), fill),
        torch.zeros(n, obs_size),
        torch.zeros(n),
    )


def test_q_compared_weight_by_hand() -> None:
    q_target_demo = torch.tensor([5.0, 1.0, 3.0, -2.0])
    q_policy = torch.tensor([2.0, 4.0, 3.0, -3.5], requires_grad=True)
    c = q_compared_weight(q_target_demo, q_policy)
    assert c.tolist() == [3.0, 0.0, 0.0, 1.5]
    assert not c.requires_grad


def test_no_gradient_flows_through_c() -> None:
    q_target_demo = torch.tensor([5.0, 1.0])
    q_policy = torch.tensor([2.0, 0.5], requires_grad=True)
    action = torch.tensor([[0.5, -0.5], [0.0, 0.2]], requires_grad=True)
    demo_action = torch.tensor([[0.1, -0.1], [0.4, 0.2]])
    loss = qco_bc_loss(q_compared_weight(q_target_demo, q_policy), action, demo_action)
    loss.backward()  # type: ignore[no-untyped-call]
    assert q_policy.grad is None
    # J_BC = mean(C·L1): C = (3, 0.5); L1 = (0.4, 0.2); (3·0.4 + 0.5·0.2)/2 = 0.65.
    assert loss.item() == pytest.approx(0.65)
    # d/da of C·mean|a − a_d| / batch: C/(2·2)·sign.
    assert action.grad is not None
    assert action.grad.flatten().tolist() == pytest.approx([0.75, -0.75, -0.125, 0.0])


def test_l1_is_bounded_by_two_on_the_action_box() -> None:
    a = torch.tensor([[1.0, -1.0]])
    assert l1_per_row(a, -a).item() == 2.0


def test_qnfd_batch_is_the_union_in_order() -> None:
    rl, demo = batch(3, fill=1.0), batch(2, fill=2.0)
    union = critic_batch(rl, demo, enabled=True)
    assert len(union) == 5
    assert union.reward.tolist() == [1.0, 1.0, 1.0, 2.0, 2.0]
    assert critic_batch(rl, demo, enabled=False) is rl
    assert critic_batch(rl, None, enabled=True) is rl


def test_sddu_appends_only_episodes_above_the_running_mean() -> None:
    demo = DemoSet(4, 2)
    returns = np.array([10.0, -20.0, 40.0])
    for r in returns:
        demo.append_episode(np.zeros((2, 4)), np.zeros((2, 2)), np.array([r, 0.0]), np.zeros((2, 4)), np.zeros(2))
    demo.mean_return = initial_mean_return(returns)
    assert demo.mean_return == pytest.approx(10.0)

    def offer(r: float) -> bool:
        return offer_episode(
            demo, np.zeros((3, 4)), np.zeros((3, 2)), np.array([r, 0.0, 0.0]), np.zeros((3, 4)), np.zeros(3)
        )

    assert not offer(10.0)  # equal is not better
    assert demo.episodes == 3 and demo.size == 6
    assert offer(30.0)
    # (10·(4 − 1) + 30)/4 = 15, the mean of (10, −20, 40, 30).
    assert demo.mean_return == pytest.approx(15.0)
    assert demo.episodes == 4 and demo.size == 9
    assert not offer(12.0)
    assert offer(100.0)
    assert demo.mean_return == pytest.approx((10 - 20 + 40 + 30 + 100) / 5)


def test_fer_pmf_is_the_truncated_half_normal() -> None:
    n, scale = 50, 0.5
    pmf = recency_pmf(n, scale)
    assert pmf.sum().item() == pytest.approx(1.0)
    sigma = scale * n
    by_hand = [math.erf((k + 1) / (sigma * math.sqrt(2))) - math.erf(k / (sigma * math.sqrt(2))) for k in range(n)]
    norm = math.erf(n / (sigma * math.sqrt(2)))
    assert pmf.tolist() == pytest.approx([p / norm for p in by_hand])
    assert (pmf[1:] < pmf[:-1]).all(), "newer transitions are always likelier"


def test_fer_ages_follow_the_pmf() -> None:
    n, scale, draws = 40, 0.3, 200_000
    g = torch.Generator().manual_seed(0)
    ages = recency_ages(n, draws, scale, g)
    assert ages.min() >= 0 and ages.max() < n
    freq = torch.bincount(ages, minlength=n).double() / draws
    pmf = recency_pmf(n, scale)
    assert (freq - pmf).abs().max().item() < 4 * math.sqrt(pmf.max().item() / draws)


def test_fer_sampling_prefers_the_newest_rows() -> None:
    buf = ReplayBuffer(100, 4, 2)
    for i in range(150):  # wraps around: rows 50..149 remain, 149 newest
        buf.add(np.full((1, 4), i), np.zeros((1, 2)), np.array([float(i)]), np.zeros((1, 4)), np.zeros(1))
    g = torch.Generator().manual_seed(1)
    fer = buf.sample(20_000, g, fer_scale=0.2).reward
    uniform = buf.sample(20_000, g, fer_scale=None).reward
    assert fer.min() >= 50 and uniform.min() >= 50
    assert fer.mean() > 130 > uniform.mean()
    assert (fer == 149).float().mean() > (fer == 50).float().mean()


def test_bcsac_log_prob_matches_torch_distributions() -> None:
    torch.manual_seed(0)
    actor = Actor(98, 2, 32)
    obs = torch.rand(16, 98) * 10
    action = torch.rand(16, 2) * 1.8 - 0.9
    mean, log_std = actor.distribution(obs)
    base = torch.distributions.Normal(mean, log_std.exp())
    squashed = torch.distributions.TransformedDistribution(base, [torch.distributions.TanhTransform()])
    expected = squashed.log_prob(action).sum(-1)  # type: ignore[no-untyped-call]
    assert torch.allclose(actor.log_prob(obs, action), expected, atol=1e-4)


def test_bcsac_actor_loss_adds_minus_lambda_log_prob(monkeypatch: pytest.MonkeyPatch) -> None:
    """BC-SAC's actor loss is SAC's plus −λ·mean log π(a_E|s_E), λ from the settings."""
    seen: dict[str, torch.Tensor] = {}

    def capture(learner: Learner, lam: float) -> None:
        original = Learner._step

        def step(optimizer: torch.optim.Optimizer, loss: torch.Tensor, network: object = None) -> None:
            if optimizer is learner.actor_optim:
                seen[str(lam)] = loss.detach()
            original(optimizer, loss, network)  # type: ignore[arg-type]

        monkeypatch.setattr(learner, "_step", step)

    rl = Batch(torch.rand(8, 98) * 5, torch.rand(8, 2) - 0.5, torch.randn(8), torch.rand(8, 98) * 5, torch.zeros(8))
    demo = Batch(torch.rand(8, 98) * 5, torch.rand(8, 2) - 0.5, torch.randn(8), torch.rand(8, 98) * 5, torch.zeros(8))
    losses = {}
    for lam in (0.0, 0.5):
        learner = Learner(TrainSettings(method="bcsac", bc_lambda=lam, seed=3), 98, 2)
        capture(learner, lam)
        log_prob = learner.actor.log_prob(demo.obs, demo.action).mean().detach()
        learner.update(rl, demo)
        losses[lam] = (seen[str(lam)], log_prob)
    # Same seed, same networks and noise: the losses differ by exactly −λ·log π.
    assert (losses[0.5][0] - losses[0.0][0]).item() == pytest.approx(-0.5 * losses[0.5][1].item(), rel=1e-5)


@pytest.mark.slow
def test_bc_fits_a_known_linear_map() -> None:
    torch.manual_seed(0)
    w = torch.tensor([[0.8, -0.3], [0.2, 0.5], [-0.6, 0.1]])
    obs = torch.rand(2048, 3) * 2 - 1
    action = torch.tanh(obs @ w)
    demo = Batch(obs, action, torch.zeros(2048), obs, torch.zeros(2048))
    settings = TrainSettings(method="bc", hidden=64, lr=3e-3, seed=0)
    learner = Learner(settings, 3, 2, obs_scale=np.ones(3, dtype=np.float32))
    g = torch.Generator().manual_seed(0)
    for _ in range(1500):
        index = torch.randint(2048, (128,), generator=g)
        learner.update(None, Batch(*(t[index] for t in demo.fields())))
    test = torch.rand(512, 3) * 2 - 1
    with torch.no_grad():
        error = (learner.actor.mean_action(test) - torch.tanh(test @ w)).abs().mean().item()
    assert error < 0.02, f"BC mean absolute error {error}"
