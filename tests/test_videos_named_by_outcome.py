"""``qcsac.recording``: one file per episode, named by index and outcome, showing the episodes that were scored."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from qcsac.demos import generate
from qcsac.drivers import DemonstratorPolicy, zero_policy
from qcsac.recording import play_episodes, record_episodes
from qcsac.sim import BatchSim, Outcome
from qcsac.topdown import View, banner_colour, contact_sheet

SMALL = View(pixels_per_metre=4.0)


def first_outcomes(seed: int, episodes: int) -> list[str]:
    """How env i's first episode of ``BatchSim(episodes, seed)`` ends under zero input."""
    sim = BatchSim(episodes, seed=seed)
    sim.reset(seed=seed)
    result = np.zeros(episodes, dtype=np.int8)
    while (result == 0).any():
        info = sim.step(np.zeros((episodes, 2), dtype=np.float32))[4]
        result = np.where(result == 0, info["outcome"], result)
    return [Outcome(int(o)).label for o in result]


def test_gifs_are_named_by_index_and_outcome(tmp_path: Path) -> None:
    paths = record_episodes(zero_policy, tmp_path / "videos", seed=5, episodes=3, fmt="gif", view=SMALL)
    outcomes = first_outcomes(5, 3)
    assert [p.name for p in paths] == [f"episode-{i:03d}-{o}.gif" for i, o in enumerate(outcomes)]
    assert sorted(p.name for p in (tmp_path / "videos").iterdir()) == [p.name for p in paths]
    for path, outcome in zip(paths, outcomes):
        with Image.open(path) as gif:
            gif.seek(gif.n_frames - 1)
            last = np.asarray(gif.convert("RGB"))
        colour = np.array(banner_colour(outcome), dtype=np.int16)
        assert (np.abs(last[1, :].astype(np.int16) - colour).max(axis=-1) < 12).mean() > 0.5, "the banner"


def test_traces_match_the_batch_and_the_frames(tmp_path: Path) -> None:
    traces = play_episodes(zero_policy, seed=5, episodes=2)
    assert [t.outcome for t in traces] == first_outcomes(5, 2)
    for trace in traces:
        assert len(trace.scenes) == len(trace.huds) == trace.steps + 1
        assert [h.step for h in trace.huds] == list(range(trace.steps + 1))
        assert trace.huds[-1].outcome == trace.outcome and trace.huds[-2].outcome == "running"


def test_demonstrator_videos_show_the_generated_episodes() -> None:
    data = generate(3, seed=2)
    traces = play_episodes(DemonstratorPolicy(2), seed=2, episodes=3)
    assert [t.outcome for t in traces] == list(data.episode_outcomes)
    assert [t.steps for t in traces] == list(data.episode_lengths)
    np.testing.assert_allclose([t.episode_return for t in traces], data.episode_returns, rtol=1e-5)


def test_pinned_scenarios_and_contact_sheets(tmp_path: Path) -> None:
    pins = [{"kick_impulse": 1500.0, "obstacles": []}, {"kick_impulse": -1500.0, "obstacles": []}]
    paths = record_episodes(
        zero_policy, tmp_path, seed=0, episodes=2, scenarios=pins, fmt="gif", view=SMALL, contact_sheets=True
    )
    for path in paths:
        assert re.fullmatch(r"episode-00[01]-[a-z]+\.gif", path.name)
        with Image.open(path.with_suffix(".png")) as sheet:
            assert sheet.width > SMALL.size(5.25)[0]


def test_contact_sheet_layout() -> None:
    frames = [np.full((10, 20, 3), k, dtype=np.uint8) for k in range(30)]
    sheet = contact_sheet(frames, tiles=4, columns=2, scale=1.0, gap=2)
    assert sheet.shape == (2 * 10 + 3 * 2, 2 * 20 + 3 * 2, 3)
    assert [sheet[2, 2, 0], sheet[2, 24, 0], sheet[14, 2, 0], sheet[14, 24, 0]] == [0, 10, 19, 29]


def test_mp4(tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg")
    [path] = record_episodes(zero_policy, tmp_path, seed=1, episodes=1, view=View(pixels_per_metre=3.0))
    assert path.suffix == ".mp4" and path.stat().st_size > 1000
    assert [p.name for p in tmp_path.iterdir()] == [path.name], "no partial file is left"


@pytest.mark.parametrize(
    ("kwargs", "error"),
    [
        ({"fmt": "avi"}, "video format"),
        ({"config": {"road": {"frction": 1.0}}}, r"road\.frction"),
        ({"episodes": 0}, "at least 1"),
    ],
)
def test_bad_arguments_create_nothing(tmp_path: Path, kwargs: dict[str, object], error: str) -> None:
    arguments: dict[str, object] = {"seed": 0, "episodes": 1, "fmt": "gif", **kwargs}
    with pytest.raises(ValueError, match=error):
        record_episodes(zero_policy, tmp_path / "videos", **arguments)  # type: ignore[arg-type]
    assert not (tmp_path / "videos").exists()
