"""Procedurally varied symbol artwork: the training pool of the offline symbol classifier.

Real wayfinding signs draw the same instruction in many ways: block arrows, a thin shaft
with an open chevron or a filled triangle, outlined or rounded arrows, arrows knocked out
of a disc or a rounded square, bent arrows with sharp or rounded corners; stairs and
escalators as silhouettes, outlines or with a walking figure. :func:`random_symbol_mask`
draws one instruction with every such choice taken at random, so that a classifier
trained on its output learns what a symbol *is*, not one drawing of it.

This module is the **training pool**. The simulator paints its boards with artwork of
its own (``signscene.sim.artwork``), which nothing here imports or imitates line for line,
so that the benchmark measures the classifier on families it never saw. Orientation is as
the reader sees the sign: ``forward`` points up in the image, ``left`` to the image's
left; a bearing ``theta`` (sign frame) points along the image vector
``(-sin theta, -cos theta)``.

Besides the instructions, :func:`random_clutter_mask` draws what a sign's binarised row
also holds and is *not* a symbol: letters and digits in several typefaces, pairs of
touching letters, bars, rules, frames and specks (the classifier's ``none`` class).

Example:
    >>> rng = np.random.default_rng(0)
    >>> m = random_symbol_mask(Instruction.LEFT, rng)
    >>> m.dtype, m.ndim
    (dtype('float32'), 2)
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from signscene.instructions import Instruction, meaning

__all__ = ["CLUTTER_GLYPHS", "augment_mask", "random_clutter_mask", "random_symbol_mask"]

_CANVAS = 128
"""Side of the drawing canvas, pixels (symbol space [-0.5, 0.5]^2 maps onto it)."""

CLUTTER_GLYPHS = (
    "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789&@/()-+.,:#%'"
)
"""Characters drawn for the ``none`` class (a row's letters, digits and punctuation)."""

Pt = tuple[float, float]


class _Pen:
    """Draws in symbol space (a right, b up, centre 0) on a square PIL canvas."""

    def __init__(self, size: int = _CANVAS) -> None:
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


def _dir(theta: float) -> np.ndarray:
    return np.array([-math.sin(theta), math.cos(theta)])


def _perp(d: np.ndarray) -> np.ndarray:
    return np.array([-d[1], d[0]])


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


# --- arrows ------------------------------------------------------------------------------


def _arrow_head(pen: _Pen, tip: np.ndarray, d: np.ndarray, style: str, length: float, width: float, w: float, fill: int = 255) -> np.ndarray:
    """Draw a head at ``tip`` pointing along ``d``; returns where the shaft should end."""
    n = _perp(d)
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
    length = _u(rng, 0.18, 0.42)
    width = max(w * _u(rng, 1.8, 3.6), _u(rng, 0.28, 0.7))
    if style == "chevron":
        length = _u(rng, 0.16, 0.32)
        width = _u(rng, 0.35, 0.8)
    return style, length, min(width, 0.9)


def _draw_polyline_arrow(pen: _Pen, pts: list[np.ndarray], rng: np.random.Generator, w: float, fill: int = 255) -> None:
    """A (possibly bent) shaft through ``pts`` with a head at the last point."""
    style, length, width = _head_params(rng, w)
    d = pts[-1] - pts[-2]
    d = d / np.linalg.norm(d)
    end = _arrow_head(pen, pts[-1], d, style, length, width, w, fill=fill)
    shaft = [*pts[:-1], end]
    rounded = bool(rng.random() < 0.5)
    pen.line(shaft, w, fill=fill, round_joints=rounded)
    if rounded and rng.random() < 0.6:
        pen.disc(shaft[0], w / 2, fill=fill)


def _single(pen: _Pen, theta: float, rng: np.random.Generator, w: float, fill: int = 255) -> None:
    d = _dir(theta)
    half = _u(rng, 0.3, 0.45)
    _draw_polyline_arrow(pen, [-d * half, d * half], rng, w, fill)


def _compound(pen: _Pen, first: float, second: float, rng: np.random.Generator, w: float, fill: int = 255) -> None:
    d1, d2 = _dir(first), _dir(second)
    a, b = _u(rng, 0.35, 0.6), _u(rng, 0.3, 0.55)
    corner = np.zeros(2)
    start, tip = corner - d1 * a, corner + d2 * b
    mid = (start + tip) / 2
    pts = [start - mid, corner - mid, tip - mid]
    if rng.random() < 0.4:
        # A rounded bend: replace the corner with a short arc of points.
        r = min(a, b) * _u(rng, 0.3, 0.6)
        p0, p1 = pts[1] - d1 * r, pts[1] + d2 * r
        bend = [p0 * (1 - t) ** 2 + 2 * pts[1] * t * (1 - t) + p1 * t**2 for t in np.linspace(0, 1, 8)]
        pts = [pts[0], *bend, pts[2]]
    _draw_polyline_arrow(pen, pts, rng, w, fill)


def _u_turn(pen: _Pen, rng: np.random.Generator, w: float, fill: int = 255) -> None:
    r = _u(rng, 0.14, 0.24)
    top = _u(rng, 0.0, 0.15)
    side = 1.0 if rng.random() < 0.7 else -1.0
    leg = _u(rng, 0.3, 0.45)
    t = np.linspace(0.0, math.pi, 16)
    arc = [np.array([side * r * math.cos(a), top + r * math.sin(a)]) for a in t]
    pts = [np.array([side * r, top - leg]), *arc, np.array([-side * r, top - leg * _u(rng, 0.8, 1.1)])]
    _draw_polyline_arrow(pen, pts, rng, w, fill)


# --- pictograms --------------------------------------------------------------------------


def _figure(pen: _Pen, foot: np.ndarray, height: float, lean: float, fill: int = 255) -> None:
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


def _stairs(pen: _Pen, rng: np.random.Generator, w: float) -> None:
    n = int(rng.integers(3, 6))
    span = _u(rng, 0.6, 0.85)
    run = span / n
    rise = run * _u(rng, 0.75, 1.1)
    x0, y0 = -span / 2, -rise * n / 2
    kind = rng.choice(["solid", "outline", "figure", "figure"])
    pts = _steps(n, x0, y0, run, rise)
    if kind == "outline":
        pen.line(pts, w * _u(rng, 0.5, 0.9))
    else:
        pen.polygon([*pts, (x0 + span, y0)])
    if kind == "figure":
        k = int(rng.integers(1, n))
        foot = np.array([x0 + (k - 0.5) * run, y0 + k * rise + 0.01])
        _figure(pen, foot, _u(rng, 0.35, 0.5), 0.6)


def _escalator(pen: _Pen, rng: np.random.Generator, w: float) -> None:
    bw = w * _u(rng, 0.6, 1.0)
    flat = _u(rng, 0.1, 0.2)
    rise = _u(rng, 0.35, 0.55)
    band = [(-0.45, -rise / 2 - 0.05), (-0.45 + flat, -rise / 2 - 0.05), (0.45 - flat, rise / 2 - 0.05), (0.45, rise / 2 - 0.05)]
    kind = rng.choice(["band", "steps", "figure", "figure", "outline"])
    pen.line(band, bw * (2.2 if kind == "outline" else 1.0))
    if kind == "outline":
        pen.line(band, bw * 1.0, fill=0)
    if kind == "steps":
        for t in np.linspace(0.15, 0.85, 4):
            p = np.array(band[1]) * (1 - t) + np.array(band[2]) * t
            pen.polygon([p + (0, bw / 2), p + (0.06, bw / 2), p + (0.06, bw / 2 + 0.05)])
    offset = _u(rng, 0.18, 0.3)
    rail = [(x, y + offset) for x, y in band]
    pen.line(rail, bw * _u(rng, 0.4, 0.7))
    if kind == "figure":
        foot = np.array(band[1]) * 0.5 + np.array(band[2]) * 0.5 + (0, bw / 2)
        _figure(pen, foot, _u(rng, 0.32, 0.45), 0.4)


def _travelator(pen: _Pen, rng: np.random.Generator, w: float) -> None:
    bw = w * _u(rng, 0.6, 1.0)
    y = _u(rng, -0.3, -0.15)
    pen.line([(-0.45, y), (0.45, y)], bw)
    kind = rng.choice(["rail", "figure", "arrow", "chevrons"])
    if kind == "chevrons":
        # A walkway seen from the side as a rounded loop with chevrons running along it.
        top, bottom = _u(rng, 0.05, 0.2), _u(rng, -0.25, -0.1)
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
        top = y + _u(rng, 0.2, 0.3)
        pen.line([(-0.42, y), (-0.38, top), (0.38, top), (0.42, y)], bw * 0.6)
    if kind in ("figure", "arrow"):
        _figure(pen, np.array([_u(rng, -0.15, 0.15), y + bw / 2]), _u(rng, 0.35, 0.5), 0.3)
    if kind == "arrow" or rng.random() < 0.4:
        side = 1.0 if rng.random() < 0.5 else -1.0
        ya = _u(rng, 0.25, 0.38)
        _draw_polyline_arrow(pen, [np.array([-0.25 * side, ya]), np.array([0.25 * side, ya])], rng, w * 0.7)


def _lift(pen: _Pen, rng: np.random.Generator, w: float) -> None:
    kind = rng.choice(["cabin", "doors", "figure", "side", "above"])
    hw, hh = _u(rng, 0.25, 0.38), _u(rng, 0.36, 0.46)
    edge = w * _u(rng, 0.4, 0.8)
    tri = _u(rng, 0.1, 0.17)
    if kind == "above":
        hh2 = _u(rng, 0.26, 0.34)
        pen.rect(-hw, -0.46, hw, -0.46 + 2 * hh2, radius=_u(rng, 0.0, 0.05))
        pen.rect(-hw + edge, -0.46 + edge, hw - edge, -0.46 + 2 * hh2 - edge, fill=0)
        if rng.random() < 0.6:
            pen.line([(0, -0.46 + edge), (0, -0.46 + 2 * hh2 - edge)], edge * 0.7)
        else:
            _figure(pen, np.array([0.0, -0.46 + edge]), 2 * hh2 - 2 * edge - 0.05, 0.0)
        y = -0.46 + 2 * hh2 + 0.08
        t = min(tri, 0.12)
        pen.polygon([(-0.12 - t, y), (-0.12 + t, y), (-0.12, y + 1.6 * t)])
        pen.polygon([(0.12 - t, y + 1.6 * t), (0.12 + t, y + 1.6 * t), (0.12, y)])
        return
    if kind == "side":
        pen.rect(-0.45, -hh, 0.05, hh, radius=0.03)
        pen.rect(-0.45 + edge, -hh + edge, 0.05 - edge, hh - edge, fill=0)
        _figure(pen, np.array([-0.2, -hh + edge]), 2 * hh - 2 * edge - 0.05, 0.0)
        cx = 0.28
        pen.polygon([(cx, 0.08 + 2 * tri), (cx - tri, 0.08), (cx + tri, 0.08)])
        pen.polygon([(cx, -0.08 - 2 * tri), (cx + tri, -0.08), (cx - tri, -0.08)])
        return
    pen.rect(-hw, -hh, hw, hh, radius=_u(rng, 0.0, 0.08))
    pen.rect(-hw + edge, -hh + edge, hw - edge, hh - edge, fill=0)
    if kind == "doors":
        pen.line([(0, -hh + edge), (0, hh - edge)], edge * 0.7)
    if kind == "figure":
        _figure(pen, np.array([0.0, -hh + edge]), 2 * hh - 2 * edge - 0.08, 0.0)
        return
    pen.polygon([(0, 0.04 + 2 * tri), (-tri, 0.04), (tri, 0.04)])
    pen.polygon([(0, -0.04 - 2 * tri), (tri, -0.04), (-tri, -0.04)])


def _pin(pen: _Pen, rng: np.random.Generator, w: float) -> None:
    if rng.random() < 0.3:
        # "You are here" as a target: a ring around a dot.
        r = _u(rng, 0.3, 0.45)
        pen.disc((0.0, 0.0), r)
        pen.disc((0.0, 0.0), r * _u(rng, 0.6, 0.8), fill=0)
        pen.disc((0.0, 0.0), r * _u(rng, 0.25, 0.45))
        return
    r = _u(rng, 0.2, 0.3)
    c = np.array([0.0, _u(rng, 0.05, 0.15)])
    tip = np.array([0.0, -0.45])
    a = math.asin(min(0.95, r / float(np.linalg.norm(c - tip))))
    pts = [tip]
    for t in np.linspace(-math.pi / 2 + a, 3 * math.pi / 2 - a, 24):
        pts.append(c + r * np.array([math.cos(t), math.sin(t)]))
    pen.polygon(pts)
    if rng.random() < 0.8:
        pen.disc(c, r * _u(rng, 0.3, 0.5), fill=0)


_BODIES: dict[str, Callable[[_Pen, np.random.Generator, float], None]] = {
    "stairs": _stairs,
    "escalator": _escalator,
    "travelator": _travelator,
    "lift": _lift,
}


def _with_level(body: Callable[[_Pen, np.random.Generator, float], None], level: int | None, rng: np.random.Generator, w: float) -> _Pen:
    """A structure body, shrunk beside a small arrow for a level change.

    The body rises to the right; going down mirrors it, so it descends to the right. The
    arrow runs along the slope (up-right for up, down-right for down) or straight up or
    down beside the body; the whole picture may then be mirrored, as real pictograms are.
    """
    pen = _Pen()
    if not level:
        body(pen, rng, w)
        return pen
    inner = _Pen()
    body(inner, rng, w)
    if level < 0:
        inner.image = inner.image.transpose(Image.FLIP_LEFT_RIGHT)
    scale = _u(rng, 0.62, 0.78)
    small = inner.image.resize((round(_CANVAS * scale),) * 2, Image.BILINEAR)
    place = rng.choice(["corner", "corner", "beside", "over"])
    if place == "over":
        scale = _u(rng, 0.78, 0.95)
        small = inner.image.resize((round(_CANVAS * scale),) * 2, Image.BILINEAR)
        pen.image.paste(small, ((_CANVAS - small.width) // 2, _CANVAS - small.height), small)
    else:
        pen.image.paste(small, (_CANVAS - small.width, _CANVAS - small.height), small)
    d = np.array([0.0, 1.0]) if place == "beside" else np.array([1.0, 1.0]) / math.sqrt(2)
    if level < 0:
        d = d * np.array([1.0, -1.0])
    c = np.array([-0.3, 0.28]) if place != "over" else np.array([_u(rng, -0.2, 0.0), _u(rng, 0.2, 0.3)])
    if place == "over":
        # Keep clear of the body under the arrow.
        pen.disc(c, 0.2, fill=0)
    _draw_polyline_arrow(pen, [c - d * 0.17, c + d * 0.17], rng, w * 0.75)
    if rng.random() < 0.5:
        pen.image = pen.image.transpose(Image.FLIP_LEFT_RIGHT)
    return pen


def _panel(pen: _Pen, rng: np.random.Generator) -> _Pen:
    """Put the symbol in a disc or rounded square: knocked out of it, or inside a ring."""
    shape = rng.choice(["disc", "square"])
    out = _Pen()
    if shape == "disc":
        out.disc((0.0, 0.0), 0.5)
    else:
        out.rect(-0.5, -0.5, 0.5, 0.5, radius=_u(rng, 0.0, 0.15))
    inner = pen.image.resize((round(_CANVAS * _u(rng, 0.52, 0.78)),) * 2, Image.BILINEAR)
    off = (_CANVAS - inner.width) // 2
    if rng.random() < 0.7:
        out.image.paste(0, (off, off), inner)  # knocked out
    else:
        ring = _Pen()
        ring.image.paste(out.image, (0, 0))
        edge = round(_CANVAS * _u(rng, 0.05, 0.09))
        hole = out.image.resize((_CANVAS - 2 * edge,) * 2, Image.BILINEAR)
        ring.image.paste(0, (edge, edge), hole)
        ring.image.paste(255, (off, off), inner)
        return ring
    return out


def _outline(mask: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A hollow version of a filled shape (an outlined arrow)."""
    k = int(rng.integers(5, 11))
    inner = cv2.erode((mask > 0.5).astype(np.uint8), np.ones((k, k), np.uint8))
    return np.clip(mask - inner.astype(np.float32), 0, 1)


def random_symbol_mask(instruction: Instruction, rng: np.random.Generator) -> np.ndarray:
    """One randomly styled drawing of an instruction's symbol, as ink coverage.

    Args:
        instruction: Which symbol.
        rng: Source of every style choice.

    Returns:
        (128, 128) float32 coverage in [0, 1], 1 = ink.
    """
    instr = Instruction(instruction)
    m = meaning(instr)
    w = _u(rng, 0.05, 0.2)
    pen = _Pen()
    if instr is Instruction.U_TURN:
        _u_turn(pen, rng, w)
    elif m.bearing_rad is not None:
        _single(pen, m.bearing_rad, rng, w)
    elif m.first_leg_rad is not None and m.second_leg_rad is not None:
        _compound(pen, m.first_leg_rad, m.second_leg_rad, rng, w)
    elif instr is Instruction.LOCATIONAL:
        _pin(pen, rng, w)
    else:
        pen = _with_level(_BODIES[m.structure.value if m.structure else "stairs"], m.level_change, rng, w)
    mask = pen.mask()
    arrowish = m.bearing_rad is not None or m.first_leg_rad is not None or instr is Instruction.U_TURN
    if arrowish and rng.random() < 0.2:
        mask = _outline(mask, rng)
    if rng.random() < 0.35:
        pen.image = Image.fromarray((mask * 255).astype(np.uint8))
        mask = _panel(pen, rng).mask()
    return mask


@functools.lru_cache(maxsize=1)
def _fonts() -> tuple[Path, ...]:
    import matplotlib

    folder = Path(matplotlib.get_data_path()) / "fonts" / "ttf"
    text_faces = ("DejaVuSans", "DejaVuSerif", "STIXGeneral", "cmr10", "cmss10", "cmtt10", "cmb10")
    fonts = sorted(p for p in folder.glob("*.ttf") if p.name.startswith(text_faces) and "Display" not in p.name)
    return tuple(fonts)


@functools.lru_cache(maxsize=256)
def _font(path: Path, size: int) -> ImageFont.FreeTypeFont:
    return ImageFont.truetype(str(path), size=size)


def _other_pictogram(pen: _Pen, rng: np.random.Generator) -> None:
    """A pictogram outside the dictionary: toilets, a cup, a cross, a plane, a bus, a star."""
    kind = rng.choice(["figure", "figures", "cup", "cross", "plane", "bus", "star", "blob", "info"])
    w = _u(rng, 0.06, 0.14)
    if kind == "figure":
        _figure(pen, np.array([0.0, -0.42]), _u(rng, 0.7, 0.85), _u(rng, -0.3, 0.3))
    elif kind == "figures":
        _figure(pen, np.array([-0.2, -0.42]), 0.8, 0.0)
        pen.polygon([(0.2, 0.2), (0.05, -0.15), (0.35, -0.15)])
        pen.disc((0.2, 0.3), 0.08)
        pen.line([(0.15, -0.15), (0.15, -0.42)], 0.06)
        pen.line([(0.25, -0.15), (0.25, -0.42)], 0.06)
    elif kind == "cup":
        pen.polygon([(-0.3, 0.2), (0.2, 0.2), (0.12, -0.3), (-0.22, -0.3)])
        pen.line([(0.2, 0.1), (0.35, 0.05), (0.32, -0.1), (0.15, -0.15)], w)
        for x in (-0.15, 0.0, 0.12):
            pen.line([(x, 0.28), (x + 0.04, 0.38), (x, 0.45)], w * 0.6)
    elif kind == "cross":
        t = _u(rng, 0.12, 0.2)
        pen.rect(-t, -0.4, t, 0.4)
        pen.rect(-0.4, -t, 0.4, t)
    elif kind == "plane":
        a = _u(rng, 0, 2 * math.pi)
        d, n = _dir(a), _perp(_dir(a))
        pen.line([-d * 0.42, d * 0.42], 0.1)
        pen.polygon([d * 0.05 + n * 0.4, d * 0.15, d * -0.05, d * 0.05 - n * 0.4])
        pen.polygon([-d * 0.3 + n * 0.15, -d * 0.35, -d * 0.42, -d * 0.3 - n * 0.15])
    elif kind == "bus":
        pen.rect(-0.4, -0.2, 0.4, 0.3, radius=0.05)
        pen.rect(-0.3, 0.05, 0.3, 0.22, fill=0)
        pen.disc((-0.22, -0.25), 0.09)
        pen.disc((0.22, -0.25), 0.09)
    elif kind == "star":
        k = int(rng.integers(5, 7))
        pts = [(0.45 * (1 if i % 2 == 0 else 0.45) * math.cos(math.pi * i / k), 0.45 * (1 if i % 2 == 0 else 0.45) * math.sin(math.pi * i / k)) for i in range(2 * k)]
        pen.polygon(pts)
    elif kind == "info":
        pen.disc((0.0, 0.3), 0.09)
        pen.rect(-0.08, -0.4, 0.08, 0.15)
    else:
        k = int(rng.integers(5, 9))
        ang = np.sort(rng.uniform(0, 2 * math.pi, k))
        rad = rng.uniform(0.2, 0.45, k)
        pen.polygon([(r * math.cos(a), r * math.sin(a)) for a, r in zip(ang, rad, strict=True)])


def random_clutter_mask(rng: np.random.Generator) -> np.ndarray:
    """Something a sign holds that is not one of the instructions' symbols: glyphs, touching
    pairs, bars, frames, specks, and pictograms outside the dictionary (which the classifier
    must call unknown, never guess).

    Returns:
        (128, 128) float32 coverage in [0, 1].
    """
    pen = _Pen()
    kind = rng.random()
    if kind < 0.2:
        _other_pictogram(pen, rng)
        mask = pen.mask()
        if rng.random() < 0.3:
            pen.image = Image.fromarray((mask * 255).astype(np.uint8))
            mask = _panel(pen, rng).mask()
        return mask
    if kind < 0.75:
        fonts = _fonts()
        font = _font(fonts[int(rng.integers(len(fonts)))], int(rng.integers(60, 100)))
        count = 1 if rng.random() < 0.7 else int(rng.integers(2, 4))
        text = "".join(CLUTTER_GLYPHS[int(rng.integers(len(CLUTTER_GLYPHS)))] for _ in range(count))
        stroke = int(rng.integers(0, 4)) if rng.random() < 0.3 else 0
        pen.draw.text((_CANVAS / 2, _CANVAS / 2), text, font=font, fill=255, anchor="mm", stroke_width=stroke, stroke_fill=255)
    elif kind < 0.85:
        # Bars and rules: a separator, the stub of a frame, a dash.
        a = _u(rng, 0.2, 0.9)
        t = _u(rng, 0.03, 0.2)
        if rng.random() < 0.5:
            pen.rect(-a / 2, -t / 2, a / 2, t / 2)
        else:
            pen.rect(-t / 2, -a / 2, t / 2, a / 2)
    elif kind < 0.93:
        # A frame corner or a hollow box.
        t = _u(rng, 0.03, 0.1)
        pen.rect(-0.45, -0.45, 0.45, 0.45, radius=_u(rng, 0, 0.1))
        pen.rect(-0.45 + t, -0.45 + t, 0.45 - t, 0.45 - t, fill=0)
        if rng.random() < 0.5:
            pen.rect(-0.5, -0.5, _u(rng, -0.3, 0.5), _u(rng, -0.3, 0.0), fill=0)
    else:
        # Specks and blotches.
        for _ in range(int(rng.integers(1, 5))):
            pen.disc((_u(rng, -0.4, 0.4), _u(rng, -0.4, 0.4)), _u(rng, 0.03, 0.15))
    return pen.mask()


def augment_mask(mask: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """How a drawing looks after a camera, a rectification and a binarisation.

    A small rotation, shear and anisotropic scale (a rectified view is never exact), a
    resampling to a small size (far signs are a few pixels tall), blur, and a threshold at
    a random level (thicker or thinner strokes than drawn).

    Returns:
        (h, w) bool, the binarised shape at its small size.
    """
    size = mask.shape[0]
    angle = _u(rng, -8.0, 8.0)
    shear = _u(rng, -0.12, 0.12)
    sx, sy = math.exp(_u(rng, -0.15, 0.15)), math.exp(_u(rng, -0.15, 0.15))
    c = size / 2
    rot = cv2.getRotationMatrix2D((c, c), angle, 1.0)
    affine = np.array([[sx, shear, 0.0], [0.0, sy, 0.0]])
    full = np.vstack([rot, [0, 0, 1]]) @ np.vstack([affine, [0, 0, 1]])
    full[:2, 2] += np.array([c, c]) - full[:2, :2] @ np.array([c, c])
    warped = cv2.warpAffine(mask, full[:2], (size, size), flags=cv2.INTER_LINEAR, borderValue=0)
    target = int(rng.integers(12, 48))
    small = cv2.resize(warped, (target, target), interpolation=cv2.INTER_AREA)
    if rng.random() < 0.5:
        small = cv2.GaussianBlur(small, (0, 0), _u(rng, 0.3, 1.0))
    small = small + rng.normal(0.0, _u(rng, 0.0, 0.08), small.shape).astype(np.float32)
    return small > _u(rng, 0.35, 0.65)
