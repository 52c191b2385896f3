"""The fused gradient step (``update_path="fused"``) is the eager one to round-off.

Two learners with the same seed, one per path, take the same updates on the same fixed
batches: every method and ablation, three consecutive updates (Adam past its first step).
Losses, statistics, every gradient, every new parameter, the target critics, log α and
the sampling generator's state must agree: to 1e-9 in float64, where only the order of
the arithmetic differs, and to fp32 round-off in float32, the training dtype.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import torch

from qcsac.learn.learner import Learner
from qcsac.learn.settings import TrainSettings
from qcsac.learn.transitions import Batch

OBS, ACT, HIDDEN = 10, 2, 16
SCALE = np.linspace(0.5, 5.0, OBS).astype(np.float32)

CASES: dict[str, dict[str, object]] = {
    "sac": {"method": "sac"},
    "sac+qnfd": {"method": "sac", "qnfd": True},
    "qcsac-full": {"method": "qcsac", "ablation": "full"},
    "qcsac-no-qnfd": {"method": "qcsac", "ablation": "no-qnfd"},
    "qcsac-none": {"method": "qcsac", "ablation": "none"},
    "bcsac": {"method": "bcsac"},
    "bcsac+qnfd": {"method": "bcsac", "qnfd": True},
    "bc": {"method": "bc"},
}
TOLERANCES = {torch.float64: (1e-9, 1e-12), torch.float32: (2e-4, 2e-6)}
"""(rtol, atol) per dtype; fp32's allow a few ulps of the losses' scale through Adam's
first steps, which divide a gradient by its own magnitude."""


@pytest.fixture(params=[torch.float64, torch.float32], ids=["float64", "float32"])
def dtype(request: pytest.FixtureRequest) -> Iterator[torch.dtype]:
    previous = torch.get_default_dtype()
    torch.set_default_dtype(request.param)
    try:
        yield request.param
    finally:
        torch.set_default_dtype(previous)


def make_batch(n: int, g: torch.Generator) -> Batch:
    done = torch.zeros(n)
    done[::3] = 1.0
    scale = torch.as_tensor(SCALE, dtype=torch.get_default_dtype())
    return Batch(
        torch.rand(n, OBS, generator=g) * scale * 2,
        torch.rand(n, ACT, generator=g) * 1.998 - 0.999,  # beyond BC-SAC's clip at ±0.997 too
        torch.randn(n, generator=g),
        torch.rand(n, OBS, generator=g) * scale * 2,
        done,
    )


def learners(case: dict[str, object]) -> tuple[Learner, Learner]:
    pair = []
    for path in ("eager", "fused"):
        settings = TrainSettings(**case, hidden=HIDDEN, seed=7, update_path=path)  # type: ignore[arg-type]
        learner = Learner(settings, OBS, ACT, obs_scale=SCALE)
        with torch.no_grad():
            learner.log_alpha.fill_(math.log(0.3))
        pair.append(learner)
    return pair[0], pair[1]


def close(actual: torch.Tensor, expected: torch.Tensor, tol: tuple[float, float], what: str) -> None:
    torch.testing.assert_close(
        actual.detach(), expected.detach(), rtol=tol[0], atol=tol[1], msg=lambda m: f"{what}: {m}"
    )


def assert_same(eager: Learner, fused: Learner, tol: tuple[float, float], what: str) -> None:
    optims = {"actor": (eager.actor_optim, fused.actor_optim), "critic": (eager.critic_optim, fused.critic_optim)}
    for name in ("actor", "critic", "critic_target"):
        for (k, a), b in zip(getattr(eager, name).named_parameters(), getattr(fused, name).parameters()):
            close(b, a, tol, f"{what} {name}.{k}")
            if name in optims and a.grad is not None:
                close(b.grad, a.grad, tol, f"{what} {name}.{k} gradient")
                eager_optim, fused_optim = optims[name]
                close(fused_optim.state[b]["exp_avg"], eager_optim.state[a]["exp_avg"], tol, f"{what} {name}.{k} m")
    close(fused.log_alpha, eager.log_alpha, tol, f"{what} log α")
    assert torch.equal(fused.generator.get_state(), eager.generator.get_state()), f"{what}: noise drawn differently"


@pytest.mark.parametrize("name", list(CASES))
def test_fused_updates_equal_the_eager_ones(name: str, dtype: torch.dtype) -> None:
    eager, fused = learners(CASES[name])
    tol = TOLERANCES[dtype]
    data = torch.Generator().manual_seed(3)
    for step in (1, 2, 3):
        rl, demo = make_batch(24, data), make_batch(18, data)
        for learner in (eager, fused):
            learner.update(rl if learner.settings.uses_critics else None, demo)
        assert_same(eager, fused, tol, f"update {step}")
    a, b = eager.read_stats(), fused.read_stats()
    for k in a:
        assert b[k] == pytest.approx(a[k], rel=tol[0], abs=tol[1]), f"statistic {k}"
    if CASES[name].get("method") == "qcsac":
        assert 0.0 < a["nonzero_c"] < 1.0, "the batches must exercise both sides of C's max(·, 0)"


@pytest.mark.slow
@pytest.mark.timeout(900)  # a compile without inductor's cache took 1-4 minutes on the loaded 2-core EPYC
def test_compiled_updates_equal_the_eager_ones() -> None:
    """The compiled path: plain fused steps first, compiled from step ``compile_after + 1``
    (inductor, cached in data/cache/inductor), with a progress note saying how long it took."""
    from qcsac.learn.fused import Phases

    eager, compiled = learners({"method": "qcsac", "ablation": "full"})
    compiled.phases = Phases(compile_after=1)
    data = torch.Generator().manual_seed(3)
    for step in (1, 2, 3):
        rl, demo = make_batch(24, data), make_batch(18, data)
        for learner in (eager, compiled):
            learner.update(rl, demo)
        assert_same(eager, compiled, TOLERANCES[torch.float32], f"update {step}")
        assert (compiled.phases.compile_s is None) == (step == 1)
    assert compiled.phases.critic is not Phases().critic, "the phases were compiled"
    assert compiled.phases.note is not None and "update compiled after 1 steps" in compiled.phases.note


def test_compiled_waits_long_for_a_cold_cache_and_briefly_for_a_warm_one(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from qcsac.learn import fused

    monkeypatch.setenv("TORCHINDUCTOR_CACHE_DIR", str(tmp_path))
    assert fused.Phases.for_run(TrainSettings(update_path="fused"), OBS, ACT).compile_after is None
    compiled = TrainSettings(update_path="compiled")
    cold = fused.Phases.for_run(compiled, OBS, ACT)
    assert cold.compile_after == fused.COMPILE_AFTER
    cold.compiled(1.0)  # what the compiling step notes: the shapes are cached now
    assert cold.note is not None and str(tmp_path) in cold.note
    assert fused.Phases.for_run(compiled, OBS, ACT).compile_after == fused.WARM_COMPILE_AFTER
    other_width = TrainSettings(update_path="compiled", hidden=128)
    assert fused.Phases.for_run(other_width, OBS, ACT).compile_after == fused.COMPILE_AFTER


def test_fused_path_is_fp32_only() -> None:
    for path in ("fused", "compiled"):
        with pytest.raises(ValueError, match=f"update_path {path} computes in fp32"):
            TrainSettings(update_path=path, precision="bf16")
    with pytest.raises(ValueError, match="update_path must be one of"):
        TrainSettings(update_path="autograd")
