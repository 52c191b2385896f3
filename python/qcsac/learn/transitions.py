"""Transition storage: the replay buffer D_RL and the demonstration set D.

Both hold (s, a, r, s', d) rows in torch tensors and hand out batches by index, so
sampling costs a few tensor ops and no Python work per sample. Both sample by *logical*
index (age order), never by physical slot, so a checkpoint can store rows oldest first
and a reload samples exactly the same rows. Checkpoints store s' only where it is not
the s of the same env's next row (episode ends), about halving their size.
"""

from __future__ import annotations

from collections import deque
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


def compact_rows(rows: Batch, stride: int) -> dict[str, Any]:
    """Rows in age order as a checkpoint stores them: s' kept only where it differs from
    the s ``stride`` rows later (the same env's next step)."""
    n = len(rows)
    differs = torch.ones(n, dtype=torch.bool)
    if n > stride:
        differs[:-stride] = (rows.next_obs[:-stride] != rows.obs[stride:]).any(dim=1).cpu()
    # ``rows`` is a fresh gather (``batch``), so its tensors are stored without a copy.
    return {
        "rows": n,
        "stride": stride,
        "obs": rows.obs.cpu(),
        "action": rows.action.cpu(),
        "reward": rows.reward.cpu(),
        "done": rows.done.cpu(),
        "next_obs_differs": differs,
        "next_obs": rows.next_obs.cpu()[differs],
    }


def expand_rows(state: dict[str, Any]) -> Batch:
    """Inverse of :func:`compact_rows`."""
    obs, stride, differs = state["obs"], int(state["stride"]), state["next_obs_differs"]
    next_obs = torch.empty_like(obs)
    next_obs[:-stride] = obs[stride:]
    next_obs[differs] = state["next_obs"]
    return Batch(obs, state["action"], state["reward"], next_obs, state["done"])


class TransitionStore:
    """Rows of (s, a, r, s', d) in tensors of a given capacity."""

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

    def _write(self, index: torch.Tensor, rows: tuple[np.ndarray | torch.Tensor, ...]) -> None:
        for column, values in zip(self._columns(), rows):
            column[index.to(column.device)] = torch.as_tensor(values, dtype=torch.float32, device=column.device)

    def _resize(self, capacity: int) -> None:
        """Grows every column in place (row-major: the rows held keep their slots)."""
        for column in self._columns():
            column.resize_((capacity, *column.shape[1:]))
        self.capacity = capacity

    def batch(self, index: torch.Tensor) -> Batch:
        """The rows at physical slots ``index``."""
        index = index.to(self.obs.device)
        return Batch(*(column.index_select(0, index) for column in self._columns()))


class ReplayBuffer(TransitionStore):
    """D_RL: a ring buffer; sampled uniformly or with FER's recency weighting."""

    def __init__(self, capacity: int, observation_size: int, action_size: int, device: str = "cpu") -> None:
        super().__init__(capacity, observation_size, action_size, device)
        self.position = 0
        self.stride = 1

    def add(
        self, obs: np.ndarray, action: np.ndarray, reward: np.ndarray, next_obs: np.ndarray, done: np.ndarray
    ) -> None:
        """Appends one row per env (arrays with a leading env axis)."""
        n = len(obs)
        self.stride = n
        index = (torch.arange(n) + self.position) % self.capacity
        self._write(index, (obs, action, reward, next_obs, done))
        self.position = (self.position + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def _slots(self, rows: torch.Tensor) -> torch.Tensor:
        """Physical slots of logical rows (0 = the oldest held)."""
        return (self.position - self.size + rows) % self.capacity

    def sample(self, count: int, generator: torch.Generator, fer_scale: float | None) -> Batch:
        """``count`` rows: uniform, or FER ages (0 = newest) when ``fer_scale`` is set."""
        if fer_scale is None:
            rows = torch.randint(self.size, (count,), generator=generator)
        else:
            rows = self.size - 1 - recency_ages(self.size, count, fer_scale, generator)
        return self.batch(self._slots(rows))

    def state_dict(self) -> dict[str, Any]:
        """The rows, oldest first (sampling is by age, so a reload needs no wrap-around)."""
        rows = self.batch(self._slots(torch.arange(self.size)))
        return {"capacity": self.capacity, **compact_rows(rows, self.stride)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state_dict`."""
        rows = expand_rows(state)
        n = len(rows)
        if n > self.capacity:
            raise ValueError(f"checkpoint holds {n} transitions, capacity is {self.capacity}")
        self._write(torch.arange(n), rows.fields())
        self.size, self.position, self.stride = n, n % self.capacity, int(state["stride"])


class DemoSet(TransitionStore):
    """D: the loaded demonstrations, never evicted, then SDDU's appended episodes as a FIFO
    of at most ``appended_capacity`` transitions (the oldest whole episodes leave first).

    Storage grows in place by half its size at a time up to the cap, then the appended
    part is a ring. It knows r̄_epi (``mean_return``) and how many episodes it ever
    admitted (``admitted_episodes``, the |D| of SDDU's running mean, unaffected by eviction).
    """

    def __init__(
        self, observation_size: int, action_size: int, device: str = "cpu", appended_capacity: int = 100_000
    ) -> None:
        super().__init__(0, observation_size, action_size, device)
        self.appended_capacity = appended_capacity
        self.original_rows = 0
        self.original_episodes = 0
        self.appended: deque[int] = deque()  # appended episodes' lengths, oldest first
        self.appended_rows = 0
        self.head = 0  # slot (after the originals) of the oldest appended row
        self.admitted_episodes = 0
        self.mean_return = 0.0

    @property
    def episodes(self) -> int:
        """Episodes held now."""
        return self.original_episodes + len(self.appended)

    @property
    def ring_capacity(self) -> int:
        return self.capacity - self.original_rows

    def load_originals(self, rows: Batch, episodes: int) -> None:
        """The loaded demonstration set (only into an empty set)."""
        if self.size:
            raise ValueError("the original demonstrations go into an empty set")
        n = len(rows)
        self._resize(n + min(self.appended_capacity, 4096))
        self._write(torch.arange(n), rows.fields())
        self.original_rows, self.original_episodes, self.size = n, episodes, n
        self.admitted_episodes = episodes

    def append_episode(
        self, obs: np.ndarray, action: np.ndarray, reward: np.ndarray, next_obs: np.ndarray, done: np.ndarray
    ) -> bool:
        """Adds one episode's rows, evicting the oldest appended episodes beyond the cap;
        an episode longer than the cap is not stored. It does not touch ``mean_return``
        (that is SDDU's rule). True when stored."""
        n = len(obs)
        self.admitted_episodes += 1
        if n > self.appended_capacity:
            return False
        needed = self.appended_rows + n
        if needed > self.ring_capacity and self.ring_capacity < self.appended_capacity:
            grown = max(needed, self.ring_capacity + self.ring_capacity // 2)
            self._resize(self.original_rows + min(self.appended_capacity, grown))
        while self.appended_rows + n > self.appended_capacity:
            oldest = self.appended.popleft()
            self.head = (self.head + oldest) % self.ring_capacity
            self.appended_rows -= oldest
        slots = self.original_rows + (self.head + self.appended_rows + torch.arange(n)) % self.ring_capacity
        self._write(slots, (obs, action, reward, next_obs, done))
        self.appended.append(n)
        self.appended_rows += n
        self.size = self.original_rows + self.appended_rows
        return True

    def _slots(self, rows: torch.Tensor) -> torch.Tensor:
        """Physical slots of logical rows (originals, then appended oldest first)."""
        appended = self.original_rows + (self.head + rows - self.original_rows) % max(self.ring_capacity, 1)
        return torch.where(rows < self.original_rows, rows, appended)

    def sample(self, count: int, generator: torch.Generator) -> Batch:
        """``count`` rows drawn uniformly."""
        return self.batch(self._slots(torch.randint(self.size, (count,), generator=generator)))

    def state_dict(self) -> dict[str, Any]:
        """Rows in logical order plus the episode bookkeeping and r̄_epi."""
        return {
            **compact_rows(self.batch(self._slots(torch.arange(self.size))), 1),
            "original_rows": self.original_rows,
            "original_episodes": self.original_episodes,
            "appended": list(self.appended),
            "admitted_episodes": self.admitted_episodes,
            "mean_return": self.mean_return,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state_dict`."""
        rows = expand_rows(state)
        self.original_rows = int(state["original_rows"])
        self.original_episodes = int(state["original_episodes"])
        self.appended = deque(int(n) for n in state["appended"])
        self.appended_rows = sum(self.appended)
        if self.appended_rows > self.appended_capacity:
            raise ValueError(
                f"checkpoint holds {self.appended_rows} appended transitions, the cap is {self.appended_capacity}"
            )
        self.size, self.head = len(rows), 0
        self._resize(max(self.size, self.original_rows + min(self.appended_capacity, 4096)))
        self._write(torch.arange(self.size), rows.fields())
        self.admitted_episodes = int(state["admitted_episodes"])
        self.mean_return = float(state["mean_return"])
