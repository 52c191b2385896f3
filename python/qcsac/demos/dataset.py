"""``DemoDataset``: demonstrations as flat per-step arrays with an episode index.

Step t holds the transition (s, a, r, s', terminated, truncated); episodes lie end to
end, in order, and every step but an episode's last has neither flag set. s' is the
observation the step reached, before any autoreset, so within an episode
``next_observations[t] == observations[t + 1]`` exactly: the dataset holds T + E
distinct observations, which is what the file and the Minari export store.

A dataset checks itself when it is made: whatever is built, loaded or appended is
consistent, or a ``DemoFormatError`` says what is not.
"""

from __future__ import annotations

import hashlib
import json
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qcsac.sim import ACTION_SIZE, OBSERVATION_SIZE, Outcome, recorded_benchmark, rules

_TRUNCATED_OUTCOME = Outcome.TIMEOUT.label


class DemoFormatError(ValueError):
    """A demonstration dataset or file is malformed; the message names what is wrong."""


@dataclass(frozen=True)
class Episode:
    """One finished episode as a driver produced it, ready to append to a dataset."""

    observations: NDArray[np.float32]
    """(L + 1, obs_size): s_0 … s_L, the last being the observation the episode ended in."""
    actions: NDArray[np.float32]
    """(L, 2) the actions applied, in [-1, 1]."""
    rewards: NDArray[np.float32]
    """(L,) the rewards received."""
    outcome: str
    """How it ended (``qcsac.sim.Outcome`` label); ``timeout`` is a truncation."""


@dataclass(frozen=True, eq=False)
class DemoDataset:
    """Demonstration transitions with episode boundaries, returns, outcomes and provenance."""

    observations: NDArray[np.float32]
    """(T, obs_size) s."""
    actions: NDArray[np.float32]
    """(T, 2) the actions applied, in [-1, 1] [pedal, steering-wheel rate]."""
    rewards: NDArray[np.float32]
    """(T,) r."""
    next_observations: NDArray[np.float32]
    """(T, obs_size) s', the observation the step reached (before any autoreset)."""
    terminated: NDArray[np.bool_]
    """(T,) the episode ended in success or failure at this step."""
    truncated: NDArray[np.bool_]
    """(T,) the episode ran out of time at this step."""
    episode_starts: NDArray[np.int64]
    """(E,) index of each episode's first step."""
    episode_lengths: NDArray[np.int64]
    """(E,) steps per episode."""
    episode_returns: NDArray[np.float64]
    """(E,) undiscounted sum of each episode's rewards."""
    episode_outcomes: NDArray[np.str_]
    """(E,) how each episode ended (``qcsac.sim.Outcome`` labels)."""
    settings: dict[str, Any] = field(default_factory=dict)
    """Everything that made the data: driver settings, seed, simulator config, versions."""

    def __post_init__(self) -> None:
        validate(self)

    @property
    def benchmark(self) -> str:
        """The benchmark version the episodes were recorded under (a set that names none is v2's)."""
        return recorded_benchmark(self.settings)

    @property
    def num_steps(self) -> int:
        """Number of transitions T."""
        return int(self.rewards.shape[0])

    @property
    def num_episodes(self) -> int:
        """Number of episodes E."""
        return int(self.episode_lengths.shape[0])

    @property
    def success_rate(self) -> float:
        """Fraction of episodes that ended in success (0 for an empty dataset)."""
        if self.num_episodes == 0:
            return 0.0
        return float(np.mean(self.episode_outcomes == Outcome.SUCCESS.label))

    @property
    def mean_return(self) -> float:
        """Mean episode return (0 for an empty dataset); SDDU's threshold."""
        return float(self.episode_returns.mean()) if self.num_episodes else 0.0

    def content_digest(self) -> str:
        """sha256 (hex) of the data itself: every array's dtype, shape and values, the
        outcomes and the settings. Equal datasets have equal digests whatever file they
        were read from (a ``.npz`` or a Minari export)."""
        h = hashlib.sha256()
        for name in (*_STEP_FIELDS, *_EPISODE_FIELDS):
            array = np.ascontiguousarray(getattr(self, name))
            h.update(f"{name}:{array.dtype.str}:{array.shape};".encode())
            h.update(array.tobytes())
        h.update(json.dumps([str(o) for o in self.episode_outcomes]).encode())
        h.update(json.dumps(self.settings, sort_keys=True).encode())
        return h.hexdigest()

    def outcome_counts(self) -> dict[str, int]:
        """Episodes per outcome name, every ending of the set's version listed (zeros included)."""
        counts = Counter(str(o) for o in self.episode_outcomes)
        return {name: counts.get(name, 0) for name in rules(self.benchmark).ending_labels}

    def summary(self) -> dict[str, Any]:
        """The summary ``qcsac.demos --json`` writes: episodes, steps, success_rate, outcomes (name -> count)."""
        return {
            "episodes": self.num_episodes,
            "steps": self.num_steps,
            "success_rate": self.success_rate,
            "outcomes": self.outcome_counts(),
        }

    def episode(self, index: int) -> Episode:
        """Episode ``index`` in the form ``append_episode`` takes."""
        start, length = int(self.episode_starts[index]), int(self.episode_lengths[index])
        steps = slice(start, start + length)
        observations = np.concatenate([self.observations[steps], self.next_observations[start + length - 1][None]])
        return Episode(observations, self.actions[steps], self.rewards[steps], str(self.episode_outcomes[index]))

    def append_episode(self, episode: Episode) -> DemoDataset:
        """A new dataset with ``episode`` after the existing ones (the settings are kept)."""
        return concat([self, from_episodes([episode], self.settings)], self.settings)

    @classmethod
    def empty(
        cls, settings: dict[str, Any], observation_size: int = OBSERVATION_SIZE, action_size: int = ACTION_SIZE
    ) -> DemoDataset:
        """A dataset with no episodes, for a recorder to append to."""
        return from_episodes([], settings, observation_size, action_size)


def from_episodes(
    episodes: list[Episode],
    settings: dict[str, Any],
    observation_size: int = OBSERVATION_SIZE,
    action_size: int = ACTION_SIZE,
) -> DemoDataset:
    """A dataset of ``episodes`` in order; sizes are used only when the list is empty."""
    if episodes:
        observation_size = episodes[0].observations.shape[-1]
        action_size = episodes[0].actions.shape[-1]
    for i, e in enumerate(episodes):
        steps = e.rewards.shape[0]
        if e.observations.shape[0] != steps + 1 or e.actions.shape[0] != steps:
            raise DemoFormatError(
                f"episode {i}: {e.observations.shape[0]} observations, {e.actions.shape[0]} actions and "
                f"{steps} rewards; an episode of L steps has L + 1 observations and L actions"
            )
    lengths = np.array([e.rewards.shape[0] for e in episodes], dtype=np.int64)
    ends = np.cumsum(lengths) - 1
    truncated_episode = np.array([e.outcome == _TRUNCATED_OUTCOME for e in episodes], dtype=bool)
    terminated = np.zeros(int(lengths.sum()), dtype=bool)
    truncated = np.zeros_like(terminated)
    terminated[ends] = ~truncated_episode
    truncated[ends] = truncated_episode

    def stacked(parts: list[NDArray[Any]], dtype: type, width: int | None) -> NDArray[Any]:
        shape = (0,) if width is None else (0, width)
        return np.concatenate(parts).astype(dtype, copy=False) if parts else np.zeros(shape, dtype=dtype)

    rewards = stacked([e.rewards for e in episodes], np.float32, None)
    return DemoDataset(
        observations=stacked([e.observations[:-1] for e in episodes], np.float32, observation_size),
        actions=stacked([e.actions for e in episodes], np.float32, action_size),
        rewards=rewards,
        next_observations=stacked([e.observations[1:] for e in episodes], np.float32, observation_size),
        terminated=terminated,
        truncated=truncated,
        episode_starts=(np.cumsum(lengths) - lengths).astype(np.int64),
        episode_lengths=lengths,
        episode_returns=_episode_sums(rewards, lengths),
        episode_outcomes=np.array([e.outcome for e in episodes], dtype=np.str_).reshape(-1),
        settings=settings,
    )


def concat(datasets: list[DemoDataset], settings: dict[str, Any] | None = None) -> DemoDataset:
    """The episodes of ``datasets`` end to end; ``settings`` defaults to the first one's. The
    episodes of two benchmark versions are never one set."""
    if not datasets:
        raise ValueError("concat needs at least one dataset")
    versions = sorted({d.benchmark for d in datasets} | ({recorded_benchmark(settings)} if settings else set()))
    if len(versions) > 1:
        raise ValueError(f"demonstrations of benchmarks {', '.join(versions)} are never one set")
    lengths = np.concatenate([d.episode_lengths for d in datasets])

    def joined(name: str) -> NDArray[Any]:
        return np.concatenate([getattr(d, name) for d in datasets])

    return DemoDataset(
        observations=joined("observations"),
        actions=joined("actions"),
        rewards=joined("rewards"),
        next_observations=joined("next_observations"),
        terminated=joined("terminated"),
        truncated=joined("truncated"),
        episode_starts=(np.cumsum(lengths) - lengths).astype(np.int64),
        episode_lengths=lengths,
        episode_returns=joined("episode_returns"),
        episode_outcomes=joined("episode_outcomes"),
        settings=datasets[0].settings if settings is None else settings,
    )


def _episode_sums(rewards: NDArray[np.float32], lengths: NDArray[np.int64]) -> NDArray[np.float64]:
    """Per-episode float64 sums of float32 rewards, summed in step order (so exactly reproducible)."""
    sums = np.zeros(lengths.shape[0], dtype=np.float64)
    start = 0
    for i, length in enumerate(lengths.tolist()):
        sums[i] = float(np.sum(rewards[start : start + length], dtype=np.float64))
        start += length
    return sums


_STEP_FIELDS: dict[str, tuple[np.dtype[Any], int]] = {
    "observations": (np.dtype(np.float32), 2),
    "actions": (np.dtype(np.float32), 2),
    "rewards": (np.dtype(np.float32), 1),
    "next_observations": (np.dtype(np.float32), 2),
    "terminated": (np.dtype(np.bool_), 1),
    "truncated": (np.dtype(np.bool_), 1),
}
_EPISODE_FIELDS: dict[str, tuple[np.dtype[Any], int]] = {
    "episode_starts": (np.dtype(np.int64), 1),
    "episode_lengths": (np.dtype(np.int64), 1),
    "episode_returns": (np.dtype(np.float64), 1),
}


def validate(data: DemoDataset) -> None:
    """Raises ``DemoFormatError`` naming the first inconsistency of ``data``."""
    _check_arrays(data)
    _check_episode_index(data)
    _check_transitions(data)
    if not isinstance(data.settings, dict):
        raise DemoFormatError(f"settings must be a dict, got {type(data.settings).__name__}")
    try:
        json.dumps(data.settings, allow_nan=False)
    except (TypeError, ValueError) as err:
        raise DemoFormatError(f"settings must be JSON-serialisable: {err}") from err


def _check_arrays(data: DemoDataset) -> None:
    def check(name: str, dtype: np.dtype[Any], ndim: int, rows: int | None) -> None:
        value = getattr(data, name)
        if not isinstance(value, np.ndarray):
            raise DemoFormatError(f"{name} must be a numpy array, got {type(value).__name__}")
        if value.dtype != dtype or value.ndim != ndim:
            raise DemoFormatError(f"{name} must be {ndim}-D {dtype}, got {value.ndim}-D {value.dtype}")
        if rows is not None and value.shape[0] != rows:
            raise DemoFormatError(f"{name} has {value.shape[0]} rows, expected {rows}")

    steps = data.rewards.shape[0] if isinstance(data.rewards, np.ndarray) and data.rewards.ndim == 1 else None
    for name, (dtype, ndim) in _STEP_FIELDS.items():
        check(name, dtype, ndim, steps)
    episodes = data.episode_lengths.shape[0] if isinstance(data.episode_lengths, np.ndarray) else None
    for name, (dtype, ndim) in _EPISODE_FIELDS.items():
        check(name, dtype, ndim, episodes)
    outcomes = data.episode_outcomes
    if not isinstance(outcomes, np.ndarray) or outcomes.dtype.kind != "U" or outcomes.ndim != 1:
        raise DemoFormatError("episode_outcomes must be a 1-D numpy str array")
    if outcomes.shape[0] != episodes:
        raise DemoFormatError(f"episode_outcomes has {outcomes.shape[0]} rows, expected {episodes}")
    obs_size = data.observations.shape[1]
    if obs_size < 8 or data.next_observations.shape[1] != obs_size:
        raise DemoFormatError(
            f"observations and next_observations must share a width of at least 8, got "
            f"{obs_size} and {data.next_observations.shape[1]}"
        )
    if data.actions.shape[1] != 2:
        raise DemoFormatError(f"actions must have 2 columns [pedal, steering-wheel rate], got {data.actions.shape[1]}")
    for name in ("observations", "next_observations", "actions", "rewards"):
        if not np.isfinite(getattr(data, name)).all():
            raise DemoFormatError(f"{name} holds NaN or inf")
    if data.num_steps and np.abs(data.actions).max() > 1.0:
        raise DemoFormatError("actions must lie in [-1, 1] (the actions applied, after clipping)")


def _check_episode_index(data: DemoDataset) -> None:
    lengths, starts = data.episode_lengths, data.episode_starts
    if (lengths <= 0).any():
        raise DemoFormatError(f"episode_lengths must be positive; episode {int(np.argmax(lengths <= 0))} is not")
    expected = np.cumsum(lengths) - lengths
    if not np.array_equal(starts, expected):
        bad = int(np.argmax(starts != expected))
        raise DemoFormatError(
            f"episode_starts must place episodes end to end: episode {bad} starts at {int(starts[bad])}, "
            f"expected {int(expected[bad])}"
        )
    if int(lengths.sum()) != data.num_steps:
        raise DemoFormatError(f"episode_lengths sum to {int(lengths.sum())}, but there are {data.num_steps} steps")
    try:
        endings = rules(data.benchmark).ending_labels
    except ValueError as err:
        raise DemoFormatError(f"settings: {err}") from None
    unknown = sorted(set(data.episode_outcomes.tolist()) - set(endings))
    if unknown:
        raise DemoFormatError(
            f"episode_outcomes holds outcomes {unknown} that benchmark {data.benchmark} has not; "
            f"expected any of {endings}"
        )


def _check_transitions(data: DemoDataset) -> None:
    ends = data.episode_starts + data.episode_lengths - 1
    last = np.zeros(data.num_steps, dtype=bool)
    last[ends] = True
    flagged = data.terminated | data.truncated
    if (flagged != last).any():
        step = int(np.argmax(flagged != last))
        raise DemoFormatError(f"step {step}: terminated or truncated must be set exactly on each episode's last step")
    if (data.terminated & data.truncated).any():
        raise DemoFormatError(
            f"step {int(np.argmax(data.terminated & data.truncated))} is both terminated and truncated"
        )
    timeout = data.episode_outcomes == _TRUNCATED_OUTCOME
    if (data.truncated[ends] != timeout).any():
        bad = int(np.argmax(data.truncated[ends] != timeout))
        raise DemoFormatError(
            f"episode {bad}: outcome {data.episode_outcomes[bad]!r} disagrees with its truncated flag"
        )
    inner = ~last[:-1]
    if data.num_steps and not np.array_equal(data.next_observations[:-1][inner], data.observations[1:][inner]):
        step = int(np.flatnonzero(inner & (data.next_observations[:-1] != data.observations[1:]).any(axis=1))[0])
        raise DemoFormatError(f"step {step}: next_observations differs from the next step's observations")
    sums = _episode_sums(data.rewards, data.episode_lengths)
    off = ~np.isclose(data.episode_returns, sums, rtol=1e-9, atol=1e-9)
    if off.any():
        bad = int(np.argmax(off))
        raise DemoFormatError(
            f"episode {bad}: episode_returns is {data.episode_returns[bad]}, its rewards sum to {sums[bad]}"
        )
