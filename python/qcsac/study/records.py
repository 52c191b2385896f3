"""One training run as a study sees it: its settings, held-out curve, cost and test score."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from qcsac._io import file_digest
from qcsac.run_folder import (
    CONFIG,
    EVALS,
    METRICS_FILE,
    POLICY,
    finished,
    read_json,
    read_jsonl,
    read_metrics,
    score_file_name,
)
from qcsac.scoring import TEST_EPISODES
from qcsac.sim import recorded_benchmark


@dataclass(frozen=True)
class CurvePoint:
    """A periodic held-out evaluation (eval.jsonl) and the training cost at it."""

    episode: int
    success_rate: float
    mean_return: float | None
    env_steps: int
    wall_s: float


@dataclass(frozen=True)
class TrainingEpisode:
    """One training episode's row of metrics.csv, as a study plots it."""

    episode: int
    episode_return: float
    demo_episodes: int


@dataclass(frozen=True)
class RunRecord:
    """A run folder: settings from config.json, curve from eval.jsonl, cost from
    metrics.csv, test score from test-eval.json (None until evaluated)."""

    path: Path
    settings: dict[str, Any]
    curve: list[CurvePoint]
    episodes: int
    env_steps: int
    wall_s: float
    test: dict[str, Any] | None
    training: list[TrainingEpisode] = field(default_factory=list)
    """Every training episode (return and SDDU's demonstration-set size), in order."""

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def seed(self) -> int:
        return int(self.settings["seed"])

    @property
    def benchmark(self) -> str:
        """The benchmark version the run trained on (a run made before versions were named is v2's)."""
        return str(self.settings["benchmark"])

    @property
    def finished(self) -> bool:
        """Trained its target episodes (a sweep may still raise the target): ``run_folder.finished``."""
        return finished(self.path, int(self.settings["episodes"]))


def _metrics(path: Path) -> tuple[dict[int, tuple[int, float]], list[TrainingEpisode]]:
    """Episode → (env steps, training wall seconds), and the training episodes, from
    metrics.csv. A run still training may have a last row half written: it is left out."""
    cost = {}
    training = []
    for r in read_metrics(path, quiet=True):
        try:
            episode = int(r["episode"])
            cost[episode] = (int(r["env_steps"]), float(r["wall_s"]))
            training.append(TrainingEpisode(episode, float(r["return"]), int(r["demo_episodes"])))
        except (KeyError, TypeError, ValueError):
            continue
    return cost, training


def policy_digest(path: Path) -> str | None:
    """sha256 of the run's policy.pt (None without one): a score is of these weights."""
    policy = path / POLICY
    return file_digest(policy) if policy.exists() else None


def load_run(
    path: Path, eval_seed: int = 0, eval_episodes: int = TEST_EPISODES, rescore: str | None = None
) -> RunRecord:
    """The record of the run folder ``path`` (it must hold config.json), with its test
    evaluation of (``eval_seed``, ``eval_episodes``) where one scored its current policy: on
    the run's own version, or its re-score on version ``rescore``."""
    config = read_json(path / CONFIG)
    settings = config.get("settings") if isinstance(config, dict) else None
    if not isinstance(settings, dict) or not {"seed", "episodes"} <= set(settings):
        raise ValueError(f"{path / CONFIG}: not a qcsac.train run (no settings with seed and episodes)")
    # Every run names its version, those made before versions (v2's) too: one view of the settings.
    settings = settings | {"benchmark": recorded_benchmark(settings)}
    cost, training = _metrics(path / METRICS_FILE)
    curve = []
    for row in read_jsonl(path / EVALS, quiet=True):
        try:
            episode = int(row["episode"])
        except (KeyError, TypeError, ValueError):
            continue
        if episode not in cost:
            continue  # its metrics row is not flushed yet
        steps, wall = cost[episode]
        curve.append(CurvePoint(episode, float(row["success_rate"]), row.get("mean_return"), steps, wall))
    last = max(cost) if cost else 0
    steps, wall = cost.get(last, (0, 0.0))
    test_path = path / score_file_name(eval_seed, eval_episodes, rescore)
    test = read_json(test_path) if test_path.exists() else None
    expected = rescore or settings["benchmark"]
    if test is not None and recorded_benchmark(test) != expected:
        raise ValueError(f"{test_path}: a score on benchmark {recorded_benchmark(test)}, not the {expected} it must be")
    if test is not None and (test.get("run_episodes") != last or test.get("policy_sha256") != policy_digest(path)):
        test = None  # scored before the run trained on, or before it was trained again
    return RunRecord(path, settings, curve, last, steps, wall, test, training)


def load_runs(
    root: Path, eval_seed: int = 0, eval_episodes: int = TEST_EPISODES, rescore: str | None = None
) -> list[RunRecord]:
    """Every run folder directly under ``root`` (or ``root`` itself if it is one), by
    name (see :func:`load_run`)."""
    if not root.is_dir():
        raise ValueError(f"{root} is not a folder")
    if (root / CONFIG).exists():
        return [load_run(root, eval_seed, eval_episodes, rescore)]
    folders = [p for p in sorted(root.iterdir()) if (p / CONFIG).exists()]
    runs = [load_run(p, eval_seed, eval_episodes, rescore) for p in folders]
    if not runs:
        raise ValueError(f"{root} holds no run folders (no */config.json)")
    return runs
