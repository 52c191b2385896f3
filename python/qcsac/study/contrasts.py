"""A study's contrasts over runs: the primary test of each of a protocol's claims.

Each contrast compares two configurations on one per-run measure (test success, or the
mean held-out success over the early episodes): the difference of means with Welch's 95%
interval and two-sided t-test, the exact Mann–Whitney U test, rliable's probability of
improvement (three runs or more a side), and Holm's adjustment of the Welch p-values over
the whole family, so that a family of claims is held to a family-wise 5%. A contrast is
*shown* where its Holm-adjusted Welch p is below 0.05. The paired test over shared test
scenarios is not here: it is conditional on the runs (``stats.paired_over_scenarios``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from qcsac.study.stats import MIN_RUNS, holm, improvement_probability, mann_whitney, welch_test

ALPHA = 0.05
"""The family-wise level a contrast is shown at."""
EARLY = (50, 1000)
"""The episodes whose held-out evaluations make the "early" measure (how fast a method learns)."""
MEASURES = ("test", "early")
"""``test``: test success of the run's policy; ``early``: its mean held-out success over :data:`EARLY`."""


@dataclass(frozen=True)
class Contrast:
    """A claim that ``first`` scores above ``second`` on ``measure``."""

    label: str
    first: str
    second: str
    measure: str = "test"


V3_PROTOCOL: tuple[Contrast, ...] = (
    Contrast("1 Table I", "QC-SAC", "SAC"),
    Contrast("2 Table I", "QC-SAC", "BC-SAC"),
    Contrast("3 Table I", "BC-SAC", "SAC"),
    Contrast("4 Table I", "SAC", "BC"),
    Contrast("5 Fig. 7a", "QC-SAC", "SAC", "early"),
    Contrast("6 Fig. 7b", "SAC + QNfD + SDDU", "SAC"),
    Contrast("7 Fig. 7b", "BC-SAC + QNfD + SDDU", "BC-SAC"),
    Contrast("8 Fig. 7b", "BC + SDDU", "BC"),
    Contrast("9 Fig. 7b", "QC-SAC", "SAC + QNfD + SDDU"),
    Contrast("10 Fig. 7c", "QC-SAC", "QC-SAC w/o QNfD"),
    Contrast("11 Fig. 7c", "QC-SAC", "QC-SAC w/o SDDU"),
    Contrast("12 Fig. 7c", "QC-SAC", "QC-SAC w/o QNfD, SDDU"),
    Contrast("13 demonstrations", "QC-SAC (oracle-demos-200-s0-v3)", "QC-SAC"),
)
"""The family of results/study-v3/README.md's protocol, in its order and numbering."""

Values = Callable[[str, str], Sequence[float] | None]
"""(configuration, measure) → its runs' values, or None where it has none yet."""


def over_runs(first: Sequence[float], second: Sequence[float]) -> dict[str, Any]:
    """The over-runs statistics of one contrast (two runs or more a side)."""
    out: dict[str, Any] = {
        "welch": welch_test(list(first), list(second)),
        "mann_whitney": mann_whitney(list(first), list(second)),
    }
    if min(len(first), len(second)) >= MIN_RUNS:
        out["improvement"] = improvement_probability(list(first), list(second))
    return out


def family(contrasts: Sequence[Contrast], values: Values) -> list[dict[str, Any]]:
    """Each contrast's statistics, Holm-adjusted over the whole family (a contrast without
    two runs a side says so, ``"runs"``, and counts in the adjustment with p = 1)."""
    rows: list[dict[str, Any]] = []
    for c in contrasts:
        a, b = values(c.first, c.measure), values(c.second, c.measure)
        row: dict[str, Any] = {"label": c.label, "first": c.first, "second": c.second, "measure": c.measure,
                               "runs": [len(a or ()), len(b or ())]}  # fmt: skip
        if a is not None and b is not None and min(len(a), len(b)) >= 2:
            row |= over_runs(a, b)
        rows.append(row)
    # Holm over the whole family: a contrast without its runs yet counts with p = 1, so an
    # interim report is no less strict than the final one.
    welch = holm([r["welch"]["p"] if "welch" in r else 1.0 for r in rows])
    whitney = holm([r["mann_whitney"]["p"] if "welch" in r else 1.0 for r in rows])
    for r, welch_p, mw_p in zip(rows, welch, whitney):
        if "welch" in r:
            r["holm_p"], r["holm_mann_whitney_p"] = welch_p, mw_p
            # Shown: the claimed direction (first above second), at the family-wise level.
            r["shown"] = welch_p < ALPHA and r["welch"]["difference"] > 0
    return rows


def markdown(rows: Sequence[dict[str, Any]]) -> str:
    """The family as a table: one line per contrast, the over-runs statistics in points."""
    head = (
        "| contrast | first − second | measure | runs | difference, points [Welch 95% CI] | Welch p | Holm p | "
        "Mann–Whitney p (Holm) | P(first > second) | shown |\n|---|---|---|---|---|---|---|---|---|---|"
    )
    lines = [head]
    for r in rows:
        pair = f"{r['first']} − {r['second']}"
        if "welch" not in r:
            lines.append(f"| {r['label']} | {pair} | {r['measure']} | {r['runs'][0]} / {r['runs'][1]} | "
                         "(fewer than 2 runs a side) | | | | | |")  # fmt: skip
            continue
        w, m = r["welch"], r["mann_whitney"]
        lo, hi = (100 * x for x in w["ci95"])
        p_imp = r.get("improvement")
        improvement = f"{p_imp['probability']:.2f} [{p_imp['ci95'][0]:.2f}, {p_imp['ci95'][1]:.2f}]" if p_imp else "–"
        lines.append(
            f"| {r['label']} | {pair} | {r['measure']} | {r['runs'][0]} / {r['runs'][1]} | "
            f"{100 * w['difference']:+.1f} [{lo:+.1f}, {hi:+.1f}] | {w['p']:.2g} | {r['holm_p']:.2g} | "
            f"{m['p']:.2g} ({r['holm_mann_whitney_p']:.2g}) | {improvement} | {'yes' if r['shown'] else 'no'} |"
        )
    return "\n".join(lines) + "\n"
