"""Evaluation as in the paper's Table I: N random test scenarios, deterministic actions,
success rate and the count of each failure outcome.

Seeding. The simulator's env streams hash (seed, env index). Test episode k of
evaluation seed S is the first episode of env k's stream of simulator seed
:data:`EVAL_SEED_BASE` + S (:data:`HELD_OUT_SEED_BASE` + S for the periodic held-out
evaluation during training; training uses S itself), all in one batch: episode k is
the same for any episode count, and no two (S, k) share a stream, so evaluations of
different seeds never overlap. :func:`evaluation_scenarios` lists them, which is how the
avoidability oracle (``qcsac.oracle``) labels exactly the scenarios evaluated.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qcsac.sim import BatchSim, Outcome

EVAL_SEED_BASE = 1 << 62
HELD_OUT_SEED_BASE = 1 << 61

Policy = Callable[[np.ndarray], np.ndarray]


def evaluation_batch(
    episodes: int, sim_seed: int, config: dict[str, Any] | None = None, threads: int | None = None
) -> tuple[BatchSim, NDArray[np.float32]]:
    """A batch whose env k is about to play test episode k of ``sim_seed``, and its observations
    (``threads``: the simulator's, None for all cores; results do not depend on it)."""
    sim = BatchSim(episodes, seed=sim_seed, config=config, threads=threads)
    return sim, sim.reset(seed=sim_seed)


def evaluation_scenarios(
    episodes: int, seed: int, config: dict[str, Any] | None = None, threads: int | None = None
) -> list[dict[str, Any]]:
    """The scenarios of ``qcsac.evaluate``'s test episodes 0 … episodes − 1 of seed ``seed``."""
    return evaluation_batch(episodes, EVAL_SEED_BASE + seed, config, threads)[0].scenarios()


def play_episodes(
    policy: Policy, episodes: int, sim_seed: int, config: dict[str, Any] | None = None, threads: int | None = None
) -> tuple[list[Outcome], NDArray[np.float64]]:
    """The outcome and the undiscounted return of the first episode of envs 0 … episodes − 1
    of ``sim_seed``."""
    sim, obs = evaluation_batch(episodes, sim_seed, config, threads)
    result = np.zeros(episodes, dtype=np.int8)
    returns = np.zeros(episodes, dtype=np.float64)
    while (result == 0).any():
        obs, reward, _, _, info = sim.step(np.asarray(policy(obs), dtype=np.float32))
        running = result == 0
        returns[running] += reward[running]
        ended = (info["outcome"] != 0) & running
        result[ended] = info["outcome"][ended]
    return [Outcome(int(o)) for o in result], returns


def summarize(outcomes: list[Outcome], returns: NDArray[np.float64] | None = None) -> dict[str, Any]:
    """The evaluation summary (docs/benchmark.md, interfaces): episodes, success, fail, success_rate,
    outcomes, and mean_return where the returns are given."""
    counts = {o.label: 0 for o in Outcome if o is not Outcome.RUNNING}
    for o in outcomes:
        counts[o.label] += 1
    success = counts["success"]
    summary: dict[str, Any] = {
        "episodes": len(outcomes),
        "success": success,
        "fail": len(outcomes) - success,
        "success_rate": success / len(outcomes) if outcomes else 0.0,
        "outcomes": counts,
    }
    if returns is not None:
        summary["mean_return"] = float(np.mean(returns)) if len(returns) else 0.0
    return summary


def evaluate(policy: Policy, episodes: int, seed: int, config: dict[str, Any] | None = None) -> dict[str, Any]:
    """The Table I row of ``policy`` on ``episodes`` test scenarios of evaluation seed ``seed``."""
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    return summarize(*play_episodes(policy, episodes, EVAL_SEED_BASE + seed, config))


def split_by_avoidability(outcomes: list[Outcome], avoidable: NDArray[np.bool_]) -> dict[str, Any]:
    """The oracle's view of an evaluation: success among the avoidable scenarios, and each
    failure outcome split into avoidable (the policy's fault) and not found (perhaps no one's).

    ``avoidable[k]`` is the oracle's label of test episode k.
    """
    if len(avoidable) != len(outcomes):
        raise ValueError(f"{len(avoidable)} oracle labels for {len(outcomes)} episodes")
    success = np.array([o is Outcome.SUCCESS for o in outcomes])
    n_avoidable = int(avoidable.sum())
    failures = {
        o.label: {
            "avoidable": int(sum(x is o and a for x, a in zip(outcomes, avoidable))),
            "not_found": int(sum(x is o and not a for x, a in zip(outcomes, avoidable))),
        }
        for o in Outcome
        if o not in (Outcome.RUNNING, Outcome.SUCCESS)
    }
    return {
        "avoidable": n_avoidable,
        "avoidable_fraction": n_avoidable / len(outcomes) if outcomes else 0.0,
        "success_on_avoidable": int((success & avoidable).sum()),
        "success_on_not_found": int((success & ~avoidable).sum()),
        "success_among_avoidable": float((success & avoidable).sum() / n_avoidable) if n_avoidable else 0.0,
        "failures": failures,
    }
