"""Pictograms of the training pool: stairs, escalators, travelators, lifts, "you are here",
level-change arrows, panels and outlines."""

from __future__ import annotations

import math
from collections.abc import Callable

import cv2
import numpy as np
from PIL import Image

from signscene.signs.art.arrows import polyline_arrow
from signscene.signs.art.pen import CANVAS, Pen, Pt, uniform

__all__ = ["BODIES", "MIRROR_SHARE", "figure", "outline", "panel", "pin", "with_level"]

MIRROR_SHARE = 0.2
"""Share of level-change pictograms drawn mirrored (an up flight rising to the left).

Wayfinding pictograms read left to right: an up escalator or stair rises to the right and a
down one descends to the right (ISO 7001's figures, and most transit and mall signage);
mirrored ones appear, beside a left-pointing arrow for instance, but are the exception.
Where the small arrow is lost to blur, that slope is what tells up from down; drawing the
mirrored form half the time (as this pool once did) taught the classifier to ignore it."""

def figure(pen: Pen, foot: np.ndarray, height: float, lean: float, fill: int = 255) -> None:
    """A stick figure standing at ``foot``: head, body, legs apart, arms."""
    w = height * 0.16
    hip = foot + np.array([lean * height * 0.1, height * 0.42])
    neck = hip + np.array([lean * height * 0.12, height * 0.34])
    pen.line([foot + np.array([-height * 0.14, 0.0]), hip, foot + np.array([height * 0.16, height * 0.06])], w, fill)
    pen.line([hip, neck], w * 1.2, fill)
    pen.line([neck + np.array([-height * 0.16, -height * 0.2]), neck, neck + np.array([height * 0.18, -height * 0.16])], w * 0.9, fill)
    pen.disc(neck + np.array([lean * height * 0.04, height * 0.14]), height * 0.1, fill)


def _steps(n: int, x0: float, y0: float, run: float, rise: float) -> list[Pt]:
    pts: list[Pt] = [(x0, y0)]
    for i in range(n):
        pts += [(x0 + i * run, y0 + (i + 1) * rise), (x0 + (i + 1) * run, y0 + (i + 1) * rise)]
    return pts


def _stairs(pen: Pen, rng: np.random.Generator, w: float) -> None:
    n = int(rng.integers(3, 6))
    span = uniform(rng, 0.6, 0.85)
    run = span / n
    rise = run * uniform(rng, 0.75, 1.1)
    x0, y0 = -span / 2, -rise * n / 2
    kind = rng.choice(["solid", "outline", "hollow", "figure", "figure"])
    pts = _steps(n, x0, y0, run, rise)
    stroke = w * uniform(rng, 0.4, 0.9)
    if kind == "outline":
        pen.line(pts, stroke)
    elif kind == "hollow":
        closed = [*pts, (x0 + span, y0), (x0, y0)]
        pen.line(closed, stroke)
    else:
        pen.polygon([*pts, (x0 + span, y0)])
    if kind == "figure":
        k = int(rng.integers(1, n))
        foot = np.array([x0 + (k - 0.5) * run, y0 + k * rise + 0.01])
        figure(pen, foot, uniform(rng, 0.35, 0.5), 0.6)
    if rng.random() < 0.4:
        # A handrail along the flight, above the nosings.
        lift = uniform(rng, 0.15, 0.3)
        pen.line([(x0 + run * 0.5, y0 + rise + lift), (x0 + span - run * 0.5, y0 + rise * n + lift)], stroke * 0.8)


def _escalator(pen: Pen, rng: np.random.Generator, w: float) -> None:
    bw = w * uniform(rng, 0.6, 1.0)
    flat = uniform(rng, 0.1, 0.2)
    rise = uniform(rng, 0.35, 0.55)
    band = [(-0.45, -rise / 2 - 0.05), (-0.45 + flat, -rise / 2 - 0.05), (0.45 - flat, rise / 2 - 0.05), (0.45, rise / 2 - 0.05)]
    kind = rng.choice(["band", "steps", "figure", "figure", "outline"])
    pen.line(band, bw * (2.2 if kind == "outline" else 1.0))
    if kind == "outline":
        pen.line(band, bw * 1.0, fill=0)
    if kind == "steps":
        for t in np.linspace(0.15, 0.85, 4):
            p = np.array(band[1]) * (1 - t) + np.array(band[2]) * t
            pen.polygon([p + (0, bw / 2), p + (0.06, bw / 2), p + (0.06, bw / 2 + 0.05)])
    offset = uniform(rng, 0.18, 0.3)
    rail = [(x, y + offset) for x, y in band]
    pen.line(rail, bw * uniform(rng, 0.4, 0.7))
    if kind == "figure":
        foot = np.array(band[1]) * 0.5 + np.array(band[2]) * 0.5 + (0, bw / 2)
        figure(pen, foot, uniform(rng, 0.32, 0.45), 0.4)


def _travelator(pen: Pen, rng: np.random.Generator, w: float) -> None:
    bw = w * uniform(rng, 0.6, 1.0)
    y = uniform(rng, -0.3, -0.15)
    pen.line([(-0.45, y), (0.45, y)], bw)
    kind = rng.choice(["rail", "figure", "arrow", "chevrons"])
    if kind == "chevrons":
        # A walkway seen from the side as a rounded loop with chevrons running along it.
        top, bottom = uniform(rng, 0.05, 0.2), uniform(rng, -0.25, -0.1)
        r = (top - bottom) / 2
        edge = min(bw * 0.6, 0.3 * (top - bottom))
        pen.rect(-0.46, bottom, 0.46, top, radius=r)
        pen.rect(-0.46 + edge, bottom + edge, 0.46 - edge, top - edge, fill=0, radius=r * 0.7)
        side = 1.0 if rng.random() < 0.7 else -1.0
        for cx in np.linspace(-0.2, 0.2, int(rng.integers(2, 4))):
            a = r * 0.5
            pen.line([(cx - side * a * 0.5, (top + bottom) / 2 + a), (cx + side * a * 0.5, (top + bottom) / 2), (cx - side * a * 0.5, (top + bottom) / 2 - a)], bw * 0.5)
        return
    if kind in ("rail", "arrow"):
        top = y + uniform(rng, 0.2, 0.3)
        pen.line([(-0.42, y), (-0.38, top), (0.38, top), (0.42, y)], bw * 0.6)
    if kind in ("figure", "arrow"):
        figure(pen, np.array([uniform(rng, -0.15, 0.15), y + bw / 2]), uniform(rng, 0.35, 0.5), 0.3)
    if kind == "arrow" or rng.random() < 0.4:
        side = 1.0 if rng.random() < 0.5 else -1.0
        ya = uniform(rng, 0.25, 0.38)
        polyline_arrow(pen, [np.array([-0.25 * side, ya]), np.array([0.25 * side, ya])], rng, w * 0.7)


def _lift(pen: Pen, rng: np.random.Generator, w: float) -> None:
    kind = rng.choice(["cabin", "doors", "figure", "side", "above", "solid", "leaves"])
    hw, hh = uniform(rng, 0.25, 0.38), uniform(rng, 0.36, 0.46)
    edge = w * uniform(rng, 0.4, 0.8)
    tri = uniform(rng, 0.1, 0.17)
    if kind == "above":
        hh2 = uniform(rng, 0.26, 0.34)
        pen.rect(-hw, -0.46, hw, -0.46 + 2 * hh2, radius=uniform(rng, 0.0, 0.05))
        pen.rect(-hw + edge, -0.46 + edge, hw - edge, -0.46 + 2 * hh2 - edge, fill=0)
        if rng.random() < 0.6:
            pen.line([(0, -0.46 + edge), (0, -0.46 + 2 * hh2 - edge)], edge * 0.7)
        else:
            figure(pen, np.array([0.0, -0.46 + edge]), 2 * hh2 - 2 * edge - 0.05, 0.0)
        y = -0.46 + 2 * hh2 + 0.08
        t = min(tri, 0.12)
        pen.polygon([(-0.12 - t, y), (-0.12 + t, y), (-0.12, y + 1.6 * t)])
        pen.polygon([(0.12 - t, y + 1.6 * t), (0.12 + t, y + 1.6 * t), (0.12, y)])
        return
    if kind == "leaves":
        # Two door leaves side by side (outlined, a thin gap or a shared edge between them)
        # under a pair of call triangles, outlined or filled.
        top = uniform(rng, 0.12, 0.3)
        gap = uniform(rng, 0.0, 0.05)
        rim = min(edge, 0.3 * (hw - gap / 2))
        for sx in (-1.0, 1.0):
            a0, a1 = sorted((sx * gap / 2, sx * hw))
            pen.rect(a0, -0.46, a1, top)
            pen.rect(a0 + rim, -0.46 + rim, a1 - rim, top - rim, fill=0)
        y, t = top + uniform(rng, 0.06, 0.1), min(tri, 0.1)
        hollow = rng.random() < 0.5
        for cx, up in ((-uniform(rng, 0.08, 0.16), True), (uniform(rng, 0.08, 0.16), False)):
            tri_pts = [(cx - t, y), (cx + t, y), (cx, y + 1.6 * t)] if up else [(cx - t, y + 1.6 * t), (cx + t, y + 1.6 * t), (cx, y)]
            if hollow:
                pen.line([*tri_pts, tri_pts[0]], max(edge * 0.6, 0.02))
            else:
                pen.polygon(tri_pts)
        return
    if kind == "solid":
        # A filled cabin, doors parted by a slit, triangles cut out or set above it.
        top = hh if rng.random() < 0.5 else hh * 0.7
        pen.rect(-hw, -hh, hw, top, radius=uniform(rng, 0.0, 0.06))
        pen.line([(0, -hh), (0, top - edge)], max(edge * 0.5, 0.02), fill=0)
        if top < hh:
            t = min(tri, 0.1)
            pen.polygon([(-0.12 - t, top + 0.05), (-0.12 + t, top + 0.05), (-0.12, top + 0.05 + 1.5 * t)])
            pen.polygon([(0.12 - t, top + 0.05 + 1.5 * t), (0.12 + t, top + 0.05 + 1.5 * t), (0.12, top + 0.05)])
        else:
            pen.polygon([(-0.1, 0.05), (-0.1 - tri * 0.8, -0.1), (-0.1 + tri * 0.8, -0.1)], fill=0)
            pen.polygon([(0.1, -0.1), (0.1 - tri * 0.8, 0.05), (0.1 + tri * 0.8, 0.05)], fill=0)
        return
    if kind == "side":
        pen.rect(-0.45, -hh, 0.05, hh, radius=0.03)
        pen.rect(-0.45 + edge, -hh + edge, 0.05 - edge, hh - edge, fill=0)
        figure(pen, np.array([-0.2, -hh + edge]), 2 * hh - 2 * edge - 0.05, 0.0)
        cx = 0.28
        pen.polygon([(cx, 0.08 + 2 * tri), (cx - tri, 0.08), (cx + tri, 0.08)])
        pen.polygon([(cx, -0.08 - 2 * tri), (cx + tri, -0.08), (cx - tri, -0.08)])
        return
    pen.rect(-hw, -hh, hw, hh, radius=uniform(rng, 0.0, 0.08))
    pen.rect(-hw + edge, -hh + edge, hw - edge, hh - edge, fill=0)
    if kind == "doors":
        pen.line([(0, -hh + edge), (0, hh - edge)], edge * 0.7)
    if kind == "figure":
        figure(pen, np.array([0.0, -hh + edge]), 2 * hh - 2 * edge - 0.08, 0.0)
        return
    pen.polygon([(0, 0.04 + 2 * tri), (-tri, 0.04), (tri, 0.04)])
    pen.polygon([(0, -0.04 - 2 * tri), (tri, -0.04), (-tri, -0.04)])


def pin(pen: Pen, rng: np.random.Generator, w: float) -> None:
    if rng.random() < 0.3:
        # "You are here" as a target: a ring around a dot.
        r = uniform(rng, 0.3, 0.45)
        pen.disc((0.0, 0.0), r)
        pen.disc((0.0, 0.0), r * uniform(rng, 0.6, 0.8), fill=0)
        pen.disc((0.0, 0.0), r * uniform(rng, 0.25, 0.45))
        return
    r = uniform(rng, 0.2, 0.3)
    c = np.array([0.0, uniform(rng, 0.05, 0.15)])
    tip = np.array([0.0, -0.45])
    a = math.asin(min(0.95, r / float(np.linalg.norm(c - tip))))
    pts = [tip]
    for t in np.linspace(-math.pi / 2 + a, 3 * math.pi / 2 - a, 24):
        pts.append(c + r * np.array([math.cos(t), math.sin(t)]))
    pen.polygon(pts)
    if rng.random() < 0.8:
        pen.disc(c, r * uniform(rng, 0.3, 0.5), fill=0)


BODIES: dict[str, Callable[[Pen, np.random.Generator, float], None]] = {
    "stairs": _stairs,
    "escalator": _escalator,
    "travelator": _travelator,
    "lift": _lift,
}


def with_level(body: Callable[[Pen, np.random.Generator, float], None], level: int | None, rng: np.random.Generator, w: float) -> Pen:
    """A structure body, shrunk beside a small arrow for a level change.

    The body rises to the right; going down mirrors it, so it descends to the right. The
    arrow runs along the slope (up-right for up, down-right for down) or straight up or
    down beside the body; the whole picture may then be mirrored (:data:`MIRROR_SHARE`).
    """
    pen = Pen()
    if not level:
        body(pen, rng, w)
        return pen
    inner = Pen()
    body(inner, rng, w)
    if level < 0:
        inner.image = inner.image.transpose(Image.FLIP_LEFT_RIGHT)
    scale = uniform(rng, 0.62, 0.78)
    small = inner.image.resize((round(CANVAS * scale),) * 2, Image.BILINEAR)
    place = rng.choice(["corner", "corner", "beside", "over", "under", "high", "along", "along"])
    if place == "along":
        _along_slope(pen, inner, level, rng, w)
        return pen
    if place in ("under", "high"):
        # The arrow at the slope's upper end ("high") or under the body ("under").
        pen.image.paste(small, ((CANVAS - small.width) // 2 if place == "high" else (CANVAS - small.width) // 2,
                                0 if place == "under" else CANVAS - small.height), small)
        d = np.array([1.0, 1.0]) / math.sqrt(2)
        if level < 0:
            d = d * np.array([1.0, -1.0])
        c = np.array([uniform(rng, 0.15, 0.3), uniform(rng, 0.25, 0.35)]) if place == "high" else np.array([uniform(rng, -0.2, 0.2), -0.32])
        pen.disc(c, 0.17, fill=0)
        polyline_arrow(pen, [c - d * 0.14, c + d * 0.14], rng, w * 0.7, head_scale=uniform(rng, 0.4, 1.0))
        if rng.random() < MIRROR_SHARE:
            pen.image = pen.image.transpose(Image.FLIP_LEFT_RIGHT)
        return pen
    if place == "over":
        scale = uniform(rng, 0.78, 0.95)
        small = inner.image.resize((round(CANVAS * scale),) * 2, Image.BILINEAR)
        pen.image.paste(small, ((CANVAS - small.width) // 2, CANVAS - small.height), small)
    else:
        pen.image.paste(small, (CANVAS - small.width, CANVAS - small.height), small)
    d = np.array([0.0, 1.0]) if place == "beside" else np.array([1.0, 1.0]) / math.sqrt(2)
    if level < 0:
        d = d * np.array([1.0, -1.0])
    c = np.array([-0.3, 0.28]) if place != "over" else np.array([uniform(rng, -0.2, 0.0), uniform(rng, 0.2, 0.3)])
    if place == "over":
        # Keep clear of the body under the arrow.
        pen.disc(c, 0.2, fill=0)
    polyline_arrow(pen, [c - d * 0.17, c + d * 0.17], rng, w * 0.75, head_scale=uniform(rng, 0.4, 1.0))
    if rng.random() < MIRROR_SHARE:
        pen.image = pen.image.transpose(Image.FLIP_LEFT_RIGHT)
    return pen


def _along_slope(pen: Pen, inner: Pen, level: int, rng: np.random.Generator, w: float) -> None:
    """The body at (nearly) full size and a small arrow parallel to its slope in the free
    space above or below the flight (whichever holds less of the body), cleared of the body
    by a thin margin or drawn over it."""
    scale = uniform(rng, 0.82, 1.0)
    body = inner.image.resize((round(CANVAS * scale),) * 2, Image.BILINEAR)
    pen.image.paste(body, ((CANVAS - body.width) // 2, (CANVAS - body.height) // 2), body)
    ink = np.asarray(pen.image, np.float32) / 255.0
    slope = np.array([1.0, 1.0 if level > 0 else -1.0]) / math.sqrt(2)
    normal = np.array([-slope[1], slope[0]])
    offset = uniform(rng, 0.2, 0.32)
    along = slope * uniform(rng, -0.12, 0.12)

    def inked(c: np.ndarray) -> float:
        x, y = pen.xy(c)
        r = int(0.12 * CANVAS)
        return float(ink[max(0, int(y) - r) : int(y) + r, max(0, int(x) - r) : int(x) + r].mean())

    sides = sorted((normal, -normal), key=lambda n: inked(n * offset + along))
    c = (sides[0] if rng.random() < 0.85 else sides[1]) * offset + along
    half = uniform(rng, 0.12, 0.22)
    stroke = w * uniform(rng, 0.4, 0.8)
    if rng.random() < 0.6:
        pen.line([c - slope * (half + 0.04), c + slope * (half + 0.06)], stroke * uniform(rng, 2.5, 4.0), fill=0)
    polyline_arrow(pen, [c - slope * half, c + slope * half], rng, stroke, head_scale=uniform(rng, 0.3, 0.5))
    if rng.random() < MIRROR_SHARE:
        pen.image = pen.image.transpose(Image.FLIP_LEFT_RIGHT)


def panel(pen: Pen, rng: np.random.Generator) -> Pen:
    """Put the symbol in a disc or rounded square: knocked out of it, or inside a ring."""
    shape = rng.choice(["disc", "square"])
    out = Pen()
    if shape == "disc":
        out.disc((0.0, 0.0), 0.5)
    else:
        out.rect(-0.5, -0.5, 0.5, 0.5, radius=uniform(rng, 0.0, 0.15))
    inner = pen.image.resize((round(CANVAS * uniform(rng, 0.52, 0.78)),) * 2, Image.BILINEAR)
    off = (CANVAS - inner.width) // 2
    if rng.random() < 0.7:
        out.image.paste(0, (off, off), inner)  # knocked out
    else:
        ring = Pen()
        ring.image.paste(out.image, (0, 0))
        edge = round(CANVAS * uniform(rng, 0.05, 0.09))
        hole = out.image.resize((CANVAS - 2 * edge,) * 2, Image.BILINEAR)
        ring.image.paste(0, (edge, edge), hole)
        ring.image.paste(255, (off, off), inner)
        return ring
    return out


def outline(mask: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A hollow version of a filled shape (an outlined arrow)."""
    k = int(rng.integers(5, 11))
    inner = cv2.erode((mask > 0.5).astype(np.uint8), np.ones((k, k), np.uint8))
    return np.clip(mask - inner.astype(np.float32), 0, 1)
