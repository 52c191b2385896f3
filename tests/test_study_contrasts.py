"""The over-runs contrasts of a study's protocol (``qcsac.study.contrasts``): each contrast's
Welch, Mann–Whitney and P(improvement) on its runs, Holm's adjustment over the family, and a
contrast without runs left out of the adjustment, by hand."""

from __future__ import annotations

import pytest

from qcsac.study.contrasts import V3_PROTOCOL, Contrast, family, markdown
from qcsac.study.stats import holm, welch_test

RUNS = {
    ("A", "test"): [0.50, 0.60, 0.70],
    ("B", "test"): [0.20, 0.30, 0.40],
    ("C", "test"): [0.45, 0.55, 0.65],
    ("A", "early"): [0.30, 0.20, 0.25],
    ("B", "early"): [0.10, 0.15, 0.05],
}


def values(config: str, measure: str) -> list[float] | None:
    return RUNS.get((config, measure))


def test_a_family_is_holm_adjusted_over_the_contrasts_it_can_test() -> None:
    contrasts = [Contrast("1", "A", "B"), Contrast("2", "A", "C"), Contrast("3", "A", "B", "early"),
                 Contrast("4", "A", "D")]  # fmt: skip
    rows = family(contrasts, values)
    welch = [welch_test(RUNS[("A", "test")], RUNS[("B", "test")])["p"],
             welch_test(RUNS[("A", "test")], RUNS[("C", "test")])["p"],
             welch_test(RUNS[("A", "early")], RUNS[("B", "early")])["p"]]  # fmt: skip
    # Holm over all four: the one without runs counts with p = 1.
    assert [r["holm_p"] for r in rows[:3]] == pytest.approx(holm([*welch, 1.0])[:3])
    # A − B: +0.3, t = 3.67 on 4 df, p = 0.021, Holm over four: 4 × 0.021 (the smallest).
    assert rows[0]["welch"]["difference"] == pytest.approx(0.3) and rows[0]["holm_p"] == pytest.approx(4 * welch[0])
    assert rows[0]["mann_whitney"]["p"] == pytest.approx(0.1) and rows[0]["improvement"]["probability"] == 1.0
    # A − C: +0.05 with the same spread, far from shown.
    assert not rows[1]["shown"] and rows[1]["holm_p"] > 0.5
    # D has no runs: reported, not tested (it counts in the adjustment as p = 1).
    assert rows[3]["runs"] == [3, 0] and "welch" not in rows[3] and "holm_p" not in rows[3]
    text = markdown(rows)
    assert "| 1 | A − B | test | 3 / 3 | +30.0 [" in text and "(fewer than 2 runs a side)" in text


def test_the_v3_protocols_family_is_its_thirteen_contrasts() -> None:
    assert [c.label.split()[0] for c in V3_PROTOCOL] == [str(k) for k in range(1, 14)]
    assert sum(c.measure == "early" for c in V3_PROTOCOL) == 1


def test_the_reports_measures_are_test_success_and_the_early_held_out_mean() -> None:
    from pathlib import Path

    from qcsac.study.records import CurvePoint, RunRecord
    from qcsac.study.report import run_values

    def run(seed: int, test: float | None, early: list[float], episodes: int = 3000) -> RunRecord:
        curve = [CurvePoint(50 * (k + 1), s, None, 0, 0.0) for k, s in enumerate(early)]
        curve.append(CurvePoint(1050, 0.99, None, 0, 0.0))  # past the early window: left out
        score = None if test is None else {"success_rate": test}
        return RunRecord(Path(f"r{seed}"), {"seed": seed}, curve, episodes, 0, 0.0, score)

    groups = {"A": [run(0, 0.5, [0.0, 0.2]), run(1, 0.7, [0.4, 0.6])], "B": [run(0, 0.1, [0.1]), run(1, None, [0.3])],
              "C": [run(0, 0.2, [0.1], episodes=800)]}  # fmt: skip
    values = run_values(groups)
    assert values("A", "test") == [0.5, 0.7] and values("A", "early") == pytest.approx([0.1, 0.5])
    assert values("B", "test") is None, "not every run scored yet"
    assert values("C", "early") is None, "not trained through the early window"
    assert values("D", "test") is None


def test_a_difference_against_the_claim_is_not_shown() -> None:
    runs = {("A", "test"): [0.1, 0.11, 0.12, 0.1, 0.11], ("B", "test"): [0.5, 0.51, 0.52, 0.5, 0.51]}
    (row,) = family([Contrast("1", "A", "B")], lambda c, m: runs.get((c, m)))
    assert row["holm_p"] < 0.001 and not row["shown"], "A is far below B: the claim A > B is not shown"
