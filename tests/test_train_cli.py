"""The training and evaluation command lines (README, docs/learners.md) with tiny budgets:
every method × ablation runs, a resumed run equals an uninterrupted one, a NaN loss stops
the run and keeps the last good checkpoint, and the evaluation summary has the documented
keys."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from qcsac import demos
from qcsac.evaluate import main as evaluate_main
from qcsac.learn import checkpoint
from qcsac.learn.learner import Learner
from qcsac.learn.settings import TrainSettings
from qcsac.learn.trainer import Trainer, TrainingDivergedError
from qcsac.policy import load_policy
from qcsac.sim import Outcome
from qcsac.train import main as train_main

TINY = [
    "--hidden", "32", "--batch-size", "32", "--demo-batch-size", "32", "--learning-starts", "32",
    "--buffer-size", "5000", "--eval-every", "0", "--checkpoint-every", "2",
]  # fmt: skip


@pytest.fixture(scope="module")
def demo_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("demos") / "demos.npz"
    demos.save(path, demos.generate(episodes=6, seed=0))
    return path


def rows(run: Path) -> list[dict[str, str]]:
    with (run / "metrics.csv").open() as f:
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)]


@pytest.mark.parametrize(
    ("method", "flags"),
    [
        ("qcsac", ["--ablation", "full"]),
        ("qcsac", ["--ablation", "no-sddu"]),
        ("qcsac", ["--ablation", "no-qnfd"]),
        ("qcsac", ["--ablation", "none", "--no-fer"]),
        ("sac", []),
        ("sac", ["--qnfd", "--sddu"]),
        ("bcsac", []),
        ("bcsac", ["--qnfd", "--sddu"]),
        ("bc", []),
        ("bc", ["--sddu"]),
    ],
)
def test_every_method_and_ablation_runs(method: str, flags: list[str], demo_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    summary = tmp_path / "summary.json"
    demo_flags = [] if method == "sac" and not flags else ["--demos", str(demo_file)]
    args = ["--method", method, *flags, "--episodes", "3", "--seed", "1", *demo_flags, "--out", str(out)]
    assert train_main([*args, *TINY, "--json", str(summary)]) == 0
    logged = rows(out)
    assert len(logged) == 3
    ended = {o.label for o in Outcome if o is not Outcome.RUNNING}
    assert all(r["outcome"] in ended for r in logged)
    config = json.loads((out / "config.json").read_text())
    assert config["settings"]["method"] == method and "git_revision" in config["versions"]
    assert json.loads(summary.read_text())["episodes"] == 3
    policy = load_policy(out)
    obs = np.zeros((5, 98), dtype=np.float32)
    action = policy(obs)
    assert action.shape == (5, 2) and np.all(np.abs(action) <= 1.0)
    assert np.array_equal(action, policy(obs)), "load_policy must be deterministic"


def test_ablation_flags_resolve_to_the_elements() -> None:
    full = TrainSettings(method="qcsac")
    assert (full.uses_qco, full.uses_qnfd, full.uses_sddu) == (True, True, True)
    assert (TrainSettings(ablation="no-sddu").uses_qnfd, TrainSettings(ablation="no-sddu").uses_sddu) == (True, False)
    assert (TrainSettings(ablation="no-qnfd").uses_qnfd, TrainSettings(ablation="no-qnfd").uses_sddu) == (False, True)
    assert (TrainSettings(ablation="none").uses_qnfd, TrainSettings(ablation="none").uses_sddu) == (False, False)
    sac = TrainSettings(method="sac")
    assert not (sac.uses_qco or sac.uses_qnfd or sac.uses_sddu or sac.uses_demos)
    with pytest.raises(ValueError, match="ablation"):
        TrainSettings(method="sac", ablation="none")
    with pytest.raises(ValueError, match="QNfD"):
        TrainSettings(method="bc", qnfd=True)


def test_resumed_run_equals_an_uninterrupted_one(demo_file: Path, tmp_path: Path) -> None:
    common = ["--seed", "4", "--demos", str(demo_file), "--num-envs", "2", *TINY]
    straight, split = tmp_path / "straight", tmp_path / "split"
    assert train_main([*common, "--episodes", "6", "--out", str(straight)]) == 0
    assert train_main([*common, "--episodes", "3", "--out", str(split)]) == 0
    assert train_main(["--resume", str(split), "--episodes", "6"]) == 0
    assert rows(straight) == rows(split)
    a = checkpoint.load(straight / "checkpoint.pt")["learner"]["actor"]
    b = checkpoint.load(split / "checkpoint.pt")["learner"]["actor"]
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_nan_loss_stops_and_keeps_the_last_good_checkpoint(
    demo_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    settings = TrainSettings(
        episodes=8, seed=2, demos=str(demo_file), hidden=32, batch_size=32, demo_batch_size=32,
        learning_starts=32, buffer_size=5000, eval_every=0, checkpoint_every=2,
    )  # fmt: skip
    trainer = Trainer(settings, tmp_path / "run")
    original = Learner.update
    calls = {"n": 0}

    def poisoned(self: Learner, rl: object, demo: object) -> None:
        calls["n"] += 1
        original(self, rl, demo)  # type: ignore[arg-type]
        if calls["n"] > 150:
            self.stats += float("nan")

    monkeypatch.setattr(Learner, "update", poisoned)
    with pytest.raises(TrainingDivergedError, match="non-finite"):
        trainer.run(progress=False)
    saved = checkpoint.load(tmp_path / "run" / "checkpoint.pt")
    assert saved["counters"]["episodes"] >= 2
    assert all(torch.isfinite(v).all() for v in saved["learner"]["actor"].values())


def test_evaluate_cli_writes_the_table_row(demo_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert train_main(["--method", "bc", "--episodes", "2", "--demos", str(demo_file), "--out", str(out), *TINY]) == 0
    summary = tmp_path / "eval.json"
    assert evaluate_main([str(out), "--episodes", "20", "--seed", "3", "--json", str(summary)]) == 0
    result = json.loads(summary.read_text())
    assert {"episodes", "success", "fail", "success_rate", "outcomes"} <= set(result)
    assert len(result["episode_outcomes"]) == result["episodes"]
    assert result["episodes"] == 20 and result["success"] + result["fail"] == 20
    assert sum(result["outcomes"].values()) == 20
    assert "success rate" in capsys.readouterr().out
    # The same seed gives the same row; evaluation never touches training's scenarios.
    assert evaluate_main([str(out), "--episodes", "20", "--seed", "3", "--json", str(summary)]) == 0
    assert json.loads(summary.read_text()) == result


def test_bad_input_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert train_main(["--resume", str(tmp_path / "nowhere")]) == 2
    assert "no checkpoint" in capsys.readouterr().err
    assert evaluate_main([str(tmp_path / "missing.pt")]) == 2
    assert train_main(["--method", "bc", "--qnfd", "--out", str(tmp_path / "bc")]) == 2
    assert "QNfD" in capsys.readouterr().err
    assert not (tmp_path / "bc").exists()
