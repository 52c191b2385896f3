"""Rendered frames: the right shape, the car drawn where the simulator says it is, and a HUD that
reports the state, the action and the outcome."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from PIL import Image

from helpers import ENV_ID
from qcsac.drivers import zero_policy
from qcsac.recording import record_episode
from qcsac.sim import BatchSim, Outcome
from qcsac.topdown import (
    BRAKE,
    CAR,
    FAILURE_BANNER,
    HEADING,
    OBSTACLE,
    STEER,
    SUCCESS_BANNER,
    THROTTLE,
    TIMEOUT_BANNER,
    VELOCITY,
    Hud,
    View,
    banner_colour,
    draw_scene,
)


def pixels_of(frame: np.ndarray, *colours: tuple[int, int, int]) -> np.ndarray:
    """(k, 2) (column, row) of the pixel centres painted exactly one of ``colours``."""
    mask = np.zeros(frame.shape[:2], dtype=bool)
    for colour in colours:
        mask |= (frame == np.array(colour, dtype=np.uint8)).all(axis=-1)
    rows, cols = np.nonzero(mask)
    return np.stack([cols, rows], axis=1).astype(np.float64) + 0.5


def assert_car_drawn_where_it_is(frame: np.ndarray, scene: dict[str, Any], view: View | None = None) -> None:
    """The car's footprint (rasterised from the scene) is painted in the car's colours (its
    body, its heading, the velocity arrow over it): almost all of it, and centred on it."""
    from PIL import ImageDraw

    view = view or View()
    corners = [tuple(p) for p in view.to_pixels(scene, np.asarray(scene["car"], dtype=np.float64))]
    mask_image = Image.new("L", (frame.shape[1], frame.shape[0]), 0)
    ImageDraw.Draw(mask_image).polygon(corners, fill=255)
    mask = np.asarray(mask_image) > 0
    painted = np.zeros_like(mask)
    for colour in (CAR, HEADING, VELOCITY):
        painted |= (frame == np.array(colour, dtype=np.uint8)).all(axis=-1)
    inside = painted & mask
    assert inside.sum() >= 0.8 * mask.sum() and mask.sum() > 200, (inside.sum(), mask.sum())
    rows, cols = np.nonzero(inside)
    mrows, mcols = np.nonzero(mask)
    np.testing.assert_allclose([cols.mean(), rows.mean()], [mcols.mean(), mrows.mean()], atol=1.5)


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
        assert frame.shape[0] == View().road_size(5.25)[1] + View().hud_height
        assert_car_drawn_where_it_is(frame, env.unwrapped.sim.scene(0, last_step=True))  # type: ignore[attr-defined]


def test_the_readme_states_the_default_frame_size() -> None:
    sim = BatchSim(1, seed=0, threads=1)
    sim.reset(seed=0)
    height, width, _ = draw_scene(sim.scene(0)).shape
    road = draw_scene(sim.scene(0), View(hud=False)).shape[0]
    readme = " ".join((Path(__file__).parents[1] / "README.md").read_text().split())
    stated = f"A frame ({width:,} × {height} px by default: the road {road} px high over the HUD's {height - road})"
    assert stated in readme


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


@pytest.mark.slow
def test_record_episode_writes_an_mp4(tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg")
    episode = record_episode(zero_policy, tmp_path / "zero.mp4", seed=0, scenario={"kick_impulse": 1500.0})
    assert Path(episode.path).stat().st_size > 1000


def test_record_episode_rejects_other_formats(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"\.gif or \.mp4"):
        record_episode(zero_policy, tmp_path / "zero.avi")


def count(frame: np.ndarray, colour: tuple[int, int, int]) -> int:
    return int((frame == np.array(colour, dtype=np.uint8)).all(axis=-1).sum())


def scene_and_vehicle(steps: int = 0) -> tuple[dict[str, object], dict[str, object]]:
    """The scene and car after ``steps`` zero-input steps of a gentle kick (still sliding, no ending)."""
    sim = BatchSim(1, seed=0, threads=1)
    sim.reset(scenarios=[{"kick_impulse": 900.0, "obstacles": []}])
    for _ in range(steps):
        sim.step(np.zeros((1, 2), dtype=np.float32))
    return sim.scene(0), sim.vehicle(0)


def test_default_frame_is_large_enough_for_a_slide() -> None:
    width, height = View().size(5.25)
    assert width >= 1200 and height >= 280
    assert View(hud=False).size(5.25) == View().road_size(5.25)


def test_hud_reports_state_and_step() -> None:
    _, vehicle = scene_and_vehicle(steps=24)
    assert vehicle["time"] == pytest.approx(1.2) and vehicle["side_slip"] != 0.0
    hud = Hud.from_vehicle(vehicle, step=24, action=[0.5, -0.25])
    text = dict(hud.readouts())
    assert text["step"] == "24"
    assert text["t"] == "1.20 s"
    assert text["speed"] == f"{3.6 * float(vehicle['speed']):.1f} km/h"  # type: ignore[arg-type]
    beta = np.degrees(float(vehicle["side_slip"]))  # type: ignore[arg-type]
    assert text["β"].endswith("°") and float(text["β"][1:-1]) == pytest.approx(abs(beta), abs=0.05)
    assert text["β"][0] == ("+" if beta > 0 else "−")
    assert text["yaw rate"].endswith("°/s")
    assert hud.banner() is None


@pytest.mark.parametrize(("pedal", "colour", "other"), [(0.5, THROTTLE, BRAKE), (-1.0, BRAKE, THROTTLE)])
def test_pedal_bar_fills_in_proportion(pedal: float, colour: tuple[int, int, int], other: tuple[int, int, int]) -> None:
    scene, vehicle = scene_and_vehicle()
    full = draw_scene(scene, hud=Hud.from_vehicle(vehicle, step=0, action=[np.sign(pedal), 0.0]))
    frame = draw_scene(scene, hud=Hud.from_vehicle(vehicle, step=0, action=[pedal, 0.0]))
    none = draw_scene(scene, hud=Hud.from_vehicle(vehicle, step=0, action=[0.0, 0.0]))
    assert count(none, colour) == 0 and count(frame, other) == 0
    assert count(frame, colour) / count(full, colour) == pytest.approx(abs(pedal), abs=0.03)


def test_steering_bar_grows_towards_the_turn() -> None:
    scene, vehicle = scene_and_vehicle()
    left = draw_scene(scene, hud=Hud.from_vehicle(vehicle, step=0, action=[0.0, 1.0]))
    right = draw_scene(scene, hud=Hud.from_vehicle(vehicle, step=0, action=[0.0, -1.0]))
    left_cols = pixels_of(left, STEER)[:, 0]
    right_cols = pixels_of(right, STEER)[:, 0]
    assert len(left_cols) > 100 and len(left_cols) == pytest.approx(len(right_cols), rel=0.05)
    assert left_cols.max() < right_cols.min() + 2, "a left turn (+) fills the bar's left half"


@pytest.mark.parametrize("outcome", [o for o in Outcome if o is not Outcome.RUNNING])
def test_final_frame_carries_the_outcome_banner(outcome: Outcome) -> None:
    scene, vehicle = scene_and_vehicle()
    colour = banner_colour(outcome.label)
    expected = {Outcome.SUCCESS: SUCCESS_BANNER, Outcome.TIMEOUT: TIMEOUT_BANNER}.get(outcome, FAILURE_BANNER)
    assert colour == expected
    running = draw_scene(scene, hud=Hud.from_vehicle(vehicle, step=3))
    ended_hud = Hud.from_vehicle(vehicle, step=3, outcome=outcome.label)
    ended = draw_scene(scene, hud=ended_hud)
    band = View().verge * View().pixels_per_metre
    assert count(running, colour) == 0
    assert count(ended, colour) > 0.8 * band * ended.shape[1]
    assert outcome.label.upper() in str(ended_hud.banner())


def test_env_frames_carry_the_hud_and_end_with_the_banner() -> None:
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0, options={"scenario": {"kick_impulse": 1500.0}})
    ended = False
    while not ended:
        _, _, terminated, truncated, info = env.step(np.array([-1.0, 0.0], dtype=np.float32))
        ended = terminated or truncated
        frame = env.render()
        assert isinstance(frame, np.ndarray)
        if not ended:
            assert count(frame, BRAKE) > 100 and count(frame, FAILURE_BANNER) == 0
    assert isinstance(frame, np.ndarray)
    assert count(frame, banner_colour(info["outcome"])) > 1000


def test_fixed_camera_holds_still_while_the_car_moves() -> None:
    view = View(fixed_x=-15.0)
    sim = BatchSim(1, seed=0, threads=1)
    sim.reset(scenarios=[{"kick_impulse": 0.0, "obstacles": []}])
    before = pixels_of(draw_scene(sim.scene(0), view), CAR, HEADING)[:, 0].mean()
    for _ in range(20):
        sim.step(np.zeros((1, 2), dtype=np.float32))
    scene = sim.scene(0)
    after = pixels_of(draw_scene(scene, view), CAR, HEADING)[:, 0].mean()
    assert after - before == pytest.approx(float(scene["position"][0]) * view.pixels_per_metre, abs=2.0)
    following = pixels_of(draw_scene(scene), CAR, HEADING)[:, 0].mean()
    assert following == pytest.approx(View().behind * View().pixels_per_metre, abs=8.0)


@pytest.mark.slow
def test_render_test_episode_plays_evaluates_scenario(tmp_path: Path) -> None:
    # `render --test-episode K` drives evaluate's test episode K: with a deterministic
    # policy the same outcome and return as evaluate's episode K; `--episodes 3` without
    # `--out-dir` is refused rather than writing one episode.
    import json

    from qcsac.evaluate import main as evaluate
    from qcsac.render import main as render

    policy = str(Path(__file__).resolve().parents[1] / "results" / "v0" / "first-run" / "qcsac-0")
    assert evaluate([policy, "--episodes", "4", "--no-oracle", "--json", str(tmp_path / "e.json")]) == 0
    scored = json.loads((tmp_path / "e.json").read_text())
    for k in (0, 3):
        out = tmp_path / f"t{k}.gif"
        args = ["--policy", policy, "--test-episode", str(k), "--out", str(out), "--json", str(tmp_path / "r.json")]
        assert render(args) == 0
        r = json.loads((tmp_path / "r.json").read_text())
        assert r["outcome"] == scored["episode_outcomes"][k] and r["test_episode"] == k
        assert r["episode_return"] == pytest.approx(scored["episode_returns"][k], abs=1e-3)
    assert render(["--episodes", "3"]) == 2


def test_the_car_is_anti_aliased_and_its_heading_shows_above_the_velocity() -> None:
    sim = BatchSim(1, seed=0, threads=1)
    sim.reset(scenarios=[{"kick_impulse": 0.0, "obstacles": [], "ego_lane": 1}])
    scene = sim.scene(0)
    scene["velocity"] = np.array([19.4, 0.0])  # straight ahead: the arrow runs along the heading line
    scene["car"] = np.asarray(scene["car"]) @ np.array([[np.cos(0.05), np.sin(0.05)], [-np.sin(0.05), np.cos(0.05)]])
    frame = draw_scene(scene, View(hud=False))
    assert len(pixels_of(frame, HEADING)) > 20, "the heading is drawn over the velocity arrow"
    # Edge pixels are blends of the car's blue and the road, not two offset blocks of pure blue.
    blue = frame[..., 2].astype(int) - frame[..., 0].astype(int)
    pure = (frame == np.array(CAR, dtype=np.uint8)).all(axis=-1)
    assert ((blue > 40) & ~pure).sum() > 30


def test_hud_shows_return_reward_terms_cross_track_and_the_obstacle_beside_or_ahead() -> None:
    from qcsac.topdown import obstacle_gap

    hud = Hud(step=3, time=0.15, speed=19.4, side_slip=0.0, yaw_rate=0.0, steer_wheel_angle=0.0,
              episode_return=12.34, reward_terms=(0.5, 0.97, 0.8, 0.0), cross_track=-1.25)  # fmt: skip
    row = dict(hud.reward_readouts(("ahead", 4.0)))
    assert row == {"return": "+12.3", "R_safe": "+0.50", "R_prog": "+0.97", "R_aux": "+0.80", "R_term": "0.00",
                   "d": "−1.25 m", "obstacle ahead": "4.0 m"}  # fmt: skip
    # The gap from the car's nearest corner to a box, by hand: corners at x in [-2, 2], a box
    # ahead from x = 5 (3 m), another up the road to the left (x 1–3, overlapping the car).
    car = np.array([[2.0, 1.0], [2.0, -1.0], [-2.0, -1.0], [-2.0, 1.0]])
    ahead = np.array([[5.0, -1.5, 9.5, 1.5]])
    assert obstacle_gap({"car": car, "obstacles": ahead}) == ("ahead", 3.0)
    assert obstacle_gap({"car": car, "obstacles": np.zeros((0, 4))}) is None
    # A box the car has passed is no obstacle, however near; one beside the car (their spans
    # along the road overlap) is the one that matters, and is called so.
    behind = np.array([[-9.0, -0.5, -2.5, 0.5]])
    assert obstacle_gap({"car": car, "obstacles": behind}) is None
    assert obstacle_gap({"car": car, "obstacles": np.vstack([behind, ahead])}) == ("ahead", 3.0)
    beside = np.array([[-3.0, 2.0, 0.0, 3.0]])
    assert obstacle_gap({"car": car, "obstacles": np.vstack([behind, ahead, beside])}) == ("beside", 1.0)


def test_a_long_caption_fits_the_panel() -> None:
    """The policy's path as the caption used to run off the frame's right edge."""
    from qcsac.topdown import _font, fitted

    long = "runs/study-v3/qcsac-full-s0-426f6c/at-3000/policy.pt, test episode 16, seed 0"
    text, size = fitted(long, 14, 200)
    assert _font(size)[0].getlength(text) <= 200 and text.endswith("seed 0") and text.startswith("…")
    assert fitted("qcsac s0", 14, 200) == ("qcsac s0", 14)
