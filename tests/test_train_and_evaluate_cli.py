"""The training and evaluation command lines (README, docs/learners.md) with tiny budgets:
every method × ablation runs, a resumed run equals an uninterrupted one, a NaN loss stops
the run and keeps the last good checkpoint, and the evaluation summary has the documented
keys."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from helpers import run_metrics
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
    logged = run_metrics(out)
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
    assert run_metrics(straight) == run_metrics(split)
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


@pytest.mark.parametrize(
    ("flags", "words"),
    [
        (["--buffer-size", "10"], "cannot hold one batch"),
        (["--batch-size", "100000"], "less than batch_size"),
        (["--learning-starts", "-1"], "learning_starts must be at least 0"),
        (["--episodes", "1", "--learning-starts", "700"], "beyond the run's reach"),
        (["--eval-episodes", "0"], "eval_episodes must be at least 1"),
        (["--eval-episodes", "-1"], "eval_episodes must be at least 1"),
        (["--initial-alpha", "-1"], "initial_alpha must be a positive number"),
        (["--initial-alpha", "0"], "initial_alpha must be a positive number"),
        (["--checkpoint-every", "-1"], "checkpoint_every must be at least 0"),
        (["--buffer-size", "100000000"], "(the replay buffer alone) needs about"),
        (["--config", "not json"], "not JSON"),
    ],
)
def test_settings_that_cannot_train_are_refused_before_anything_is_written(
    flags: list[str], words: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    code = train_main([*flags, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and words in err, err
    assert not out.exists()


def test_folders_that_cannot_be_written_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for out in (a_file, a_file / "run", Path("/sys/qcsac-run")):
        assert train_main(["--episodes", "1", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "error" in err, err
    assert a_file.read_text() == "x"


def test_bf16_without_matrix_units_is_refused_unless_forced(
    demo_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from qcsac.learn import hardware

    # An AVX2-only CPU, whatever CPU runs the suite (tests/test_precision_per_cpu_kind.py has the others).
    avx2 = {"cpu": "AMD EPYC", "torch_cpu_capability": "AVX2", "amx_bf16": False, "avx512_bf16": False}
    slow = {"fp32_gflops": 77.0, "bf16_gflops": 1.5, "bf16_speedup": 1.5 / 77.0}
    monkeypatch.setattr(hardware, "capability", lambda: dict(avx2))
    monkeypatch.setattr(hardware, "measure_bf16", lambda seconds=0.3, device="cpu": dict(slow))
    base = ["--episodes", "1", "--demos", str(demo_file), *TINY]
    assert train_main([*base, "--precision", "bf16", "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert "51.3x slower" in err and "--precision fp32" in err and not (tmp_path / "a").exists()
    assert train_main([*base, "--precision", "bf16", "--force-precision", "--out", str(tmp_path / "b")]) == 0
    # auto measures and picks fp32 here, says so once; config.json records the check and the CPU.
    capsys.readouterr()
    assert train_main([*base, "--precision", "auto", "--out", str(tmp_path / "c")]) == 0
    chose = [line for line in capsys.readouterr().out.splitlines() if line.startswith("--precision auto")]
    assert chose == ["--precision auto: fp32 (a bf16 matmul measured 0.02x fp32's speed here)"]
    config = json.loads((tmp_path / "c" / "config.json").read_text())
    assert config["settings"]["precision"] == "fp32"
    assert config["hardware"]["precision_check"]["chose"] == "fp32"
    assert config["hardware"]["cpu"] and "amx_bf16" in config["hardware"]
    assert config["hardware"]["torch_threads"] == 1


def test_a_run_without_gradient_steps_says_so(
    demo_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    flags = ["--episodes", "1", "--learning-starts", "300", "--demos", str(demo_file), "--out", str(out)]
    assert train_main([*flags, "--hidden", "16", "--eval-every", "0"]) == 0
    err = capsys.readouterr().err
    assert "no gradient step was taken" in err
    assert checkpoint.load(out / "policy.pt")["updates"] == 0
    load_policy(out)
    assert "untrained actor" in capsys.readouterr().err


def test_help_is_plain_text(capsys: pytest.CaptureFixture[str]) -> None:
    assert train_main(["--help"]) == 0
    text = capsys.readouterr().out
    assert ":data:" not in text and "``" not in text and "--threads" in text
    # "--threads": torch's, one per process, and the description says why, citing the measurement.
    flat = " ".join(text.split())
    assert "torch threads of the learner" in flat and "run two processes of one thread each" in flat
    assert "docs/learners.md" in flat


def test_evaluate_takes_a_run_folder_its_policy_and_its_checkpoint(demo_file: Path, tmp_path: Path) -> None:
    # A training checkpoint is a zip file too: it must not be taken for an SB3 model.
    out = tmp_path / "run"
    assert train_main(["--episodes", "2", "--demos", str(demo_file), "--out", str(out), *TINY]) == 0
    scores = []
    for target in (out, out / "policy.pt", out / "checkpoint.pt"):
        summary = tmp_path / f"{target.name}.json"
        assert evaluate_main([str(target), "--episodes", "3", "--no-oracle", "--json", str(summary)]) == 0
        scores.append(json.loads(summary.read_text())["episode_outcomes"])
    assert scores[0] == scores[1] == scores[2]
