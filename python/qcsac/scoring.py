"""The benchmark's scoring rules, torch-free: which scenarios a score is on, how an episode
is played and counted, and the oracle's split (docs/benchmark.md, evaluation and the
protocol). ``qcsac.evaluate`` and ``qcsac.study`` score through :func:`score`; training's
held-out evaluation and the oracle use the same scenario functions.

Evaluation as in the paper's Table I: N random test scenarios, deterministic actions,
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

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from qcsac._io import file_digest
from qcsac._version import __version__
from qcsac.run_folder import policy_path
from qcsac.sim import (
    DEFAULT_BENCHMARK,
    BatchSim,
    FirstEpisodes,
    Outcome,
    Policy,
    check_benchmark,
    config_digest,
    full_config,
    rules,
)

EVAL_SEED_BASE = 1 << 62
HELD_OUT_SEED_BASE = 1 << 61
TEST_EPISODES = 500
"""The paper's test set: how many test episodes a score is on unless told otherwise (Table I)."""


def test_sim_seed(eval_seed: int) -> int:
    """The simulator seed of evaluation seed S's test scenarios (the one place S becomes a simulator seed)."""
    return EVAL_SEED_BASE + eval_seed


def held_out_sim_seed(seed: int) -> int:
    """The simulator seed of training seed S's held-out scenarios."""
    return HELD_OUT_SEED_BASE + seed


def evaluation_batch(
    episodes: int,
    sim_seed: int,
    config: dict[str, Any] | None = None,
    threads: int | None = None,
    *,
    benchmark: str,
) -> tuple[BatchSim, NDArray[np.float32]]:
    """A batch of version ``benchmark`` whose env k is about to play test episode k of ``sim_seed``,
    and its observations (``threads``: the simulator's, None for all cores; results do not
    depend on it). The scenarios are the same under every version."""
    sim = BatchSim(episodes, seed=sim_seed, config=config, threads=threads, benchmark=benchmark)
    return sim, sim.reset(seed=sim_seed)


def evaluation_scenarios(
    episodes: int, seed: int, config: dict[str, Any] | None = None, threads: int | None = None
) -> list[dict[str, Any]]:
    """The scenarios of ``qcsac.evaluate``'s test episodes 0 … episodes − 1 of seed ``seed`` (the
    same under every version)."""
    return evaluation_batch(episodes, test_sim_seed(seed), config, threads, benchmark=DEFAULT_BENCHMARK)[0].scenarios()


def play_episodes(
    policy: Policy,
    episodes: int,
    sim_seed: int,
    config: dict[str, Any] | None = None,
    threads: int | None = None,
    *,
    benchmark: str,
) -> tuple[list[Outcome], NDArray[np.float64]]:
    """The outcome and the undiscounted return of the first episode of envs 0 … episodes − 1
    of ``sim_seed``, under version ``benchmark``'s rules."""
    batch = evaluation_batch(episodes, sim_seed, config, threads, benchmark=benchmark)
    played = FirstEpisodes(*batch, lambda obs, _: policy(obs)).play()
    return [Outcome(int(o)) for o in played.outcome], played.returns


def summarize(outcomes: list[Outcome], returns: NDArray[np.float64] | None = None, *, benchmark: str) -> dict[str, Any]:
    """The evaluation summary (docs/benchmark.md, interfaces): episodes, success, fail, success_rate,
    outcomes (every ending of version ``benchmark``), and mean_return where the returns are given."""
    counts = dict.fromkeys(rules(benchmark).ending_labels, 0)
    for o in outcomes:
        counts[o.label] += 1
    success = counts[Outcome.SUCCESS.label]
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


def split_by_avoidability(outcomes: list[Outcome], avoidable: NDArray[np.bool_], *, benchmark: str) -> dict[str, Any]:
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
        for o in rules(benchmark).failures
    }
    return {
        "avoidable": n_avoidable,
        "avoidable_fraction": n_avoidable / len(outcomes) if outcomes else 0.0,
        "success_on_avoidable": int((success & avoidable).sum()),
        "success_on_not_found": int((success & ~avoidable).sum()),
        "success_among_avoidable": float((success & avoidable).sum() / n_avoidable) if n_avoidable else 0.0,
        "failures": failures,
    }


def score(
    policy: Policy,
    checkpoint: Path,
    episodes: int = TEST_EPISODES,
    seed: int = 0,
    config: dict[str, Any] | None = None,
    threads: int | None = None,
    labels: tuple[Any, Path] | None = None,
    *,
    benchmark: str,
) -> tuple[dict[str, Any], list[Outcome]]:
    """The score of ``policy`` (loaded from ``checkpoint``: ``qcsac.load_policy``) on the
    test scenarios of evaluation seed ``seed`` under version ``benchmark``, as
    ``qcsac.evaluate`` writes it: what the
    score is of (benchmark, scenarios, simulator and policy digests), Table I's counts,
    per-episode outcomes and returns, and the oracle's split where ``labels`` (the oracle's
    labels of these scenarios and their file, ``qcsac.oracle.labels.labels_for``) are
    given. Returns the summary and the outcomes."""
    summary = provenance(checkpoint, episodes, seed, config, benchmark=benchmark)
    outcomes, returns = play_episodes(policy, episodes, test_sim_seed(seed), config, threads, benchmark=benchmark)
    summary |= summarize(outcomes, returns, benchmark=benchmark)
    # Per-episode outcomes and returns, so runs on the same scenarios can be compared pair by pair.
    summary["episode_outcomes"] = [x.label for x in outcomes]
    summary["episode_returns"] = [round(float(r), 4) for r in returns]
    if labels is not None:
        summary["oracle"] = oracle_split(outcomes, labels, benchmark=benchmark)
    return summary, outcomes


def oracle_split(outcomes: list[Outcome], labels: tuple[Any, Path], *, benchmark: str) -> dict[str, Any]:
    """A score's ``oracle`` section: :func:`split_by_avoidability` under ``labels`` (the
    oracle's labels and their file), with the file, the search's budget and any policy-label
    files merged in (``qcsac.oracle.policy_labels``)."""
    found, labels_path = labels
    split = split_by_avoidability(outcomes, found.avoidable, benchmark=benchmark)
    split |= {"labels": str(labels_path), "labels_budget": found.budget}
    if found.merged:
        split["policy_labels"] = found.merged
    return split


def provenance(
    checkpoint: Path, episodes: int, seed: int, config: dict[str, Any] | None, *, benchmark: str
) -> dict[str, Any]:
    """What makes a score comparable with another: the benchmark version, the scenarios
    (evaluation seed, count, and the settings that draw them), the simulator's digest,
    and the policy's file and digest."""
    full = full_config(config)
    return {
        "benchmark": check_benchmark(benchmark),
        "qcsac_version": __version__,
        "eval_seed": seed,
        "sim_seed": test_sim_seed(seed),
        "episodes": episodes,
        "actions": "deterministic",
        "config_digest": config_digest(full, benchmark=benchmark),
        "config_overrides": config or {},
        "scenario_settings": {"road": full["road"], "scenario": full["scenario"]},
        "policy": str(checkpoint),
        "policy_sha256": file_digest(policy_path(Path(checkpoint))),
    }
