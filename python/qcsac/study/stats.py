"""Interval estimates for success rates."""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from qcsac.extras import require

# Two-sided 95%: the standard normal's 97.5% quantile.
Z95 = 1.959963984540054
MIN_RUNS = 3
"""Runs a side for an interval over runs or a probability of improvement: the paper's
ablations have three seeds. Three runs give wide intervals; they are reported as such."""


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
    if len(scores) < MIN_RUNS:
        raise ValueError(f"an interval over runs needs at least {MIN_RUNS} runs, got {len(scores)}")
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
    if min(len(x), len(y)) < MIN_RUNS:
        raise ValueError(f"a probability of improvement needs at least {MIN_RUNS} runs each, got {len(x)} and {len(y)}")
    rl_metrics = require("rliable.metrics", "study", "the probability of improvement")
    pair = {"pair": (np.asarray(x, dtype=np.float64).reshape(-1, 1), np.asarray(y, dtype=np.float64).reshape(-1, 1))}
    point, ci = interval_estimates(pair, rl_metrics.probability_of_improvement, reps, seed)
    return {
        "probability": float(point["pair"]),
        "ci95": [float(v) for v in np.ravel(ci["pair"])],
        "runs": [len(x), len(y)],
    }


def sign_test(wins: int, losses: int) -> float:
    """Two-sided exact sign test: the chance, were either side equally likely to win each
    untied pair, of a split at least this uneven (ties dropped). With one run a side and
    the pairs being scenarios, this is McNemar's exact test."""
    n = wins + losses
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(min(wins, losses) + 1)) / float(2**n)
    return min(1.0, 2 * tail)


def paired_over_scenarios(a: np.ndarray, b: np.ndarray, reps: int = 10_000, seed: int = 0) -> dict[str, Any]:
    """Configuration A against B on the same test scenarios. ``a[i, s]`` is 1 where A's run i
    succeeds in scenario s (``b`` likewise; the run counts may differ).

    Per scenario, d_s = A's success fraction over its runs − B's; their mean is the
    difference of the mean success rates. Reported: that difference with a paired
    bootstrap 95% interval over scenarios (seeded), the scenarios A does better in (wins)
    and worse in (losses), and the exact sign test over them. The scenario is the unit, so this asks whether
    these runs differ on this test set, with the power of 500 pairs; it does not carry the
    seed-to-seed variance, which the intervals over runs do."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1] or a.shape[1] == 0:
        raise ValueError(
            f"paired scores need (runs, scenarios) arrays over the same scenarios, got {a.shape}, {b.shape}"
        )
    d = a.mean(axis=0) - b.mean(axis=0)
    rng = np.random.default_rng(seed)
    boot = d[rng.integers(0, len(d), size=(reps, len(d)))].mean(axis=1)
    wins, losses = int((d > 0).sum()), int((d < 0).sum())
    return {
        "difference": float(d.mean()),
        "ci95": [float(np.quantile(boot, 0.025)), float(np.quantile(boot, 0.975))],
        "wins": wins,
        "losses": losses,
        "ties": len(d) - wins - losses,
        "sign_test_p": sign_test(wins, losses),
        "runs": [len(a), len(b)],
        "scenarios": len(d),
    }


def slope(x: np.ndarray, y: np.ndarray) -> float:
    """The least-squares slope of y on x."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if len(x) < 2 or np.ptp(x) == 0:
        raise ValueError(f"a slope needs two or more distinct x, got {len(x)}")
    xc = x - x.mean()
    return float((xc * (y - y.mean())).sum() / (xc * xc).sum())


def mean_interval(values: list[float]) -> dict[str, Any]:
    """The mean of per-run values with Student's t 95% interval over runs (two or more)."""
    if len(values) < 2:
        raise ValueError(f"an interval over runs needs at least 2 runs, got {len(values)}")
    t = require("scipy.stats", "study", "Student's t interval").t
    v = np.asarray(values, dtype=np.float64)
    half = float(t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v)))
    return {"mean": float(v.mean()), "ci95": [float(v.mean() - half), float(v.mean() + half)], "runs": len(v)}


def welch_test(x: list[float], y: list[float]) -> dict[str, Any]:
    """:func:`welch_interval` with Welch's two-sided t-test p-value of no difference (1 where
    both sides are constant and equal, 0 where constant and different)."""
    out = welch_interval(x, y)
    if out["df"] is None:
        return out | {"p": 1.0 if out["difference"] == 0 else 0.0}
    a, b = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    t_dist = require("scipy.stats", "study", "Welch's t-test").t
    t = out["difference"] / math.sqrt(a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b))
    return out | {"t": float(t), "p": float(2.0 * t_dist.sf(abs(t), out["df"]))}


def mann_whitney(x: list[float], y: list[float]) -> dict[str, Any]:
    """The Mann–Whitney U test of per-run scores, two-sided: U of x, and the exact p where
    there are no ties (scipy's asymptotic one otherwise). With three runs a side the
    smallest possible p is 0.10, with five 0.008: few runs cannot show much."""
    stats = require("scipy.stats", "study", "the Mann-Whitney test")
    ties = len(set(x) | set(y)) < len(x) + len(y)
    result = stats.mannwhitneyu(x, y, alternative="two-sided", method="asymptotic" if ties else "exact")
    return {"u": float(result.statistic), "p": float(result.pvalue), "exact": not ties, "runs": [len(x), len(y)]}


def holm(pvalues: list[float]) -> list[float]:
    """Holm's step-down adjustment of a family's p-values, in their order: the k-th smallest
    is multiplied by (m − k + 1), kept monotone, capped at 1. A contrast is shown at
    family-wise level α where its adjusted p < α."""
    m = len(pvalues)
    order = sorted(range(m), key=lambda i: pvalues[i])
    adjusted = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        adjusted[i] = running
    return adjusted


def welch_interval(x: list[float], y: list[float]) -> dict[str, Any]:
    """mean(x) − mean(y) with Welch's t 95% interval (unequal variances, Welch–Satterthwaite
    degrees of freedom; two or more values a side). With three runs a side a percentile
    bootstrap over runs covers the true difference far less often than 95% (it ignores the
    t quantile and shrinks the variance by (n − 1)/n); Welch's interval does not."""
    if min(len(x), len(y)) < 2:
        raise ValueError(f"a difference's interval over runs needs at least 2 runs a side, got {len(x)} and {len(y)}")
    a, b = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    d = float(a.mean() - b.mean())
    if va + vb == 0:
        return {"difference": d, "ci95": [d, d], "df": None, "runs": [len(a), len(b)]}
    df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    t = require("scipy.stats", "study", "Welch's t interval").t
    half = float(t.ppf(0.975, df) * math.sqrt(va + vb))
    return {"difference": d, "ci95": [d - half, d + half], "df": float(df), "runs": [len(a), len(b)]}
