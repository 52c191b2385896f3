"""``--update-path auto`` times the eager and fused steps, takes fused only where it is at
least 1.1× faster, and records the check in config.json; the default stays eager."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from qcsac.learn import update_check
from qcsac.learn.settings import TrainSettings
from qcsac.train import main as train_main

TINY = ["--method", "qcsac", "--episodes", "2", "--hidden", "16", "--batch-size", "32", "--demo-batch-size", "32"]
TINY += ["--learning-starts", "32", "--eval-every", "0", "--checkpoint-every", "0"]


def test_the_measured_check_chooses_by_its_ratio() -> None:
    settings = TrainSettings(hidden=8, batch_size=16, demo_batch_size=16, learning_starts=16)
    check = update_check.measure(settings, seconds=0.1)
    assert check["eager_updates_per_s"] > 0 and check["fused_updates_per_s"] > 0
    ratio = check["fused_updates_per_s"] / check["eager_updates_per_s"]
    assert check["fused_speedup"] == pytest.approx(ratio, rel=1e-2)
    assert check["chose"] == ("fused" if check["fused_speedup"] >= update_check.AUTO_MIN_SPEEDUP else "eager")


@pytest.mark.slow
@pytest.mark.parametrize(("speedup", "chose"), [(1.5, "fused"), (1.05, "eager")])
def test_auto_is_recorded_and_followed(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, speedup: float, chose: str
) -> None:
    def stub(settings: TrainSettings, seconds: float = 0.6, rounds: int = 3) -> dict[str, Any]:
        assert settings.update_path == "eager"  # measured from the eager settings of the run
        return {"eager_updates_per_s": 100.0, "fused_updates_per_s": 100.0 * speedup, "fused_speedup": speedup,
                "min_speedup": 1.1, "chose": "fused" if speedup >= 1.1 else "eager"}  # fmt: skip

    monkeypatch.setattr(update_check, "measure", stub)
    out = tmp_path / "run"
    assert train_main([*TINY, "--update-path", "auto", "--out", str(out)]) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["settings"]["update_path"] == chose
    assert config["hardware"]["update_path_check"]["fused_speedup"] == speedup


@pytest.mark.slow
def test_the_default_is_eager_and_measures_nothing(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    def never(*args: object, **kwargs: object) -> dict[str, Any]:
        raise AssertionError("the default must not measure")

    monkeypatch.setattr(update_check, "measure", never)
    out = tmp_path / "run"
    assert train_main([*TINY, "--out", str(out)]) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["settings"]["update_path"] == "eager"
    assert "update_path_check" not in config["hardware"]
