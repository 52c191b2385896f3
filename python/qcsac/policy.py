"""Loading a trained policy for deployment: ``qcsac.load_policy(path)``."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from qcsac.learn import checkpoint
from qcsac.learn.networks import Actor


def load_actor(path: str | Path) -> Actor:
    """The actor of a run directory, a ``policy.pt`` or a ``checkpoint.pt``."""
    p = Path(path)
    if p.is_dir():
        p = p / "policy.pt"
    state = checkpoint.load(p)
    if "actor" in state:
        weights = state["actor"]
    elif "learner" in state:
        weights = state["learner"]["actor"]
    else:
        raise ValueError(f"{p} holds no policy")
    hidden = int(weights["body.0.weight"].shape[0])
    observation_size = int(weights["body.0.weight"].shape[1])
    action_size = int(weights["head.weight"].shape[0]) // 2
    actor = Actor(observation_size, action_size, hidden, obs_scale=weights["scaler.scale"].numpy())
    actor.load_state_dict(weights)
    actor.eval()
    return actor


def load_policy(path: str | Path) -> Callable[[np.ndarray], np.ndarray]:
    """A deterministic policy: observations (N, obs_size) → actions (N, 2), float32 (π's mean)."""
    actor = load_actor(path)
    size = actor.scaler.scale.shape[0]

    @torch.no_grad()
    def policy(obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)
        if x.ndim != 2 or x.shape[1] != size:
            raise ValueError(f"observations must have shape (N, {size}), got {x.shape}")
        return actor.mean_action(torch.from_numpy(x)).numpy()

    return policy
