"""``--precision bf16`` keeps fp32 where it must and agrees with fp32 where it can.

A bf16 update runs its network passes on bf16 copies of the weights; the weights, their
gradients, the Adam moments, the temperature and the losses stay fp32, the copies follow
the weights after every step, and the update's losses agree with the fp32 update's to
bf16's precision. A bf16 run is recorded as such in config.json and resumes bit for bit;
fp32 (the default) has no copies at all. (Where bf16 is allowed: tests/test_precision_per_cpu_kind.py.)
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import pytest
import torch

from helpers import WALL_CLOCK, assert_same_run_state, learner_batch, run_metrics
from qcsac import demos
from qcsac.learn import checkpoint
from qcsac.learn.learner import Learner
from qcsac.learn.settings import TrainSettings
from qcsac.learn.trainer import Trainer
from qcsac.learn.transitions import Batch
from qcsac.run_folder import CHECKPOINT

OBS, ACT, HIDDEN, ROWS = 98, 2, 64, 64
METHODS = ["qcsac", "sac", "bcsac", "bc"]


def make_batch(n: int, g: torch.Generator) -> Batch:
    batch: Batch = learner_batch(n, g, OBS, ACT)
    return batch


def learner(method: str, precision: str) -> Learner:
    settings = TrainSettings(method=method, hidden=HIDDEN, batch_size=ROWS, demo_batch_size=ROWS, precision=precision)
    return Learner(settings, OBS, ACT)


def updated(method: str, precision: str, updates: int = 2) -> tuple[Learner, dict[str, float]]:
    lrn = learner(method, precision)
    g = torch.Generator().manual_seed(1)
    for _ in range(updates):
        rl, demo = make_batch(ROWS, g), make_batch(ROWS, g)
        lrn.update(rl if method != "bc" else None, demo)
    return lrn, lrn.read_stats()


def test_fp32_is_the_default_and_has_no_copies() -> None:
    assert TrainSettings().precision == "fp32"
    lrn = learner("qcsac", "fp32")
    for network in lrn.networks:
        assert all(w is p for w, p in zip(network.pass_weights(), network.parameters()))
    with pytest.raises(ValueError, match="precision must be one of"):
        TrainSettings(precision="fp16")


@pytest.mark.parametrize("method", METHODS)
def test_a_bf16_update_keeps_fp32_masters_and_optimiser_state(method: str) -> None:
    lrn, _ = updated(method, "bf16")
    optimisers = [lrn.actor_optim, lrn.critic_optim, lrn.alpha_optim]
    for network in lrn.networks:
        for p in network.parameters():
            assert p.dtype == torch.float32
            assert p.grad is None or p.grad.dtype == torch.float32
        with torch.no_grad(), lrn._passes():
            copies = network.pass_weights()
        assert all(c.dtype == torch.bfloat16 and c.grad is None for c in copies)
        # The copies follow the weights: they are the weights rounded, after the last step.
        for c, p in zip(copies, network.parameters()):
            assert torch.equal(c, p.detach().to(torch.bfloat16))
    for optimiser in optimisers:
        for state in optimiser.state.values():
            assert state["exp_avg"].dtype == state["exp_avg_sq"].dtype == torch.float32
    assert lrn.log_alpha.dtype == torch.float32
    assert lrn.actor_optim.state, "the actor was stepped"
    if method != "bc":
        assert lrn.critic_optim.state and lrn.alpha_optim.state
        # The critics, frozen for the actor loss (their copies took no gradient above), are unfrozen again.
        assert all(p.requires_grad for p in lrn.critic.parameters())


@pytest.mark.parametrize("method", METHODS)
def test_a_bf16_update_agrees_with_the_fp32_update(method: str) -> None:
    fp32, fp32_stats = updated(method, "fp32")
    bf16, bf16_stats = updated(method, "bf16")
    keys = ["actor_loss"] + (["critic_loss", "alpha"] if method != "bc" else [])
    for key in keys:
        assert bf16_stats[key] == pytest.approx(fp32_stats[key], rel=2e-2), key
    # Two Adam steps of 3e-4 each move a weight by at most ~6e-4; bf16 must not move it elsewhere.
    for a, b in zip(fp32.actor.parameters(), bf16.actor.parameters()):
        torch.testing.assert_close(b, a, atol=2e-3, rtol=0)
    # And it does compute in bf16: the results are not fp32's bit for bit.
    assert any(not torch.equal(a, b) for a, b in zip(fp32.actor.parameters(), bf16.actor.parameters()))


# --- a bf16 training run --------------------------------------------------------------------

TINY: dict[str, Any] = {"hidden": 16, "batch_size": 16, "demo_batch_size": 16, "learning_starts": 16, "eval_every": 0,
        "checkpoint_every": 1, "num_envs": 2, "seed": 3, "precision": "bf16"}  # fmt: skip


@pytest.fixture(scope="module")
def demo_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("demos") / "demos.npz"
    demos.save(path, demos.generate(episodes=4, seed=0))
    return path


def run(out: Path, demo_file: Path, episodes: int, resume: bool = False) -> None:
    settings = TrainSettings(**TINY, episodes=episodes, demos=str(demo_file))
    if resume:
        trainer = Trainer(settings, out, resume=checkpoint.load_latest(out / CHECKPOINT))
    else:
        trainer = Trainer(settings, out)
    trainer.run(progress=False)


@pytest.mark.slow
def test_a_bf16_run_is_recorded_and_resumes_exactly(demo_file: Path, tmp_path: Path) -> None:
    import json

    straight, split = tmp_path / "straight", tmp_path / "split"
    run(straight, demo_file, 3)
    config = json.loads((straight / "config.json").read_text())
    assert config["settings"]["precision"] == "bf16"
    run(split, demo_file, 1)
    run(split, demo_file, 3, resume=True)
    assert run_metrics(split) == run_metrics(straight)
    assert_same_run_state(
        checkpoint.load(split / CHECKPOINT), checkpoint.load(straight / CHECKPOINT), skip=WALL_CLOCK | {"settings"}
    )
    # Resuming with another precision would be another run.
    settings = dataclasses.replace(TrainSettings(**TINY, episodes=4, demos=str(demo_file)), precision="fp32")
    with pytest.raises(ValueError, match="precision"):
        Trainer(settings, split, resume=checkpoint.load_latest(split / CHECKPOINT))
