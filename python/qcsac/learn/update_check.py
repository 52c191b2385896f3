"""``train --update-path auto``: the eager and fused steps timed on the CPU at hand; the v3 default.

The fused step is equal to round-off and faster wherever it was measured (1.2–1.6× on the
AMD EPYC of issue 28), but how much depends on the CPU, the width and the load; ``auto``
times both (the run's method, width and batch sizes, on random batches, in interleaved
rounds by this process's CPU time) and takes ``fused`` only when it is at least
:data:`AUTO_MIN_SPEEDUP` faster. The check is recorded in ``config.json``. ``compiled`` is
never chosen: its gain shows only after its compile, which a short check cannot time.

A ``train`` run given no ``--update-path`` is measured the same way when it is new work
(:func:`unmeasured_default` says when it is not): the fast path is then the default
wherever it pays, and the check says so in ``config.json``.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import torch

from qcsac.learn.learner import Learner
from qcsac.learn.settings import TrainSettings
from qcsac.learn.transitions import Batch
from qcsac.sim import ACTION_SIZE, DEFAULT_BENCHMARK, OBSERVATION_SIZE

AUTO_MIN_SPEEDUP = 1.1
"""``--update-path auto`` takes ``fused`` when its updates/s are at least this many times eager's."""
AUTO_DEFAULT_MIN_EPISODES = 200
"""A run given no update path is measured only from this many episodes: the check takes 1–5 s,
and a v3 run of 200 episodes (≥ 6,000 updates, ≥ 3 min at width 256) saves more than that at
the 1.1× the check asks for; a shorter run, the suite's included, keeps eager unmeasured."""


def unmeasured_default(settings: TrainSettings) -> str | None:
    """Why a run given no update path keeps ``eager`` without a check, or None when it is
    measured as ``auto`` is. Runs on another benchmark than the one for new work keep eager,
    the path v2's study and experiments trained on, so their runs stay comparable."""
    if settings.benchmark != DEFAULT_BENCHMARK:
        return f"benchmark {settings.benchmark}: the path its runs started with"
    if settings.device != "cpu":
        return f"device {settings.device}: the check times CPU work"
    if settings.precision != "fp32":
        return f"precision {settings.precision}: the fused step is fp32 only"
    if settings.episodes < AUTO_DEFAULT_MIN_EPISODES:
        return f"{settings.episodes} episodes: the check would cost more than it saves"
    return None


def _batch(n: int, g: torch.Generator, device: str) -> Batch:
    return Batch(
        (torch.rand(n, OBSERVATION_SIZE, generator=g) * 20).to(device),
        (torch.rand(n, ACTION_SIZE, generator=g) * 2 - 1).to(device),
        torch.randn(n, generator=g).to(device),
        (torch.rand(n, OBSERVATION_SIZE, generator=g) * 20).to(device),
        (torch.rand(n, generator=g) < 0.01).float().to(device),
    )


def measure(settings: TrainSettings, seconds: float = 0.6, rounds: int = 3) -> dict[str, Any]:
    """Updates/s of both paths for ``settings`` (medians of ``rounds``, ``seconds`` in all)
    and the path ``auto`` chooses. A run with settings only the eager path computes
    (:attr:`TrainSettings.eager_only`) gets eager, unmeasured."""
    if settings.eager_only:
        return {"chose": "eager", "reason": f"{', '.join(settings.eager_only)}: computed by the eager path alone"}
    g = torch.Generator().manual_seed(0)
    rl, demo = _batch(settings.batch_size, g, settings.device), _batch(settings.demo_batch_size, g, settings.device)
    learners = {
        path: Learner(dataclasses.replace(settings, update_path=path, precision="fp32"), OBSERVATION_SIZE, ACTION_SIZE)
        for path in ("eager", "fused")
    }
    rates: dict[str, list[float]] = {path: [] for path in learners}
    for learner in learners.values():
        learner.update(rl, demo)  # Adam's state made; the fused step runs its own kernel call after
        learner.update(rl, demo)
    for _ in range(rounds):
        for path, learner in learners.items():
            count, start, cpu = 0, time.perf_counter(), time.process_time()
            while time.perf_counter() - start < seconds / (2 * rounds) or count < 3:
                learner.update(rl, demo)
                count += 1
            rates[path].append(count / max(time.process_time() - cpu, 1e-9))
    eager, fused = (sorted(rates[p])[len(rates[p]) // 2] for p in ("eager", "fused"))
    speedup = fused / eager
    return {
        "eager_updates_per_s": round(eager, 1),
        "fused_updates_per_s": round(fused, 1),
        "fused_speedup": round(speedup, 3),
        "min_speedup": AUTO_MIN_SPEEDUP,
        "chose": "fused" if speedup >= AUTO_MIN_SPEEDUP else "eager",
    }
