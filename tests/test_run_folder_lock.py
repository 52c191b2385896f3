"""One trainer per run folder: a second ``train`` on a folder a live process trains in is
refused in one line naming that process (exit 2, nothing touched), the lock goes when its
owner ends (SIGTERM included: exit 143), and a lock left by a dead process is taken over."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import run_metrics
from qcsac import demos
from qcsac.learn.run_lock import LOCK, RunFolderBusyError, RunLock

TINY = ["--hidden", "16", "--batch-size", "16", "--demo-batch-size", "16", "--learning-starts", "16",
        "--eval-every", "0", "--seed", "2"]  # fmt: skip


@pytest.fixture(scope="module")
def demo_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("demos") / "demos.npz"
    demos.save(path, demos.generate(episodes=4, seed=0))
    return path


def train(*args: str) -> subprocess.CompletedProcess[str]:
    command = [sys.executable, "-m", "qcsac.train", *args]
    return subprocess.run(command, capture_output=True, text=True, check=False, timeout=300)


def dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_a_lock_is_exclusive_and_a_dead_owners_lock_is_taken_over(tmp_path: Path) -> None:
    (tmp_path / LOCK).write_text(f"{dead_pid()}\n")  # what a killed run leaves
    first = RunLock(tmp_path)
    first.acquire()
    assert (tmp_path / LOCK).read_text() == f"{os.getpid()}\n"
    with pytest.raises(RunFolderBusyError, match=f"in use by process {os.getpid()}"):
        RunLock(tmp_path).acquire()
    first.release()
    assert not (tmp_path / LOCK).exists()
    again = RunLock(tmp_path)
    again.acquire()
    again.release()


@pytest.mark.slow
@pytest.mark.skipif(os.name != "posix", reason="POSIX signals and flock")
def test_a_second_train_on_a_live_run_is_refused_naming_its_process(demo_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    command = [sys.executable, "-m", "qcsac.train", "--demos", str(demo_file), "--out", str(out), *TINY,
               "--episodes", "100000", "--checkpoint-every", "2"]  # fmt: skip
    first = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 120
        while not ((out / "checkpoint.pt").exists() and len(run_metrics(out)) >= 2) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert (out / LOCK).read_text().strip() == str(first.pid)
        for second in (
            train("--resume", str(out)),
            train("--demos", str(demo_file), "--out", str(out), "--force", *TINY, "--episodes", "3"),
        ):
            assert second.returncode == 2, second.stderr
            assert second.stderr.count("\n") == 1 and f"in use by process {first.pid}" in second.stderr
        assert first.poll() is None, "the refused commands must leave the live run alone"
    finally:
        first.send_signal(signal.SIGTERM)
        _, err = first.communicate(timeout=120)
    assert first.returncode == 128 + signal.SIGTERM, err
    assert not (out / LOCK).exists()
    stopped_at = len(run_metrics(out))
    (out / LOCK).write_text(f"{dead_pid()}\n")  # as if it had been killed with SIGKILL
    resumed = train("--resume", str(out), "--episodes", str(stopped_at + 1))
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming from episode {stopped_at}" in resumed.stdout
    assert not (out / LOCK).exists()


@pytest.mark.slow
def test_a_resume_before_the_first_checkpoint_names_the_live_owner(demo_file: Path, tmp_path: Path) -> None:
    """Not "no checkpoint": the run is alive, it just has not written one yet."""
    out = tmp_path / "run"
    command = [sys.executable, "-m", "qcsac.train", "--demos", str(demo_file), "--out", str(out), *TINY,
               "--episodes", "100000", "--checkpoint-every", "100000"]  # fmt: skip
    first = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not (out / LOCK).exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not (out / "checkpoint.pt").exists()
        second = train("--resume", str(out))
        assert second.returncode == 2 and f"in use by process {first.pid}" in second.stderr, second.stderr
        assert "no checkpoint" not in second.stderr
    finally:
        first.send_signal(signal.SIGTERM)
        first.communicate(timeout=120)
