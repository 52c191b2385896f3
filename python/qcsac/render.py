"""Record one episode of a policy as a GIF (pillow) or MP4 (imageio-ffmpeg).

``python -m qcsac.render --policy zero --seed 0 --out runs/zero.gif`` draws every step
top-down (see ``qcsac.drawing``), the last frame showing how the episode ended.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, cast

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from PIL import Image

from qcsac import ENV_ID
from qcsac.drawing import RENDER_FPS
from qcsac.policies import POLICY_NAMES, Policy, named_policy


@dataclass(frozen=True)
class Episode:
    """What a recorded episode did."""

    outcome: str
    steps: int
    episode_return: float
    path: str


def record_episode(
    policy: Policy,
    path: str | Path,
    *,
    seed: int = 0,
    config: dict[str, Any] | None = None,
    scenario: dict[str, Any] | None = None,
) -> Episode:
    """Runs one episode of ``policy`` and writes its frames to ``path`` (.gif or .mp4)."""
    path = Path(path)
    if path.suffix not in (".gif", ".mp4"):
        raise ValueError(f"path must end in .gif or .mp4, got {path.name!r}")
    env = gym.make(ENV_ID, config=config, render_mode="rgb_array")
    obs, _ = env.reset(seed=seed, options=None if scenario is None else {"scenario": scenario})
    frames = [_frame(env)]
    total, steps, outcome = 0.0, 0, "running"
    while outcome == "running":
        action = policy(obs[None, :])[0]
        obs, reward, _, _, info = env.step(action)
        total += float(reward)
        steps += 1
        outcome = info["outcome"]
        frames.append(_frame(env))
    env.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    write_frames(frames, path)
    return Episode(outcome=outcome, steps=steps, episode_return=total, path=str(path))


def _frame(env: gym.Env[Any, Any]) -> NDArray[np.uint8]:
    frame = env.render()
    assert isinstance(frame, np.ndarray), "the env was made with render_mode='rgb_array'"
    return frame


def write_frames(frames: list[NDArray[np.uint8]], path: Path) -> None:
    """Writes (H, W, 3) frames at the control rate: GIF with pillow, MP4 with imageio-ffmpeg."""
    if path.suffix == ".gif":
        images = [Image.fromarray(f) for f in frames]
        images[0].save(path, save_all=True, append_images=images[1:], duration=round(1000 / RENDER_FPS), loop=0)
        return
    try:
        import imageio.v2 as imageio
    except ImportError as e:
        raise RuntimeError("MP4 output needs imageio and imageio-ffmpeg: pip install 'qcsac[video]'") from e
    imageio.mimwrite(path, cast("list[Any]", frames), fps=RENDER_FPS, macro_block_size=1)


def main(argv: list[str] | None = None) -> None:
    """Command line: record one episode of a reference policy."""
    parser = argparse.ArgumentParser(prog="python -m qcsac.render", description=__doc__)
    parser.add_argument("--policy", choices=POLICY_NAMES, default="zero", help="which reference driver")
    parser.add_argument("--seed", type=int, default=0, help="episode seed (scenario and random actions)")
    parser.add_argument("--out", type=Path, default=Path("runs/episode.gif"), help="output .gif or .mp4")
    parser.add_argument("--json", type=Path, help="also write the episode summary here")
    args = parser.parse_args(argv)
    episode = record_episode(named_policy(args.policy, args.seed), args.out, seed=args.seed)
    summary = f"{episode.outcome} after {episode.steps} steps, return {episode.episode_return:.1f}"
    print(f"{args.policy}: {summary} -> {episode.path}")
    if args.json:
        args.json.write_text(json.dumps(asdict(episode), indent=2) + "\n")


if __name__ == "__main__":
    main()
