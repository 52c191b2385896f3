"""Interval estimates for success rates."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from qcsac.extras import require

# Two-sided 95%: the standard normal's 97.5% quantile.
Z95 = 1.959963984540054


def wilson_interval(successes: int, trials: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (Wilson 1927): unlike the normal
    approximation it stays inside [0, 1] and is not empty at 0 or ``trials`` successes,
    which a benchmark scored on a few hundred scenarios meets all the time."""
    if trials < 1:
        raise ValueError(f"trials must be at least 1, got {trials}")
    if not 0 <= successes <= trials:
        raise ValueError(f"successes must be in [0, {trials}], got {successes}")
    p = successes / trials
    z2 = z * z
    centre = (p + z2 / (2 * trials)) / (1 + z2 / trials)
    half = z / (1 + z2 / trials) * math.sqrt(p * (1 - p) / trials + z2 / (4 * trials * trials))
    # At 0 or `trials` successes the bound at the edge is exactly 0 or 1 (rounding would miss it).
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == trials else min(1.0, centre + half)
    return lo, hi


def interval_estimates(
    scores: dict[str, np.ndarray] | dict[str, tuple[np.ndarray, np.ndarray]], func: Any, reps: int = 2000, seed: int = 0
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """rliable's point and stratified-bootstrap 95% interval estimates of ``func`` over runs
    (``scores[name]``: (runs, tasks), or a pair of them for a two-sample ``func``), the same
    every time for the same ``seed``.

    rliable's ``StratifiedBootstrap`` draws its resamples from numpy's global generator
    and ignores the ``random_state`` it is given (rliable 1.x, ``update_indices``), so the
    global generator is seeded here for the call and restored after it."""
    library = require("rliable.library", "study", "the interval over runs")
    saved = np.random.get_state()  # noqa: NPY002 - rliable reads the legacy global generator
    np.random.seed(seed)  # noqa: NPY002
    try:
        with warnings.catch_warnings():
            # rliable hands arch a RandomState, which arch has deprecated.
            warnings.filterwarnings("ignore", category=FutureWarning, module="arch")
            point, interval = library.get_interval_estimates(
                scores, func, reps=reps, random_state=np.random.RandomState(seed)
            )
    finally:
        np.random.set_state(saved)  # noqa: NPY002
    return point, interval


def iqm_interval(scores: list[float], reps: int = 2000, seed: int = 0) -> dict[str, Any]:
    """The interquartile mean of per-run scores with rliable's percentile-bootstrap 95%
    interval over runs (Agarwal et al. 2021, "Deep RL at the edge of the statistical
    precipice"): the estimate that carries the seed-to-seed variance a pooled count
    leaves out. Seeded, so a study reports the same interval every time."""
    if len(scores) < 4:
        raise ValueError(f"an interval over runs needs at least 4 runs, got {len(scores)}")
    rl_metrics = require("rliable.metrics", "study", "the interval over runs")
    table = {"runs": np.asarray(scores, dtype=np.float64).reshape(-1, 1)}
    point, ci = interval_estimates(table, lambda x: np.array([rl_metrics.aggregate_iqm(x)]), reps, seed)
    return {
        "iqm": float(point["runs"][0]),
        "ci95": [float(ci["runs"][0, 0]), float(ci["runs"][1, 0])],
        "runs": len(scores),
    }


def improvement_probability(x: list[float], y: list[float], reps: int = 2000, seed: int = 0) -> dict[str, Any]:
    """rliable's probability of improvement P(X > Y): the chance that a random run of X
    scores above a random run of Y (ties count a half; the Mann-Whitney U over all
    pairs), with its independent stratified-bootstrap 95% interval over both sets of
    runs (Agarwal et al. 2021). Seeded, so a study reports the same interval every time."""
    if min(len(x), len(y)) < 4:
        raise ValueError(f"a probability of improvement needs at least 4 runs each, got {len(x)} and {len(y)}")
    rl_metrics = require("rliable.metrics", "study", "the probability of improvement")
    pair = {"pair": (np.asarray(x, dtype=np.float64).reshape(-1, 1), np.asarray(y, dtype=np.float64).reshape(-1, 1))}
    point, ci = interval_estimates(pair, rl_metrics.probability_of_improvement, reps, seed)
    return {
        "probability": float(point["pair"]),
        "ci95": [float(v) for v in np.ravel(ci["pair"])],
        "runs": [len(x), len(y)],
    }
