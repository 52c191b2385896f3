"""Selective Demonstration Data Update (SDDU), Algorithm 1 lines 10–13.

At the end of each training episode: if its return r_epi beats the demonstration set's
mean episode return r̄_epi, the episode joins the set and
r̄_epi ← (r̄_epi·(|D| − 1) + r_epi) / |D|, with |D| the count of episodes admitted so far
— the running form of eq. (r̄_epi = mean of the set's episode returns). The set's memory
cap (:class:`DemoSet`) may evict old appended episodes; r̄_epi and |D| still count them,
so the rule does not depend on how much memory the run was given.
"""

from __future__ import annotations

import numpy as np

from qcsac.learn.transitions import DemoSet


def initial_mean_return(episode_returns: np.ndarray) -> float:
    """r̄_epi of a demonstration set: the mean of its episodes' returns."""
    if len(episode_returns) == 0:
        raise ValueError("a demonstration set needs at least one episode")
    return float(np.mean(episode_returns))


def offer_episode(
    demo_set: DemoSet,
    obs: np.ndarray,
    action: np.ndarray,
    reward: np.ndarray,
    next_obs: np.ndarray,
    done: np.ndarray,
) -> bool:
    """Applies the SDDU rule to one finished episode; True when it was appended."""
    episode_return = float(np.sum(reward, dtype=np.float64))
    if episode_return <= demo_set.mean_return:
        return False
    demo_set.append_episode(obs, action, reward, next_obs, done)
    size = demo_set.admitted_episodes
    demo_set.mean_return = (demo_set.mean_return * (size - 1) + episode_return) / size
    return True
