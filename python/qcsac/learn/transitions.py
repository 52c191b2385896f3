"""Transition storage: the replay buffer D_RL and the demonstration set D.

Both hold (s, a, r, s', d) rows in preallocated torch tensors and hand out batches by
index, so sampling costs a few tensor ops and no Python work per sample.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from qcsac.learn.fer import recency_ages


@dataclass(frozen=True)
class Batch:
    """A batch of transitions; ``done`` is 1 where the episode terminated (no bootstrap)."""

    obs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    next_obs: torch.Tensor
    done: torch.Tensor

    def __len__(self) -> int:
        return int(self.obs.shape[0])

    def cat(self, other: Batch) -> Batch:
        """This batch followed by ``other``."""
        return Batch(*(torch.cat([a, b]) for a, b in zip(self.fields(), other.fields())))

    def fields(self) -> tuple[torch.Tensor, ...]:
        """(obs, action, reward, next_obs, done)."""
        return (self.obs, self.action, self.reward, self.next_obs, self.done)


class TransitionStore:
    """Rows of (s, a, r, s', d) in tensors of a fixed capacity."""

    def __init__(self, capacity: int, observation_size: int, action_size: int, device: str = "cpu") -> None:
        self.capacity = capacity
        self.obs = torch.zeros(capacity, observation_size, device=device)
        self.action = torch.zeros(capacity, action_size, device=device)
        self.reward = torch.zeros(capacity, device=device)
        self.next_obs = torch.zeros(capacity, observation_size, device=device)
        self.done = torch.zeros(capacity, device=device)
        self.size = 0

    def _columns(self) -> tuple[torch.Tensor, ...]:
        return (self.obs, self.action, self.reward, self.next_obs, self.done)

    def _write(self, index: torch.Tensor, rows: tuple[np.ndarray, ...]) -> None:
        for column, values in zip(self._columns(), rows):
            column[index] = torch.as_tensor(np.asarray(values, dtype=np.float32), device=column.device)

    def batch(self, index: torch.Tensor) -> Batch:
        """The rows at ``index``."""
        index = index.to(self.obs.device)
        return Batch(*(column.index_select(0, index) for column in self._columns()))

    def state_dict(self) -> dict[str, Any]:
        """The filled rows, for checkpoints."""
        n = self.size
        return {
            "size": n,
            **{k: v[:n].clone() for k, v in zip(("obs", "action", "reward", "next_obs", "done"), self._columns())},
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state_dict`."""
        n = int(state["size"])
        if n > self.capacity:
            raise ValueError(f"checkpoint holds {n} transitions, capacity is {self.capacity}")
        for name, column in zip(("obs", "action", "reward", "next_obs", "done"), self._columns()):
            column[:n] = state[name]
        self.size = n


class ReplayBuffer(TransitionStore):
    """D_RL: a ring buffer; sampled uniformly or with FER's recency weighting."""

    def __init__(self, capacity: int, observation_size: int, action_size: int, device: str = "cpu") -> None:
        super().__init__(capacity, observation_size, action_size, device)
        self.position = 0

    def add(
        self, obs: np.ndarray, action: np.ndarray, reward: np.ndarray, next_obs: np.ndarray, done: np.ndarray
    ) -> None:
        """Appends one row per env (arrays with a leading env axis)."""
        n = len(obs)
        index = (torch.arange(n) + self.position) % self.capacity
        self._write(index, (obs, action, reward, next_obs, done))
        self.position = (self.position + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def sample(self, count: int, generator: torch.Generator, fer_scale: float | None) -> Batch:
        """``count`` rows: uniform, or FER ages (0 = newest) when ``fer_scale`` is set."""
        if fer_scale is None:
            index = torch.randint(self.size, (count,), generator=generator)
        else:
            ages = recency_ages(self.size, count, fer_scale, generator)
            index = (self.position - 1 - ages) % self.capacity
        return self.batch(index)

    def state_dict(self) -> dict[str, Any]:
        """Rows in age order (oldest first) so a reload needs no wrap-around."""
        n = self.size
        order = (torch.arange(n) + self.position - n) % self.capacity
        rows = self.batch(order)
        names = ("obs", "action", "reward", "next_obs", "done")
        return {"size": n, "capacity": self.capacity, **{k: v.clone() for k, v in zip(names, rows.fields())}}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state_dict`."""
        super().load_state_dict(state)
        self.position = self.size % self.capacity


class DemoSet(TransitionStore):
    """D: the demonstration set, which SDDU grows; it knows its episodes' mean return r̄_epi."""

    def __init__(self, observation_size: int, action_size: int, device: str = "cpu", capacity: int = 4096) -> None:
        super().__init__(capacity, observation_size, action_size, device)
        self.episodes = 0
        self.mean_return = 0.0

    def append_episode(
        self, obs: np.ndarray, action: np.ndarray, reward: np.ndarray, next_obs: np.ndarray, done: np.ndarray
    ) -> None:
        """Adds one episode's rows (it does not touch ``mean_return``: that is SDDU's rule)."""
        n = len(obs)
        if self.size + n > self.capacity:
            self._grow(max(2 * self.capacity, self.size + n))
        self._write(torch.arange(self.size, self.size + n), (obs, action, reward, next_obs, done))
        self.size += n
        self.episodes += 1

    def _grow(self, capacity: int) -> None:
        old = self._columns()
        self.capacity = capacity
        for name, column in zip(("obs", "action", "reward", "next_obs", "done"), old):
            grown = torch.zeros((capacity, *column.shape[1:]), device=column.device)
            grown[: self.size] = column[: self.size]
            setattr(self, name, grown)

    def sample(self, count: int, generator: torch.Generator) -> Batch:
        """``count`` rows drawn uniformly."""
        return self.batch(torch.randint(self.size, (count,), generator=generator))

    def state_dict(self) -> dict[str, Any]:
        """Rows plus the episode count and r̄_epi."""
        return {**super().state_dict(), "episodes": self.episodes, "mean_return": self.mean_return}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state_dict`."""
        n = int(state["size"])
        if n > self.capacity:
            self._grow(n)
        super().load_state_dict(state)
        self.episodes = int(state["episodes"])
        self.mean_return = float(state["mean_return"])
