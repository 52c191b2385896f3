"""How fast a run learned (``qcsac.study.learning``, ``compare --held-out``), by hand on small
run folders: the first training success from metrics.csv, the mean held-out success over a
window of eval.jsonl (both ends included), an arm's difference from the control with
Welch's interval, and the table's cells for a run that logged nothing (an SB3 model)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from helpers import SCENARIOS, scored_run
from qcsac.study.compare import main
from qcsac.study.learning import arm_learning, learning


def trained(root: Path, name: str, outcomes: list[str], held_out: dict[int, float]) -> Path:
    """A scored run folder with these training outcomes (episodes 1, 2, …) and held-out evaluations."""
    folder = scored_run(root, name, {0})
    rows = ["episode,env_steps,outcome"] + [f"{i},{10 * i},{o}" for i, o in enumerate(outcomes, 1)]
    (folder / "metrics.csv").write_text("\n".join(rows) + "\n")
    evals = [json.dumps({"episode": e, "success_rate": r}) for e, r in held_out.items()]
    (folder / "eval.jsonl").write_text("\n".join(evals) + "\n")
    return folder


def test_first_success_and_the_window_mean_by_hand(tmp_path: Path) -> None:
    run = trained(tmp_path, "r", ["spin", "collision", "success", "success"], {50: 0.1, 100: 0.2, 150: 0.6, 200: 0.9})
    got = learning(run, (100, 150))
    assert got.logged and got.first_success == 3
    assert got.held_out == pytest.approx(0.4)  # (0.2 + 0.6) / 2: both ends of the window count
    assert learning(run, (160, 190)).held_out is None  # no evaluation in the window
    never = trained(tmp_path, "n", ["spin", "offroad"], {50: 0.0})
    assert learning(never, (0, 100)).first_success is None


def test_an_arm_against_the_control_with_welch_interval(tmp_path: Path) -> None:
    arm = tuple(trained(tmp_path, f"a{i}", ["success"], {100: r}) for i, r in enumerate([0.3, 0.4, 0.5]))
    row = arm_learning(arm, (0, 100), [0.1, 0.2, 0.3])
    assert row["held_out_mean"] == pytest.approx(0.4)
    diff = row["held_out_difference"]
    # Equal variances 0.01 a side: the standard error is sqrt(0.01/3 + 0.01/3), df = 4, t(0.975, 4) = 2.776.
    half = 2.7764451 * (0.02 / 3) ** 0.5
    assert diff["difference"] == pytest.approx(0.2)
    assert diff["ci95"] == pytest.approx([0.2 - half, 0.2 + half], abs=1e-6)
    assert diff["df"] == pytest.approx(4.0)


def test_compare_reports_learning_speed_and_marks_what_a_run_cannot_say(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ours = [trained(tmp_path, f"o{i}", ["spin"] * (i + 1) + ["success"], {100: 0.5, 200: 0.7}) for i in range(2)]
    sb3 = [scored_run(tmp_path, f"s{i}", {0}) for i in range(2)]  # no metrics.csv, no eval.jsonl
    out = tmp_path / "c.json"
    argv = ["--arm", "ours", *map(str, ours), "--arm", "sb3", *map(str, sb3), "--control", "sb3"]
    assert main([*argv, "--episodes", str(SCENARIOS), "--held-out", "100", "200", "--json", str(out)]) == 0
    rows = {r["arm"]: r["learning"] for r in json.loads(out.read_text())["arms"]}
    assert rows["ours"]["first_success_per_run"] == [2, 3]
    assert rows["ours"]["held_out_mean"] == pytest.approx(0.6)
    assert rows["ours"]["held_out_difference"] is None  # the control has no held-out curve
    assert "held_out_difference" not in rows["sb3"]
    table = capsys.readouterr().out
    assert "| ours | 2 3 | 60.0% 60.0% | 60.0% | – |" in table
    assert "| sb3 | – – | – – | – | (control) |" in table


def test_a_backwards_window_is_refused_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = str(scored_run(tmp_path, "r", {0}))
    assert main(["--arm", "a", run, "--control", "a", "--episodes", str(SCENARIOS), "--held-out", "500", "100"]) == 2
    assert "--held-out 500 100: FIRST must be at least 0 and at most LAST" in capsys.readouterr().err
