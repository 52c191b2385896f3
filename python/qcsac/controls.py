"""Driver input for the recorder: keyboard, gamepad or steering wheel, as benchmark actions.

A person steers a wheel *angle*; the benchmark's action is a steering-wheel *rate*. Each
device therefore yields a wanted steering-wheel angle, and ``Controls.action`` turns it
into the rate that brings the simulated wheel there within one 50 ms step (capped at the
actuator's 700°/s), so the car's wheel follows the person's.

- ``KeyboardControls``: arrows or WASD. Left/right turn the wheel at ``steer_speed`` and it
  self-centres when released, as a car's does; up is throttle, down is brake.
- ``JoystickControls``: any pygame joystick (gamepad or racing wheel) through a
  ``JoystickMapping`` of axis numbers and ranges; the joystick object is passed in, so a
  test can hand it a scripted one.

Both read pygame events only through ``handle``, so posted events drive them headless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

from qcsac._pygame import pygame
from qcsac.sim import rate_command


class Controls(Protocol):
    """An input device as the recorder uses it."""

    name: str
    """What the device is, for the dataset's settings (``"keyboard"``, ``"joystick: <name>"``)."""

    def handle(self, event: pygame.event.Event) -> None:
        """Takes one pygame event (key and button presses)."""

    def wanted(self, dt: float) -> tuple[float, float]:
        """(pedal in [-1, 1], wanted steering-wheel angle [rad]) after ``dt`` seconds."""

    def reset(self) -> None:
        """Forgets held state between episodes (the wheel returns to centre)."""


def rate_action(pedal: float, wanted_angle: float, angle: float, steering: dict[str, Any], dt: float) -> list[float]:
    """The action [pedal, rate] that moves the wheel from ``angle`` to ``wanted_angle`` within ``dt``."""
    wanted_angle = max(-steering["max_wheel_angle"], min(steering["max_wheel_angle"], wanted_angle))
    rate = float(rate_command(wanted_angle, angle, steering["max_rate"], 1.0 / dt))
    return [max(-1.0, min(1.0, pedal)), rate]


@dataclass
class KeyboardControls:
    """Arrow keys or WASD; the wheel angle ramps while a steering key is held."""

    max_angle: float = math.radians(180.0)
    """Wheel angle at full keyboard lock [rad]; less than the car's ±450° so taps stay gentle."""
    steer_speed: float = math.radians(360.0)
    """How fast a held key turns the wheel [rad/s]."""
    centre_speed: float = math.radians(540.0)
    """How fast the wheel self-centres with no steering key held [rad/s]."""
    throttle: float = 0.5
    """Pedal while the throttle key is held; half, since full power spins a half-grip road's wheels."""
    brake: float = -1.0
    """Pedal while the brake key is held."""
    name: str = "keyboard"
    _held: set[str] = field(default_factory=set)
    _angle: float = 0.0

    _KEYS: ClassVar[dict[int, str]] = {
        pygame.K_LEFT: "left",
        pygame.K_a: "left",
        pygame.K_RIGHT: "right",
        pygame.K_d: "right",
        pygame.K_UP: "throttle",
        pygame.K_w: "throttle",
        pygame.K_DOWN: "brake",
        pygame.K_s: "brake",
    }

    def handle(self, event: pygame.event.Event) -> None:
        """Tracks which driving keys are held."""
        if event.type in (pygame.KEYDOWN, pygame.KEYUP) and event.key in self._KEYS:
            action = self._KEYS[event.key]
            if event.type == pygame.KEYDOWN:
                self._held.add(action)
            else:
                self._held.discard(action)

    def wanted(self, dt: float) -> tuple[float, float]:
        """Pedal from the pedal keys; the wheel angle turned (left +) or self-centred by ``dt``."""
        turn = ("left" in self._held) - ("right" in self._held)
        if turn:
            self._angle += turn * self.steer_speed * dt
        else:
            step = min(abs(self._angle), self.centre_speed * dt)
            self._angle -= math.copysign(step, self._angle)
        self._angle = max(-self.max_angle, min(self.max_angle, self._angle))
        pedal = (self.throttle if "throttle" in self._held else 0.0) + (self.brake if "brake" in self._held else 0.0)
        return pedal, self._angle

    def reset(self) -> None:
        """Centres the wheel; held keys stay held."""
        self._angle = 0.0


@dataclass(frozen=True)
class JoystickMapping:
    """Which joystick axes mean what. Defaults suit a racing wheel with separate pedals."""

    steer_axis: int = 0
    """Axis of the wheel or stick."""
    steer_range: float = math.radians(450.0)
    """Wheel angle at the axis's end [rad]; 450° for a 900° racing wheel, less for a stick."""
    steer_inverted: bool = True
    """Whether the axis's positive end is right (pygame's convention), the car's left being +."""
    throttle_axis: int | None = 1
    """Axis of the throttle pedal or trigger; None for none."""
    brake_axis: int | None = 2
    """Axis of the brake pedal or trigger; None for none."""
    pedal_released: float = 1.0
    """Axis value of a released pedal (many wheels read +1 released, -1 floored)."""
    pedal_pressed: float = -1.0
    """Axis value of a fully pressed pedal."""
    dead_zone: float = 0.02
    """Fraction of travel read as zero at the released end and the wheel's centre."""


class _Axes(Protocol):
    def get_axis(self, axis: int) -> float: ...
    def get_name(self) -> str: ...


class JoystickControls:
    """A gamepad or steering wheel read through ``mapping``."""

    def __init__(self, joystick: _Axes, mapping: JoystickMapping | None = None) -> None:
        self.joystick = joystick
        self.mapping = mapping or JoystickMapping()
        self.name = f"joystick: {joystick.get_name()}"

    def handle(self, event: pygame.event.Event) -> None:
        """Axes are polled, not evented; nothing to track."""

    def _pedal(self, axis: int | None) -> float:
        if axis is None:
            return 0.0
        m = self.mapping
        travel = (self.joystick.get_axis(axis) - m.pedal_released) / (m.pedal_pressed - m.pedal_released)
        travel = max(0.0, min(1.0, travel))
        return 0.0 if travel < m.dead_zone else travel

    def wanted(self, dt: float) -> tuple[float, float]:
        """Throttle minus brake, and the wheel angle the axis points at."""
        m = self.mapping
        position = self.joystick.get_axis(m.steer_axis)
        position = 0.0 if abs(position) < m.dead_zone else position
        angle = (-position if m.steer_inverted else position) * m.steer_range
        return self._pedal(m.throttle_axis) - self._pedal(m.brake_axis), angle

    def reset(self) -> None:
        """The wheel's position is the driver's; nothing to reset."""
