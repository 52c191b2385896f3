"""The oracle's third label source: a committed policy's success where the search found nothing.

The bank and CEM label a scenario ``not found`` when their budget finds no way through: a
lower bound, never a proof. A learner that succeeds there proves the scenario avoidable.
Its actions, recorded as it drove in ``qcsac.evaluate``'s own batch, replay open-loop to
the same success bit for bit, so they are a label like the search's, with method
``policy`` and their provenance (the run, its policy's digest, the commit that recorded
them).

Such labels live in a file beside the search's labels (``…-seed{S}-n{N}.policies.json``,
in the cache folder or the package's), and looking labels up merges them in
(:func:`qcsac.oracle.labels.find_labels`): the search's own file and its cache stay what
the search found. ``python -m qcsac.study RUNS --policy-labels`` writes them from a study's
committed scores.
"""

from __future__ import annotations

import json
import subprocess
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from qcsac._io import file_digest, write_atomic
from qcsac.oracle.labels import (
    FORMAT,
    Label,
    Labels,
    fill_digests,
)
from qcsac.run_folder import POLICY, score_file_name
from qcsac.scoring import evaluation_batch, test_sim_seed
from qcsac.sim import Act, FirstEpisodes, Outcome, Policy, recorded_benchmark


def _commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def _driver(policy: Policy) -> Act:
    return lambda obs, _: policy(obs)


def policy_successes(
    labels: Labels,
    runs: Sequence[Path],
    load: Callable[[Path], Policy],
    episodes: int,
    seed: int,
    threads: int | None = None,
    *,
    benchmark: str,
    rescore: bool = False,
) -> list[Label]:
    """Labels of the scenarios that ``labels`` has as not found and a run's committed score
    has as a success: each run's policy (``load(run)``) is played on evaluate's whole batch,
    as it was scored, and its actions in those scenarios are kept; the first run that
    proves a scenario labels it. Every label is replayed open-loop before it is returned."""
    not_found = {label.episode for label in labels.labels if not label.avoidable}
    found: dict[int, Label] = {}
    commit = _commit()
    for path in runs:
        score_path = path / score_file_name(seed, episodes, benchmark if rescore else None)
        if not score_path.is_file() or not (path / POLICY).is_file():
            raise ValueError(f"{path}: no {score_path.name} and {POLICY} to take successes from")
        score = json.loads(score_path.read_text())
        if recorded_benchmark(score) != benchmark:
            raise ValueError(f"{score_path}: a score on benchmark {score.get('benchmark')}, not {benchmark}")
        digest = file_digest(path / POLICY)
        if score.get("policy_sha256") not in (None, digest):
            raise ValueError(f"{score_path}: a score of other weights than {path / POLICY}")
        wins = [
            k
            for k, outcome in enumerate(score["episode_outcomes"][:episodes])
            if outcome == Outcome.SUCCESS.label and k in not_found and k not in found
        ]
        if not wins:
            continue
        policy = load(path)
        sim, obs = evaluation_batch(episodes, test_sim_seed(seed), threads=threads, benchmark=benchmark)
        scenarios = sim.scenarios()
        played = FirstEpisodes(sim, obs, _driver(policy))
        actions = [step.actions for step in played]
        for k in wins:
            if played.outcome[k] != Outcome.SUCCESS:
                raise RuntimeError(f"{path}: test episode {k} does not succeed as its score says; re-score it")
            steps = int(played.steps[k])
            source = {"run": str(path), "policy_sha256": digest, "commit": commit}
            trace = np.stack([a[k] for a in actions[:steps]]).astype(np.float32)
            found[k] = Label(k, scenarios[k], True, "policy", trace, None, source)
    extra = sorted(found.values(), key=lambda label: label.episode)
    fill_digests(extra, None, threads, benchmark=benchmark)
    return extra


def save_policy_labels(path: Path, labels: Labels, extra: list[Label]) -> None:
    """Writes the policy labels for the scenarios of ``labels`` (their seed and simulator)."""
    body = {
        "format": FORMAT,
        "seed": labels.seed,
        "episodes": len(labels.labels),
        "config_digest": labels.config_digest,
        "labels": [label.to_dict() for label in extra],
    }
    write_atomic(path, json.dumps(body) + "\n")
