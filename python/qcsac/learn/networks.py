"""The actor (tanh-squashed Gaussian) and the twin critics, fused into one network.

The twin critics share no weights, but their layers are stacked along a leading axis of
size 2 and evaluated with one batched matmul (``baddbmm``) per layer: one kernel where
two ``nn.Linear`` stacks would launch two, for the same arithmetic. Both networks' passes
read :meth:`~qcsac.learn.precision.MasterWeights.pass_weights`: their fp32 parameters, or
bf16 copies of them in a ``--precision bf16`` update.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F  # noqa: N812

from qcsac.envs.spaces import observation_scale
from qcsac.learn.precision import MasterWeights, full_precision

LOG_STD_MIN = -5.0
LOG_STD_MAX = 2.0
CLIP_LOG_STD_MIN = -20.0
"""Stable-Baselines3's lower clip of log σ (``log_std_bound="clip"``)."""
SB3_SQUASH_EPSILON = 1e-6
"""Stable-Baselines3's ε in log(1 − a² + ε) (``squash_correction="epsilon"``)."""
_EPS = 1e-6


class ObservationScaler(nn.Module):
    """Divides observations by a fixed scale (``qcsac.envs.spaces.observation_scale``); part
    of the networks, so a saved policy carries its scale."""

    scale: torch.Tensor

    def __init__(self, scale: np.ndarray) -> None:
        super().__init__()
        self.register_buffer("scale", torch.as_tensor(np.asarray(scale, dtype=np.float32)))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Scaled observations."""
        return obs / self.scale


class Actor(MasterWeights):
    """π_φ(a|s): an MLP giving mean and log-std of a Gaussian squashed by tanh to [−1, 1].

    Observations are divided by ``obs_scale`` (default: the benchmark's fixed scale).
    """

    def __init__(
        self,
        observation_size: int,
        action_size: int,
        hidden: int,
        obs_scale: np.ndarray | None = None,
        log_std_bound: str = "squash",
        squash_correction: str = "exact",
    ) -> None:
        super().__init__()
        self.scaler = ObservationScaler(observation_scale(observation_size) if obs_scale is None else obs_scale)
        self.body = nn.Sequential(nn.Linear(observation_size, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU())
        self.head = nn.Linear(hidden, 2 * action_size)
        self.action_size = action_size
        self.log_std_bound = log_std_bound
        self.squash_correction = squash_correction

    def distribution(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Mean and log-std of the pre-tanh Gaussian."""
        w1, b1, w2, b2, w_head, b_head = self.pass_weights()  # body.0, body.2, head
        h = torch.relu(F.linear(self.scaler(obs).to(w1.dtype), w1, b1))
        h = torch.relu(F.linear(h, w2, b2))
        mean, log_std = full_precision(F.linear(h, w_head, b_head)).chunk(2, dim=-1)
        if self.log_std_bound == "clip":  # SB3's: the head's output itself, clipped (σ ≈ 1 untrained)
            return mean, log_std.clamp(CLIP_LOG_STD_MIN, LOG_STD_MAX)
        # Smoothly bounded log-std (CleanRL's form): no dead gradient at the clamp.
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (torch.tanh(log_std) + 1.0)
        return mean, log_std

    def sample(self, obs: torch.Tensor, generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised action a = tanh(μ + σ·ε) and its log-probability log π(a|s)."""
        mean, log_std = self.distribution(obs)
        std = log_std.exp()
        noise = torch.randn(mean.shape, generator=generator, device=mean.device, dtype=mean.dtype)
        pre = mean + std * noise
        action = torch.tanh(pre)
        log_prob = gaussian_log_prob(noise, log_std) - self._squash_log_det(pre, action)
        return action, log_prob

    def log_prob(self, obs: torch.Tensor, action: torch.Tensor, clip: float = 1.0 - _EPS) -> torch.Tensor:
        """Log π(a|s) of given actions, clipped to ±``clip`` first (BC-SAC's term on demonstrations)."""
        mean, log_std = self.distribution(obs)
        clipped = action.clamp(-clip, clip)
        pre = torch.atanh(clipped)
        noise = (pre - mean) / log_std.exp()
        # SB3's correction reads the action as given (only atanh's input is clipped there).
        return gaussian_log_prob(noise, log_std) - self._squash_log_det(pre, action)

    def _squash_log_det(self, pre: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Σ log(1 − tanh²u) of the squash a = tanh u, as :data:`~qcsac.learn.settings.SQUASH_CORRECTIONS` says."""
        if self.squash_correction == "epsilon":  # SB3's: from a, so it is flat where a rounds to ±1
            return torch.log(1.0 - action.pow(2) + SB3_SQUASH_EPSILON).sum(-1)
        return tanh_log_det(pre)

    def mean_action(self, obs: torch.Tensor) -> torch.Tensor:
        """The deterministic action tanh(μ) used for evaluation and by BC."""
        return torch.tanh(self.distribution(obs)[0])


def gaussian_log_prob(noise: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    return (-0.5 * noise.pow(2) - log_std - 0.5 * math.log(2.0 * math.pi)).sum(-1)


def tanh_log_det(pre: torch.Tensor) -> torch.Tensor:
    # log(1 − tanh(u)²) = 2·(log 2 − u − softplus(−2u)), stable for large |u|.
    return (2.0 * (math.log(2.0) - pre - nn.functional.softplus(-2.0 * pre))).sum(-1)


class TwinCritic(MasterWeights):
    """Q_θ1 and Q_θ2 in one module: ``forward`` returns both, shape (2, batch)."""

    def __init__(
        self, observation_size: int, action_size: int, hidden: int, obs_scale: np.ndarray | None = None
    ) -> None:
        super().__init__()
        self.scaler = ObservationScaler(observation_scale(observation_size) if obs_scale is None else obs_scale)
        sizes = [observation_size + action_size, hidden, hidden, 1]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in itertools.pairwise(sizes):
            # nn.Linear's default initialisation, drawn independently for each critic.
            bound = 1.0 / math.sqrt(fan_in)
            self.weights.append(nn.Parameter(torch.empty(2, fan_in, fan_out).uniform_(-bound, bound)))
            self.biases.append(nn.Parameter(torch.empty(2, 1, fan_out).uniform_(-bound, bound)))

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Q values of both critics, (2, batch)."""
        weights = self.pass_weights()  # weights.0, ..., then biases.0, ...
        layers = len(weights) // 2
        x = torch.cat([self.scaler(obs), action], dim=-1).to(weights[0].dtype)
        h = x.unsqueeze(0).expand(2, -1, -1)
        for i, (w, b) in enumerate(zip(weights[:layers], weights[layers:])):
            h = torch.baddbmm(b, h, w)
            if i < layers - 1:
                h = torch.relu(h)
        return full_precision(h.squeeze(-1))

    def min_q(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """min(Q_θ1, Q_θ2), the twin-critic estimate, (batch,)."""
        q: torch.Tensor = self(obs, action)
        return q.min(dim=0).values
