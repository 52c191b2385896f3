"""A run stopped at any checkpoint and resumed equals the uninterrupted run bit for bit:
metrics.csv, eval.jsonl, weights, optimiser states, temperature, sampling generator,
replay buffer, demonstration set, simulator, running episodes and torch's RNG. In every
configuration: FER on and off, the replay buffer wrapped or not, the demonstration set
grown by SDDU past its cap, and a stop in the middle of an episode (Ctrl-C / SIGTERM).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import pytest

from helpers import assert_same_run_state, run_metrics
from qcsac import demos
from qcsac.learn import checkpoint
from qcsac.learn.settings import TrainSettings
from qcsac.learn.trainer import Trainer, TrainingInterruptedError
from qcsac.run_folder import CHECKPOINT

EPISODES = 5
TINY: dict[str, Any] = {"hidden": 16, "batch_size": 16, "demo_batch_size": 16, "learning_starts": 16, "eval_every": 0,
        "checkpoint_every": 1, "num_envs": 2, "seed": 3}  # fmt: skip

CONFIGS: dict[str, dict[str, Any]] = {
    "qcsac-fer": {"method": "qcsac"},
    "qcsac-no-fer-wrapped": {"method": "qcsac", "fer": False, "buffer_size": 40},
    "sac-fer-wrapped": {"method": "sac", "buffer_size": 40},
    "sac-no-fer": {"method": "sac", "fer": False, "eval_every": 2, "eval_episodes": 2},
    "bc-sddu": {"method": "bc", "sddu": True},
}


@pytest.fixture(scope="module")
def demo_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("demos") / "demos.npz"
    demos.save(path, demos.generate(episodes=4, seed=0))
    return path


def settings_for(name: str, demo_file: Path, episodes: int) -> TrainSettings:
    values = {**TINY, "buffer_size": 5000, "episodes": episodes, **CONFIGS[name]}
    s = TrainSettings(**values)
    if s.uses_demos:
        s = dataclasses.replace(s, demos=str(demo_file), demo_capacity=80)
    return s


def fresh(settings: TrainSettings, out: Path) -> Trainer:
    trainer = Trainer(settings, out)
    if trainer.demo_set is not None:
        trainer.demo_set.mean_return = -1e9  # every episode joins: the set grows past its cap
    return trainer


def resumed(settings: TrainSettings, out: Path) -> Trainer:
    return Trainer(settings, out, resume=checkpoint.load_latest(out / CHECKPOINT))


def final_state(out: Path) -> dict[str, Any]:
    state = checkpoint.load(out / CHECKPOINT)
    state.pop("settings")  # the split run's settings.episodes was raised on resume
    return state


def evals(out: Path) -> str:
    path = out / "eval.jsonl"
    return path.read_text() if path.exists() else ""


@pytest.fixture(scope="module")
def straight(demo_file: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    runs = {}
    for name in CONFIGS:
        out = tmp_path_factory.mktemp(name) / "run"
        fresh(settings_for(name, demo_file, EPISODES), out).run(progress=False)
        runs[name] = out
    return runs


@pytest.mark.parametrize("split", [1, 3])
@pytest.mark.parametrize("name", list(CONFIGS))
def test_split_run_equals_the_uninterrupted_one(
    name: str, split: int, straight: dict[str, Path], demo_file: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    fresh(settings_for(name, demo_file, split), out).run(progress=False)
    resumed(settings_for(name, demo_file, EPISODES), out).run(progress=False)
    assert run_metrics(out) == run_metrics(straight[name])
    assert evals(out) == evals(straight[name])
    assert_same_run_state(final_state(out), final_state(straight[name]))


def test_the_configurations_exercise_what_they_claim(straight: dict[str, Path]) -> None:
    for name in ("qcsac-no-fer-wrapped", "sac-fer-wrapped"):
        # Wrapped before the split at episode 3, with the write position mid-buffer.
        steps_at_split = int(run_metrics(straight[name])[2]["env_steps"])
        assert steps_at_split > 40 and steps_at_split % 40 != 0
        assert checkpoint.load(straight[name] / CHECKPOINT)["replay"]["rows"] == 40
    for name in ("qcsac-fer", "bc-sddu"):
        demo_set = checkpoint.load(straight[name] / CHECKPOINT)["demo_set"]
        assert demo_set["admitted_episodes"] > demo_set["original_episodes"] + len(demo_set["appended"]), (
            f"{name}: SDDU must have evicted appended episodes at the cap"
        )


def test_a_stop_in_mid_episode_resumes_exactly(straight: dict[str, Path], demo_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    trainer = fresh(settings_for("qcsac-no-fer-wrapped", demo_file, EPISODES), out)
    iteration = trainer._iteration
    calls = {"n": 0}

    def counted(start: float) -> list[dict[str, Any]]:
        calls["n"] += 1
        if calls["n"] == 37:
            trainer.stop_signal = "SIGTERM"  # what the signal handler sets
        return iteration(start)

    trainer._iteration = counted  # type: ignore[method-assign]
    with pytest.raises(TrainingInterruptedError, match="SIGTERM: stopped at episode"):
        trainer.run(progress=False)
    assert any(len(r["reward"]) for r in checkpoint.load(out / CHECKPOINT)["records"]), "stopped mid-episode"
    resumed(settings_for("qcsac-no-fer-wrapped", demo_file, EPISODES), out).run(progress=False)
    assert run_metrics(out) == run_metrics(straight["qcsac-no-fer-wrapped"])
    assert_same_run_state(final_state(out), final_state(straight["qcsac-no-fer-wrapped"]))
