"""``tools/shadow_update.py`` on a tiny QC-SAC run: the fused step, taken beside the eager
one from the same state on the same batches all along the run, lands within fp32
round-off of it, draws the same noise, and leaves the eager run itself unchanged."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import pytest

from helpers import run_metrics
from qcsac import demos
from qcsac.learn.settings import TrainSettings
from qcsac.learn.trainer import Trainer

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


def shadow_tool() -> ModuleType:
    spec = importlib.util.spec_from_file_location("shadow_update", ROOT / "tools" / "shadow_update.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_fused_step_shadows_the_eager_one_along_a_run(tmp_path: Path) -> None:
    path = tmp_path / "demos.npz"
    demos.save(path, demos.generate(episodes=4, seed=0))
    settings = TrainSettings(method="qcsac", hidden=16, batch_size=16, demo_batch_size=16, learning_starts=16,
                             episodes=6, eval_every=0, seed=5, demos=str(path))  # fmt: skip
    plain = Trainer(settings, tmp_path / "plain")
    plain.run(progress=False)
    shadowed = Trainer(settings, tmp_path / "shadowed")
    shadow = shadow_tool().attach(shadowed, every=25)
    shadowed.run(progress=False)
    assert len(shadow.checks) >= 4 and shadow.checks[-1]["episode"] >= 1
    for check in shadow.checks:
        assert check["same_noise"]
        for name in ("actor", "critic", "log_alpha"):
            assert check[f"{name}_gap_per_step"] < 1e-3, check  # round-off; a different step is of order 1
    assert run_metrics(tmp_path / "shadowed") == run_metrics(tmp_path / "plain")
