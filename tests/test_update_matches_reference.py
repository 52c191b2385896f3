"""One whole update of every method and ablation equals a plain re-implementation.

The reference below shares no code with ``qcsac.learn``: its own MLP forward passes over
the networks' raw parameters, its own tanh-Gaussian log-density, target, twin minimum,
QCO weight, BC-SAC and BC terms, Adam and Polyak step, and the paper's constants written
out (γ = 0.99, τ = 0.005, Adam 3·10⁻⁴, target entropy −|A|, λ = 0.1). Which elements
each case switches on is written out too, not read from the settings. Two consecutive
updates are compared (the second runs Adam past its first step) in float64: losses,
every gradient and every new parameter, to 1e-9.

The reference draws its noise like the learner: one ε for the next states of the critic
batch, then one for the actor batch (B_RL followed by the QCO demonstrations).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
import torch

from qcsac.learn.learner import Learner
from qcsac.learn.settings import TrainSettings
from qcsac.learn.transitions import Batch

OBS, ACT, HIDDEN = 10, 2, 16
GAMMA, TAU, LR, BC_LAMBDA = 0.99, 0.005, 3e-4, 0.1
TARGET_ENTROPY = -float(ACT)
ADAM_BETAS, ADAM_EPS = (0.9, 0.999), 1e-8
LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0
ALPHA = 0.3  # not 1, so that confusing α with log α shows
SCALE = torch.linspace(0.5, 5.0, OBS, dtype=torch.float64)
RTOL, ATOL = 1e-9, 1e-11


@dataclass(frozen=True)
class Case:
    """A method's settings and, written out, what its update must contain."""

    settings: dict[str, Any]
    critics: bool
    qnfd: bool
    qco: bool
    bc_log_prob: bool


CASES = {
    "sac": Case({"method": "sac"}, True, False, False, False),
    "sac+qnfd": Case({"method": "sac", "qnfd": True}, True, True, False, False),
    "qcsac-full": Case({"method": "qcsac", "ablation": "full"}, True, True, True, False),
    "qcsac-no-sddu": Case({"method": "qcsac", "ablation": "no-sddu"}, True, True, True, False),
    "qcsac-no-qnfd": Case({"method": "qcsac", "ablation": "no-qnfd"}, True, False, True, False),
    "qcsac-none": Case({"method": "qcsac", "ablation": "none"}, True, False, True, False),
    "bcsac": Case({"method": "bcsac"}, True, False, False, True),
    "bcsac+qnfd": Case({"method": "bcsac", "qnfd": True}, True, True, False, True),
    "bc": Case({"method": "bc"}, False, False, False, False),
}


@pytest.fixture(autouse=True)
def float64() -> Iterator[None]:
    previous = torch.get_default_dtype()
    torch.set_default_dtype(torch.float64)
    try:
        yield
    finally:
        torch.set_default_dtype(previous)


def make_batch(n: int, g: torch.Generator) -> Batch:
    done = torch.zeros(n)
    done[::3] = 1.0  # terminated rows: no bootstrap
    return Batch(
        torch.rand(n, OBS, generator=g) * SCALE * 2,
        torch.rand(n, ACT, generator=g) * 1.8 - 0.9,
        torch.randn(n, generator=g),
        torch.rand(n, OBS, generator=g) * SCALE * 2,
        done,
    )


# --- the reference, in plain tensor code -------------------------------------------------


def actor_forward(p: dict[str, torch.Tensor], obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    x = obs / SCALE
    h = torch.relu(x @ p["body.0.weight"].T + p["body.0.bias"])
    h = torch.relu(h @ p["body.2.weight"].T + p["body.2.bias"])
    out = h @ p["head.weight"].T + p["head.bias"]
    mean, raw = out[:, :ACT], out[:, ACT:]
    log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (torch.tanh(raw) + 1.0)
    return mean, log_std


def squashed_log_prob(pre: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """log N(pre; mean, σ) − log|d tanh/d pre|, summed over action dimensions."""
    normal = -((pre - mean) ** 2) / (2.0 * torch.exp(2.0 * log_std)) - log_std - 0.5 * math.log(2.0 * math.pi)
    return (normal - torch.log(1.0 - torch.tanh(pre) ** 2)).sum(-1)


def q_pair(p: dict[str, torch.Tensor], obs: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    x = torch.cat([obs / SCALE, action], dim=-1)
    qs = []
    for j in range(2):
        h = torch.relu(x @ p["weights.0"][j] + p["biases.0"][j])
        h = torch.relu(h @ p["weights.1"][j] + p["biases.1"][j])
        qs.append((h @ p["weights.2"][j] + p["biases.2"][j])[:, 0])
    return qs[0], qs[1]


class Adam:
    """Adam (Kingma & Ba 2015) with PyTorch's defaults besides the learning rate."""

    def __init__(self) -> None:
        self.t = 0
        self.m: dict[str, torch.Tensor] = {}
        self.v: dict[str, torch.Tensor] = {}

    def step(self, params: dict[str, torch.Tensor], grads: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        self.t += 1
        b1, b2 = ADAM_BETAS
        new = {}
        for k, g in grads.items():
            self.m[k] = b1 * self.m.get(k, torch.zeros_like(g)) + (1 - b1) * g
            self.v[k] = b2 * self.v.get(k, torch.zeros_like(g)) + (1 - b2) * g * g
            m_hat = self.m[k] / (1 - b1**self.t)
            v_hat = self.v[k] / (1 - b2**self.t)
            new[k] = params[k] - LR * m_hat / (v_hat.sqrt() + ADAM_EPS)
        return new


class Reference:
    """The networks' parameters and optimiser states, updated by the plain formulas."""

    def __init__(self, learner: Learner, case: Case) -> None:
        def trainable(module: torch.nn.Module) -> dict[str, torch.Tensor]:
            return {k: v.detach().clone() for k, v in module.named_parameters()}

        self.case = case
        self.actor = trainable(learner.actor)
        self.critic = trainable(learner.critic)
        self.target = trainable(learner.critic_target)
        self.log_alpha = learner.log_alpha.detach().clone()
        self.optims = {"actor": Adam(), "critic": Adam(), "alpha": Adam()}
        self.out: dict[str, Any] = {}

    def update(self, rl: Batch, demo: Batch, g: torch.Generator) -> None:
        if not self.case.critics:
            self.bc_update(demo)
            return
        c = self.case
        alpha = float(torch.exp(self.log_alpha))
        rows = [rl, demo] if c.qnfd else [rl]
        obs, action, reward, next_obs, done = (
            torch.cat([getattr(b, f) for b in rows]) for f in ("obs", "action", "reward", "next_obs", "done")
        )

        # Target: y = r + γ(1 − d)(min_j Q⁻_j(s', a') − α log π(a'|s')), a' ~ π(s').
        eps = torch.randn(len(obs), ACT, generator=g)
        mean, log_std = actor_forward(self.actor, next_obs)
        pre = mean + torch.exp(log_std) * eps
        next_log_prob = squashed_log_prob(pre, mean, log_std)
        q1_t, q2_t = q_pair(self.target, next_obs, torch.tanh(pre))
        y = reward + GAMMA * (1.0 - done) * (torch.minimum(q1_t, q2_t) - alpha * next_log_prob)

        critic = {k: v.clone().requires_grad_(True) for k, v in self.critic.items()}
        q1, q2 = q_pair(critic, obs, action)
        critic_loss = ((q1 - y) ** 2).mean() + ((q2 - y) ** 2).mean()
        critic_grads = dict(zip(critic, torch.autograd.grad(critic_loss, list(critic.values()))))
        new_critic = self.optims["critic"].step(self.critic, critic_grads)

        # Actor: J_SAC on B_RL with the updated critics held fixed, plus the demo term.
        actor = {k: v.clone().requires_grad_(True) for k, v in self.actor.items()}
        m = len(rl)
        pi_obs = torch.cat([rl.obs, demo.obs]) if c.qco else rl.obs
        eps = torch.randn(len(pi_obs), ACT, generator=g)
        mean, log_std = actor_forward(actor, pi_obs)
        pre = mean + torch.exp(log_std) * eps
        pi_action = torch.tanh(pre)
        log_prob = squashed_log_prob(pre, mean, log_std)
        q1_pi, q2_pi = q_pair(new_critic, pi_obs, pi_action)
        q_pi = torch.minimum(q1_pi, q2_pi)
        actor_loss = (alpha * log_prob[:m] - q_pi[:m]).mean()
        weight = torch.zeros(0)
        if c.qco:
            q1_d, q2_d = q_pair(self.target, demo.obs, demo.action)
            weight = torch.clamp(torch.minimum(q1_d, q2_d) - q_pi[m:].detach(), min=0.0)
            l1 = (pi_action[m:] - demo.action).abs().mean(-1)
            actor_loss = actor_loss + (weight * l1).mean()
        if c.bc_log_prob:
            d_mean, d_log_std = actor_forward(actor, demo.obs)
            actor_loss = actor_loss - BC_LAMBDA * squashed_log_prob(torch.atanh(demo.action), d_mean, d_log_std).mean()
        actor_grads = dict(zip(actor, torch.autograd.grad(actor_loss, list(actor.values()))))
        new_actor = self.optims["actor"].step(self.actor, actor_grads)

        # Temperature: J(α) = E[−log α · (log π + H̄)], the log-probabilities held fixed.
        log_alpha = self.log_alpha.clone().requires_grad_(True)
        alpha_loss = (-log_alpha * (log_prob[:m].detach() + TARGET_ENTROPY)).mean()
        (alpha_grad,) = torch.autograd.grad(alpha_loss, [log_alpha])
        new_log_alpha = self.optims["alpha"].step({"a": self.log_alpha}, {"a": alpha_grad})["a"]

        self.target = {k: TAU * new_critic[k] + (1.0 - TAU) * self.target[k] for k in self.target}
        self.critic, self.actor, self.log_alpha = new_critic, new_actor, new_log_alpha
        self.out = {
            "critic_loss": float(critic_loss.detach()),
            "actor_loss": float(actor_loss.detach()),
            "alpha": alpha,
            "critic_grads": critic_grads,
            "actor_grads": actor_grads,
            "alpha_grad": alpha_grad,
            "weight": weight.detach(),
        }

    def bc_update(self, demo: Batch) -> None:
        actor = {k: v.clone().requires_grad_(True) for k, v in self.actor.items()}
        mean, _ = actor_forward(actor, demo.obs)
        loss = (torch.tanh(mean) - demo.action).abs().mean(-1).mean()
        grads = dict(zip(actor, torch.autograd.grad(loss, list(actor.values()))))
        self.actor = self.optims["actor"].step(self.actor, grads)
        self.out = {"actor_loss": float(loss.detach()), "actor_grads": grads}


# --- the comparison ----------------------------------------------------------------------


def assert_close(actual: torch.Tensor, expected: torch.Tensor, what: str) -> None:
    torch.testing.assert_close(actual.detach(), expected, rtol=RTOL, atol=ATOL, msg=lambda m: f"{what}: {m}")


def grads_of(module: torch.nn.Module) -> dict[str, torch.Tensor]:
    out = {}
    for k, p in module.named_parameters():
        assert p.grad is not None, f"{k} has no gradient"
        out[k] = p.grad
    return out


def compare(learner: Learner, ref: Reference, step: int) -> None:
    stats = learner.read_stats()
    out = ref.out
    assert stats["actor_loss"] == pytest.approx(out["actor_loss"], rel=1e-9), f"update {step}: actor loss"
    for k, v in ref.actor.items():
        assert_close(dict(learner.actor.named_parameters())[k], v, f"update {step}: actor {k}")
    for k, v in out["actor_grads"].items():
        assert_close(grads_of(learner.actor)[k], v, f"update {step}: actor gradient {k}")
    if not ref.case.critics:
        return
    assert stats["critic_loss"] == pytest.approx(out["critic_loss"], rel=1e-9), f"update {step}: critic loss"
    assert stats["alpha"] == pytest.approx(out["alpha"], rel=1e-12), f"update {step}: α used"
    # The critics' gradients are their own loss's alone: the actor loss must not reach them.
    for k, v in out["critic_grads"].items():
        assert_close(grads_of(learner.critic)[k], v, f"update {step}: critic gradient {k}")
    for k, v in ref.critic.items():
        assert_close(dict(learner.critic.named_parameters())[k], v, f"update {step}: critic {k}")
    for k, v in ref.target.items():
        assert_close(dict(learner.critic_target.named_parameters())[k], v, f"update {step}: target critic {k}")
    assert learner.log_alpha.grad is not None
    assert_close(learner.log_alpha.grad, out["alpha_grad"], f"update {step}: ∂J(α)/∂log α")
    assert_close(learner.log_alpha, ref.log_alpha, f"update {step}: log α")
    if ref.case.qco:
        c = out["weight"]
        assert stats["mean_c"] == pytest.approx(float(c.mean()), rel=1e-9), f"update {step}: mean C"
        assert stats["nonzero_c"] == pytest.approx(float((c > 0).double().mean()), rel=1e-6)


@pytest.mark.parametrize("name", list(CASES))
def test_two_updates_equal_the_plain_reference(name: str) -> None:
    case = CASES[name]
    settings = TrainSettings(**case.settings, hidden=HIDDEN, seed=11)
    learner = Learner(settings, OBS, ACT, obs_scale=SCALE.numpy().astype(np.float32))
    with torch.no_grad():
        learner.log_alpha.fill_(math.log(ALPHA))
    ref = Reference(learner, case)
    data = torch.Generator().manual_seed(5)
    for step in (1, 2):
        rl, demo = make_batch(24, data), make_batch(18, data)
        noise = torch.Generator().set_state(learner.generator.get_state())
        ref.update(rl, demo, noise)
        learner.update(rl if case.critics else None, demo)
        compare(learner, ref, step)
    if case.qco:
        c = ref.out["weight"]
        assert (c > 0).any() and (c == 0).any(), "the batch must exercise both sides of C's max(·, 0)"


def test_scale_matches_the_documented_divisors() -> None:
    from qcsac.envs.spaces import observation_scale

    state = [math.radians(37.0), 20.0, 5.0, 5.0, 5.25, math.pi, 1.0, math.radians(450.0)]
    expected = np.array(state + [100.0] * 90, dtype=np.float32)
    np.testing.assert_array_equal(observation_scale(98), expected)
    # Both networks divide by it: a state entry of 20 m/s is seen as 1.
    learner = Learner(TrainSettings(hidden=8), 98, 2)
    for module in (learner.actor, learner.critic):
        np.testing.assert_array_equal(module.scaler(torch.as_tensor(expected)[None]).numpy(), np.ones((1, 98)))
