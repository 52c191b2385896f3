"""``python -m qcsac.study.margin``: one method's margin over another by condition, by hand on
small score files: the margin and its two intervals, a condition not run yet, patterns read
from the conditions file's folder, the figure, and the files it must refuse."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from helpers import SCENARIOS, scored_run
from qcsac.study.margin import main

scipy_stats = pytest.importorskip("scipy.stats")  # the study extra, as the margin's interval needs it


def conditions_file(folder: Path, conditions: list[dict[str, Any]]) -> Path:
    path = folder / "conditions.json"
    path.write_text(json.dumps({"arm": "QC-SAC", "control": "SAC", "conditions": conditions}))
    return path


def margin(path: Path, out: Path, *extra: str) -> tuple[int, dict[str, Any]]:
    code = main([str(path), "--episodes", str(SCENARIOS), "--json", str(out), *extra])
    return code, json.loads(out.read_text()) if out.exists() else {}


@pytest.fixture
def study(tmp_path: Path) -> Path:
    """runs/: SAC's three runs solve scenarios 0–4, 0–5 and 0–6; QC-SAC's four solve 0–9, 0–9,
    0–11 and 0–7; one more QC-SAC run (condition B) solves 0–1."""
    runs = tmp_path / "runs"
    for i in range(3):
        scored_run(runs, f"sac-s{i}", set(range(5 + i)))
    for i, solved in enumerate((10, 10, 12, 8)):
        scored_run(runs, f"qcsac-s{i}", set(range(solved)))
    scored_run(runs, "qcsac-b-s0", {0, 1})
    return tmp_path


def test_margins_by_hand(
    study: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    config = study / "figures"
    config.mkdir()
    path = conditions_file(config, [
        {"name": "A", "group": "demos", "arm": ["../runs/qcsac-s?"], "control": ["../runs/sac-s*"]},
        {"name": "B", "group": "demos", "arm": ["../runs/qcsac-b-s*"], "control": ["../runs/sac-s0"]},
        {"name": "C", "group": "budget", "arm": ["../runs/none-*"], "control": ["../runs/sac-s*"]},
        {"name": "D", "group": "budget", "arm": ["../runs/none-*"], "control": ["../runs/nor-*"]},
    ])  # fmt: skip
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # patterns are the file's, not the working directory's
    code, result = margin(path, tmp_path / "margin.json", "--plot", str(tmp_path / "margin.png"))
    assert code == 0
    a, b, c, d = result["conditions"]
    assert a["success_per_run"] == {"arm": [0.5, 0.5, 0.6, 0.4], "control": [0.25, 0.30, 0.35]}
    assert a["margin"] == pytest.approx(0.2)
    # Pairing gives the same difference: per scenario 0 on 0–4, 1/3 on 5, 2/3 on 6, 1 on 7,
    # 3/4 on 8–9 and 1/4 on 10–11 (sum 4, over 20 scenarios).
    assert a["paired"]["difference"] == pytest.approx(0.2) and (a["paired"]["wins"], a["paired"]["losses"]) == (7, 0)
    # Welch over runs: variances of the means 0.02/3/4 and 0.005/2/3, so a standard error of
    # 0.05 and Welch–Satterthwaite's df = 0.0025² / ((0.02/12)²/3 + (0.005/6)²/2) = 4.909.
    df = 0.0025**2 / ((0.02 / 12) ** 2 / 3 + (0.005 / 6) ** 2 / 2)
    half = scipy_stats.t.ppf(0.975, df) * 0.05
    over = a["over_runs"]
    assert over["df"] == pytest.approx(df) and over["ci95"] == pytest.approx([0.2 - half, 0.2 + half])
    assert a["improvement"]["probability"] == 1.0  # every QC-SAC run beats every SAC run
    # One run a side: the paired test alone, with its own sign.
    assert b["margin"] == pytest.approx(0.10 - 0.25) and b["over_runs"] is None and b["improvement"] is None
    assert (b["paired"]["wins"], b["paired"]["losses"]) == (0, 3)
    assert c["ran"] is False and c["runs"]["arm"] == []
    table = capsys.readouterr().out
    low, high = 100 * (0.2 - half), 100 * (0.2 + half)
    assert f"| A | 4 / 3 | 50.0% | 30.0% | +20.0 | [{low:+.1f}, {high:+.1f}] |" in table
    assert "| C | QC-SAC not run yet (SAC: 3 scored) |" in table
    assert "| D | not run yet |" in table and d["ran"] is False
    assert (tmp_path / "margin.png").stat().st_size > 10_000
    # Its own file is rewritten on the next call (the figures follow the runs).
    assert margin(path, tmp_path / "margin.json")[0] == 0


@pytest.mark.parametrize(
    ("conditions", "words"),
    [
        ([], ["non-empty list 'conditions'"]),
        ([{"name": "A", "arm": ["../runs/qcsac-s*"]}], ["condition 'A'", "no 'control' run patterns"]),
        (
            [{"name": "A", "arm": "../runs/qcsac-s*", "control": ["../runs/sac-s*"]}],
            ["'arm'", "list of run-folder glob patterns"],
        ),
        ([{"name": "A", "arm": ["../runs/*-s0"], "control": ["../runs/sac-s*"]}], ["sac-s0 is on both sides"]),
        (
            [{"name": "A", "arm": ["../runs/x*"], "control": ["../runs/sac-s*"]}],
            ["no condition has runs on both sides yet"],
        ),
        ([{"name": "A", "arm": ["/runs/x*"], "control": ["../runs/sac-s*"]}], ["'/runs/x*' is absolute"]),
        (
            [{"name": "A", "arm": ["../runs/../runs/sac-s0"], "control": ["../runs/sac-s*"]}],
            ["sac-s0 is on both sides"],
        ),
    ],
)
def test_bad_conditions_are_one_line(
    conditions: list[dict[str, Any]], words: list[str], study: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (study / "figures").mkdir()
    code, _ = margin(conditions_file(study / "figures", conditions), study / "margin.json")
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and all(w in err for w in words), err


def test_scores_of_other_scenarios_and_foreign_files_are_refused(
    study: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scored_run(study / "runs", "sac-v3", {1}, benchmark="v3")
    (study / "figures").mkdir()
    path = conditions_file(study / "figures", [
        {"name": "A", "arm": ["../runs/qcsac-s*"], "control": ["../runs/sac-s*"]},
        {"name": "B", "arm": ["../runs/qcsac-b-s0"], "control": ["../runs/sac-v3"]},
    ])  # fmt: skip
    code, _ = margin(path, study / "margin.json")
    assert code == 2 and "different test scenarios" in capsys.readouterr().err
    saved = study / "notes.json"
    saved.write_text('{"mine": true}')
    code, _ = margin(conditions_file(study / "figures", [{"name": "A", "arm": ["../runs/qcsac-s*"],
                                                          "control": ["../runs/sac-s?"]}]), saved)  # fmt: skip
    assert code == 2 and "never written over" in capsys.readouterr().err and saved.read_text() == '{"mine": true}'


def test_a_run_not_scored_yet_is_left_out_with_a_warning(study: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (study / "runs" / "sac-s9").mkdir()  # a run still training: no score
    (study / "figures").mkdir()
    path = conditions_file(
        study / "figures", [{"name": "A", "arm": ["../runs/qcsac-s?"], "control": ["../runs/sac-s*"]}]
    )
    code, result = margin(path, study / "margin.json")
    err = capsys.readouterr().err
    assert code == 0 and "sac-s9 has no test-eval-s0-n20.json yet; left out" in err
    (row,) = result["conditions"]
    assert row["unscored"] == ["../runs/sac-s9"] and len(row["success_per_run"]["control"]) == 3
