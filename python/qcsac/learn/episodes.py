"""Per-env collection of the running episode (Algorithm 1's D_epi and r_epi)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class EpisodeRecord:
    """The transitions of one env's current episode."""

    obs: list[np.ndarray] = field(default_factory=list)
    action: list[np.ndarray] = field(default_factory=list)
    reward: list[float] = field(default_factory=list)
    next_obs: list[np.ndarray] = field(default_factory=list)
    done: list[float] = field(default_factory=list)

    def add(self, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray, done: float) -> None:
        """Appends one transition."""
        self.obs.append(obs)
        self.action.append(action)
        self.reward.append(reward)
        self.next_obs.append(next_obs)
        self.done.append(done)

    @property
    def episode_return(self) -> float:
        """r_epi: the undiscounted sum of rewards."""
        return float(np.sum(self.reward, dtype=np.float64))

    def __len__(self) -> int:
        return len(self.reward)

    def arrays(self) -> tuple[np.ndarray, ...]:
        """(obs, action, reward, next_obs, done) as stacked float32 arrays."""
        return (
            np.stack(self.obs).astype(np.float32),
            np.stack(self.action).astype(np.float32),
            np.asarray(self.reward, dtype=np.float32),
            np.stack(self.next_obs).astype(np.float32),
            np.asarray(self.done, dtype=np.float32),
        )
