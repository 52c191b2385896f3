"""Helpers the tests share (imported as ``from helpers import …``; conftest.py only
configures pytest): the env id, lossless-dataset and run-state comparisons, and a run's
metrics without wall-clock time, and a scored run folder for the study's comparisons."""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

import qcsac
from qcsac._io import file_digest
from qcsac.demos import DemoDataset

ENV_ID = qcsac.ENV_ID


def assert_same_dataset(a: DemoDataset, b: DemoDataset) -> None:
    """Every field equal, arrays bit for bit and of the same dtype (a lossless round trip)."""
    for f in dataclasses.fields(DemoDataset):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype, f.name
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        else:
            assert x == y, f.name


WALL_CLOCK = frozenset({"wall", "wall_s"})
"""Keys of a run's state that hold wall time: the only ones a resumed run may differ in."""


def assert_same_run_state(a: Any, b: Any, where: str = "checkpoint", skip: frozenset[str] = WALL_CLOCK) -> None:
    """Two nested run states (checkpoint dicts) equal bit for bit, except the keys in ``skip``."""
    import torch

    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            if k not in skip:
                assert_same_run_state(a[k], b[k], f"{where}.{k}", skip)
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same_run_state(x, y, f"{where}[{i}]", skip)
    elif isinstance(a, torch.Tensor):
        assert torch.equal(a, b), where
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=where)
    else:
        assert a == b, where


def run_metrics(out: Path) -> list[dict[str, str]]:
    """A run's metrics.csv rows without the wall-clock column."""
    with (out / "metrics.csv").open() as f:
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)]


def learner_batch(n: int, g: Any, obs_size: int, action_size: int = 2) -> Any:
    """A random ``qcsac.learn.transitions.Batch`` of ``n`` rows from generator ``g``: observations
    in [0, 20), actions in [−0.9, 0.9), a done in about one row of ten (torch imported here,
    so the torch-free tests need not)."""
    import torch

    from qcsac.learn.transitions import Batch

    return Batch(
        torch.rand(n, obs_size, generator=g) * 20,
        torch.rand(n, action_size, generator=g) * 1.8 - 0.9,
        torch.randn(n, generator=g),
        torch.rand(n, obs_size, generator=g) * 20,
        (torch.rand(n, generator=g) < 0.1).float(),
    )


SCENARIOS = 20
"""Test scenarios of a :func:`scored_run`'s score."""


def scored_run(root: Path, name: str, successes: set[int], **score: object) -> Path:
    """A run folder with a policy file and a score of SCENARIOS test scenarios (v2, eval seed 0)
    that succeeds in ``successes``; ``score`` overrides the score's fields."""
    folder = root / name
    folder.mkdir(parents=True)
    (folder / "policy.pt").write_bytes(name.encode())
    outcomes = ["success" if i in successes else "collision" for i in range(SCENARIOS)]
    data = {"benchmark": "v2", "eval_seed": 0, "episodes": SCENARIOS, "config_digest": "abc",
            "policy_sha256": file_digest(folder / "policy.pt"), "episode_outcomes": outcomes} | score  # fmt: skip
    (folder / f"test-eval-s0-n{SCENARIOS}.json").write_text(json.dumps(data))
    return folder
