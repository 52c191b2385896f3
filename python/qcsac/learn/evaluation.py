"""Evaluation as in the paper's Table I: N random test scenarios, deterministic actions,
success rate and the count of each failure outcome.

Scenario seeds are disjoint from training's by construction: the simulator's env
streams hash (seed, env index), and evaluation seeds live in their own range
(:data:`EVAL_SEED_BASE` + S for ``qcsac.evaluate``, :data:`HELD_OUT_SEED_BASE` + S for
the periodic held-out evaluation during training) while training uses S itself.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from qcsac.sim import BatchSim, Outcome

EVAL_SEED_BASE = 1 << 62
HELD_OUT_SEED_BASE = 1 << 61
MAX_PARALLEL = 500

Policy = Callable[[np.ndarray], np.ndarray]


def run_episodes(policy: Policy, episodes: int, sim_seed: int, config: dict[str, Any] | None = None) -> list[Outcome]:
    """The outcome of the first episode of envs 0 … episodes − 1 of ``sim_seed``."""
    outcomes: list[Outcome] = []
    for start in range(0, episodes, MAX_PARALLEL):
        n = min(MAX_PARALLEL, episodes - start)
        # Env i's scenarios depend only on (seed, i): chunking keeps episode k the same.
        sim = BatchSim(n, seed=sim_seed + start, config=config)
        obs = sim.reset()
        result = np.zeros(n, dtype=np.int8)
        while (result == 0).any():
            obs, _, _, _, info = sim.step(np.asarray(policy(obs), dtype=np.float32))
            ended = (info["outcome"] != 0) & (result == 0)
            result[ended] = info["outcome"][ended]
        outcomes.extend(Outcome(int(o)) for o in result)
    return outcomes


def summarize(outcomes: list[Outcome]) -> dict[str, Any]:
    """SPEC §9's evaluation summary: episodes, success, fail, success_rate, outcomes."""
    counts = {o.label: 0 for o in Outcome if o is not Outcome.RUNNING}
    for o in outcomes:
        counts[o.label] += 1
    success = counts["success"]
    return {
        "episodes": len(outcomes),
        "success": success,
        "fail": len(outcomes) - success,
        "success_rate": success / len(outcomes) if outcomes else 0.0,
        "outcomes": counts,
    }


def evaluate(policy: Policy, episodes: int, seed: int, config: dict[str, Any] | None = None) -> dict[str, Any]:
    """The Table I row of ``policy`` on ``episodes`` test scenarios of evaluation seed ``seed``."""
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    return summarize(run_episodes(policy, episodes, EVAL_SEED_BASE + seed, config))
