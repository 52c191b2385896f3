"""Q-Network from Demonstration (QNfD), Algorithm 1 lines 17–19: the critics learn from
the union B = B_RL ∪ B_BC of a replay batch and a demonstration batch.
"""

from __future__ import annotations

from qcsac.learn.transitions import Batch


def critic_batch(rl: Batch, demo: Batch | None, enabled: bool) -> Batch:
    """B_RL ∪ B_BC when QNfD is on (and a demonstration batch exists), else B_RL."""
    if enabled and demo is not None:
        return rl.cat(demo)
    return rl
