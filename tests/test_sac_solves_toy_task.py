"""An honest learning test: SAC, as the project implements it, solves a small
continuous-control task within a fixed, seeded budget.

The task: a point on a line, x' = clip(x + 0.25·a, −2, 2), reward −|x'|, 25 steps from
x₀ ~ U(−1.5, 1.5). A random policy scores about −25 per episode, the optimum about −3
(head for 0 at full speed, then hold).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from qcsac.learn.learner import Learner
from qcsac.learn.settings import TrainSettings
from qcsac.learn.transitions import ReplayBuffer

HORIZON = 25


def episode_return(learner: Learner, x0: np.ndarray) -> float:
    x = x0.copy()
    total = np.zeros_like(x)
    for _ in range(HORIZON):
        a = learner.act(x[:, None].astype(np.float32), deterministic=True)[:, 0]
        x = np.clip(x + 0.25 * a, -2.0, 2.0)
        total -= np.abs(x)
    return float(total.mean())


@pytest.mark.slow
def test_sac_learns_to_reach_the_origin() -> None:
    # One intra-op thread: the same floating-point sums (and so the same run) on any machine.
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        run_budget()
    finally:
        torch.set_num_threads(threads)


def run_budget() -> None:
    settings = TrainSettings(method="sac", hidden=64, batch_size=64, seed=0, lr=1e-3)
    learner = Learner(settings, 1, 1, obs_scale=np.ones(1, dtype=np.float32))
    buffer = ReplayBuffer(10_000, 1, 1)
    rng = np.random.default_rng(0)
    test_starts = np.linspace(-1.5, 1.5, 31)
    before = episode_return(learner, test_starts)
    g = torch.Generator().manual_seed(0)
    for _ in range(120):  # 3,000 env steps, one update each
        x = rng.uniform(-1.5, 1.5)
        for _ in range(HORIZON):
            a = learner.act(np.array([[x]], dtype=np.float32), deterministic=False)[0]
            x2 = float(np.clip(x + 0.25 * a[0], -2.0, 2.0))
            done = 0.0  # the horizon is a truncation: bootstrap through it
            buffer.add(np.array([[x]]), a[None], np.array([-abs(x2)]), np.array([[x2]]), np.array([done]))
            x = x2
            if buffer.size >= settings.batch_size:
                learner.update(buffer.sample(settings.batch_size, g, None), None)
    after = episode_return(learner, test_starts)
    assert before < -15.0, f"the untrained policy already scores {before}"
    assert after > -5.0, f"SAC scored {after} after 3,000 steps (optimum ≈ −3, untrained {before})"
