"""``python -m qcsac.demos`` writes the dataset and its summary; the built-in set is
made once and then reused from the cache."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from qcsac import _cache
from qcsac.demos import builtin, load
from qcsac.demos.__main__ import main


def test_cli_writes_dataset_and_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, summary_path = tmp_path / "demos.npz", tmp_path / "summary.json"
    args = ["--episodes", "6", "--seed", "3", "--out", str(out), "--json", str(summary_path), "--set", "gain_bias=0.1"]
    assert main(args) == 0
    summary = json.loads(summary_path.read_text())
    assert {"episodes", "steps", "success_rate", "outcomes"} <= set(summary)
    data = load(out)
    assert summary["episodes"] == data.num_episodes == 6
    assert summary["steps"] == data.num_steps
    assert sum(summary["outcomes"].values()) == 6
    assert data.settings["demonstrator"]["gain_bias"] == 0.1
    assert json.loads(capsys.readouterr().out) == summary


def test_cli_runs_as_a_module(tmp_path: Path) -> None:
    out, summary_path = tmp_path / "d.npz", tmp_path / "s.json"
    command = [sys.executable, "-m", "qcsac.demos", "--episodes", "2", "--seed", "0", "--out", str(out)]
    subprocess.run([*command, "--json", str(summary_path), "--competent"], check=True, capture_output=True)
    assert json.loads(summary_path.read_text())["episodes"] == 2


def test_cli_refuses_unknown_settings(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--episodes", "1", "--out", str(tmp_path / "d.npz"), "--set", "bravery=1"]) == 2
    assert "unknown demonstrator settings" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_builtin_set_is_made_once_and_cached(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(_cache.CACHE_ENV, str(tmp_path))
    monkeypatch.setattr(builtin, "BUILTIN_EPISODES", 3)
    path = builtin.builtin_path("v3")
    assert path.parent == tmp_path and load(path).num_episodes == 3
    made = path.stat().st_mtime_ns
    assert builtin.builtin_path("v3") == path and path.stat().st_mtime_ns == made
    path.write_bytes(b"damaged")
    assert load(builtin.builtin_path("v3")).num_episodes == 3
    assert load(path).settings["seed"] == builtin.BUILTIN_SEED
    # Each version has its own set, recorded under its rules and saying which.
    v2 = builtin.builtin_path("v2")
    assert v2 != path and load(v2).benchmark == "v2" and load(path).benchmark == "v3"


def test_cache_dir_defaults_to_the_checkout(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(_cache.CACHE_ENV, raising=False)
    assert _cache.cache_dir().parts[-2:] == ("data", "cache") or _cache.cache_dir().name == "qcsac"
    assert os.path.isabs(_cache.cache_dir())


def test_v2s_built_in_set_is_the_one_the_study_trained_on(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Made afresh, v2's built-in set is byte for byte the file whose digest every v2 study
    # run recorded: a v2 record leaves its version unsaid, as before versions were named.
    import json

    from qcsac._io import file_digest

    monkeypatch.setenv(_cache.CACHE_ENV, str(tmp_path))
    config = Path(__file__).resolve().parents[1] / "results/study-v2/runs/qcsac-full-s0-5a8727/config.json"
    recorded = json.loads(config.read_text())["digests"]["demo_set_sha256"]
    assert file_digest(builtin.builtin_path("v2")) == recorded
    assert "benchmark" not in load(builtin.builtin_path("v2")).settings
