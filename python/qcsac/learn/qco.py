"""The Q-Compared Objective's behaviour-cloning term (paper eqs. 3–5).

J_BC = E_(s_d, a_d)~D [ C(s_d, a_d) · L1(a ~ π(s_d), a_d) ] with the Q-compared weight
C(s_d, a_d) = max(Q⁻(s_d, a_d) − Q(s_d, a ~ π(s_d)), 0): a demonstration is cloned in
proportion to how much better the target critics rate it than the policy's own action,
and not at all when it is worse. Both Q's are twin-critic minima. C is a constant of
the gradient. L1 (bounded by 2 on [−1, 1]²) instead of −log π keeps immature
demonstrations far from the policy from blowing the loss up.
"""

from __future__ import annotations

import torch


def q_compared_weight(q_target_demo: torch.Tensor, q_policy_demo: torch.Tensor) -> torch.Tensor:
    """C = max(Q⁻(s_d, a_d) − Q(s_d, ã), 0), detached, per demonstration row."""
    return (q_target_demo - q_policy_demo).clamp(min=0.0).detach()


def l1_per_row(policy_action: torch.Tensor, demo_action: torch.Tensor) -> torch.Tensor:
    """L1(ã, a_d): mean absolute difference over the action dimensions, per row."""
    return (policy_action - demo_action).abs().mean(dim=-1)


def qco_bc_loss(weight: torch.Tensor, policy_action: torch.Tensor, demo_action: torch.Tensor) -> torch.Tensor:
    """J_BC: the batch mean of C · L1."""
    return (weight * l1_per_row(policy_action, demo_action)).mean()
