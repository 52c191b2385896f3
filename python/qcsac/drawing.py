"""Top-down frames of one env: road, lane lines, kick plate, obstacles, ray fan, car.

The geometry comes from ``BatchSim.scene`` in road coordinates; this module only maps
metres to pixels and paints with pillow. The view follows the car: ``behind`` metres
behind its centre of gravity to ``ahead`` metres in front, the whole road width plus a
verge, at ``pixels_per_metre``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from qcsac.sim import default_config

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


@dataclass(frozen=True)
class View:
    """Which part of the road a frame shows and at what scale."""

    behind: float = 15.0
    """Road shown behind the car's centre of gravity [m]."""
    ahead: float = 85.0
    """Road shown ahead of it [m]; the rays reach 100 m, most hit an edge far sooner."""
    verge: float = 3.0
    """Ground shown beyond each road edge [m], so off-road cars stay in view."""
    pixels_per_metre: float = 8.0
    """Scale; frame width is (behind + ahead) times this."""
    velocity_horizon: float = 0.5
    """The velocity arrow shows where the car would be after this long [s]."""

    def size(self, road_half_width: float) -> tuple[int, int]:
        """Frame (width, height) in pixels for a road of this half width."""
        width = round((self.behind + self.ahead) * self.pixels_per_metre)
        height = round(2.0 * (road_half_width + self.verge) * self.pixels_per_metre)
        return width, height

    def origin(self, scene: dict[str, Any]) -> tuple[float, float]:
        """Road coordinates [m] of the frame's top-left corner."""
        return float(scene["position"][0]) - self.behind, float(scene["road_half_width"]) + self.verge

    def to_pixels(self, scene: dict[str, Any], points: NDArray[np.float64]) -> NDArray[np.float64]:
        """(…, 2) road coordinates [m] as (…, 2) pixel coordinates (column, row)."""
        x0, y0 = self.origin(scene)
        cols = (points[..., 0] - x0) * self.pixels_per_metre
        rows = (y0 - points[..., 1]) * self.pixels_per_metre
        return np.stack([cols, rows], axis=-1)


def draw_scene(scene: dict[str, Any], view: View | None = None) -> NDArray[np.uint8]:
    """An (H, W, 3) uint8 frame of ``scene`` (a ``BatchSim.scene`` dict)."""
    view = view or View()
    half = float(scene["road_half_width"])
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
    draw = ImageDraw.Draw(image)
    draw.polygon(pixels(scene["car"]), fill=CAR)
    car = np.asarray(scene["car"])
    front_centre = 0.5 * (car[0] + car[1])
    body_centre = car.mean(axis=0)
    draw.line(pixels([body_centre, front_centre]), fill=HEADING, width=2)
    position = np.asarray(scene["position"])
    tip = position + view.velocity_horizon * np.asarray(scene["velocity"])
    draw.line(pixels([position, tip]), fill=VELOCITY, width=2)
    draw.text((4, 2), f"t = {float(scene['time']):5.2f} s", fill=LINE)
    return np.asarray(image, dtype=np.uint8)


def _lane_lines(
    draw: ImageDraw.ImageDraw, pixels: Any, scene: dict[str, Any], span: tuple[float, float], width: int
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
