"""``python -m qcsac.drive --record PATH``: a person drives the benchmark and is recorded.

The window shows the top-down view (``qcsac.topdown``) at the benchmark's 20 Hz. Space
(or any joystick button) starts an episode; Esc or closing the window quits. Each
finished episode is appended to the demonstration file at PATH (``qcsac.demos`` format,
written atomically), so a crash or a quit loses at most the episode being driven; an
unfinished episode is not recorded.

    python -m qcsac.drive --record my_demos.npz --driver alice            # keyboard
    python -m qcsac.drive --record my_demos.npz --joystick 0              # wheel or gamepad

``run`` is the loop without the command line: tests give it scripted pygame events
(``SDL_VIDEODRIVER=dummy``) through ``tick_hook`` and any ``Controls``. It needs pygame
(``pip install 'qcsac[drive]'``) and a display; without either the command says so in
one line and exits with status 2.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import sys
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from qcsac._cli import Parser, UsageError, add_benchmark, json_object
from qcsac._cli import run as run_cli
from qcsac.extras import require

try:
    from qcsac._pygame import pygame
    from qcsac.controls import Controls, JoystickControls, JoystickMapping, KeyboardControls, rate_action
except ImportError:  # without pygame, main() and run() name the extra that brings it, in one line
    pygame = None  # type: ignore[assignment]
from qcsac.demos.dataset import DemoDataset, Episode
from qcsac.demos.generate import versions
from qcsac.demos.storage import load, save
from qcsac.sim import DEFAULT_BENCHMARK, OUTCOME_LABELS, BatchSim, benchmark_entry
from qcsac.topdown import RENDER_FPS, draw_scene

PROG = "python -m qcsac.drive"


@dataclass(frozen=True)
class Session:
    """Who drove with what, for the dataset's settings."""

    driver: str
    device: str
    seed: int
    started: str


def run(
    record: Path,
    controls: Controls,
    *,
    driver: str = "anonymous",
    seed: int | None = None,
    config: dict[str, Any] | None = None,
    episodes: int | None = None,
    realtime: bool = True,
    scale: float = 1.5,
    tick_hook: Callable[[int], None] | None = None,
    benchmark: str = DEFAULT_BENCHMARK,
) -> DemoDataset:
    """Drives until the person quits (or ``episodes`` are recorded) under version ``benchmark``'s
    rules; returns the dataset at ``record`` (an existing one must be of that version).

    ``tick_hook(tick)`` runs before each frame's events are read, so a test can post them.
    """
    require("pygame", "drive", "The driving recorder")
    pygame.display.init()
    pygame.font.init()
    try:
        return _Recorder(record, controls, driver, seed, config, scale, benchmark).loop(episodes, realtime, tick_hook)
    finally:
        pygame.display.quit()


class _Recorder:
    """The drive loop's state: the sim, the window, the episode being driven and the file."""

    def __init__(
        self,
        record: Path,
        controls: Controls,
        driver: str,
        seed: int | None,
        config: dict[str, Any] | None,
        scale: float,
        benchmark: str,
    ) -> None:
        self.record = record
        self.controls = controls
        self.sim = BatchSim(1, seed=seed, config=config, threads=1, benchmark=benchmark)
        self.config = self.sim.config()
        self.dt = float(self.config["timing"]["control_dt"])
        self.scale = scale
        self.session = Session(driver, controls.name, self.sim.seed, datetime.datetime.now().isoformat())
        self.dataset = self._open(config)
        self.obs = self.sim.reset()
        self.trace: dict[str, list[Any]] = {}
        self.driving = False
        self.last_outcome = ""
        self.screen: pygame.Surface | None = None
        self.font = pygame.font.Font(None, 20)

    def _open(self, config: dict[str, Any] | None) -> DemoDataset:
        """The existing file with this session added to its settings, or a new empty dataset."""
        session = asdict(self.session)
        if self.record.exists():
            existing = load(self.record)
            if existing.benchmark != self.sim.benchmark:
                raise ValueError(
                    f"{self.record} holds benchmark {existing.benchmark} episodes; "
                    f"record {self.sim.benchmark} ones in another file"
                )
            settings = {**existing.settings, "sessions": [*existing.settings.get("sessions", []), session]}
            return DemoDataset(**{**_fields(existing), "settings": settings})
        settings = {
            "source": "human",
            **benchmark_entry(self.sim.benchmark),
            "config_overrides": config or {},
            "config": self.config,
            "sessions": [session],
            "versions": versions(),
        }
        return DemoDataset.empty(settings, observation_size=self.sim.observation_size)

    def loop(self, episodes: int | None, realtime: bool, tick_hook: Callable[[int], None] | None) -> DemoDataset:
        clock = pygame.time.Clock()
        recorded, tick = 0, 0
        while episodes is None or recorded < episodes:
            if tick_hook is not None:
                tick_hook(tick)
            tick += 1
            if not self._events():
                break
            if self.driving:
                recorded += self._step()
            self._draw()
            if realtime:
                clock.tick(RENDER_FPS)
        return self.dataset

    def _events(self) -> bool:
        """Handles the queued events; False when the person quits."""
        for event in pygame.event.get():
            if event.type == pygame.QUIT or (event.type == pygame.KEYDOWN and event.key == pygame.K_ESCAPE):
                return False
            space = event.type == pygame.KEYDOWN and event.key == pygame.K_SPACE
            if (space or event.type == pygame.JOYBUTTONDOWN) and not self.driving:
                self.driving = True
                self.trace = {"observations": [self.obs[0].copy()], "actions": [], "rewards": []}
            self.controls.handle(event)
        return True

    def _step(self) -> int:
        """One 50 ms step of the episode being driven; 1 when it ended (and was saved)."""
        pedal, angle = self.controls.wanted(self.dt)
        wheel = float(self.obs[0, 7])
        action = np.array([rate_action(pedal, angle, wheel, self.config["vehicle"]["steering"], self.dt)], np.float32)
        self.obs, reward, terminated, truncated, info = self.sim.step(action)
        self.trace["actions"].append(action[0])
        self.trace["rewards"].append(reward[0])
        self.trace["observations"].append(info["final_obs"][0].copy())
        if not (terminated[0] or truncated[0]):
            return 0
        self.last_outcome = OUTCOME_LABELS[int(info["outcome"][0])]
        episode = Episode(
            observations=np.stack(self.trace["observations"]),
            actions=np.stack(self.trace["actions"]),
            rewards=np.array(self.trace["rewards"], dtype=np.float32),
            outcome=self.last_outcome,
        )
        self.dataset = self.dataset.append_episode(episode)
        save(self.record, self.dataset)
        self.driving = False
        self.controls.reset()
        return 1

    def _draw(self) -> None:
        """The top-down view of the state the last step reached, with a status line."""
        frame = draw_scene(self.sim.scene(0, last_step=not self.driving))
        surface = pygame.surfarray.make_surface(np.ascontiguousarray(frame.swapaxes(0, 1)))
        size = (round(frame.shape[1] * self.scale), round(frame.shape[0] * self.scale))
        if self.screen is None:
            self.screen = pygame.display.set_mode(size)
            pygame.display.set_caption("qcsac: oversteer control and collision avoidance")
        self.screen.blit(pygame.transform.scale(surface, size), (0, 0))
        speed = float(self.obs[0, 1]) * 3.6
        status = f"{speed:5.1f} km/h   episodes {self.dataset.num_episodes}"
        if not self.driving:
            status += f"   {self.last_outcome + ' - ' if self.last_outcome else ''}space: start, esc: quit"
        self.screen.blit(self.font.render(status, True, (255, 255, 255)), (6, size[1] - 18))
        pygame.display.flip()


def _fields(dataset: DemoDataset) -> dict[str, Any]:
    return {name: getattr(dataset, name) for name in DemoDataset.__dataclass_fields__}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line."""
    parser = Parser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--record", type=Path, required=True, help="demonstration file to append episodes to")
    parser.add_argument("--driver", default=os.environ.get("USER", "anonymous"), help="who is driving")
    parser.add_argument("--seed", type=int, help="scenario seed (default: random, stored in the file)")
    parser.add_argument("--config", type=json_object, help="simulator overrides as JSON")
    add_benchmark(parser, unset="an existing --record file's version, else v3")
    parser.add_argument("--episodes", type=int, help="stop after this many episodes")
    parser.add_argument("--joystick", type=int, help="pygame joystick index (gamepad or wheel); default keyboard")
    parser.add_argument("--steer-axis", type=int, default=0)
    parser.add_argument("--steer-range", type=float, default=450.0, help="wheel angle at the axis end [deg]")
    parser.add_argument("--throttle-axis", type=int, default=1)
    parser.add_argument("--brake-axis", type=int, default=2)
    parser.add_argument("--pedal-released", type=float, default=1.0, help="axis value of a released pedal")
    parser.add_argument("--pedal-pressed", type=float, default=-1.0, help="axis value of a floored pedal")
    parser.add_argument("--scale", type=float, default=1.5, help="window scale")
    return parser.parse_args(argv)


def controls_from(args: argparse.Namespace) -> Controls:
    """The input device the arguments name."""
    if args.joystick is None:
        return KeyboardControls()
    pygame.joystick.init()
    if args.joystick >= pygame.joystick.get_count():
        raise UsageError(f"no joystick {args.joystick}: pygame sees {pygame.joystick.get_count()}")
    mapping = JoystickMapping(
        steer_axis=args.steer_axis,
        steer_range=math.radians(args.steer_range),
        throttle_axis=args.throttle_axis,
        brake_axis=args.brake_axis,
        pedal_released=args.pedal_released,
        pedal_pressed=args.pedal_pressed,
    )
    return JoystickControls(pygame.joystick.Joystick(args.joystick), mapping)


def display_problem(environ: dict[str, str] | None = None, platform: str | None = None) -> str | None:
    """Why no window can open here (None if one can): on Linux, no X11 or Wayland display and no SDL driver."""
    env = os.environ if environ is None else environ
    if not (platform or sys.platform).startswith("linux") or env.get("SDL_VIDEODRIVER"):
        return None
    if env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"):
        return None
    return "no display to open the recorder's window on (DISPLAY and WAYLAND_DISPLAY are unset); run it on a desktop"


def _main(argv: list[str] | None = None) -> int:
    """Runs the recorder; returns the exit status."""
    args = parse_args(argv)
    require("pygame", "drive", "The driving recorder")
    problem = display_problem()
    if problem is not None:
        raise UsageError(problem)
    benchmark = args.benchmark or DEFAULT_BENCHMARK
    if args.record.exists():
        existing = load(args.record).benchmark  # a corrupt file is reported before the window opens
        if args.benchmark not in (None, existing):
            raise UsageError(f"--record {args.record} holds benchmark {existing} episodes, not {args.benchmark}")
        benchmark = existing
    BatchSim(1, seed=0, config=args.config, threads=1)
    dataset = run(
        args.record,
        controls_from(args),
        driver=args.driver,
        seed=args.seed,
        config=args.config,
        episodes=args.episodes,
        scale=args.scale,
        benchmark=benchmark,
    )
    print(json.dumps({**dataset.summary(), "out": str(args.record)}, indent=2))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point (``qcsac-drive``): one-line errors (exit 2), Ctrl-C 130."""
    return run_cli(_main, argv, PROG)


if __name__ == "__main__":
    sys.exit(main())
