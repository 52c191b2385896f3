"""Each of QC-SAC's elements does what the paper says it does, seen from outside.

- QCO clones a demonstration the target critics rate better than the policy's own
  action and ignores one they rate worse (its weight C is then exactly 0).
- QNfD puts the demonstration rows into the critics' loss: their reward and done flag
  change it with QNfD and do not without.
- FER's replay batches have the half-normal age distribution (newest most likely).
"""

from __future__ import annotations

import math

import numpy as np
import torch

from qcsac.learn.learner import Learner
from qcsac.learn.settings import TrainSettings
from qcsac.learn.transitions import Batch, ReplayBuffer

OBS, ACT = 10, 2
ONES = np.ones(OBS, dtype=np.float32)


def batch(n: int, seed: int, action: tuple[float, float] | None = None) -> Batch:
    g = torch.Generator().manual_seed(seed)
    actions = torch.rand(n, ACT, generator=g) * 1.8 - 0.9 if action is None else torch.tensor([action]).repeat(n, 1)
    return Batch(torch.rand(n, OBS, generator=g), actions, torch.randn(n, generator=g), torch.rand(n, OBS, generator=g),
                 torch.zeros(n))  # fmt: skip


def rate_by_first_action(learner: Learner, slope: float) -> None:
    """Both critics and both target critics become Q(s, a) = slope·a₀ (ReLU units kept active)."""
    with torch.no_grad():
        for critic in (learner.critic, learner.critic_target):
            for p in critic.parameters():
                p.zero_()
            critic.weights[0][:, OBS, 0] = 1.0
            critic.biases[0][:, 0, 0] = 10.0
            critic.weights[1][:, 0, 0] = 1.0
            critic.weights[2][:, 0, 0] = slope
            critic.biases[2][:, 0, 0] = -10.0 * slope


def qco_run(demo_action: tuple[float, float], updates: int = 20) -> tuple[Learner, list[float]]:
    learner = Learner(TrainSettings(method="qcsac", ablation="none", hidden=8, seed=0), OBS, ACT, ONES)
    rate_by_first_action(learner, slope=5.0)
    rl, demo = batch(32, 1), batch(32, 2, demo_action)
    nonzero = []
    for _ in range(updates):
        learner.update(rl, demo)
        nonzero.append(learner.read_stats()["nonzero_c"])
    return learner, nonzero


def test_qco_clones_a_better_rated_demonstration_and_ignores_a_worse_one() -> None:
    demo_obs = batch(32, 2).obs
    better, better_nonzero = qco_run((0.9, 0.7))  # Q⁻ = 4.5, above any likely policy action
    worse, worse_nonzero = qco_run((-0.99, 0.7))  # Q⁻ = −4.95, below every policy action
    worse_elsewhere, _ = qco_run((-0.99, -0.7))
    assert min(better_nonzero) > 0.9 and max(worse_nonzero) == 0.0
    with torch.no_grad():
        a1_better = better.actor.mean_action(demo_obs)[:, 1].mean().item()
        a1_worse = worse.actor.mean_action(demo_obs)[:, 1].mean().item()
    # The second action dimension does not enter Q: only cloning moves it toward 0.7.
    assert abs(0.7 - a1_better) < abs(0.7 - a1_worse) - 0.01, (a1_better, a1_worse)
    # C = 0: the worse demonstration's action has no influence at all.
    for a, b in zip(worse.actor.parameters(), worse_elsewhere.actor.parameters()):
        assert torch.equal(a, b)


def critic_loss(ablation: str, demo: Batch) -> float:
    learner = Learner(TrainSettings(method="qcsac", ablation=ablation, hidden=8, seed=0), OBS, ACT, ONES)
    learner.update(batch(16, 1), demo)
    return learner.read_stats()["critic_loss"]


def test_qnfd_puts_the_demonstration_rows_into_the_critic_loss() -> None:
    demo = batch(16, 2)
    richer = Batch(demo.obs, demo.action, demo.reward + 10.0, demo.next_obs, demo.done)
    terminal = Batch(demo.obs, demo.action, demo.reward, demo.next_obs, torch.ones(16))
    assert critic_loss("full", richer) != critic_loss("full", demo)
    assert critic_loss("full", terminal) != critic_loss("full", demo)
    assert critic_loss("no-qnfd", richer) == critic_loss("no-qnfd", demo) == critic_loss("no-qnfd", terminal)


def test_fer_batches_have_the_half_normal_age_distribution() -> None:
    n, scale, draws = 60, 0.5, 200_000  # the default: 4.6 % of the half-normal lies past the buffer
    buffer = ReplayBuffer(n, 1, 1)
    for i in range(n + 25):  # wrapped: rows 25 … 84 remain, 84 the newest
        buffer.add(np.zeros((1, 1)), np.zeros((1, 1)), np.array([float(i)]), np.zeros((1, 1)), np.zeros(1))
    reward = buffer.sample(draws, torch.Generator().manual_seed(0), fer_scale=scale).reward
    ages = (n + 24 - reward).long()
    freq = torch.bincount(ages, minlength=n).double() / draws
    sigma = scale * n

    def cdf(x: float) -> float:
        return math.erf(x / (sigma * math.sqrt(2.0)))

    pmf = torch.tensor([(cdf(k + 1) - cdf(k)) / cdf(n) for k in range(n)], dtype=torch.float64)
    assert len(freq) == n, "ages outside the buffer"
    assert (freq - pmf).abs().max().item() < 4 * math.sqrt(pmf.max().item() / draws)
