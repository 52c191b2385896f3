"""``python -m qcsac.study.compare``: an experiment's arms against its control, by hand on
small score files: the per-run rates, the paired difference and its wins and losses, the
probability of improvement, and the scores it must refuse."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from helpers import SCENARIOS, scored_run
from qcsac.study.compare import main


def compare(tmp_path: Path, arms: dict[str, list[Path]], control: str, *extra: str) -> tuple[int, dict[str, Any]]:
    out = tmp_path / "compare.json"
    argv = [a for name, runs in arms.items() for a in ("--arm", name, *map(str, runs))]
    code = main([*argv, "--control", control, "--episodes", str(SCENARIOS), "--json", str(out), *extra])
    return code, json.loads(out.read_text()) if out.exists() else {}


def test_arms_against_the_control_by_hand(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # The control's three runs solve scenarios 0–4, 0–5 and 0–6; the arm's solve 0–9 each.
    control = [scored_run(tmp_path, f"c{i}", set(range(5 + i))) for i in range(3)]
    arm = [scored_run(tmp_path, f"a{i}", set(range(10))) for i in range(3)]
    code, result = compare(tmp_path, {"arm": arm, "control": control}, "control")
    assert code == 0
    a, c = result["arms"]
    assert a["success_per_run"] == [0.5, 0.5, 0.5] and c["success_per_run"] == [0.25, 0.30, 0.35]
    assert c["mean"] == pytest.approx(0.30) and "paired" not in c
    paired = a["paired"]
    # Per scenario, the arm's fraction minus the control's: 0 on 0–4, 1/3 on 5, 2/3 on 6, 1 on 7–9.
    assert paired["difference"] == pytest.approx((1 / 3 + 2 / 3 + 3) / SCENARIOS)
    assert (paired["wins"], paired["losses"], paired["ties"]) == (5, 0, 15)
    assert paired["sign_test_p"] == pytest.approx(2 / 2**5)
    assert a["improvement"]["probability"] == 1.0  # every arm run beats every control run
    table = capsys.readouterr().out
    assert "| arm | 3 | 50.0% 50.0% 50.0% | 50.0% |" in table and "(control)" in table


def test_fewer_than_three_runs_get_the_paired_test_alone(tmp_path: Path) -> None:
    code, result = compare(
        tmp_path, {"one": [scored_run(tmp_path, "a", {1, 2})], "other": [scored_run(tmp_path, "b", {2})]}, "other"
    )
    assert code == 0 and result["arms"][0]["improvement"] is None and result["arms"][0]["iqm"] is None
    assert result["arms"][0]["paired"]["difference"] == pytest.approx(1 / SCENARIOS)


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"eval_seed": 1}, ["different test scenarios", "eval_seed 1 vs 0"]),
        ({"benchmark": "v3"}, ["different test scenarios", "benchmark v3 vs v2"]),
        ({"config_digest": "xyz"}, ["different test scenarios", "config_digest"]),
        ({"policy_sha256": "0" * 64}, ["scores other weights than", "score it again"]),
    ],
)
def test_scores_that_cannot_be_paired_are_refused_in_one_line(
    change: dict[str, object], words: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = scored_run(tmp_path, "good", {0})
    odd = scored_run(tmp_path, "odd", {1}, **change)
    code, result = compare(tmp_path, {"good": [good], "odd": [odd]}, "good")
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and not result, err
    assert all(w in err for w in words), err


def test_a_missing_score_and_a_wrong_control_are_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = scored_run(tmp_path, "r", {0})
    bare = tmp_path / "bare"
    bare.mkdir()
    assert compare(tmp_path, {"r": [run], "bare": [bare]}, "r")[0] == 2
    assert "bare: no score test-eval-s0-n20.json" in capsys.readouterr().err
    assert compare(tmp_path, {"r": [run]}, "nope")[0] == 2
    assert "--control 'nope' is none of the arms (r)" in capsys.readouterr().err


def test_a_folder_given_twice_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a, b = scored_run(tmp_path, "a", {0}), scored_run(tmp_path, "b", {1})
    for arms in ({"x": [a, a], "y": [b]}, {"x": [a], "y": [b, tmp_path / "a"]}):
        assert compare(tmp_path, arms, "y")[0] == 2
        err = capsys.readouterr().err
        assert "is given twice" in err and "a run counts once" in err, err


def test_arms_of_unequal_size_pair_their_fractions(tmp_path: Path) -> None:
    """Four control runs against three: each scenario's fraction is over each arm's own runs."""
    control = [scored_run(tmp_path, f"c{i}", {0} if i == 0 else set()) for i in range(4)]
    arm = [scored_run(tmp_path, f"a{i}", {0, 1}) for i in range(3)]
    code, result = compare(tmp_path, {"arm": arm, "control": control}, "control")
    paired = result["arms"][0]["paired"]
    assert code == 0 and paired["runs"] == [3, 4]
    assert paired["difference"] == pytest.approx(((1 - 1 / 4) + 1) / SCENARIOS)
    assert result["arms"][1]["iqm"]["runs"] == 4 and result["arms"][0]["improvement"]["probability"] == 1.0
