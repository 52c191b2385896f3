"""The demonstration set D stays bounded: SDDU's appended episodes are a FIFO capped at
``demo_capacity`` transitions that never evicts the loaded demonstrations; storage grows
in place a half at a time; a checkpoint stores it compactly and reloads it exactly."""

from __future__ import annotations

import itertools

import numpy as np
import torch

from qcsac.learn.sddu import offer_episode
from qcsac.learn.transitions import Batch, DemoSet, ReplayBuffer, compact_rows, expand_rows

OBS = 3


def episode(tag: float, length: int) -> tuple[np.ndarray, ...]:
    """An episode whose every observation holds ``tag`` (s' = the next s; the last s' differs)."""
    obs = np.full((length, OBS), tag, dtype=np.float32)
    obs[:, 1] = np.arange(length)
    next_obs = np.roll(obs, -1, axis=0)
    next_obs[-1] = -1.0
    return obs, np.zeros((length, 2)), np.full(length, tag), next_obs, np.zeros(length)


def originals(rows: int = 10) -> Batch:
    obs, action, reward, next_obs, done = (torch.as_tensor(a, dtype=torch.float32) for a in episode(-5.0, rows))
    return Batch(obs, action, reward, next_obs, done)


def held_tags(demo: DemoSet) -> list[float]:
    tags = demo.batch(demo._slots(torch.arange(demo.size))).obs[:, 0].tolist()
    return [t for i, t in enumerate(tags) if i == 0 or t != tags[i - 1]]


def test_appended_episodes_are_a_fifo_under_the_cap_and_originals_stay() -> None:
    demo = DemoSet(OBS, 2, appended_capacity=25)
    demo.load_originals(originals(), episodes=1)
    for tag in range(1, 8):
        assert demo.append_episode(*episode(float(tag), 7))
        assert demo.size - demo.original_rows <= 25
    # 3 episodes of 7 fit under 25; the originals (−5) are never evicted.
    assert held_tags(demo) == [-5.0, 5.0, 6.0, 7.0]
    assert demo.episodes == 4 and demo.admitted_episodes == 8 and demo.size == 10 + 21
    assert not demo.append_episode(*episode(9.0, 26)), "longer than the cap: not stored"
    assert held_tags(demo) == [-5.0, 5.0, 6.0, 7.0]


def test_sddu_running_mean_counts_every_admitted_episode() -> None:
    demo = DemoSet(OBS, 2, appended_capacity=10)
    demo.load_originals(originals(2), episodes=1)
    demo.mean_return = -10.0
    returns = [-10.0]
    for tag in (1.0, 2.0, 3.0):  # each a 5-step episode of return 5·tag, evicting the one before last
        assert offer_episode(demo, *episode(tag, 5))
        returns.append(5 * tag)
        assert demo.mean_return == np.mean(returns)


def test_storage_grows_in_place_by_halves_up_to_the_cap() -> None:
    demo = DemoSet(OBS, 2, appended_capacity=100_000)
    demo.load_originals(originals(), episodes=1)
    capacities = [demo.capacity]
    for tag in range(2000):
        demo.append_episode(*episode(float(tag), 30))
        if demo.capacity != capacities[-1]:
            capacities.append(demo.capacity)
    assert demo.capacity - demo.original_rows <= 100_000
    assert len(capacities) < 12, "amortised: a handful of resizes, not one per episode"
    ring = [c - demo.original_rows for c in capacities]
    assert all(b <= max(a + a // 2, 30) or b == 100_000 for a, b in itertools.pairwise(ring))


def test_checkpoint_is_compact_and_reloads_the_same_samples() -> None:
    demo = DemoSet(OBS, 2, appended_capacity=40)
    demo.load_originals(originals(), episodes=1)
    for tag in range(1, 12):  # wraps the ring several times
        demo.append_episode(*episode(float(tag), 9))
    state = demo.state_dict()
    assert state["next_obs"].shape[0] == demo.episodes, "s' stored once per episode end only"
    again = DemoSet(OBS, 2, appended_capacity=40)
    again.load_state_dict(state)
    a = demo.sample(500, torch.Generator().manual_seed(4))
    b = again.sample(500, torch.Generator().manual_seed(4))
    assert all(torch.equal(x, y) for x, y in zip(a.fields(), b.fields()))
    assert all(torch.equal(x, y) for x, y in zip(expand_rows(state).fields(), expand_rows(again.state_dict()).fields()))


def test_replay_rows_compact_with_the_env_stride() -> None:
    buffer = ReplayBuffer(50, OBS, 2)
    for t in range(40):  # two envs interleaved, each s' the same env's next s
        obs = np.array([[0.0, t, 0.0], [1.0, t, 0.0]], dtype=np.float32)
        buffer.add(obs, np.zeros((2, 2)), np.zeros(2), obs + np.array([0.0, 1.0, 0.0], np.float32), np.zeros(2))
    state = buffer.state_dict()
    assert state["stride"] == 2 and state["next_obs"].shape[0] == 2  # the last step of each env only
    rows = buffer.batch(buffer._slots(torch.arange(buffer.size)))
    assert all(torch.equal(x, y) for x, y in zip(expand_rows(compact_rows(rows, 2)).fields(), rows.fields()))
