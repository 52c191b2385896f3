"""The study's two tests beyond intervals over runs, each against a hand computation.

- The paired test over the shared test scenarios: the mean of the per-scenario success
  differences is the difference of the mean success rates, the bootstrap is seeded, and
  the sign test is the exact binomial (McNemar's exact test with one run a side).
- The late slope of the held-out success: least squares over episodes 2,000–3,000 per
  run, Student's t interval over runs.
- A difference of means over runs: Welch's t interval.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from qcsac.study.records import CurvePoint, RunRecord
from qcsac.study.report import late_slopes, paired_tests
from qcsac.study.stats import mean_interval, paired_over_scenarios, sign_test, slope, welch_interval


def test_the_sign_test_is_the_exact_binomial() -> None:
    # 9 wins, 1 loss: P(X <= 1 | n = 10, 1/2) = 11 / 1024, doubled.
    assert sign_test(9, 1) == pytest.approx(22 / 1024, abs=1e-15)
    assert sign_test(1, 9) == sign_test(9, 1)
    assert sign_test(5, 5) == 1.0 and sign_test(0, 0) == 1.0
    assert sign_test(20, 0) == pytest.approx(2 / 2**20)


def test_the_paired_difference_is_the_difference_of_success_rates() -> None:
    # A: two runs; B: one. Per scenario A's fractions 1, 1/2, 0, 1/2 against B's 0, 1, 0, 0.
    a = np.array([[1, 1, 0, 0], [1, 0, 0, 1]])
    b = np.array([[0, 1, 0, 0]])
    result = paired_over_scenarios(a, b, reps=2000)
    assert result["difference"] == pytest.approx(0.5 - 0.25)
    assert (result["wins"], result["losses"], result["ties"]) == (2, 1, 1)
    assert result["sign_test_p"] == pytest.approx(sign_test(2, 1)) == 1.0
    assert result["ci95"][0] <= 0.25 <= result["ci95"][1] and result["runs"] == [2, 1]
    assert paired_over_scenarios(a, b, reps=2000) == result, "seeded: the same interval every time"
    # On 500 random scenarios, of 5 runs against 3, the identity holds exactly.
    rng = np.random.default_rng(0)
    x, y = rng.random((5, 500)) < 0.55, rng.random((3, 500)) < 0.45
    big = paired_over_scenarios(x, y)
    assert big["difference"] == pytest.approx(x.mean() - y.mean(), abs=1e-12)
    assert big["ci95"][0] > 0, "a 10-point gap on 500 shared scenarios is seen"
    with pytest.raises(ValueError, match="same scenarios"):
        paired_over_scenarios(x, y[:, :400])


def test_one_run_a_side_is_mcnemars_exact_test() -> None:
    a = np.array([[1] * 30 + [0] * 10 + [1] * 50 + [0] * 10])  # 30 only A, 10 only B, 50 both, 10 neither
    b = np.array([[0] * 30 + [1] * 10 + [1] * 50 + [0] * 10])
    result = paired_over_scenarios(a, b)
    assert (result["wins"], result["losses"], result["ties"]) == (30, 10, 60)
    mcnemar = 2 * sum(math.comb(40, k) for k in range(11)) / 2**40
    assert result["sign_test_p"] == pytest.approx(mcnemar)


def test_slope_and_its_interval_by_hand() -> None:
    x = np.arange(2000, 3001, 50)
    assert slope(x, 3.0 * x - 7) == pytest.approx(3.0)
    est = mean_interval([1.0, 2.0, 3.0])
    half = 4.302652729911275 / math.sqrt(3)  # t(0.975, 2) · s / √n with s = 1
    assert est["mean"] == 2.0 and est["ci95"] == [pytest.approx(2 - half), pytest.approx(2 + half)]
    with pytest.raises(ValueError, match="two or more"):
        slope(np.array([1.0]), np.array([1.0]))


def record(name: str, episodes: int, points: dict[int, float], outcomes: list[str] | None = None) -> RunRecord:
    curve = [CurvePoint(ep, rate, None, 0, 0.0) for ep, rate in points.items()]
    test = None if outcomes is None else {"episode_outcomes": outcomes, "success_rate": outcomes.count("success")}
    return RunRecord(Path(name), {"seed": 0, "episodes": episodes}, curve, episodes, 0, 0.0, test)


def test_late_slopes_use_episodes_2000_to_3000_of_runs_that_reached_them() -> None:
    # Success falls 10 points per 1,000 episodes after 2,000 (and rose before: left out).
    falling = {ep: (0.1 + ep / 10_000 if ep < 2000 else 0.5 - (ep - 2000) / 10_000) for ep in range(50, 3001, 50)}
    steeper = {ep: 0.6 - (ep - 2000) / 5_000 for ep in range(2000, 3001, 50)}
    groups = {
        "QC-SAC w/o SDDU": [record("a", 3000, falling), record("b", 3000, steeper), record("c", 2500, steeper)],
        "QC-SAC": [record("d", 3000, falling)],
    }
    (only,) = late_slopes(groups)
    assert only["configuration"] == "QC-SAC w/o SDDU" and only["runs"] == 2, "c stopped at 2,500; QC-SAC has one run"
    assert only["per_run"] == {"a": pytest.approx(-10.0), "b": pytest.approx(-20.0)}
    assert only["mean"] == pytest.approx(-15.0) and only["ci95"][1] > only["ci95"][0]


def test_paired_tests_take_the_papers_pairs_whose_runs_are_all_scored() -> None:
    win, lose = ["success"] * 3 + ["collision"], ["collision"] * 3 + ["success"]
    groups = {
        "QC-SAC": [record("q0", 10, {}, win), record("q1", 10, {}, win)],
        "SAC": [record("s0", 10, {}, lose)],
        "BC": [record("b0", 10, {}, win), record("b1", 10, {}, None)],  # one unscored: no pair
        "SAC + QNfD + SDDU": [record("sq0", 10, {}, lose), record("sq1", 10, {}, win)],
    }
    pairs = paired_tests(groups)
    # In the paper's order: Table I's pair, then Fig. 7b's lift, then QC-SAC over the lifted SAC.
    assert [(p["better"], p["than"]) for p in pairs] == [
        ("QC-SAC", "SAC"), ("SAC + QNfD + SDDU", "SAC"), ("QC-SAC", "SAC + QNfD + SDDU")
    ]  # fmt: skip
    assert pairs[0]["difference"] == pytest.approx(0.5) and (pairs[0]["wins"], pairs[0]["losses"]) == (3, 1)
    # Per scenario the lifted SAC's fraction is 1/2 everywhere: +1/2 on 0–2 and −1/2 on 3, against QC-SAC.
    assert pairs[2]["difference"] == pytest.approx((3 * 0.5 - 0.5) / 4) and (pairs[2]["wins"], pairs[2]["losses"]) == (
        3,
        1,
    )


def test_welch_interval_by_hand() -> None:
    # Equal sizes and variances: Welch's df is 2(n − 1) and its interval Student's pooled one.
    result = welch_interval([0.5, 0.6, 0.7], [0.2, 0.3, 0.4])
    se = math.sqrt(0.01 / 3 + 0.01 / 3)
    assert result["difference"] == pytest.approx(0.3) and result["df"] == pytest.approx(4.0)
    assert result["ci95"] == pytest.approx([0.3 - 2.7764451051977987 * se, 0.3 + 2.7764451051977987 * se])
    # No spread on either side: the interval is the point.
    assert welch_interval([0.5, 0.5], [0.25, 0.25])["ci95"] == [0.25, 0.25]
    with pytest.raises(ValueError, match="at least 2 runs a side"):
        welch_interval([0.5], [0.2, 0.3])


def test_welchs_p_mann_whitney_and_holm_by_hand() -> None:
    from qcsac.study.stats import holm, mann_whitney, welch_test

    # t = 0.3 / sqrt(0.01/3 + 0.01/3) = 3.674 on 4 df: two-sided p = 0.02131 (t tables).
    result = welch_test([0.5, 0.6, 0.7], [0.2, 0.3, 0.4])
    assert result["t"] == pytest.approx(0.3 / math.sqrt(0.02 / 3)) and result["p"] == pytest.approx(0.02131, abs=1e-4)
    assert welch_test([0.5, 0.5], [0.5, 0.5])["p"] == 1.0
    # Every x above every y, three a side: U = 9, and the exact two-sided p is 2 / C(6, 3) = 0.1,
    # the smallest three runs a side can give; five a side: 2 / C(10, 5) = 0.0079.
    assert mann_whitney([0.5, 0.6, 0.7], [0.2, 0.3, 0.4]) == {
        "u": 9.0,
        "p": pytest.approx(0.1),
        "exact": True,
        "runs": [3, 3],
    }
    assert mann_whitney([6.0, 7, 8, 9, 10], [1.0, 2, 3, 4, 5])["p"] == pytest.approx(2 / 252)
    # Holm: sorted 0.01, 0.03, 0.04 become 3·0.01, max(0.03, 2·0.03), max(0.06, 0.04), in place.
    assert holm([0.04, 0.01, 0.03]) == pytest.approx([0.06, 0.03, 0.06])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0]) and holm([]) == []
