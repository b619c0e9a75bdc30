"""Drawing in symbol space for the procedural training art: a square canvas, a right, b up.

Symbol space is [-0.5, 0.5]^2 with the centre at 0; :class:`Pen` maps it onto a PIL canvas.
"""

from __future__ import annotations

import math

import numpy as np
from PIL import Image, ImageDraw

__all__ = ["CANVAS", "Pen", "Pt", "direction", "perp", "uniform"]

CANVAS = 128
"""Side of the drawing canvas, pixels (symbol space [-0.5, 0.5]^2 maps onto it)."""


Pt = tuple[float, float]


class Pen:
    """Draws in symbol space (a right, b up, centre 0) on a square PIL canvas."""

    def __init__(self, size: int = CANVAS) -> None:
        self.size = size
        self.image = Image.new("L", (size, size), 0)
        self.draw = ImageDraw.Draw(self.image)

    def xy(self, p: Pt | np.ndarray) -> tuple[float, float]:
        return ((float(p[0]) + 0.5) * self.size, (0.5 - float(p[1])) * self.size)

    def polygon(self, pts: np.ndarray | list, fill: int = 255) -> None:
        self.draw.polygon([self.xy(p) for p in pts], fill=fill)

    def line(self, pts: np.ndarray | list, width: float, fill: int = 255, round_joints: bool = True) -> None:
        px = max(1, int(round(width * self.size)))
        coords = [self.xy(p) for p in pts]
        self.draw.line(coords, fill=fill, width=px, joint="curve" if round_joints else None)

    def disc(self, c: Pt | np.ndarray, r: float, fill: int = 255) -> None:
        x, y = self.xy(c)
        s = r * self.size
        self.draw.ellipse((x - s, y - s, x + s, y + s), fill=fill)

    def rect(self, a0: float, b0: float, a1: float, b1: float, fill: int = 255, radius: float = 0.0) -> None:
        x0, y1 = self.xy((a0, b0))
        x1, y0 = self.xy((a1, b1))
        self.draw.rounded_rectangle((x0, y0, x1, y1), radius=radius * self.size, fill=fill)

    def mask(self) -> np.ndarray:
        return np.asarray(self.image, dtype=np.float32) / 255.0


def direction(theta: float) -> np.ndarray:
    return np.array([-math.sin(theta), math.cos(theta)])


def perp(d: np.ndarray) -> np.ndarray:
    return np.array([-d[1], d[0]])


def uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))
