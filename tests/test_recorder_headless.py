"""The recorder (``python -m qcsac.drive``), driven headless: SDL's dummy video driver and
scripted input events stand in for a person at the keyboard, gamepad or wheel."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pygame")

from qcsac._pygame import pygame
from qcsac.controls import JoystickControls, JoystickMapping, KeyboardControls, rate_action
from qcsac.demos import load
from qcsac.drive import run
from qcsac.sim import default_config

STEERING = default_config()["vehicle"]["steering"]
DT = default_config()["timing"]["control_dt"]


@pytest.fixture(autouse=True)
def headless(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")


def key(kind: int, code: int) -> None:
    pygame.event.post(pygame.event.Event(kind, key=code))


def press_space_and_hold(held: int) -> Callable[[int], None]:
    """A script: hold ``held`` from the first frame and press space whenever an episode may start."""

    def hook(tick: int) -> None:
        if tick == 0:
            key(pygame.KEYDOWN, held)
        key(pygame.KEYDOWN, pygame.K_SPACE)

    return hook


@pytest.mark.slow
def test_keyboard_episodes_are_recorded(tmp_path: Path) -> None:
    record = tmp_path / "mine.npz"
    data = run(
        record,
        KeyboardControls(),
        driver="tester",
        seed=3,
        episodes=2,
        realtime=False,
        tick_hook=press_space_and_hold(pygame.K_DOWN),
    )
    loaded = load(record)
    assert loaded.num_episodes == data.num_episodes == 2
    np.testing.assert_array_equal(loaded.actions[:, 0], -1.0)  # the brake was held throughout
    assert loaded.settings["source"] == "human"
    assert loaded.settings["sessions"][0]["driver"] == "tester"
    assert loaded.settings["sessions"][0]["device"] == "keyboard"
    assert loaded.settings["sessions"][0]["seed"] == 3
    assert loaded.observations.shape[1] == 98


@pytest.mark.slow
def test_recording_appends_and_drops_unfinished_episodes(tmp_path: Path) -> None:
    record = tmp_path / "mine.npz"
    run(record, KeyboardControls(), seed=1, episodes=1, realtime=False, tick_hook=press_space_and_hold(pygame.K_LEFT))
    first = load(record)

    def quit_mid_episode(tick: int) -> None:
        if tick == 0:
            key(pygame.KEYDOWN, pygame.K_SPACE)
        if tick == 10:
            key(pygame.KEYDOWN, pygame.K_ESCAPE)

    before = record.read_bytes()
    run(record, KeyboardControls(), seed=2, realtime=False, tick_hook=quit_mid_episode)
    assert record.read_bytes() == before  # the unfinished episode left the file alone

    run(record, KeyboardControls(), seed=2, episodes=1, realtime=False, tick_hook=press_space_and_hold(pygame.K_RIGHT))
    again = load(record)
    assert again.num_episodes == 2
    assert [s["seed"] for s in again.settings["sessions"]] == [1, 2]
    np.testing.assert_array_equal(again.observations[: first.num_steps], first.observations)


def test_keyboard_steering_ramps_and_self_centres() -> None:
    keys = KeyboardControls()
    keys.handle(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_LEFT))
    _, angle = keys.wanted(DT)
    assert angle == pytest.approx(keys.steer_speed * DT)
    keys.handle(pygame.event.Event(pygame.KEYUP, key=pygame.K_LEFT))
    keys.handle(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_UP))
    pedal, angle = keys.wanted(DT)
    assert pedal == keys.throttle and angle == 0.0


class ScriptedJoystick:
    """A steering wheel whose axes a test sets."""

    def __init__(self) -> None:
        self.axes = {0: 0.0, 1: 1.0, 2: 1.0}

    def get_axis(self, axis: int) -> float:
        return self.axes[axis]

    def get_name(self) -> str:
        return "scripted wheel"


def test_joystick_axes_map_to_pedal_and_wheel_angle() -> None:
    stick = ScriptedJoystick()
    controls = JoystickControls(stick, JoystickMapping(steer_range=math.radians(450.0)))
    assert controls.wanted(DT) == (0.0, 0.0)
    stick.axes.update({0: 0.5, 1: 0.0, 2: 1.0})  # half right, half throttle
    pedal, angle = controls.wanted(DT)
    assert pedal == pytest.approx(0.5) and angle == pytest.approx(-math.radians(225.0))
    stick.axes.update({1: 1.0, 2: -1.0})  # floored brake
    assert controls.wanted(DT)[0] == pytest.approx(-1.0)


def test_joystick_drives_a_recorded_episode(tmp_path: Path) -> None:
    stick = ScriptedJoystick()
    stick.axes[2] = -1.0  # brake floored

    def start(tick: int) -> None:
        pygame.event.post(pygame.event.Event(pygame.JOYBUTTONDOWN, button=0, joy=0, instance_id=0))

    data = run(tmp_path / "wheel.npz", JoystickControls(stick), seed=0, episodes=1, realtime=False, tick_hook=start)
    assert data.num_episodes == 1
    assert data.settings["sessions"][0]["device"] == "joystick: scripted wheel"
    np.testing.assert_array_equal(data.actions[:, 0], -1.0)


def test_rate_action_follows_the_wanted_angle() -> None:
    assert rate_action(0.0, 0.0, 0.0, STEERING, DT) == [0.0, 0.0]
    small = 0.1 * STEERING["max_rate"] * DT
    assert rate_action(0.2, small, 0.0, STEERING, DT) == pytest.approx([0.2, 0.1])
    assert rate_action(2.0, 100.0, 0.0, STEERING, DT) == [1.0, 1.0]


def test_no_display_is_one_line_and_status_2(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from qcsac import drive

    for name in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    assert drive.main(["--record", str(tmp_path / "mine.npz")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no display" in err
    assert list(tmp_path.iterdir()) == []


def test_display_problem() -> None:
    from qcsac.drive import display_problem

    assert display_problem({}, "linux") is not None
    assert display_problem({"DISPLAY": ":0"}, "linux") is None
    assert display_problem({"SDL_VIDEODRIVER": "dummy"}, "linux") is None
    assert display_problem({}, "darwin") is None


def test_corrupt_record_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from qcsac import drive

    record = tmp_path / "mine.npz"
    record.write_bytes(b"not a zip")
    assert drive.main(["--record", str(record)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "corrupt" in err
