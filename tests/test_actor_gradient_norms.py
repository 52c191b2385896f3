"""``--grad-norms`` measures without changing, and ``--demo-term-scale`` scales only the
demonstration term (experiment 4, results/why-v2/04-qco-strength).

- An update with the norms on leaves every parameter, optimiser state and the noise
  generator bit for bit where the update without them leaves them (fp32 and bf16).
- The two norms equal a hand computation: each term built on its own from the plain
  formulas, its own backward, the L2 norm of all the actor's gradients concatenated.
- A tiny training run logs the two columns after the old ones and otherwise the same
  metrics.csv as without them (which keeps its exact old header), also across a resume.
- A factor of 2 on the demonstration term doubles its gradient and leaves J_SAC's; the
  settings are refused in one line where they cannot apply.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from helpers import assert_same_run_state, learner_batch, run_metrics
from qcsac import demos
from qcsac.learn.learner import Learner
from qcsac.learn.settings import TrainSettings
from qcsac.learn.transitions import Batch
from qcsac.train import main as train_main

OBS, ACT, HIDDEN, ROWS, DEMO_ROWS = 10, 2, 16, 24, 18
SCALE = np.linspace(2.0, 20.0, OBS, dtype=np.float32)
OLD_HEADER = (
    "episode,env_steps,updates,return,length,outcome,demo_episodes,demo_transitions,demo_mean_return,"
    "sddu_appended,alpha,critic_loss,actor_loss,mean_c,nonzero_c,wall_s"
)
"""metrics.csv's header before the setting existed, written out: runs without it must keep it."""
CASES: dict[str, dict[str, Any]] = {
    "qcsac-full": {"method": "qcsac", "ablation": "full"},
    "qcsac-none": {"method": "qcsac", "ablation": "none"},
    "bcsac": {"method": "bcsac"},
    "bcsac+qnfd": {"method": "bcsac", "qnfd": True},
}
TINY = [
    "--hidden", "32", "--batch-size", "32", "--demo-batch-size", "32", "--learning-starts", "32",
    "--buffer-size", "5000", "--eval-every", "0", "--checkpoint-every", "2", "--seed", "1",
]  # fmt: skip


def make_batch(n: int, g: torch.Generator) -> Batch:
    batch: Batch = learner_batch(n, g, OBS, ACT)
    return batch


def learner(case: dict[str, Any], **settings: Any) -> Learner:
    full = {"hidden": HIDDEN, "batch_size": ROWS, "demo_batch_size": DEMO_ROWS, "seed": 5, **case, **settings}
    return Learner(TrainSettings(**full), OBS, ACT, obs_scale=SCALE)


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
@pytest.mark.parametrize("name", list(CASES))
def test_measuring_leaves_the_update_bit_for_bit_unchanged(name: str, precision: str) -> None:
    measured = learner(CASES[name], grad_norms=True, precision=precision)
    plain = learner(CASES[name], precision=precision)
    data = torch.Generator().manual_seed(2)
    for _ in range(3):
        rl, demo = make_batch(ROWS, data), make_batch(DEMO_ROWS, data)
        measured.update(rl, demo)
        plain.update(rl, demo)
    a, b = measured.state_dict(), plain.state_dict()
    assert_same_run_state(a, b, "learner", skip=frozenset({"stats"}))
    assert torch.equal(a["stats"][:5], b["stats"]), "the other statistics are the same sums"
    for copy_a, copy_b in zip(measured.actor.gradient_weights(), plain.actor.gradient_weights()):
        assert torch.equal(copy_a, copy_b)  # under bf16, the copies the passes read
    stats = measured.read_stats()
    assert list(stats) == [*plain.read_stats(), "actor_grad_sac", "actor_grad_demo"]
    assert stats["actor_grad_sac"] > 0.0 and stats["actor_grad_demo"] > 0.0


def _log_prob(noise: torch.Tensor, log_std: torch.Tensor, squashed: torch.Tensor) -> torch.Tensor:
    """log N(pre; μ, σ) with pre = μ + σ·noise, less log(1 − tanh(pre)²), over the action dimensions."""
    normal = -0.5 * noise**2 - log_std - 0.5 * math.log(2.0 * math.pi)
    return (normal - torch.log(1.0 - squashed**2)).sum(-1)


def hand_norms(before: Learner, after: Learner, rl: Batch, demo: Batch) -> tuple[float, float]:
    """The last update's two norms from scratch: ``before`` holds the learner's state before
    it, ``after`` the critics the actor step saw (their own step came first)."""
    s = before.settings
    g = torch.Generator()
    g.set_state(before.generator.get_state())
    torch.randn(len(rl) + (len(demo) if s.uses_qnfd else 0), ACT, generator=g)  # the target pass's ε
    m = len(rl)
    obs = torch.cat([rl.obs, demo.obs]) if s.method == "qcsac" else rl.obs
    noise = torch.randn(len(obs), ACT, generator=g)
    alpha = float(before.log_alpha.detach().exp())
    critic = after.critic.requires_grad_(False)
    q_demo_target = before.critic_target.min_q(demo.obs, demo.action).detach()

    def term(which: str) -> torch.Tensor:
        mean, log_std = before.actor.distribution(obs)
        squashed = torch.tanh(mean + log_std.exp() * noise)
        if which == "sac":
            log_prob = _log_prob(noise, log_std, squashed)
            return (alpha * log_prob[:m] - critic.min_q(obs, squashed)[:m]).mean()
        if s.method == "qcsac":
            c = (q_demo_target - critic.min_q(obs, squashed)[m:]).clamp(min=0.0).detach()
            return (c * (squashed[m:] - demo.action).abs().mean(-1)).mean()
        d_mean, d_log_std = before.actor.distribution(demo.obs)
        clipped = demo.action.clamp(-s.bc_action_clip, s.bc_action_clip)
        d_noise = (torch.atanh(clipped) - d_mean) / d_log_std.exp()
        return -s.bc_lambda * _log_prob(d_noise, d_log_std, clipped).mean()

    norms = []
    for which in ("sac", "demo"):
        before.actor.zero_grad(set_to_none=True)
        term(which).backward()  # type: ignore[no-untyped-call]
        grads = [p.grad.flatten() for p in before.actor.parameters() if p.grad is not None]
        assert len(grads) == 6, "every actor weight has a gradient from each term"
        norms.append(float(torch.linalg.vector_norm(torch.cat(grads))))
    before.actor.zero_grad(set_to_none=True)
    critic.requires_grad_(True)
    return norms[0], norms[1]


@pytest.mark.parametrize("name", list(CASES))
def test_the_norms_equal_separate_losses_and_backwards(name: str) -> None:
    measured, before = learner(CASES[name], grad_norms=True), learner(CASES[name])
    data = torch.Generator().manual_seed(3)
    for step in range(3):  # the last one past Adam's first step, C on both sides of its max
        rl, demo = make_batch(ROWS, data), make_batch(DEMO_ROWS, data)
        measured.read_stats()
        measured.update(rl, demo)
        expected = hand_norms(before, measured, rl, demo)
        before.update(rl, demo)
        stats = measured.read_stats()
        got = (stats["actor_grad_sac"], stats["actor_grad_demo"])
        assert got == pytest.approx(expected, rel=2e-5), f"update {step + 1}"
    if CASES[name]["method"] == "qcsac":
        assert 0.0 < stats["nonzero_c"] < 1.0, "the batches must exercise both sides of C's max(·, 0)"


@pytest.mark.parametrize("name", list(CASES))
def test_a_demo_term_scale_of_two_doubles_the_demo_gradient_only(name: str) -> None:
    one, two = learner(CASES[name], grad_norms=True), learner(CASES[name], grad_norms=True, demo_term_scale=2.0)
    data = torch.Generator().manual_seed(4)
    rl, demo = make_batch(ROWS, data), make_batch(DEMO_ROWS, data)
    one.update(rl, demo)
    two.update(rl, demo)
    a, b = one.read_stats(), two.read_stats()
    assert b["actor_grad_demo"] == pytest.approx(2.0 * a["actor_grad_demo"], rel=1e-6)
    assert b["actor_grad_sac"] == pytest.approx(a["actor_grad_sac"], rel=1e-6)
    assert b["critic_loss"] == a["critic_loss"], "the critics' step comes first and does not see the factor"
    assert any(not torch.equal(p, q) for p, q in zip(one.actor.parameters(), two.actor.parameters()))
    term = torch.tensor(0.3)
    assert one._scaled(term) is term, "at 1 the term is not multiplied, so default runs keep their arithmetic"


@pytest.fixture(scope="module")
def demo_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("demos") / "demos.npz"
    demos.save(path, demos.generate(episodes=6, seed=0))
    return path


def header(out: Path) -> str:
    """metrics.csv's first line, its line end included, as written."""
    with (out / "metrics.csv").open(newline="") as f:
        return f.readline()


def test_metrics_csv_has_the_two_columns_only_with_the_setting(demo_file: Path, tmp_path: Path) -> None:
    base = ["--method", "qcsac", "--demos", str(demo_file), *TINY]
    runs = {name: tmp_path / name for name in ("off", "on", "resumed")}
    assert train_main([*base, "--episodes", "3", "--out", str(runs["off"])]) == 0
    assert train_main([*base, "--episodes", "3", "--grad-norms", "--out", str(runs["on"])]) == 0
    assert train_main([*base, "--episodes", "2", "--grad-norms", "--out", str(runs["resumed"])]) == 0
    assert train_main(["--resume", str(runs["resumed"]), "--episodes", "3"]) == 0

    assert header(runs["off"]) == OLD_HEADER + "\r\n"
    assert header(runs["on"]) == header(runs["resumed"]) == OLD_HEADER + ",actor_grad_sac,actor_grad_demo\r\n"
    off, on = run_metrics(runs["off"]), run_metrics(runs["on"])
    assert len(on) == 3 and run_metrics(runs["resumed"]) == on
    assert [{k: v for k, v in r.items() if not k.startswith("actor_grad")} for r in on] == off
    for row in on:  # an episode without updates has no statistics (NaN), as for the losses
        norms = [float(row["actor_grad_sac"]), float(row["actor_grad_demo"])]
        assert all(n > 0 for n in norms) if row["critic_loss"] != "nan" else all(math.isnan(n) for n in norms)
    assert sum(r["critic_loss"] != "nan" for r in on) >= 2
    settings = {name: json.loads((out / "config.json").read_text())["settings"] for name, out in runs.items()}
    assert settings["off"]["grad_norms"] is False and settings["on"]["grad_norms"] is True
    assert settings["off"]["demo_term_scale"] == settings["on"]["demo_term_scale"] == 1.0
    with (runs["on"] / "metrics.csv").open(newline="") as f:
        assert all(len(r) == 18 for r in csv.reader(f))


@pytest.mark.parametrize(
    ("flags", "words"),
    [
        (["--method", "sac", "--grad-norms"], ["grad_norms", "sac has none"]),
        (["--method", "bc", "--grad-norms"], ["grad_norms", "bc has none"]),
        (["--method", "sac", "--qnfd", "--demo-term-scale", "2"], ["demo_term_scale", "sac has none"]),
        (["--method", "bc", "--demo-term-scale", "0.5"], ["demo_term_scale", "bc has none"]),
        (["--grad-norms", "--update-path", "fused"], ["grad_norms", "update_path eager", "got fused"]),
        (["--demo-term-scale", "2", "--update-path", "compiled"], ["demo_term_scale", "got compiled"]),
        (["--demo-term-scale", "0"], ["demo_term_scale must be a positive finite number"]),
        (["--demo-term-scale", "-1"], ["demo_term_scale must be a positive finite number"]),
        (["--demo-term-scale", "nan"], ["demo_term_scale must be a positive finite number"]),
        (["--demo-term-scale", "inf"], ["demo_term_scale must be a positive finite number"]),
    ],
)
def test_settings_that_cannot_apply_are_refused_in_one_line(
    flags: list[str], words: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    code = train_main([*flags, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert all(w in err for w in words), err
    assert not out.exists()


def test_update_path_auto_takes_eager_for_what_only_eager_computes() -> None:
    from qcsac.learn import update_check

    for extra in ({"grad_norms": True}, {"demo_term_scale": 2.0}):
        check = update_check.measure(TrainSettings(method="qcsac", hidden=16, **extra))
        assert check["chose"] == "eager" and "eager path alone" in check["reason"]
