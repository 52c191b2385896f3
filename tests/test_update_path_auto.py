"""``--update-path auto`` times the eager and fused steps, takes fused only where it is at
least 1.1× faster, and records the check in config.json. Given no path, a v3 run on the CPU
in fp32 of at least 200 episodes is measured the same way (the fast path is the v3 default
where it pays); v2 runs, GPU runs, bf16 runs and short runs keep eager, unmeasured."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from qcsac.learn import update_check
from qcsac.learn.settings import TrainSettings
from qcsac.train import main as train_main
from qcsac.train import resolve_update_path

TINY = ["--method", "qcsac", "--episodes", "2", "--hidden", "16", "--batch-size", "32", "--demo-batch-size", "32"]
TINY += ["--learning-starts", "32", "--eval-every", "0", "--checkpoint-every", "0"]


def test_the_measured_check_chooses_by_its_ratio() -> None:
    settings = TrainSettings(hidden=8, batch_size=16, demo_batch_size=16, learning_starts=16)
    check = update_check.measure(settings, seconds=0.1)
    assert check["eager_updates_per_s"] > 0 and check["fused_updates_per_s"] > 0
    ratio = check["fused_updates_per_s"] / check["eager_updates_per_s"]
    assert check["fused_speedup"] == pytest.approx(ratio, rel=1e-2)
    assert check["chose"] == ("fused" if check["fused_speedup"] >= update_check.AUTO_MIN_SPEEDUP else "eager")


def stubbed(monkeypatch: pytest.MonkeyPatch, speedup: float) -> list[TrainSettings]:
    """``update_check.measure`` replaced by one that reports ``speedup``; the settings it was
    asked to measure are appended to the returned list."""
    asked: list[TrainSettings] = []

    def stub(settings: TrainSettings, seconds: float = 0.6, rounds: int = 3) -> dict[str, Any]:
        assert settings.update_path == "eager"  # measured from the eager settings of the run
        asked.append(settings)
        return {"eager_updates_per_s": 100.0, "fused_updates_per_s": 100.0 * speedup, "fused_speedup": speedup,
                "min_speedup": 1.1, "chose": "fused" if speedup >= 1.1 else "eager"}  # fmt: skip

    monkeypatch.setattr(update_check, "measure", stub)
    return asked


@pytest.mark.parametrize(
    ("given", "measured"),
    [
        ({}, True),  # v3, the CPU, fp32, 3,000 episodes: new work, measured
        ({"episodes": 200}, True),
        ({"episodes": 199}, False),  # the check would cost more than it saves
        ({"benchmark": "v2"}, False),  # the study's benchmark keeps its path
        ({"precision": "bf16"}, False),
        ({"update_path": "eager"}, False),  # a path given is a path taken
        ({"update_path": "fused"}, False),
        ({"update_path": "auto", "benchmark": "v2", "episodes": 2}, True),  # auto asked for is measured anywhere
    ],
)
def test_which_runs_the_default_measures(
    monkeypatch: pytest.MonkeyPatch, given: dict[str, Any], measured: bool
) -> None:
    asked = stubbed(monkeypatch, 1.5)
    before, by_default = given.get("update_path", "eager"), "update_path" not in given
    check = resolve_update_path(given)
    assert (check is not None) == measured == bool(asked)
    if check is not None:
        assert check["by_default"] == by_default
    assert given.get("update_path", "eager") == ("fused" if measured else before)


@pytest.mark.slow
@pytest.mark.parametrize(("speedup", "chose"), [(1.5, "fused"), (1.05, "eager")])
def test_auto_is_recorded_and_followed(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, speedup: float, chose: str
) -> None:
    stubbed(monkeypatch, speedup)
    out = tmp_path / "run"
    assert train_main([*TINY, "--update-path", "auto", "--out", str(out)]) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["settings"]["update_path"] == chose
    assert config["hardware"]["update_path_check"]["fused_speedup"] == speedup
    assert config["hardware"]["update_path_check"]["by_default"] is False


@pytest.mark.slow
def test_the_v3_default_is_measured_recorded_and_followed(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    asked = stubbed(monkeypatch, 1.5)
    monkeypatch.setattr(update_check, "AUTO_DEFAULT_MIN_EPISODES", 2)  # TINY's run counts as long
    out = tmp_path / "run"
    assert train_main([*TINY, "--out", str(out)]) == 0
    assert len(asked) == 1 and asked[0].benchmark == "v3"
    config = json.loads((out / "config.json").read_text())
    assert config["settings"]["update_path"] == "fused"
    assert config["hardware"]["update_path_check"]["by_default"] is True
    assert "update path: fused (the v3 default, measured" in capsys.readouterr().out


@pytest.mark.slow
def test_a_short_run_given_no_path_is_eager_and_measures_nothing(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    asked = stubbed(monkeypatch, 1.5)
    out = tmp_path / "run"
    assert train_main([*TINY, "--out", str(out)]) == 0
    assert asked == []
    config = json.loads((out / "config.json").read_text())
    assert config["settings"]["update_path"] == "eager"
    assert "update_path_check" not in config["hardware"]
