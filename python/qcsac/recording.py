"""Videos of a policy's episodes, with a HUD, named by episode index and outcome.

``record_episodes(policy, "runs/x/videos", seed=s, episodes=k)`` plays episodes 0 … k − 1
and writes ``episode-000-success.mp4``, ``episode-001-collision.mp4``, … (successes and
failures alike). Episode e is the first episode of env e of ``BatchSim(k, seed=s)``, the
convention every batch runner here follows (evaluation passes its evaluation seed), so a
video shows exactly the scenario that was scored. With ``scenarios`` each episode is
pinned instead.

Formats: ``"mp4"`` (H.264 through imageio-ffmpeg: ``pip install 'qcsac[video]'``) or
``"gif"`` (pillow only). ``contact_sheets=True`` also writes each episode's contact sheet
(``qcsac.topdown.contact_sheet``) beside its video as a PNG of the same name. Each file is
written under a temporary name and renamed into place, so an interrupted recording leaves
no half-written video; nothing is created before the arguments are checked.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from qcsac.drivers import EpisodicPolicy
from qcsac.extras import require
from qcsac.sim import DEFAULT_BENCHMARK, OUTCOME_LABELS, BatchSim, FirstEpisodes, Outcome, Policy
from qcsac.topdown import RENDER_FPS, FrameArray, Hud, View, contact_sheet, draw_scene

VideoFormat = Literal["mp4", "gif"]
FORMATS: tuple[VideoFormat, ...] = ("mp4", "gif")


@dataclass
class EpisodeTrace:
    """One played episode: what each frame shows, and how it ended."""

    index: int
    """The episode's index (its env in the batch)."""
    scenes: list[dict[str, Any]] = field(default_factory=list)
    """``BatchSim.scene`` of the reset and of every step."""
    huds: list[Hud] = field(default_factory=list)
    """The HUD of each of those frames."""
    outcome: str = Outcome.RUNNING.label
    """How it ended."""
    episode_return: float = 0.0
    """Sum of its rewards."""

    @property
    def steps(self) -> int:
        """Control steps taken."""
        return len(self.scenes) - 1

    def frames(self, view: View | None = None) -> Iterable[FrameArray]:
        """Its frames, drawn one at a time."""
        for scene, hud in zip(self.scenes, self.huds):
            yield draw_scene(scene, view, hud)


def check_format(fmt: str) -> VideoFormat:
    """``fmt`` if it is a format this module writes (and its writer is installed), else an error."""
    if fmt not in FORMATS:
        raise ValueError(f"video format must be one of {list(FORMATS)}, got {fmt!r}")
    if fmt == "mp4":
        require("imageio_ffmpeg", "video", "MP4 output")
        require("imageio", "video", "MP4 output")
    return fmt


def play_episodes(
    policy: Policy,
    *,
    seed: int,
    episodes: int,
    config: dict[str, Any] | None = None,
    scenarios: Sequence[Mapping[str, Any] | None] | None = None,
    title: str = "",
    benchmark: str = DEFAULT_BENCHMARK,
) -> list[EpisodeTrace]:
    """Plays episodes 0 … ``episodes`` − 1 of ``seed`` (or the pinned ``scenarios``) to their ends.

    All run in one batch; the policy sees every row at each step (rows that already ended
    drive on in their next episode, unrecorded). An ``EpisodicPolicy`` is started on all
    rows after the reset.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    if scenarios is not None and len(scenarios) != episodes:
        raise ValueError(f"scenarios has {len(scenarios)} entries for {episodes} episodes")
    sim = BatchSim(episodes, seed=seed, config=config, benchmark=benchmark)
    obs = sim.reset(seed=seed, scenarios=None if scenarios is None else list(scenarios))
    if isinstance(policy, EpisodicPolicy):
        policy.start(np.arange(episodes, dtype=np.int64), obs)
    caption = (title + "   ") if title else ""

    def name(i: int) -> str:
        # One titled episode is named by its title alone (a test episode's title says which).
        return title if title and episodes == 1 else f"{caption}episode {i}"

    traces = [EpisodeTrace(index=i) for i in range(episodes)]
    vehicles = sim.vehicle_state()
    for i, trace in enumerate(traces):
        trace.scenes.append(sim.scene(i))
        trace.huds.append(
            Hud.from_vehicle(_row(vehicles, i), step=0, title=name(i), episode_return=0.0, observation=obs[i])
        )

    def act(observations: NDArray[np.float32], _: int) -> NDArray[np.float32]:
        actions = np.asarray(policy(observations), dtype=np.float32)
        if actions.shape != (episodes, sim.action_size):
            raise ValueError(f"the policy returned actions of shape {actions.shape}, expected {(episodes, 2)}")
        return actions

    played = FirstEpisodes(sim, obs, act)
    for step in played:
        vehicles = sim.vehicle_state(last_step=True)
        for row in np.flatnonzero(step.running).tolist():
            trace = traces[row]
            trace.episode_return = float(played.returns[row])
            trace.outcome = OUTCOME_LABELS[int(step.info["outcome"][row])]
            trace.scenes.append(sim.scene(row, last_step=True))
            trace.huds.append(
                Hud.from_vehicle(
                    _row(vehicles, row),
                    step=step.t + 1,
                    action=step.actions[row],
                    outcome=trace.outcome,
                    title=name(row),
                    episode_return=trace.episode_return,
                    reward_terms=step.info["reward_terms"][row],
                    observation=step.info["final_obs"][row],
                )
            )
    return traces


def record_episodes(
    policy: Policy,
    out_dir: str | os.PathLike[str],
    *,
    seed: int,
    episodes: int,
    config: dict[str, Any] | None = None,
    scenarios: Sequence[Mapping[str, Any] | None] | None = None,
    fmt: VideoFormat = "mp4",
    view: View | None = None,
    contact_sheets: bool = False,
    title: str = "",
    benchmark: str = DEFAULT_BENCHMARK,
) -> list[Path]:
    """Records episodes 0 … ``episodes`` − 1 of ``policy`` as videos in ``out_dir``; returns their paths.

    ``policy`` maps observations (N, 98) to actions (N, 2), like ``qcsac.load_policy``'s.
    Files are named ``episode-{index:03d}-{outcome}.{fmt}``, in episode order; ``view``
    sets the camera and scale (default: following, 12 px/m, HUD); ``title`` is printed in
    every frame's HUD.
    """
    fmt = check_format(fmt)
    BatchSim(1, seed=0, config=config, threads=1)  # an invalid config fails before anything is written
    traces = play_episodes(
        policy, seed=seed, episodes=episodes, config=config, scenarios=scenarios, title=title, benchmark=benchmark
    )
    out = Path(out_dir)
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    try:
        for trace in traces:
            path = out / f"episode-{trace.index:03d}-{trace.outcome}.{fmt}"
            write_video(trace.frames(view), path)
            if contact_sheets:
                save_contact_sheet(list(trace.frames(view)), path.with_suffix(".png"))
            paths.append(path)
    except BaseException:
        if created and not any(out.iterdir()):
            out.rmdir()
        raise
    return paths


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
    view: View | None = None,
    sheet: str | Path | None = None,
    title: str = "",
    benchmark: str = DEFAULT_BENCHMARK,
) -> Episode:
    """Runs episode 0 of ``seed`` (or the pinned ``scenario``) and writes its frames to ``path`` (.gif or .mp4).

    ``sheet`` also writes the episode's contact sheet there (PNG).
    """
    path = Path(path)
    if path.suffix not in (".gif", ".mp4"):
        raise ValueError(f"path must end in .gif or .mp4, got {path.name!r}")
    check_format(path.suffix[1:])
    BatchSim(1, seed=0, config=config, threads=1)  # an invalid config fails before anything is written
    pins = None if scenario is None else [scenario]
    trace = play_episodes(
        policy, seed=seed, episodes=1, config=config, scenarios=pins, title=title, benchmark=benchmark
    )[0]
    path.parent.mkdir(parents=True, exist_ok=True)
    write_video(trace.frames(view), path)
    if sheet is not None:
        Path(sheet).parent.mkdir(parents=True, exist_ok=True)
        save_contact_sheet(list(trace.frames(view)), sheet)
    return Episode(outcome=trace.outcome, steps=trace.steps, episode_return=trace.episode_return, path=str(path))


def write_video(frames: Iterable[FrameArray], path: str | os.PathLike[str]) -> Path:
    """Writes (H, W, 3) uint8 frames at the control rate to ``path`` (.mp4 or .gif), atomically."""
    target = Path(path)
    fmt = check_format(target.suffix.lstrip("."))
    partial = target.with_name(f".{target.stem}.partial{target.suffix}")
    try:
        if fmt == "gif":
            images = [Image.fromarray(f).quantize(colors=255) for f in frames]
            if not images:
                raise ValueError("a video needs at least one frame")
            duration = round(1000 / RENDER_FPS)
            images[0].save(partial, save_all=True, append_images=images[1:], duration=duration, loop=0)
        else:
            imageio = require("imageio.v2", "video", "MP4 output")
            with imageio.get_writer(partial, fps=RENDER_FPS, macro_block_size=1, codec="libx264") as writer:
                for frame in frames:
                    writer.append_data(_even(frame))
        os.replace(partial, target)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    return target


def save_contact_sheet(frames: Sequence[FrameArray], path: str | os.PathLike[str], **layout: Any) -> Path:
    """Writes ``contact_sheet(frames, **layout)`` as a PNG."""
    target = Path(path)
    Image.fromarray(contact_sheet(frames, **layout)).save(target)
    return target


def _row(vehicles: Mapping[str, NDArray[Any]], i: int) -> dict[str, float]:
    return {name: float(values[i]) for name, values in vehicles.items() if values.ndim == 1}


def _even(frame: FrameArray) -> FrameArray:
    """H.264 in yuv420p needs even sides: repeat the last row or column where one is odd."""
    height, width = frame.shape[:2]
    if height % 2 or width % 2:
        frame = np.pad(frame, ((0, height % 2), (0, width % 2), (0, 0)), mode="edge")
    return frame
