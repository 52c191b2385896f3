"""One training run as a study sees it: its settings, held-out curve, cost and test score."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any


def score_file_name(eval_seed: int, episodes: int) -> str:
    """The file in a run folder holding qcsac.study --evaluate's test evaluation
    (qcsac.evaluate's JSON plus ``run_episodes``, the episodes trained when scored)."""
    return f"test-eval-s{eval_seed}-n{episodes}.json"


@dataclass(frozen=True)
class CurvePoint:
    """A periodic held-out evaluation (eval.jsonl) and the training cost at it."""

    episode: int
    success_rate: float
    mean_return: float | None
    env_steps: int
    wall_s: float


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

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def seed(self) -> int:
        return int(self.settings["seed"])

    @property
    def finished(self) -> bool:
        """Trained its target episodes (a sweep may still raise the target)."""
        return self.episodes >= int(self.settings["episodes"])


def _metrics(path: Path) -> dict[int, tuple[int, float]]:
    """Episode → (env steps, training wall seconds) from metrics.csv."""
    if not path.exists():
        return {}
    with path.open(newline="") as f:
        return {int(r["episode"]): (int(r["env_steps"]), float(r["wall_s"])) for r in csv.DictReader(f)}


def load_run(path: Path, eval_seed: int = 0, eval_episodes: int = 500) -> RunRecord:
    """The record of the run folder ``path`` (it must hold config.json), with its test
    evaluation of (``eval_seed``, ``eval_episodes``) where one scored its last policy."""
    config = json.loads((path / "config.json").read_text())
    cost = _metrics(path / "metrics.csv")
    curve = []
    evals = path / "eval.jsonl"
    for line in evals.read_text().splitlines() if evals.exists() else []:
        row = json.loads(line)
        steps, wall = cost.get(int(row["episode"]), (0, 0.0))
        curve.append(CurvePoint(int(row["episode"]), float(row["success_rate"]), row.get("mean_return"), steps, wall))
    last = max(cost) if cost else 0
    steps, wall = cost.get(last, (0, 0.0))
    test_path = path / score_file_name(eval_seed, eval_episodes)
    test = json.loads(test_path.read_text()) if test_path.exists() else None
    if test is not None and test.get("run_episodes") != last:
        test = None  # the run trained on after it was scored
    return RunRecord(path, config["settings"], curve, last, steps, wall, test)


def load_runs(root: Path, eval_seed: int = 0, eval_episodes: int = 500) -> list[RunRecord]:
    """Every run folder directly under ``root`` (or ``root`` itself if it is one), by
    name (see :func:`load_run`)."""
    if not root.is_dir():
        raise ValueError(f"{root} is not a folder")
    if (root / "config.json").exists():
        return [load_run(root, eval_seed, eval_episodes)]
    runs = [load_run(p, eval_seed, eval_episodes) for p in sorted(root.iterdir()) if (p / "config.json").exists()]
    if not runs:
        raise ValueError(f"{root} holds no run folders (no */config.json)")
    return runs
