"""``python -m qcsac.bench.sb3_sac``: Stable-Baselines3's SAC at qcsac's SAC settings, for
checking that our SAC is not the weaker one (docs/learners.md).

The same budget in episodes, network widths (two hidden layers per actor and critic) and
the SAC hyperparameters of ``qcsac.train --method sac --no-fer``, read from its
``TrainSettings``: batch size, learning starts, uniform replay of ``buffer_size``
transitions, Adam's learning rate, γ, τ, automatic entropy from ``initial_alpha`` to
``target_entropy``; one gradient step per env step, one env, and the same fixed
observation scale (``qcsac.envs.sb3.ScaledObservation``, inside the saved model). Writes
``model.zip`` (which ``qcsac.evaluate`` scores like a qcsac run) and ``metrics.csv`` (one
row per episode: episode, env_steps, return, length, outcome, wall_s) into ``--out``.

    python -m qcsac.bench.sb3_sac --episodes 1000 --seed 0 --hidden 128 --out runs/sb3-sac-s0
    python -m qcsac.train --method sac --no-fer --hidden 128 --seed 0 --episodes 1000 --out runs/sac-nofer-s0
"""

from __future__ import annotations

import csv
import sys
import time
from pathlib import Path
from typing import Any

from qcsac._cli import Parser, UsageError, add_benchmark, add_threads, run
from qcsac._io import write_json
from qcsac.extras import require
from qcsac.learn.settings import TrainSettings
from qcsac.policy import SB3_SUMMARY
from qcsac.sim import DEFAULT_BENCHMARK

PROG = "python -m qcsac.bench.sb3_sac"


def train(
    episodes: int, seed: int, hidden: int, out: Path, threads: int = 1, benchmark: str = DEFAULT_BENCHMARK
) -> dict[str, Any]:
    """Trains SB3's SAC on version ``benchmark`` until ``episodes`` episodes have ended; returns a
    summary (``qcsac.policy.trained_benchmark`` reads its version from it)."""
    require("stable_baselines3", "sb3", "the SB3 baseline")
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    from qcsac.envs.sb3 import BatchVecEnv, ScaledObservation

    sac = TrainSettings(method="sac", fer=False, seed=seed, episodes=episodes, hidden=hidden)
    torch.set_num_threads(threads)
    out.mkdir(parents=True, exist_ok=False)
    env = BatchVecEnv(sac.num_envs, seed=seed, threads=1, benchmark=benchmark)
    model = SAC(
        "MlpPolicy",
        env,
        learning_rate=sac.lr,
        buffer_size=sac.buffer_size,
        learning_starts=sac.learning_starts,
        batch_size=sac.batch_size,
        tau=sac.tau,
        gamma=sac.gamma,
        train_freq=1,
        gradient_steps=1,
        ent_coef=f"auto_{sac.initial_alpha}",
        target_entropy=sac.target_entropy,
        policy_kwargs={"net_arch": [hidden, hidden], "features_extractor_class": ScaledObservation},
        seed=seed,
        device=sac.device,
    )
    start = time.perf_counter()
    with (out / "metrics.csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["episode", "env_steps", "return", "length", "outcome", "wall_s"])

        class Episodes(BaseCallback):
            """Logs each ended episode and stops at the budget."""

            done = 0

            def _on_step(self) -> bool:
                for info in self.locals["infos"]:
                    if "episode" in info:
                        self.done += 1
                        e = info["episode"]
                        row = [self.done, self.num_timesteps, e["r"], e["l"], info["outcome"]]
                        writer.writerow([*row, round(time.perf_counter() - start, 3)])
                return self.done < episodes

        callback = Episodes()
        model.learn(total_timesteps=episodes * sac.longest_episode, callback=callback)
    model.save(out / "model.zip")
    return {
        "benchmark": benchmark,
        "episodes": callback.done,
        "env_steps": int(model.num_timesteps),
        "wall_s": round(time.perf_counter() - start, 1),
        "out": str(out),
    }


def _main(argv: list[str] | None = None) -> int:
    import json

    parser = Parser(prog=PROG, description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000, help="training episodes (default 1000)")
    parser.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    parser.add_argument("--hidden", type=int, default=128, help="width of both hidden layers (default 128)")
    add_threads(parser, "torch", default=1)
    parser.add_argument("--out", type=Path, required=True, help="a new folder for model.zip and metrics.csv")
    add_benchmark(parser)
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.hidden < 1:
        parser.error("--episodes and --hidden must be at least 1")
    if args.out.exists():
        raise UsageError(f"--out {args.out} exists; results are never written over")
    summary = train(args.episodes, args.seed, args.hidden, args.out, args.threads, args.benchmark)
    write_json(args.out / SB3_SUMMARY, summary)
    print(json.dumps(summary))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point: one-line errors."""
    return run(_main, argv, PROG)


if __name__ == "__main__":
    sys.exit(main())
