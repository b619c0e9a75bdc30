"""Held-out structure pictograms for the simulator's boards, in three families.

- ``iso``: ISO 7001-like: filled shapes with a human figure (climbing the stairs, riding
  the escalator, standing on the walkway, in the lift cabin, in the "you are here" pin).
- ``outline``: outline-only line art of the same things, no figures.
- ``silhouette``: solid silhouettes, details knocked out, no figures.

Up and down variants add a small arrow along the slope; the down variant is the up picture
mirrored (the slope descends to the right) with the arrow pointing down it, as real
pictograms do. Drawings are in unit canvas coordinates: x right, y down, the canvas
``[0, 1]^2``. See :mod:`signscene.sim.artwork` for the public entry point.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import cv2
import numpy as np
from PIL import Image, ImageDraw

from signscene.instructions import Instruction, meaning

__all__ = ["PICTOGRAM_STYLES", "Pen", "draw_pictogram", "knockout", "recentre"]

PICTOGRAM_STYLES: tuple[str, ...] = ("iso", "outline", "silhouette")
"""Names of the pictogram families."""

_Pts = Sequence[Sequence[float]] | np.ndarray


class Pen:
    """Draws binary shapes on a square canvas in unit coordinates, optionally placed.

    A pen scales about the canvas centre by ``scale`` and mirrors left-right if ``mirror``;
    :meth:`placed` gives a pen on the same canvas with another placement.
    """

    __slots__ = ("_big", "_image", "_draw", "_scale", "_mirror")

    def __init__(self, big: int, *, scale: float = 1.0, mirror: bool = False,
                 image: Image.Image | None = None) -> None:
        self._big = big
        self._image = Image.new("L", (big, big), 0) if image is None else image
        self._draw = ImageDraw.Draw(self._image)
        self._scale = scale
        self._mirror = mirror

    def placed(self, *, mirror: bool = False) -> Pen:
        """A pen on the same canvas, mirrored left-right if asked."""
        return Pen(self._big, scale=self._scale, mirror=mirror != self._mirror, image=self._image)

    def fresh(self) -> Pen:
        """A pen with the same placement on a new, empty canvas."""
        return Pen(self._big, scale=self._scale, mirror=self._mirror)

    def _xy(self, pts: _Pts) -> list[tuple[float, float]]:
        p = np.asarray(pts, dtype=np.float64).reshape(-1, 2).copy()
        if self._mirror:
            p[:, 0] = 1.0 - p[:, 0]
        p = (0.5 + (p - 0.5) * self._scale) * self._big
        return [(float(x), float(y)) for x, y in p]

    def _px(self, length: float) -> float:
        return length * self._scale * self._big

    def polygon(self, pts: _Pts, *, ink: bool = True) -> None:
        """Fill a polygon."""
        self._draw.polygon(self._xy(pts), fill=255 if ink else 0)

    def line(self, pts: _Pts, width: float, *, ink: bool = True, round_caps: bool = False) -> None:
        """Stroke a polyline of ``width`` with round joints; butt or round caps."""
        xy = self._xy(pts)
        w = max(1, round(self._px(width)))
        self._draw.line(xy, fill=255 if ink else 0, width=w, joint="curve")
        if round_caps:
            for x, y in (xy[0], xy[-1]):
                self._disc_px(x, y, w / 2, ink)

    def _disc_px(self, x: float, y: float, r: float, ink: bool) -> None:
        self._draw.ellipse((x - r, y - r, x + r, y + r), fill=255 if ink else 0)

    def circle(self, centre: Sequence[float], radius: float, *, ink: bool = True) -> None:
        """Fill a disc."""
        (x, y), = self._xy([centre])
        self._disc_px(x, y, self._px(radius), ink)

    def ring(self, centre: Sequence[float], radius: float, width: float) -> None:
        """Stroke a circle; ``radius`` is to the middle of the stroke."""
        (x, y), = self._xy([centre])
        r, w = self._px(radius + width / 2), max(1, round(self._px(width)))
        self._draw.ellipse((x - r, y - r, x + r, y + r), outline=255, width=w)

    def rect(self, x0: float, y0: float, x1: float, y1: float, *, radius: float = 0.0,
             ink: bool = True) -> None:
        """Fill an axis-aligned (rounded) rectangle."""
        (a, b), (c, d) = self._xy([(x0, y0), (x1, y1)])
        box = (min(a, c), min(b, d), max(a, c), max(b, d))
        self._draw.rounded_rectangle(box, radius=self._px(radius), fill=255 if ink else 0)

    def array(self) -> np.ndarray:
        """The canvas, (big, big) uint8 in {0, 255}."""
        return np.asarray(self._image, dtype=np.uint8).copy()

    def paste(self, layer: np.ndarray) -> None:
        """Union a (big, big) layer into this canvas."""
        merged = np.maximum(np.asarray(self._image, dtype=np.uint8), layer)
        self._image.paste(Image.fromarray(merged, "L"))

    def _kernel(self, radius: float) -> np.ndarray:
        k = max(1, round(self._px(radius)))
        return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1))

    def dilate(self, layer: np.ndarray, radius: float) -> np.ndarray:
        """``layer`` grown by ``radius`` (round corners)."""
        return cv2.dilate(layer, self._kernel(radius))

    def erode(self, layer: np.ndarray, radius: float) -> np.ndarray:
        """``layer`` shrunk by ``radius``."""
        return cv2.erode(layer, self._kernel(radius), borderType=cv2.BORDER_CONSTANT,
                         borderValue=0)

    def outline(self, draw: Callable[[Pen], None], width: float) -> None:
        """Ink only a ``width`` rim of whatever ``draw`` fills."""
        tmp = self.fresh()
        draw(tmp)
        solid = tmp.array()
        self.paste(np.minimum(solid, 255 - self.erode(solid, width)))


def recentre(layer: np.ndarray) -> np.ndarray:
    """Shift the ink of a square layer so that its bounding box is centred (zero fill)."""
    rows, cols = np.nonzero(layer)
    if rows.size == 0:
        return layer
    size = layer.shape[0]
    dy = (size - 1 - rows.max() - rows.min()) // 2
    dx = (size - 1 - cols.max() - cols.min()) // 2
    out = np.zeros_like(layer)
    src = layer[max(0, -dy):size - max(0, dy), max(0, -dx):size - max(0, dx)]
    out[max(0, dy):max(0, dy) + src.shape[0], max(0, dx):max(0, dx) + src.shape[1]] = src
    return out


def knockout(layer: np.ndarray, big: int, container: str) -> np.ndarray:
    """Cut ``layer`` out of a filled ``"disc"`` or rounded-square ``"panel"``."""
    pen = Pen(big)
    if container == "disc":
        pen.circle((0.5, 0.5), 0.485)
    else:
        pen.rect(0.03, 0.03, 0.97, 0.97, radius=0.17)
    return np.minimum(pen.array(), 255 - layer)


# --- figures and level arrows --------------------------------------------------------------


def _limbs(pen: Pen, limbs: list[tuple[_Pts, float]], head: tuple[tuple[float, float], float],
           *, ink: bool, halo: float) -> None:
    if halo > 0:
        for pts, w in limbs:
            pen.line(pts, w + 2 * halo, ink=not ink, round_caps=True)
        pen.circle(head[0], head[1] + halo, ink=not ink)
    for pts, w in limbs:
        pen.line(pts, w, ink=ink, round_caps=True)
    pen.circle(head[0], head[1], ink=ink)


def _walker(pen: Pen, x: float, y: float, h: float, *, rise: float = 0.0, ink: bool = True,
            halo: float = 0.0, reach: tuple[float, float] | None = None) -> None:
    """A figure in profile walking right; back foot at (x, y), front foot ``rise`` higher."""
    hip, shoulder = (x + 0.1 * h, y - 0.44 * h), (x + 0.17 * h, y - 0.76 * h)
    knee = (x + 0.3 * h, y - 0.3 * h - rise)
    hand = reach if reach is not None else (x + 0.36 * h, y - 0.52 * h)
    limbs = [
        ([shoulder, hip], 0.2 * h),
        ([hip, (x + 0.02 * h, y - 0.2 * h), (x - 0.04 * h, y - 0.02 * h)], 0.13 * h),
        ([hip, knee, (x + 0.34 * h, y - 0.04 * h - rise)], 0.13 * h),
        ([shoulder, (x + 0.02 * h, y - 0.58 * h), (x - 0.06 * h, y - 0.44 * h)], 0.1 * h),
        ([shoulder, hand], 0.1 * h),
    ]
    _limbs(pen, limbs, ((x + 0.21 * h, y - 0.91 * h), 0.1 * h), ink=ink, halo=halo)


def _stander(pen: Pen, x: float, y: float, h: float, *, ink: bool = True, halo: float = 0.0) -> None:
    """A figure facing the reader, feet centred on (x, y)."""
    limbs = [
        ([(x, y - 0.74 * h), (x, y - 0.42 * h)], 0.22 * h),
        ([(x - 0.06 * h, y - 0.42 * h), (x - 0.07 * h, y - 0.04 * h)], 0.11 * h),
        ([(x + 0.06 * h, y - 0.42 * h), (x + 0.07 * h, y - 0.04 * h)], 0.11 * h),
        ([(x - 0.12 * h, y - 0.72 * h), (x - 0.15 * h, y - 0.44 * h)], 0.08 * h),
        ([(x + 0.12 * h, y - 0.72 * h), (x + 0.15 * h, y - 0.44 * h)], 0.08 * h),
    ]
    _limbs(pen, limbs, ((x, y - 0.9 * h), 0.1 * h), ink=ink, halo=halo)


def _level_arrow(pen: Pen, tail: Sequence[float], tip: Sequence[float], family: str) -> None:
    t, p = np.asarray(tail, dtype=np.float64), np.asarray(tip, dtype=np.float64)
    d = (p - t) / np.linalg.norm(p - t)
    n = np.array([-d[1], d[0]])
    if family == "outline":
        pen.line([t, p - d * 0.03], 0.045)
        pen.line([p - d * 0.13 + n * 0.11, p, p - d * 0.13 - n * 0.11], 0.045, round_caps=True)
        return
    w, head, half = (0.05, 0.14, 0.1) if family == "iso" else (0.11, 0.16, 0.15)
    pen.line([t, p - d * head * 0.7], w)
    pen.polygon([p, p - d * head + n * half, p - d * head - n * half])


def _with_level(draw: Callable[[Pen, str, bool], None], arrow: tuple[tuple[float, float], ...],
                ) -> Callable[[Pen, str, int | None], None]:
    """Draw the up picture (with ``arrow``), or mirrored with the arrow reversed for down."""

    def run(pen: Pen, family: str, level: int | None) -> None:
        tail, tip = arrow
        if level is not None and level < 0:
            mirrored = pen.placed(mirror=True)
            draw(mirrored, family, True)
            _level_arrow(mirrored, tip, tail, family)
            return
        draw(pen, family, level is not None)
        if level is not None:
            _level_arrow(pen, tail, tip, family)

    return run


# --- structures ----------------------------------------------------------------------------


def _steps(n: int, x0: float, y0: float, run: float, rise: float) -> list[tuple[float, float]]:
    pts = [(x0, y0)]
    for i in range(n):
        pts += [(x0 + i * run, y0 - (i + 1) * rise), (x0 + (i + 1) * run, y0 - (i + 1) * rise)]
    return pts + [(x0 + n * run, y0)]


def _stairs(pen: Pen, family: str, with_arrow: bool) -> None:
    outline = _steps(5, 0.06, 0.94, 0.176, 0.13)
    if family == "iso":
        pen.polygon(outline)
        _walker(pen, 0.47, 0.55, 0.42, rise=0.13)
    elif family == "outline":
        pen.outline(lambda p: p.polygon(outline), 0.05)
        pen.line([(0.2, 0.72), (0.76, 0.2)], 0.035, round_caps=True)
    else:
        pen.polygon(outline)
        if with_arrow:
            return
        pen.line([(0.08, 0.62), (0.14, 0.56), (0.7, 0.04), (0.94, 0.04)], 0.06)
        for x in (0.14, 0.5):
            pen.line([(x, 0.56 - (x - 0.14) * 0.93), (x, 0.8 - (x - 0.14) * 0.93)], 0.035)


def _escalator(pen: Pen, family: str, with_arrow: bool) -> None:
    band = [(0.05, 0.86), (0.27, 0.86), (0.71, 0.42), (0.95, 0.42)]
    rail = [(0.07, 0.64), (0.26, 0.64), (0.70, 0.20), (0.93, 0.20)]
    if family == "iso":
        pen.line(band, 0.12, round_caps=True)
        pen.line(rail, 0.04, round_caps=True)
        _stander(pen, 0.47, 0.6, 0.4, halo=0.03)
    elif family == "outline":
        pen.outline(lambda p: p.line(band, 0.16, round_caps=True), 0.045)
        pen.line(rail, 0.045, round_caps=True)
        pen.line([(0.26, 0.64), (0.26, 0.8)], 0.035)
    else:
        pen.line(band, 0.2)
        for k in range(1, 5):
            x = 0.27 + 0.44 * k / 5
            y = 0.86 - 0.44 * k / 5
            pen.rect(x - 0.012, y - 0.1, x + 0.012, y + 0.02, ink=False)
        pen.line(rail, 0.07)
        pen.line([rail[0], (0.07, 0.76)], 0.07)


def _travelator(pen: Pen, family: str, with_arrow: bool) -> None:
    chevrons = [0.3, 0.47, 0.64]
    if family == "iso":
        pen.line([(0.08, 0.82), (0.92, 0.82)], 0.12, round_caps=True)
        pen.line([(0.1, 0.76), (0.1, 0.5), (0.9, 0.5), (0.9, 0.76)], 0.04)
        _stander(pen, 0.5, 0.76, 0.56, halo=0.03)
    elif family == "outline":
        pen.outline(lambda p: p.rect(0.05, 0.66, 0.95, 0.86, radius=0.1), 0.045)
        pen.outline(lambda p: p.rect(0.1, 0.3, 0.9, 0.5, radius=0.1), 0.04)
        for x in chevrons:
            pen.line([(x, 0.71), (x + 0.06, 0.76), (x, 0.81)], 0.03)
    else:
        pen.rect(0.04, 0.62, 0.96, 0.9, radius=0.04)
        for x in chevrons:
            pen.polygon([(x, 0.68), (x + 0.09, 0.76), (x, 0.84), (x + 0.04, 0.76)], ink=False)
        pen.rect(0.06, 0.3, 0.94, 0.39)
        pen.rect(0.1, 0.3, 0.16, 0.62)
        pen.rect(0.84, 0.3, 0.9, 0.62)


def _lift(pen: Pen, family: str, level: int | None) -> None:
    up, down = [(0.15, 0.2), (0.05, 0.38), (0.25, 0.38)], [(0.05, 0.6), (0.25, 0.6), (0.15, 0.78)]
    if family == "iso":
        pen.rect(0.32, 0.06, 0.95, 0.94, radius=0.04)
        _stander(pen, 0.5, 0.86, 0.6, ink=False)
        _stander(pen, 0.76, 0.86, 0.6, ink=False)
        pen.polygon(up)
        pen.polygon(down)
        return
    above_up = [(0.34, 0.05), (0.24, 0.21), (0.44, 0.21)]
    above_down = [(0.56, 0.05), (0.76, 0.05), (0.66, 0.21)]
    if family == "outline":
        pen.outline(lambda p: p.rect(0.14, 0.3, 0.86, 0.96), 0.05)
        pen.line([(0.5, 0.3), (0.5, 0.96)], 0.04)
        for tri in (above_up, above_down):
            pen.outline(lambda p, t=tri: p.polygon(t), 0.035)
    else:
        pen.rect(0.1, 0.26, 0.9, 0.96)
        pen.rect(0.16, 0.32, 0.84, 0.96, ink=False)
        pen.rect(0.2, 0.36, 0.48, 0.96)
        pen.rect(0.52, 0.36, 0.8, 0.96)
        pen.polygon(above_up)
        pen.polygon(above_down)


def _you_are_here(pen: Pen, family: str, level: int | None) -> None:
    if family == "silhouette":
        pen.circle((0.5, 0.5), 0.16)
        pen.ring((0.5, 0.5), 0.36, 0.09)
        return
    centre, r, tip = (0.5, 0.38), 0.33, (0.5, 0.97)
    half = math.asin(r / (tip[1] - centre[1]))
    t1 = (centre[0] + r * math.cos(half), centre[1] + r * math.sin(half))
    t2 = (centre[0] - r * math.cos(half), t1[1])

    def pin(p: Pen) -> None:
        p.circle(centre, r)
        p.polygon([tip, t1, t2])

    if family == "iso":
        pin(pen)
        _stander(pen, 0.5, 0.6, 0.44, ink=False)
    else:
        pen.outline(pin, 0.055)
        pen.circle(centre, 0.1)


_LEVELLED = {
    Instruction.STAIRS: _with_level(_stairs, ((0.1, 0.6), (0.32, 0.3))),
    Instruction.UP_STAIRS: _with_level(_stairs, ((0.1, 0.6), (0.32, 0.3))),
    Instruction.DOWN_STAIRS: _with_level(_stairs, ((0.1, 0.6), (0.32, 0.3))),
    Instruction.ESCALATOR: _with_level(_escalator, ((0.6, 0.94), (0.9, 0.64))),
    Instruction.UP_ESCALATOR: _with_level(_escalator, ((0.6, 0.94), (0.9, 0.64))),
    Instruction.DOWN_ESCALATOR: _with_level(_escalator, ((0.6, 0.94), (0.9, 0.64))),
    Instruction.TRAVELATOR: lambda pen, family, level: _travelator(pen, family, False),
    Instruction.LIFT: _lift,
    Instruction.LOCATIONAL: _you_are_here,
}


def draw_pictogram(pen: Pen, instr: Instruction, family: str) -> None:
    """Ink a structure's (or "you are here") pictogram of ``family`` with ``pen``."""
    _LEVELLED[instr](pen, family, meaning(instr).level_change)
