"""A run folder never loses or mixes data, and ``train`` explains every user mistake.

- ``--out`` onto an existing run refuses (naming ``--resume`` and ``--force``); ``--force``
  replaces it whole.
- ``--resume`` keeps the saved target and settings; a conflicting flag, or fewer episodes
  than the run has trained, is an error naming it, with nothing rewritten.
- A resume removes stale temporary files, falls back to the previous checkpoint when the
  latest is unreadable (saying so), and TensorBoard drops the events after the checkpoint.
- Ctrl-C and SIGTERM write a checkpoint and exit with 128 + the signal (130, 143), leaving no lock.
- config.json records the git revision, a dirty flag and sha256 digests of the simulator
  config and the demo set (a Minari dataset's by content); a demo set that cannot be read
  leaves no folder behind.
- stdout says what the run is, a resume's episode, and ends with the run's summary and the
  command to run next; ``--json`` writes it for machines.
- Without a terminal, a status line every ``--status-every`` episodes and each held-out
  evaluation appear on stderr.
- ``--help`` documents every setting with its default, from the settings' own docstrings.
- Mistakes are one line on stderr, exit code 2, nothing written (``--debug``: the traceback).
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import torch

from helpers import run_metrics
from qcsac import demos
from qcsac._cli import plain
from qcsac.learn import checkpoint
from qcsac.learn.settings import TrainSettings, field_docs
from qcsac.learn.trainer import Trainer
from qcsac.sim import DEFAULT_BENCHMARK, BatchSim, config_digest
from qcsac.train import build_parser
from qcsac.train import main as train_main

TINY = ["--hidden", "16", "--batch-size", "16", "--demo-batch-size", "16", "--learning-starts", "16",
        "--eval-every", "0", "--checkpoint-every", "2", "--seed", "2"]  # fmt: skip


@pytest.fixture(scope="module")
def demo_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("demos") / "demos.npz"
    demos.save(path, demos.generate(episodes=4, seed=0))
    return path


def train(demo_file: Path, out: Path, *flags: str) -> int:
    return train_main(["--demos", str(demo_file), "--out", str(out), *TINY, *flags])


def test_out_onto_an_existing_run_refuses_and_force_replaces_it(
    demo_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert train(demo_file, out, "--episodes", "2") == 0
    before = (out / "metrics.csv").read_text()
    capsys.readouterr()
    assert train(demo_file, out, "--episodes", "3") == 2
    err = capsys.readouterr().err
    assert "--resume" in err and "--force" in err and len(err.strip().splitlines()) == 1
    assert (out / "metrics.csv").read_text() == before
    (out / "tb" / "stale.marker").write_text("")
    assert train(demo_file, out, "--episodes", "3", "--force") == 0
    assert len(run_metrics(out)) == 3 and not (out / "tb" / "stale.marker").exists()


def stop_after(monkeypatch: pytest.MonkeyPatch, iterations: int) -> None:
    """Makes the next run act as if Ctrl-C came after ``iterations`` loop iterations."""
    original = Trainer._iteration
    calls = {"n": 0}

    def iteration(self: Trainer, start: float) -> list[dict[str, Any]]:
        calls["n"] += 1
        if calls["n"] == iterations:
            self.stop_signal = "SIGINT"
        return original(self, start)

    monkeypatch.setattr(Trainer, "_iteration", iteration)


def test_resume_keeps_the_target_and_rejects_conflicting_flags(
    demo_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    stop_after(monkeypatch, 60)
    assert train(demo_file, out, "--episodes", "5") == 130
    assert "SIGINT: stopped at episode" in capsys.readouterr().err
    monkeypatch.undo()
    stopped = run_metrics(out)
    assert 0 < len(stopped) < 5
    assert train_main(["--resume", str(out), "--seed", "9", "--hidden", "64", "--status-every", "3"]) == 2
    err = capsys.readouterr().err
    assert "seed (saved 2, given 9)" in err and "hidden (saved 16, given 64)" in err and "status-every" not in err
    assert run_metrics(out) == stopped
    assert train_main(["--resume", str(out)]) == 0
    assert len(run_metrics(out)) == 5, "the saved target of 5 episodes holds"
    assert train_main(["--resume", str(out), "--episodes", "6"]) == 0
    assert len(run_metrics(out)) == 6
    config = json.loads((out / "config.json").read_text())
    assert config["settings"]["episodes"] == 6 and [r["episode"] for r in config["resumes"]] == [len(stopped), 5]


def test_resume_with_fewer_episodes_than_trained_is_refused_and_rewrites_nothing(
    demo_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert train(demo_file, out, "--episodes", "3") == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    capsys.readouterr()
    assert train_main(["--resume", str(out), "--episodes", "2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "already trained 3 episodes" in err and "--episodes 3 or more" in err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


def test_stdout_tells_the_run_and_its_end_and_json_keeps_the_summary(
    demo_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, summary = tmp_path / "run", tmp_path / "summary.json"
    flags = ["--episodes", "2", "--eval-every", "2", "--eval-episodes", "2", "--json", str(summary)]
    assert train(demo_file, out, *flags) == 0
    lines = capsys.readouterr().out.splitlines()
    assert not any(line.startswith("{") for line in lines), "settings live in config.json, not on stdout"
    assert str(out / "config.json") in lines[0] and "2 episodes" in lines[0]
    assert lines[-4].startswith("trained 2 episodes (") and "env steps" in lines[-4]
    assert lines[-3].startswith("held-out success: ") and "of 2 scenarios (episode 2)" in lines[-3]
    assert lines[-2] == f"policy: {out / 'policy.pt'}"
    assert lines[-1] == f"next: python -m qcsac.evaluate {out}"
    data = json.loads(summary.read_text())
    assert {"episodes", "env_steps", "updates", "wall_s", "out"} <= set(data)  # what the sweep reads
    assert data["episodes"] == 2 and data["policy"] == str(out / "policy.pt") and data["held_out_episode"] == 2
    assert 0.0 <= data["held_out_success_rate"] <= 1.0
    assert train_main(["--resume", str(out), "--episodes", "3", "--eval-every", "0"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1] == f"resuming from episode 2 (env step {data['env_steps']})"
    assert sum("resuming" in line for line in lines) == 1


def test_a_missing_resume_or_demo_set_is_one_line_without_a_stray_suffix(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert train_main(["--resume", str(tmp_path / "nowhere")]) == 2
    missing = tmp_path / "nowhere" / "checkpoint.pt"
    assert capsys.readouterr().err == f"python -m qcsac.train: error: no checkpoint at {missing}\n"
    out = tmp_path / "run"
    assert train_main(["--demos", str(tmp_path / "b5"), "--out", str(out), "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.rstrip().endswith("local dataset id)") and str(out) not in err
    assert not out.exists()


def scalars(tb: Path, tag: str) -> list[tuple[int, float]]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(tb))
    acc.Reload()
    return [(e.step, e.value) for e in acc.Scalars(tag)]


def raw_values(tb: Path, tag: str) -> list[float]:
    """Every value of ``tag`` in every event file, with no purge applied."""
    from tensorboard.backend.event_processing.event_file_loader import EventFileLoader
    from tensorboard.util import tensor_util

    values = []
    for path in sorted(tb.glob("events.out.tfevents.*")):
        for event in EventFileLoader(str(path)).Load():
            for v in event.summary.value:
                if v.tag == tag:
                    values.append(float(tensor_util.make_ndarray(v.tensor)) if v.HasField("tensor") else v.simple_value)
    return values


@pytest.mark.slow
def test_corrupt_checkpoint_falls_back_stale_files_go_and_tensorboard_is_cut_back(
    demo_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    straight, split = tmp_path / "straight", tmp_path / "split"
    assert train(demo_file, straight, "--episodes", "4") == 0
    assert train(demo_file, split, "--episodes", "3") == 0  # checkpoints at episodes 2 and 3
    (split / CHECKPOINT_NAME).write_bytes(b"torn write")
    stale = split / ".checkpoint.pt.x1y2.tmp"
    stale.write_bytes(b"\0" * 1000)
    capsys.readouterr()
    assert train_main(["--resume", str(split), "--episodes", "4"]) == 0
    assert "previous checkpoint checkpoint.prev.pt (episode 2)" in capsys.readouterr().err
    assert not stale.exists()
    assert run_metrics(split) == run_metrics(straight)
    # Episode 3 was logged twice; the purge keeps only the resumed run's events.
    logged = scalars(split / "tb", "train/return")
    # TensorBoard's x-axis is env steps; the episode is a scalar of its own.
    assert [step for step, _ in logged] == [int(r["env_steps"]) for r in run_metrics(straight)]
    assert logged == scalars(straight / "tb", "train/return")
    assert [value for _, value in scalars(split / "tb", "train/episode")] == [1, 2, 3, 4]
    # Read raw, as any reader other than TensorBoard's does: no episode twice either.
    assert sorted(raw_values(split / "tb", "train/episode")) == [1, 2, 3, 4]


CHECKPOINT_NAME = "checkpoint.pt"


@pytest.mark.slow
@pytest.mark.skipif(os.name != "posix", reason="POSIX signals")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_writes_a_checkpoint_and_exits_128_plus_its_number(
    sig: signal.Signals, demo_file: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "qcsac.train", "--demos", str(demo_file), "--out", str(out), *TINY,
           "--episodes", "100000", "--checkpoint-every", "1000"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not ((out / "metrics.csv").exists() and len(run_metrics(out)) >= 2) and time.monotonic() < deadline:
        time.sleep(0.2)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + sig.value, err  # 143 for SIGTERM, 130 for SIGINT
    assert f"{sig.name}: stopped at episode" in err and "Traceback" not in err
    assert not (out / ".lock").exists()
    saved = checkpoint.load(out / CHECKPOINT_NAME)
    assert saved["counters"]["episodes"] == len(run_metrics(out)) >= 2


def test_config_json_records_provenance(demo_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert train(demo_file, out, "--episodes", "1", "--config", '{"road": {"friction": 0.6}}') == 0
    config = json.loads((out / "config.json").read_text())
    versions, digests = config["versions"], config["digests"]
    assert len(versions["git_revision"]) == 40 or versions["git_revision"] == "unknown"
    assert versions["git_dirty"] in (True, False, None)
    # One digest of the simulator everywhere: the benchmark version and the full config.
    sim_config = BatchSim(1, seed=0, config={"road": {"friction": 0.6}}).config()
    # A new run is on the default version, and says so.
    assert config["settings"]["benchmark"] == DEFAULT_BENCHMARK == "v3"
    body = json.dumps({"benchmark": "v3", "config": sim_config}, sort_keys=True)
    digest = config_digest(sim_config, benchmark="v3")
    assert digests["sim_config_sha256"] == hashlib.sha256(body.encode()).hexdigest() == digest
    assert digest != config_digest(sim_config, benchmark="v2")
    assert digests["demo_set_sha256"] == hashlib.sha256(demo_file.read_bytes()).hexdigest()


def test_minari_demos_by_id_and_by_folder_with_a_content_digest(
    demo_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("minari")
    pytest.importorskip("h5py")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    data = demos.load(demo_file)
    by_id = demos.to_minari(data, dataset_id="qcsac/test/demos-v0")
    folder = demos.to_minari(data, tmp_path / "exported")
    digests = []
    for source, out in (("qcsac/test/demos-v0", tmp_path / "a"), (str(folder), tmp_path / "b")):
        assert train_main(["--demos", source, "--out", str(out), *TINY, "--episodes", "1"]) == 0
        recorded = json.loads((out / "config.json").read_text())["digests"]
        assert recorded["demo_set_path"] == source and recorded["demo_set_digest_of"] == "content"
        digests.append(recorded["demo_set_sha256"])
    # The same data exported twice is the same digest, whatever bytes HDF5 wrote.
    assert digests[0] == digests[1] == data.content_digest() == demos.load(by_id).content_digest()
    # A folder that is not a dataset: one line, and no run folder left behind.
    (tmp_path / "empty").mkdir()
    assert train_main(["--demos", str(tmp_path / "empty"), "--out", str(tmp_path / "c" / "run"), *TINY]) == 2
    assert not (tmp_path / "c").exists()


def test_a_failure_after_the_folder_was_made_leaves_no_folder(
    demo_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def full_disk(out: Path, config: dict[str, Any]) -> None:
        raise OSError(28, "No space left on device", str(out / "config.json"))

    monkeypatch.setattr("qcsac.learn.trainer.write_config", full_disk)
    out = tmp_path / "new" / "run"
    assert train(demo_file, out, "--episodes", "1") == 2
    assert capsys.readouterr().err.endswith(f"error: No space left on device: {out / 'config.json'}\n")
    assert not (tmp_path / "new").exists()


def test_status_lines_without_a_terminal(demo_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    flags = ["--episodes", "4", "--status-every", "2", "--eval-every", "2", "--eval-episodes", "2"]
    assert train(demo_file, out, *flags) == 0
    err = capsys.readouterr().err.splitlines()
    status = [line for line in err if line.startswith("episode ") and "steps/s" in line]
    assert [line.split(" |")[0] for line in status] == ["episode 2/4", "episode 4/4"]
    assert "held-out success" in status[-1]
    assert sum("held-out success" in line and "scenarios" in line for line in err) == 2


def test_help_documents_every_setting_with_its_default(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    defaults = TrainSettings()
    for name, doc in field_docs().items():
        doc = plain(doc)
        assert f"--{name.replace('_', '-')}" in text
        assert doc in text, name
        if name not in ("qnfd", "sddu", "demos"):
            assert f"{doc} (default: {json.dumps(getattr(defaults, name))})" in text, name
    assert "SPEC" not in text and ":data:" not in text


def corrupt_demos(tmp_path: Path) -> Path:
    path = tmp_path / "corrupt.npz"
    path.write_bytes(b"not an archive")
    return path


MISTAKES = {
    "config key typo": (["--config", '{"road": {"frictoin": 1.0}}'], "unknown setting `road.frictoin`"),
    "missing demos": (["--demos", "/nonexistent/demos.npz"], "no demonstration file"),
    "sac with demos": (["--method", "sac", "--demos", "x.npz"], "--demos has no effect on sac"),
    "bad setting": (["--gamma", "1.5"], "gamma must be in (0, 1)"),
    "cuda without GPU": (["--device", "cuda"], "no CUDA GPU"),
}


@pytest.mark.parametrize("mistake", [*MISTAKES, "corrupt demos"])
def test_mistakes_are_one_line_exit_2_and_write_nothing(
    mistake: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if mistake == "cuda without GPU" and torch.cuda.is_available():
        pytest.skip("this machine has a GPU")
    flags, expected = MISTAKES.get(mistake, (["--demos", str(corrupt_demos(tmp_path))], "corrupt.npz"))
    out = tmp_path / "run"
    assert train_main([*flags, "--out", str(out), *TINY]) == 2
    err = capsys.readouterr().err
    assert expected in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()
    assert train_main([*flags, "--out", str(out), *TINY, "--debug"]) == 2
    assert "Traceback" in capsys.readouterr().err


def test_a_torn_last_line_is_dropped_with_one_warning(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from qcsac import run_folder

    evals = tmp_path / run_folder.EVALS
    evals.write_text('{"episode": 1, "success_rate": 0.5}\n{"episode": 2, "succ')
    assert [r["episode"] for r in run_folder.read_jsonl(evals)] == [1]
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and str(evals) in err and "torn" in err
    metrics = tmp_path / run_folder.METRICS_FILE
    run_folder.write_metrics(metrics, [dict.fromkeys(run_folder.METRICS, 1)])
    metrics.write_text(metrics.read_text() + "2,40,3")
    assert len(run_folder.read_metrics(metrics)) == 1
    assert str(metrics) in capsys.readouterr().err
    # A bad line elsewhere is an error naming the file and line.
    evals.write_text('{"episode": 1}\nnot json\n{"episode": 3}\n')
    with pytest.raises(ValueError, match="line 2"):
        run_folder.read_jsonl(evals)


def test_resume_drops_a_torn_eval_line_and_rewrites_atomically(
    demo_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert train(demo_file, out, "--episodes", "2", "--eval-every", "1", "--eval-episodes", "2") == 0
    evals = out / "eval.jsonl"
    good = evals.read_text()
    evals.write_text(good + '{"episode": 3, "success_ra')
    capsys.readouterr()
    assert train_main(["--resume", str(out), "--episodes", "3"]) == 0
    assert "torn" in capsys.readouterr().err
    rows_ = [json.loads(line) for line in evals.read_text().splitlines()]
    assert [r["episode"] for r in rows_] == [1, 2, 3]
    assert not list(out.glob(".*.tmp"))


def test_the_status_rate_is_windowed_not_cumulative() -> None:
    # 1,000 steps/s for a minute before learning starts, then 20 steps/s: the rate the
    # status line shows follows the last 30 s, not the run's average since the start.
    from qcsac.learn.progress import Rate

    rate, t, steps = Rate(), 0.0, 0
    for _ in range(60):
        t, steps = t + 1.0, steps + 1000
        rate.add(t, steps)
    assert rate.fps == pytest.approx(1000.0)
    for _ in range(60):
        t, steps = t + 1.0, steps + 20
        fps = rate.add(t, steps)
    assert fps == pytest.approx(20.0) and 29.0 <= rate.window_s <= 31.0


def test_the_bar_restarts_when_learning_starts_and_counts_each_episode_once(monkeypatch: pytest.MonkeyPatch) -> None:
    import io
    import sys

    from qcsac.learn.progress import Progress

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    shown = Progress(total=10, done=0, learning=False, status_every=2, show=True)
    for k in range(10):
        row = {"return": float(k), "outcome": "success" if k % 2 else "spin", "length": 50}
        shown.episodes_ended([row], k, k + 1, env_steps=50 * (k + 1), updates=10 * (k >= 5), last_eval=None)
    shown.close()
    frames = [f for f in terminal.getvalue().replace("\r", "\n").splitlines() if "ep" in f]
    assert any(f.lstrip().startswith("50%") and "?ep/s" in f for f in frames)  # the ETA started over
    assert frames[-1].lstrip().startswith("100%") and "10/10" in frames[-1] and "succ 0.50" in frames[-1]


def test_a_damaged_checkpoint_is_never_rotated_over_the_good_previous_one(tmp_path: Path) -> None:
    """Each checkpoint corrupted in turn: a good one is always left on disk."""
    path = tmp_path / CHECKPOINT_NAME
    previous = tmp_path / "checkpoint.prev.pt"
    for episode in (1, 2):
        checkpoint.save_atomic(path, {"format": 1, "counters": {"episodes": episode}}, keep_previous=True)
    assert checkpoint.intact(path) and checkpoint.intact(previous)
    # The latest torn (as a resume that fell back finds it): the next write keeps the previous one.
    path.write_bytes(path.read_bytes()[:-40])
    assert not checkpoint.intact(path)
    checkpoint.save_atomic(path, {"format": 1, "counters": {"episodes": 3}}, keep_previous=True)
    assert checkpoint.load(previous)["counters"]["episodes"] == 1
    assert checkpoint.load(path)["counters"]["episodes"] == 3
    # The previous one damaged: the good latest moves over it at the next write.
    previous.write_bytes(b"bit rot")
    checkpoint.save_atomic(path, {"format": 1, "counters": {"episodes": 4}}, keep_previous=True)
    assert checkpoint.load(previous)["counters"]["episodes"] == 3


def test_with_both_checkpoints_unreadable_the_error_names_both(
    demo_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "run"
    assert train(demo_file, run, "--episodes", "3") == 0
    (run / CHECKPOINT_NAME).write_bytes(b"torn write")
    (run / "checkpoint.prev.pt").write_bytes(b"torn too")
    capsys.readouterr()
    assert train_main(["--resume", str(run), "--episodes", "4"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "checkpoint.pt is truncated" in err and "checkpoint.prev.pt is truncated" in err
    assert "no checkpoint of this run can be read" in err


def test_the_time_left_counts_env_steps_at_the_recent_episode_length(monkeypatch: pytest.MonkeyPatch) -> None:
    """Episodes lengthen as the policy learns: 97 left at the recent 300 steps each, at
    100 steps/s, are about 5 minutes, at most 10 at the 600-step time limit; before a rate is
    known (the first status line after a resume) the line says so instead of 0 steps/s."""
    from qcsac.learn import progress

    clock = iter(float(t) for t in range(1000))
    monkeypatch.setattr("qcsac.learn.progress.time.perf_counter", lambda: next(clock))
    shown = progress.Progress(total=200, done=99, learning=True, status_every=1, show=False, episode_steps=600)
    row = {"return": 1.0, "outcome": "success", "length": 300}
    shown.episodes_ended([row], 99, 100, env_steps=0, updates=1, last_eval=None)
    assert shown.eta() == "eta -" and shown._speed() == "rate - (one episode so far)"
    for k in range(1, 4):  # one episode of 300 steps every 3 s: 100 steps/s
        next(clock), next(clock)
        shown.episodes_ended([row], 99 + k, 100 + k, env_steps=300 * k, updates=1, last_eval=None)
    assert shown.rate.fps == pytest.approx(100.0)
    assert shown.eta() == "eta 5 min, at most 10 min"  # 97 episodes × 300 (or 600) steps at 100 steps/s
