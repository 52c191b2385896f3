"""``python -m qcsac.bench.footprint``: peak memory and checkpoint size of a long run,
measured on a synthetic fill instead of hours of training.

The fill is what a QC-SAC run holds after ``--steps`` env steps: a full replay buffer and
a demonstration set of ``--demo-rows`` loaded transitions plus SDDU's appended episodes
(``--episode-length`` steps each, every one admitted: the worst case) up to the cap. It
prints one JSON line: peak RSS, checkpoint size and the rows held.
"""

from __future__ import annotations

import json
import resource
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch

from qcsac._cli import Parser, run
from qcsac.learn import checkpoint
from qcsac.learn.learner import Learner
from qcsac.learn.settings import TrainSettings
from qcsac.learn.transitions import Batch, DemoSet, ReplayBuffer
from qcsac.sim import ACTION_SIZE, OBSERVATION_SIZE

PROG = "python -m qcsac.bench.footprint"
OBS, ACT = OBSERVATION_SIZE, ACTION_SIZE


def _episode(rng: np.random.Generator, length: int) -> tuple[np.ndarray, ...]:
    states = rng.random((length + 1, OBS), dtype=np.float32)
    done = np.zeros(length, dtype=np.float32)
    done[-1] = 1.0
    actions = rng.random((length, ACT), dtype=np.float32)
    return states[:-1], actions, rng.random(length, dtype=np.float32), states[1:], done


def measure(steps: int, demo_rows: int, episode_length: int) -> dict[str, float | int]:
    """Fills, checkpoints and reports; see the module docstring."""
    settings = TrainSettings()
    rng = np.random.default_rng(0)
    replay = ReplayBuffer(settings.buffer_size, OBS, ACT)
    for _ in range(0, steps, episode_length):
        rows = _episode(rng, episode_length)
        for t in range(episode_length):
            replay.add(*(r[t : t + 1] for r in rows))
    demo_set = DemoSet(OBS, ACT, appended_capacity=settings.demo_capacity)
    loaded = [_episode(rng, episode_length) for _ in range(demo_rows // episode_length)]
    demo_set.load_originals(Batch(*(torch.from_numpy(np.concatenate(c)) for c in zip(*loaded))), len(loaded))
    for _ in range(steps // episode_length):
        demo_set.append_episode(*_episode(rng, episode_length))
    del loaded
    learner = Learner(settings, OBS, ACT)
    filled = _peak_rss_mb()
    state = {
        "format": 0,
        "learner": learner.state_dict(),
        "replay": replay.state_dict(),
        "demo_set": demo_set.state_dict(),
    }
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "checkpoint.pt"
        checkpoint.save_atomic(path, state)
        size = path.stat().st_size
    return {
        "env_steps": steps,
        "replay_rows": replay.size,
        "demo_rows": demo_set.size,
        "demo_appended_rows": demo_set.appended_rows,
        "demo_episodes_admitted": demo_set.admitted_episodes,
        "checkpoint_mb": round(size / 2**20, 1),
        "peak_rss_mb_filled": filled,
        "peak_rss_mb_with_checkpoint": _peak_rss_mb(),
    }


def _peak_rss_mb() -> float:
    return round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10, 1)


def _main(argv: list[str] | None = None) -> int:
    parser = Parser(prog=PROG, description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=400_000, help="env steps of the run (default: 400000)")
    parser.add_argument("--demo-rows", type=int, default=60_000, help="loaded demonstration rows (default: 60000)")
    parser.add_argument("--episode-length", type=int, default=300, help="steps per episode (default: 300)")
    args = parser.parse_args(argv)
    if args.steps < 0 or args.demo_rows < 0 or args.episode_length < 1:
        parser.error("--steps and --demo-rows must be at least 0, --episode-length at least 1")
    torch.set_num_threads(1)
    print(json.dumps(measure(args.steps, args.demo_rows, args.episode_length)))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point: one-line errors (exit 2), Ctrl-C 130."""
    return run(_main, argv, PROG)


if __name__ == "__main__":
    sys.exit(main())
