"""Gradient updates per second of the learners, against Stable-Baselines3's SAC.

Equal work on both sides: SAC, 2 × width MLPs for actor and each critic, batch 256,
one critic, actor, temperature and target step per update, on the same device and
thread count. QC-SAC's full update (256 RL + 256 demonstration rows, QNfD's 512-row
critic batch, QCO's extra target pass) is reported beside it.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import torch

from qcsac.learn.learner import Learner
from qcsac.learn.settings import TrainSettings
from qcsac.learn.transitions import Batch

OBS, ACT = 98, 2


def _random_batch(n: int, g: torch.Generator) -> Batch:
    return Batch(
        torch.rand(n, OBS, generator=g) * 20,
        torch.rand(n, ACT, generator=g) * 2 - 1,
        torch.randn(n, generator=g),
        torch.rand(n, OBS, generator=g) * 20,
        (torch.rand(n, generator=g) < 0.01).float(),
    )


def ours(method: str, width: int, batch: int, seconds: float, device: str) -> float:
    """Updates/s of :class:`Learner` on fixed random batches."""
    learner = Learner(TrainSettings(method=method, hidden=width, batch_size=batch, device=device), OBS, ACT)
    g = torch.Generator().manual_seed(0)
    rl = Batch(*(t.to(device) for t in _random_batch(batch, g).fields()))
    demo = Batch(*(t.to(device) for t in _random_batch(batch, g).fields()))
    for _ in range(5):
        learner.update(rl, demo)
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds or count < 10:
        learner.update(rl, demo)
        count += 1
    if device == "cuda":
        torch.cuda.synchronize()
    return count / (time.perf_counter() - start)


def stable_baselines3(width: int, batch: int, seconds: float, device: str) -> float | None:
    """Updates/s of SB3's ``SAC.train`` on a filled replay buffer (None without SB3)."""
    try:
        import gymnasium as gym
        from stable_baselines3 import SAC
        from stable_baselines3.common.logger import configure
    except ImportError:
        return None

    class _Box(gym.Env[np.ndarray, np.ndarray]):
        observation_space = gym.spaces.Box(0.0, 100.0, (OBS,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (ACT,), np.float32)

    model = SAC(
        "MlpPolicy", _Box(), batch_size=batch, policy_kwargs={"net_arch": [width, width]}, device=device, seed=0
    )
    model.set_logger(configure(folder=None, format_strings=[]))
    rng = np.random.default_rng(0)
    assert model.replay_buffer is not None
    for _ in range(2 * batch):
        model.replay_buffer.add(
            rng.uniform(0, 20, (1, OBS)).astype(np.float32),
            rng.uniform(0, 20, (1, OBS)).astype(np.float32),
            rng.uniform(-1, 1, (1, ACT)).astype(np.float32),
            rng.normal(size=1).astype(np.float32),
            np.zeros(1),
            [{}],
        )
    model.train(gradient_steps=5, batch_size=batch)
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds or count < 10:
        model.train(gradient_steps=10, batch_size=batch)
        count += 10
    return count / (time.perf_counter() - start)


def run(seconds: float = 2.0) -> dict[str, Any]:
    """The learner benchmark: per device, width and method; SB3 at equal sizes."""
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    rows = []
    for device in devices:
        for width in (64, 128, 256):
            sac = ours("sac", width, 256, seconds, device)
            qcsac = ours("qcsac", width, 256, seconds, device)
            sb3 = stable_baselines3(width, 256, seconds, device)
            rows.append(
                {
                    "device": device,
                    "width": width,
                    "batch": 256,
                    "threads": torch.get_num_threads(),
                    "sac_updates_per_s": round(sac, 1),
                    "qcsac_updates_per_s": round(qcsac, 1),
                    "sb3_sac_updates_per_s": None if sb3 is None else round(sb3, 1),
                    "sac_speedup_vs_sb3": None if sb3 is None else round(sac / sb3, 2),
                }
            )
    return {"learner": rows}
