"""Rendered frames: the right shape, and the car drawn where the simulator says it is."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from PIL import Image

from conftest import ENV_ID
from qcsac.drawing import CAR, HEADING, OBSTACLE, View
from qcsac.policies import zero_policy
from qcsac.render import record_episode


def pixels_of(frame: np.ndarray, *colours: tuple[int, int, int]) -> np.ndarray:
    """(k, 2) (column, row) of the pixel centres painted exactly one of ``colours``."""
    mask = np.zeros(frame.shape[:2], dtype=bool)
    for colour in colours:
        mask |= (frame == np.array(colour, dtype=np.uint8)).all(axis=-1)
    rows, cols = np.nonzero(mask)
    return np.stack([cols, rows], axis=1).astype(np.float64) + 0.5


def car_centre_pixels(env: gym.Env[object, object]) -> np.ndarray:
    scene = env.unwrapped.sim.scene(0, last_step=True)  # type: ignore[attr-defined]
    return View().to_pixels(scene, np.asarray(scene["car"]).mean(axis=0))


@pytest.mark.parametrize("ego_lane", [0, 1, 2])
def test_frame_shape_and_car_position(ego_lane: int) -> None:
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0, options={"scenario": {"ego_lane": ego_lane, "kick_impulse": 1200.0, "obstacles": []}})
    config = env.unwrapped.sim.config()  # type: ignore[attr-defined]
    for steps in (0, 30):
        for _ in range(steps):
            env.step(np.array([0.0, 0.0], dtype=np.float32))
        frame = env.render()
        assert isinstance(frame, np.ndarray)
        assert frame.dtype == np.uint8
        assert frame.shape == (
            *reversed(View().size(config["road"]["lane_width"] * config["road"]["lanes"] / 2)),
            3,
        )
        car = pixels_of(frame, CAR, HEADING)  # the heading line is drawn over the body
        assert len(car) > 200, "the car is visible"
        np.testing.assert_allclose(car.mean(axis=0), car_centre_pixels(env), atol=1.5)


def test_car_moves_across_the_frame_with_its_lane() -> None:
    rows = []
    for lane in (0, 2):
        env = gym.make(ENV_ID, render_mode="rgb_array")
        env.reset(seed=0, options={"scenario": {"ego_lane": lane, "kick_impulse": 0.0, "obstacles": []}})
        rows.append(pixels_of(env.render(), CAR)[:, 1].mean())  # type: ignore[arg-type]
    lane_width_px = 3.5 * View().pixels_per_metre
    assert rows[0] - rows[1] == pytest.approx(2 * lane_width_px, abs=1.0), "lane 0 is the rightmost, drawn lowest"


def test_frames_show_the_end_then_the_fresh_episode() -> None:
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0, options={"scenario": {"kick_impulse": 1500.0}})
    ended = False
    while not ended:
        _, _, terminated, truncated, _ = env.step(np.zeros(2, dtype=np.float32))
        ended = terminated or truncated
    start = car_centre_pixels(env)
    end_frame = env.render()
    env.reset()
    fresh_frame = env.render()
    assert isinstance(end_frame, np.ndarray) and isinstance(fresh_frame, np.ndarray)
    assert not np.array_equal(end_frame, fresh_frame)
    np.testing.assert_allclose(pixels_of(end_frame, CAR, HEADING).mean(axis=0), start, atol=1.5)


def test_obstacles_are_drawn() -> None:
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0, options={"scenario": {"obstacles": [{"distance": 20.0, "lane": 2}]}})
    assert len(pixels_of(env.render(), OBSTACLE)) > 200  # type: ignore[arg-type]


def test_vector_env_renders_one_frame_per_env() -> None:
    envs = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", render_mode="rgb_array")
    envs.reset(seed=0)
    frames = envs.render()
    assert isinstance(frames, tuple)
    assert len(frames) == 3
    shapes = {f.shape for f in frames if isinstance(f, np.ndarray)}
    assert len(shapes) == 1
    assert len(shapes.pop()) == 3


def test_record_episode_writes_a_gif(tmp_path: Path) -> None:
    episode = record_episode(zero_policy, tmp_path / "zero.gif", seed=0, scenario={"kick_impulse": 1500.0})
    assert episode.outcome != "running"
    with Image.open(episode.path) as gif:
        assert gif.n_frames == episode.steps + 1


def test_record_episode_writes_an_mp4(tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg")
    episode = record_episode(zero_policy, tmp_path / "zero.mp4", seed=0, scenario={"kick_impulse": 1500.0})
    assert Path(episode.path).stat().st_size > 1000


def test_record_episode_rejects_other_formats(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"\.gif or \.mp4"):
        record_episode(zero_policy, tmp_path / "zero.avi")
