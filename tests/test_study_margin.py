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


def conditions_file(folder: Path, conditions: list[dict[str, Any]]) -> Path:
    path = folder / "conditions.json"
    path.write_text(json.dumps({"arm": "QC-SAC", "control": "SAC", "conditions": conditions}))
    return path


def margin(path: Path, out: Path, *extra: str) -> tuple[int, dict[str, Any]]:
    code = main([str(path), "--episodes", str(SCENARIOS), "--json", str(out), *extra])
    return code, json.loads(out.read_text()) if out.exists() else {}


@pytest.fixture
def study(tmp_path: Path) -> Path:
    """runs/: SAC's three runs solve scenarios 0–4, 0–5 and 0–6; QC-SAC's three solve 0–9 each;
    one more QC-SAC run (condition B) solves 0–1."""
    runs = tmp_path / "runs"
    for i in range(3):
        scored_run(runs, f"sac-s{i}", set(range(5 + i)))
        scored_run(runs, f"qcsac-s{i}", set(range(10)))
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
    ])  # fmt: skip
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # patterns are the file's, not the working directory's
    code, result = margin(path, tmp_path / "margin.json", "--plot", str(tmp_path / "margin.png"))
    assert code == 0
    a, b, c = result["conditions"]
    assert a["success_per_run"] == {"arm": [0.5, 0.5, 0.5], "control": [0.25, 0.30, 0.35]}
    assert a["margin"] == pytest.approx(0.2)
    # Pairing gives the same difference: per scenario 0 on 0–4, 1/3 on 5, 2/3 on 6, 1 on 7–9.
    assert a["paired"]["difference"] == pytest.approx(0.2) and (a["paired"]["wins"], a["paired"]["losses"]) == (5, 0)
    # Over runs, QC-SAC's mean is 0.5 in every resample and SAC's stays within its runs' range.
    over = a["over_runs"]
    assert (
        over["difference"] == pytest.approx(0.2)
        and 0.15 - 1e-9 <= over["ci95"][0] < 0.2 < over["ci95"][1] <= 0.25 + 1e-9
    )
    assert a["improvement"]["probability"] == 1.0
    # One run a side: the paired test alone, with its own sign.
    assert b["margin"] == pytest.approx(0.10 - 0.25) and b["over_runs"] is None and b["improvement"] is None
    assert (b["paired"]["wins"], b["paired"]["losses"]) == (0, 3)
    assert c["ran"] is False and c["runs"]["arm"] == []
    table = capsys.readouterr().out
    assert "| A | 3 / 3 | 50.0% | 30.0% | +20.0 |" in table and "| C | not run |" in table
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
