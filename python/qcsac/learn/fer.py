"""Focused Experience Replay (Kong et al. 2021): recency-weighted replay sampling.

Uniform sampling from a growing buffer draws old transitions more often than new ones
over a run (they are there longer). FER samples the *age* of a transition (0 = the
newest) from a half-normal, so recent experience dominates. No public code exists; this
is the formula used here, a truncated half-normal over ages:

    P(age = k) = [F(k + 1) − F(k)] / F(n),   F(x) = erf(x / (σ·√2)),   σ = scale · n,

for a buffer holding n transitions, k = 0 … n − 1. It is drawn exactly by inverting F:
age = ⌊σ·√2·erfinv(u·F(n))⌋ with u ~ U(0, 1).
"""

from __future__ import annotations

import math

import torch


def recency_ages(size: int, count: int, scale: float, generator: torch.Generator | None = None) -> torch.Tensor:
    """``count`` ages in [0, size) drawn from the truncated half-normal, int64."""
    if size < 1:
        raise ValueError("cannot sample an empty buffer")
    sigma = scale * size
    top = math.erf(size / (sigma * math.sqrt(2.0)))
    u = torch.rand(count, generator=generator, dtype=torch.float64) * top
    ages = torch.floor(sigma * math.sqrt(2.0) * torch.erfinv(u)).to(torch.int64)
    return ages.clamp_(0, size - 1)


def recency_pmf(size: int, scale: float) -> torch.Tensor:
    """P(age = k) for k = 0 … size − 1 (the formula above), float64."""
    sigma = scale * size
    edges = torch.arange(size + 1, dtype=torch.float64)
    cdf = torch.erf(edges / (sigma * math.sqrt(2.0)))
    return (cdf[1:] - cdf[:-1]) / cdf[-1]
