"""Top-down frames of one env: road, lane lines, kick plate, obstacles, ray fan, car, and a HUD.

The geometry comes from ``BatchSim.scene`` in road coordinates; this module only maps
metres to pixels and paints with pillow. By default the view follows the car (``behind``
metres behind its centre of gravity to ``ahead`` metres in front); ``View(fixed_x=...)``
holds the camera still instead, so the car drives through the frame. Below the road a
HUD panel (``Hud``) shows the step and time, speed, side slip β, yaw rate, the
steering-wheel angle and the action as two bars (pedal, steering-wheel rate); on an
episode's final frame a banner says how it ended.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageFont

from qcsac.sim import REWARD_TERMS, Obs, Outcome, default_config

RENDER_FPS = round(1.0 / default_config()["timing"]["control_dt"])
"""Frames per second of a rendered episode: one frame per control step."""

GRASS = (72, 110, 60)
ROAD = (88, 88, 92)
LINE = (235, 235, 235)
KICK_PLATE = (235, 195, 40)
KICK_PLATE_USED = (150, 125, 40)
OBSTACLE = (205, 45, 45)
RAY = (90, 230, 140)
RAY_ALPHA = 90
CAR = (40, 110, 235)
HEADING = (255, 255, 255)
VELOCITY = (255, 150, 0)
PANEL = (28, 28, 32)
TEXT = (235, 235, 235)
THROTTLE = (60, 200, 90)
BRAKE = (230, 60, 50)
STEER = (80, 170, 255)
SUCCESS_BANNER = (30, 150, 70)
FAILURE_BANNER = (185, 30, 30)
TIMEOUT_BANNER = (110, 110, 118)

FrameArray = NDArray[np.uint8]


@dataclass(frozen=True)
class View:
    """Which part of the road a frame shows, at what scale, and whether a HUD panel is added."""

    behind: float = 15.0
    """Road shown behind the car's centre of gravity [m] (a following camera)."""
    ahead: float = 85.0
    """Road shown ahead of it [m]; the rays reach 100 m, most hit an edge far sooner."""
    verge: float = 3.0
    """Ground shown beyond each road edge [m], so off-road cars stay in view."""
    pixels_per_metre: float = 12.0
    """Scale; the frame is (behind + ahead) times this wide (1,200 px by default)."""
    velocity_horizon: float = 0.5
    """The velocity arrow shows where the car would be after this long [s]."""
    fixed_x: float | None = None
    """Road x [m] of the left edge for a fixed camera (the frame spans behind + ahead from
    there); None follows the car. The car starts at x = 0 and the kick plate lies just ahead."""
    hud: bool = True
    """Add the HUD panel below the road (``hud_height`` pixels)."""

    @property
    def hud_height(self) -> int:
        """Height of the HUD panel [px]; 0 without one."""
        return round(11.5 * self.pixels_per_metre) if self.hud else 0

    def road_size(self, road_half_width: float) -> tuple[int, int]:
        """(width, height) of the road part of a frame [px]."""
        width = round((self.behind + self.ahead) * self.pixels_per_metre)
        height = round(2.0 * (road_half_width + self.verge) * self.pixels_per_metre)
        return width, height

    def size(self, road_half_width: float) -> tuple[int, int]:
        """Frame (width, height) in pixels for a road of this half width, HUD included."""
        width, height = self.road_size(road_half_width)
        return width, height + self.hud_height

    def origin(self, scene: Mapping[str, Any]) -> tuple[float, float]:
        """Road coordinates [m] of the frame's top-left corner."""
        left = float(scene["position"][0]) - self.behind if self.fixed_x is None else self.fixed_x
        return left, float(scene["road_half_width"]) + self.verge

    def to_pixels(self, scene: Mapping[str, Any], points: NDArray[np.float64]) -> NDArray[np.float64]:
        """(…, 2) road coordinates [m] as (…, 2) pixel coordinates (column, row)."""
        x0, y0 = self.origin(scene)
        cols = (points[..., 0] - x0) * self.pixels_per_metre
        rows = (y0 - points[..., 1]) * self.pixels_per_metre
        return np.stack([cols, rows], axis=-1)


@dataclass(frozen=True)
class Hud:
    """What the HUD panel shows for one frame: the car's state, the action that led there, the outcome."""

    step: int
    """Control steps taken in this episode."""
    time: float
    """Episode time [s]."""
    speed: float
    """Speed over ground [m/s]."""
    side_slip: float
    """Side slip β [rad], left +."""
    yaw_rate: float
    """Yaw rate [rad/s], left +."""
    steer_wheel_angle: float
    """Steering-wheel angle [rad], left +."""
    pedal: float = 0.0
    """The last action's pedal: > 0 throttle, < 0 brake, in [-1, 1]."""
    steer_rate: float = 0.0
    """The last action's steering-wheel rate, in [-1, 1] (left +)."""
    outcome: str = Outcome.RUNNING.label
    """How the episode stands (a ``qcsac.sim.Outcome`` label); anything but running draws the banner."""
    title: str = ""
    """A caption at the panel's left (policy, episode, seed)."""
    episode_return: float | None = None
    """The return so far (None: not shown)."""
    reward_terms: tuple[float, ...] | None = None
    """The last step's unweighted [R_safe, R_prog, R_aux, R_term] (None: not shown)."""
    cross_track: float | None = None
    """Cross-track error d from the starting lane [m], left + (None: not shown)."""

    @classmethod
    def from_vehicle(
        cls,
        vehicle: Mapping[str, Any],
        *,
        step: int,
        action: Sequence[float] | NDArray[np.floating[Any]] = (0.0, 0.0),
        outcome: str = Outcome.RUNNING.label,
        title: str = "",
        episode_return: float | None = None,
        reward_terms: Sequence[float] | NDArray[np.floating[Any]] | None = None,
        observation: NDArray[np.floating[Any]] | None = None,
    ) -> Hud:
        """The HUD of a ``BatchSim.vehicle`` dict after ``step`` steps, the last with ``action``;
        the return so far, the last reward terms and the observation (for the cross-track
        error) where the caller has them."""
        pedal, steer_rate = (float(a) for a in np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0))
        return cls(
            step=step,
            time=float(vehicle["time"]),
            speed=float(vehicle["speed"]),
            side_slip=float(vehicle["side_slip"]),
            yaw_rate=float(vehicle["yaw_rate"]),
            steer_wheel_angle=float(vehicle["steer_wheel_angle"]),
            pedal=pedal,
            steer_rate=steer_rate,
            outcome=outcome,
            title=title,
            episode_return=None if episode_return is None else float(episode_return),
            reward_terms=None if reward_terms is None else tuple(float(t) for t in reward_terms),
            cross_track=None if observation is None else float(observation[Obs.CROSS_TRACK]),
        )

    def readouts(self) -> list[tuple[str, str]]:
        """(label, value) pairs in the order the panel shows them."""
        return [
            ("step", f"{self.step}"),
            ("t", f"{self.time:.2f} s"),
            ("speed", f"{3.6 * self.speed:.1f} km/h"),
            ("β", f"{_signed(math.degrees(self.side_slip))}°"),
            ("yaw rate", f"{_signed(math.degrees(self.yaw_rate))}°/s"),
            ("wheel", f"{_signed(math.degrees(self.steer_wheel_angle), 0)}°"),
        ]

    def reward_readouts(self, obstacle_gap: tuple[str, float] | None) -> list[tuple[str, str]]:
        """The third row: return so far, the reward terms, cross-track error, and the obstacle
        beside the car or, with none beside, the next one ahead (:func:`obstacle_gap`)."""
        row = []
        if self.episode_return is not None:
            row.append(("return", _signed(self.episode_return)))
        if self.reward_terms is not None:
            row += [(f"R_{name}", _signed(value, 2)) for name, value in zip(REWARD_TERMS, self.reward_terms)]
        if self.cross_track is not None:
            row.append(("d", f"{_signed(self.cross_track, 2)} m"))
        if obstacle_gap is not None:
            where, gap = obstacle_gap
            row.append((f"obstacle {where}", f"{gap:.1f} m"))
        return row

    def banner(self) -> str | None:
        """The final frame's banner text (``"COLLISION at 3.45 s"``), None while running."""
        if self.outcome == Outcome.RUNNING.label:
            return None
        return f"{self.outcome.upper()} at {self.time:.2f} s, step {self.step}"


def banner_colour(outcome: str) -> tuple[int, int, int]:
    """Green for success, grey for a timeout (a truncation), red for every failure."""
    if outcome == Outcome.SUCCESS.label:
        return SUCCESS_BANNER
    if outcome == Outcome.TIMEOUT.label:
        return TIMEOUT_BANNER
    return FAILURE_BANNER


def draw_scene(scene: Mapping[str, Any], view: View | None = None, hud: Hud | None = None) -> FrameArray:
    """An (H, W, 3) uint8 frame of ``scene`` (a ``BatchSim.scene`` dict).

    With ``view.hud`` the panel below the road shows ``hud`` (or, without one, the time
    alone); a ``hud`` whose outcome is not running also draws the outcome banner.
    """
    view = view or View()
    half = float(scene["road_half_width"])
    width, road_height = view.road_size(half)
    image = Image.new("RGB", view.size(half), GRASS)
    draw = ImageDraw.Draw(image)
    x0, _ = view.origin(scene)
    x1 = x0 + view.behind + view.ahead

    def pixels(points: Any) -> list[tuple[float, float]]:
        return [tuple(p) for p in view.to_pixels(scene, np.asarray(points, dtype=np.float64)).reshape(-1, 2)]

    draw.rectangle(pixels([[x0, half], [x1, -half]]), fill=ROAD)
    _lane_lines(draw, pixels, scene, (x0, x1), max(1, round(0.15 * view.pixels_per_metre)))
    kick = float(scene["kick_plate_x"])
    plate = KICK_PLATE_USED if scene["kicked"] else KICK_PLATE
    draw.rectangle(pixels([[kick - 0.5, half], [kick + 0.5, -half]]), fill=plate)
    for x_min, y_min, x_max, y_max in np.asarray(scene["obstacles"]).reshape(-1, 4):
        draw.rectangle(pixels([[x_min, y_max], [x_max, y_min]]), fill=OBSTACLE)
    # Rays go on a translucent layer so that 90 of them do not hide the road.
    rays = Image.new("RGBA", image.size, (0, 0, 0, 0))
    ray_draw = ImageDraw.Draw(rays)
    origin = pixels([scene["ray_origin"]])[0]
    for end in pixels(scene["ray_ends"]):
        ray_draw.line([origin, end], fill=(*RAY, RAY_ALPHA), width=1)
    image = Image.alpha_composite(image.convert("RGBA"), rays).convert("RGB")
    image = _draw_car(image, scene, view, pixels)
    draw = ImageDraw.Draw(image)
    if view.hud:
        # Everything outside the road rectangle (an off-road car) is clipped by the panel.
        draw.rectangle([0, road_height, width, image.height], fill=PANEL)
        _draw_panel(draw, view, road_height, hud, float(scene["time"]), obstacle_gap(scene))
    if hud is not None and hud.banner() is not None:
        _draw_banner(draw, view, hud)
    return np.asarray(image, dtype=np.uint8)


SUPERSAMPLE = 4
"""The car and its arrows are drawn this many times finer, then filtered down: anti-aliased edges."""


def _draw_car(image: Image.Image, scene: Mapping[str, Any], view: View, pixels: Any) -> Image.Image:
    """The car, its velocity (where it would be in ``velocity_horizon``) and, above it, its
    heading, on a supersampled layer composited over the road."""
    k = SUPERSAMPLE
    layer = Image.new("RGBA", (image.width * k, image.height * k), (0, 0, 0, 0))
    draw = ImageDraw.Draw(layer)

    def fine(points: Any) -> list[tuple[float, float]]:
        return [(k * x, k * y) for x, y in pixels(points)]

    width = k * max(2, round(view.pixels_per_metre / 4))
    draw.polygon(fine(scene["car"]), fill=(*CAR, 255))
    car = np.asarray(scene["car"])
    position = np.asarray(scene["position"])
    tip = position + view.velocity_horizon * np.asarray(scene["velocity"])
    draw.line(fine([position, tip]), fill=(*VELOCITY, 255), width=width)
    # The heading last, so the velocity arrow never hides it when the car runs straight.
    draw.line(fine([car.mean(axis=0), 0.5 * (car[0] + car[1])]), fill=(*HEADING, 255), width=width)
    small = layer.resize(image.size, Image.Resampling.BOX)
    return Image.alpha_composite(image.convert("RGBA"), small).convert("RGB")


def obstacle_gap(scene: Mapping[str, Any]) -> tuple[str, float] | None:
    """The obstacle that matters now and the distance to it [m] from the car's footprint
    corners (0 when a corner is inside one): ``("beside", gap)`` for the nearest box the car
    is alongside (their spans along the road overlap), else ``("ahead", gap)`` for the
    nearest box wholly in front of the car; None when there is neither (every box passed)."""
    corners = np.asarray(scene["car"], dtype=np.float64)[:, None, :]
    boxes = np.asarray(scene["obstacles"], dtype=np.float64).reshape(-1, 4)
    rear, front = corners[:, 0, 0].min(), corners[:, 0, 0].max()
    beside = boxes[(boxes[:, 2] >= rear) & (boxes[:, 0] <= front)]
    ahead = boxes[boxes[:, 0] > front]
    for where, chosen in (("beside", beside), ("ahead", ahead)):
        if len(chosen):
            dx = np.maximum(np.maximum(chosen[None, :, 0] - corners[..., 0], corners[..., 0] - chosen[None, :, 2]), 0.0)
            dy = np.maximum(np.maximum(chosen[None, :, 1] - corners[..., 1], corners[..., 1] - chosen[None, :, 3]), 0.0)
            return where, float(np.hypot(dx, dy).min())
    return None


@functools.lru_cache(maxsize=8)
def _font(size: int) -> tuple[ImageFont.FreeTypeFont | ImageFont.ImageFont, bool]:
    """DejaVu Sans where installed (it has β and −), else pillow's own font; and whether it has them."""
    try:
        return ImageFont.truetype("DejaVuSans.ttf", size), True
    except OSError:
        return ImageFont.load_default(size=size), False


def fitted(text: str, size: int, room: float) -> tuple[str, int]:
    """``text`` and a font size that fit ``room`` pixels: smaller type down to 60% of ``size``,
    then the start elided ("…s0-426f6c/policy.pt"), since a caption's end says the most."""
    for s in range(size, max(1, round(0.6 * size)) - 1, -1):
        if _font(s)[0].getlength(text) <= room:
            return text, s
    s = max(1, round(0.6 * size))
    font = _font(s)[0]
    while len(text) > 1 and font.getlength("…" + text) > room:
        text = text[1:]
    return "…" + text, s


def _text(draw: ImageDraw.ImageDraw, xy: tuple[float, float], text: str, size: int, fill: tuple[int, int, int]) -> None:
    font, full = _font(size)
    if not full:
        text = text.replace("β", "beta").replace("−", "-")
    draw.text(xy, text, font=font, fill=fill)


def _draw_panel(
    draw: ImageDraw.ImageDraw,
    view: View,
    top: int,
    hud: Hud | None,
    time: float,
    gap: tuple[str, float] | None = None,
) -> None:
    """The readouts on the panel's first row, the two action bars on its second, the
    return, reward terms, cross-track error and the next obstacle ahead on its third."""
    unit = view.pixels_per_metre
    size = max(10, round(1.6 * unit))
    pad = round(0.8 * unit)
    width = round((view.behind + view.ahead) * unit)
    if hud is None:
        _text(draw, (pad, top + pad), f"t {time:.2f} s", size, TEXT)
        return
    column = (width - 2 * pad) / 6
    for k, (label, value) in enumerate(hud.readouts()):
        x = pad + k * column
        _text(draw, (x, top + 0.5 * pad), label, round(0.75 * size), (170, 170, 176))
        _text(draw, (x, top + 0.5 * pad + 0.9 * size), value, size, TEXT)
    bar_top = top + round(4.3 * unit)
    bar_height = round(1.4 * unit)
    bar_width = round(0.3 * width)
    label_size = round(0.75 * size)
    pedal_left = pad + round(0.08 * width)
    _text(draw, (pad, bar_top), "pedal", label_size, TEXT)
    _bar(draw, (pedal_left, bar_top, bar_width, bar_height), hud.pedal, THROTTLE if hud.pedal > 0 else BRAKE)
    _text(draw, (pedal_left, bar_top + bar_height + 2), "brake", label_size, (170, 170, 176))
    _text(draw, (pedal_left + bar_width - 5 * label_size, bar_top + bar_height + 2), "throttle", label_size, TEXT)
    steer_label = pedal_left + bar_width + 2 * pad
    steer_left = steer_label + round(0.11 * width)
    _text(draw, (steer_label, bar_top), "steer rate", label_size, TEXT)
    # Left is +: the bar grows towards the side the wheel turns to.
    _bar(draw, (steer_left, bar_top, bar_width, bar_height), -hud.steer_rate, STEER)
    _text(draw, (steer_left, bar_top + bar_height + 2), "left", label_size, (170, 170, 176))
    _text(draw, (steer_left + bar_width - 3 * label_size, bar_top + bar_height + 2), "right", label_size, TEXT)
    if hud.title:
        left = steer_left + bar_width + 2 * pad
        title, title_size = fitted(hud.title, label_size, width - pad - left)
        _text(draw, (left, bar_top), title, title_size, TEXT)
    third = bar_top + bar_height + round(2.2 * unit)
    row = hud.reward_readouts(gap)
    column = (width - 2 * pad) / max(len(row), 8)
    for k, (label, value) in enumerate(row):
        x = pad + k * column
        _text(draw, (x, third), label, label_size, (170, 170, 176))
        _text(draw, (x + 0.0, third + 0.9 * label_size), value, round(0.85 * size), TEXT)


def _bar(draw: ImageDraw.ImageDraw, box: tuple[int, int, int, int], value: float, colour: tuple[int, int, int]) -> None:
    """A bar centred on 0 spanning [-1, 1], filled from the centre to ``value``."""
    left, top, width, height = box
    centre = left + width / 2
    end = centre + float(np.clip(value, -1.0, 1.0)) * width / 2
    if abs(end - centre) >= 1.0:
        draw.rectangle([min(centre, end), top + 1, max(centre, end), top + height - 1], fill=colour)
    draw.rectangle([left, top, left + width, top + height], outline=LINE, width=1)
    draw.line([(centre, top - 2), (centre, top + height + 2)], fill=LINE, width=1)


def _draw_banner(draw: ImageDraw.ImageDraw, view: View, hud: Hud) -> None:
    """A band in the outcome's colour across the top verge, with the outcome and when it came."""
    text = hud.banner()
    assert text is not None
    height = round(view.verge * view.pixels_per_metre)
    width = round((view.behind + view.ahead) * view.pixels_per_metre)
    draw.rectangle([0, 0, width, height - 1], fill=banner_colour(hud.outcome))
    size = max(10, round(0.65 * height))
    _text(draw, (round(view.pixels_per_metre), round(0.15 * height)), text, size, TEXT)


def _signed(x: float, digits: int = 1) -> str:
    """``x`` with its sign always shown, a true minus sign, and no ``-0.0``."""
    text = f"{abs(x):.{digits}f}"
    if float(text) == 0.0:
        return text
    return ("+" if x > 0 else "−") + text


def _lane_lines(
    draw: ImageDraw.ImageDraw, pixels: Any, scene: Mapping[str, Any], span: tuple[float, float], width: int
) -> None:
    """Solid road edges and dashed lane dividers (3 m dashes every 9 m, fixed to the road)."""
    half = float(scene["road_half_width"])
    x0, x1 = span
    for y in (-half, half):
        draw.line(pixels([[x0, y], [x1, y]]), fill=LINE, width=width)
    lanes, lane_width = int(scene["lanes"]), float(scene["lane_width"])
    start = np.floor(x0 / 9.0) * 9.0
    for k in range(1, lanes):
        y = -half + k * lane_width
        for dash in np.arange(start, x1, 9.0):
            draw.line(pixels([[dash, y], [dash + 3.0, y]]), fill=LINE, width=width)


def contact_sheet(
    frames: Sequence[FrameArray], *, tiles: int = 8, columns: int = 2, scale: float = 0.5, gap: int = 6
) -> FrameArray:
    """``tiles`` frames evenly spaced through an episode (first and last included), in a grid.

    Each frame is shrunk by ``scale``; tiles run left to right, then down, on white with
    ``gap`` pixels between them. For a figure of one episode: the HUD of each tile says
    when it was taken, and the last tile carries the outcome banner.
    """
    if not frames:
        raise ValueError("a contact sheet needs at least one frame")
    if tiles < 1 or columns < 1 or not 0.0 < scale <= 1.0:
        raise ValueError(f"tiles and columns must be >= 1 and scale in (0, 1], got {tiles}, {columns}, {scale}")
    picks = sorted({round(k) for k in np.linspace(0, len(frames) - 1, min(tiles, len(frames)))})
    height, width = frames[0].shape[:2]
    tile_w, tile_h = max(1, round(width * scale)), max(1, round(height * scale))
    rows = math.ceil(len(picks) / columns)
    used_columns = min(columns, len(picks))
    sheet = Image.new(
        "RGB", (used_columns * tile_w + (used_columns + 1) * gap, rows * tile_h + (rows + 1) * gap), (255, 255, 255)
    )
    for k, index in enumerate(picks):
        tile = Image.fromarray(frames[index]).resize((tile_w, tile_h), Image.Resampling.LANCZOS)
        row, column = divmod(k, columns)
        sheet.paste(tile, (gap + column * (tile_w + gap), gap + row * (tile_h + gap)))
    return np.asarray(sheet, dtype=np.uint8)
