"""Arrows of the training pool: straight, bent and u-turn, with varied shafts and heads."""

from __future__ import annotations

import math

import numpy as np

from signscene.signs.art.pen import Pen, direction, perp, uniform

__all__ = ["compound_arrow", "polyline_arrow", "single_arrow", "u_turn_arrow"]

def _arrow_head(pen: Pen, tip: np.ndarray, d: np.ndarray, style: str, length: float, width: float, w: float, fill: int = 255) -> np.ndarray:
    """Draw a head at ``tip`` pointing along ``d``; returns where the shaft should end."""
    n = perp(d)
    base = tip - d * length
    if style == "chevron":
        # An open head: two strokes meeting at the tip.
        sw = w * 1.0
        left, right = base + n * width / 2, base - n * width / 2
        pen.line([left, tip - d * sw * 0.3, right], sw, fill=fill)
        pen.disc(tip - d * sw * 0.35, sw / 2, fill=fill)
        return tip - d * sw * 0.6
    if style == "barbed":
        notch = base + d * length * 0.35
        pen.polygon([tip, base + n * width / 2, notch, base - n * width / 2], fill=fill)
        return notch + d * 0.01
    pen.polygon([tip, base + n * width / 2, base - n * width / 2], fill=fill)
    return base + d * min(length * 0.2, 0.03)


def _head_params(rng: np.random.Generator, w: float) -> tuple[str, float, float]:
    style = str(rng.choice(["triangle", "triangle", "chevron", "barbed"]))
    length = uniform(rng, 0.18, 0.42)
    width = max(w * uniform(rng, 1.8, 3.6), uniform(rng, 0.28, 0.7))
    if style == "chevron":
        length = uniform(rng, 0.16, 0.32)
        width = uniform(rng, 0.35, 0.8)
    return style, length, min(width, 0.9)


def polyline_arrow(pen: Pen, pts: list[np.ndarray], rng: np.random.Generator, w: float, fill: int = 255,
                   head_scale: float = 1.0) -> None:
    """A (possibly bent) shaft through ``pts`` with a head at the last point; ``head_scale``
    shrinks the head for a small arrow (a level arrow beside a pictogram)."""
    style, length, width = _head_params(rng, w)
    length, width = length * head_scale, width * head_scale
    d = pts[-1] - pts[-2]
    d = d / np.linalg.norm(d)
    end = _arrow_head(pen, pts[-1], d, style, length, width, w, fill=fill)
    shaft = [*pts[:-1], end]
    rounded = bool(rng.random() < 0.5)
    pen.line(shaft, w, fill=fill, round_joints=rounded)
    if rounded and rng.random() < 0.6:
        pen.disc(shaft[0], w / 2, fill=fill)


def single_arrow(pen: Pen, theta: float, rng: np.random.Generator, w: float, fill: int = 255) -> None:
    d = direction(theta)
    half = uniform(rng, 0.3, 0.45)
    polyline_arrow(pen, [-d * half, d * half], rng, w, fill)


def compound_arrow(pen: Pen, first: float, second: float, rng: np.random.Generator, w: float, fill: int = 255) -> None:
    d1, d2 = direction(first), direction(second)
    a, b = uniform(rng, 0.35, 0.6), uniform(rng, 0.3, 0.55)
    corner = np.zeros(2)
    start, tip = corner - d1 * a, corner + d2 * b
    mid = (start + tip) / 2
    pts = [start - mid, corner - mid, tip - mid]
    if rng.random() < 0.4:
        # A rounded bend: replace the corner with a short arc of points.
        r = min(a, b) * uniform(rng, 0.3, 0.6)
        p0, p1 = pts[1] - d1 * r, pts[1] + d2 * r
        bend = [p0 * (1 - t) ** 2 + 2 * pts[1] * t * (1 - t) + p1 * t**2 for t in np.linspace(0, 1, 8)]
        pts = [pts[0], *bend, pts[2]]
    polyline_arrow(pen, pts, rng, w, fill)


def u_turn_arrow(pen: Pen, rng: np.random.Generator, w: float, fill: int = 255) -> None:
    r = uniform(rng, 0.14, 0.24)
    top = uniform(rng, 0.0, 0.15)
    side = 1.0 if rng.random() < 0.7 else -1.0
    leg = uniform(rng, 0.3, 0.45)
    t = np.linspace(0.0, math.pi, 16)
    arc = [np.array([side * r * math.cos(a), top + r * math.sin(a)]) for a in t]
    pts = [np.array([side * r, top - leg]), *arc, np.array([-side * r, top - leg * uniform(rng, 0.8, 1.1)])]
    polyline_arrow(pen, pts, rng, w, fill)
