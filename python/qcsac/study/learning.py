"""How fast a run learned, from its own files: the episode of its first training success
(metrics.csv) and its mean held-out success over a window of training episodes
(eval.jsonl). The paper's story is about learning speed (demonstrations should bring the
first successes earlier and lift the early curve), so the experiments' predictions name
these two figures; ``python -m qcsac.study.compare --held-out FIRST LAST`` reports them
per arm beside the final test score."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from qcsac.run_folder import EVALS, METRICS_FILE, read_jsonl, read_metrics
from qcsac.sim import Outcome
from qcsac.study.stats import welch_interval


@dataclass(frozen=True)
class Learning:
    """One run's learning speed; None where its files cannot say (an SB3 model logs no metrics.csv)."""

    logged: bool
    """The run logged its training episodes (metrics.csv)."""
    first_success: int | None
    """The first training episode whose outcome was a success (None: none, or nothing logged)."""
    held_out: float | None
    """The mean of the held-out evaluations' success rates at episodes in the window (None: no evaluation there)."""


def first_success(folder: Path) -> int | None:
    """The episode of the run's first training success, from metrics.csv."""
    for row in read_metrics(folder / METRICS_FILE, quiet=True):
        if row.get("outcome") == Outcome.SUCCESS.label:
            return int(row["episode"])
    return None


def held_out(folder: Path, window: tuple[int, int]) -> float | None:
    """The mean held-out success over the evaluations at episodes ``window[0]``–``window[1]`` (both ends included)."""
    first, last = window
    evals = read_jsonl(folder / EVALS, quiet=True)
    rates = [float(r["success_rate"]) for r in evals if first <= int(r["episode"]) <= last]
    return float(np.mean(rates)) if rates else None


def learning(folder: Path, window: tuple[int, int]) -> Learning:
    """The run's :class:`Learning`."""
    return Learning((folder / METRICS_FILE).exists(), first_success(folder), held_out(folder, window))


def arm_learning(folders: tuple[Path, ...], window: tuple[int, int], control: list[float] | None) -> dict[str, Any]:
    """An arm's runs' learning speed, their mean held-out success over the window, and
    (given the control's per-run values) the difference from the control's mean with
    Welch's interval over runs (two or more runs with an evaluation in the window a side)."""
    runs = [learning(f, window) for f in folders]
    values = [r.held_out for r in runs if r.held_out is not None]
    row: dict[str, Any] = {
        "window": list(window),
        "logged_per_run": [r.logged for r in runs],
        "first_success_per_run": [r.first_success for r in runs],
        "held_out_per_run": [r.held_out for r in runs],
        "held_out_mean": float(np.mean(values)) if values else None,
    }
    if control is not None:
        enough = min(len(values), len(control)) >= 2
        row["held_out_difference"] = welch_interval(values, control) if enough else None
    return row


def _points(x: float | None, signed: bool = False) -> str:
    """A rate in points ("49.8"), or "–" where there is none."""
    return "–" if x is None or math.isnan(x) else f"{100 * x:{'+' if signed else ''}.1f}"


def _first_success(logged: bool, episode: int | None) -> str:
    return "–" if not logged else "none" if episode is None else str(episode)


def markdown(rows: list[dict[str, Any]]) -> str:
    """The learning-speed table of compare's rows (held-out success in %, its difference in points)."""
    first, last = rows[0]["learning"]["window"]
    window = f"held-out success, episodes {first:,}–{last:,}, per run"
    head = ["arm", "first training success (episode) per run", window, "mean",
            "Δ vs control, points [Welch 95% CI over runs]"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        speed = r["learning"]
        diff = speed.get("held_out_difference")
        if "held_out_difference" not in speed:
            versus = "(control)"
        elif diff is None:
            versus = "–"
        else:
            low, high = (_points(x, signed=True) for x in diff["ci95"])
            versus = f"{_points(diff['difference'], signed=True)} [{low}, {high}]"
        cells = [
            r["arm"],
            " ".join(_first_success(*run) for run in zip(speed["logged_per_run"], speed["first_success_per_run"])),
            " ".join("–" if x is None else f"{_points(x)}%" for x in speed["held_out_per_run"]),
            "–" if speed["held_out_mean"] is None else f"{_points(speed['held_out_mean'])}%",
            versus,
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
