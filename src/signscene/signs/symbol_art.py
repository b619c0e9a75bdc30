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
from pathlib import Path

import cv2
import numpy as np
from PIL import Image, ImageFont

from signscene.instructions import Instruction, meaning
from signscene.signs.art.arrows import compound_arrow, single_arrow, u_turn_arrow
from signscene.signs.art.pen import CANVAS, Pen, direction, perp, uniform
from signscene.signs.art.pictograms import BODIES, figure, outline, panel, pin, with_level

__all__ = [
    "CLUTTER_GLYPHS", "PHOTO_SHARE", "augment_mask", "disc_kernel", "drop_specks", "motion_kernel", "photo_degrade",
    "random_clutter_mask", "random_symbol_mask",
]

CLUTTER_GLYPHS = (
    "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789&@/()-+.,:#%'"
)
"""Characters drawn for the ``none`` class (a row's letters, digits and punctuation)."""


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
    w = uniform(rng, 0.05, 0.2)
    pen = Pen()
    if instr is Instruction.U_TURN:
        u_turn_arrow(pen, rng, w)
    elif m.bearing_rad is not None:
        single_arrow(pen, m.bearing_rad, rng, w)
    elif m.first_leg_rad is not None and m.second_leg_rad is not None:
        compound_arrow(pen, m.first_leg_rad, m.second_leg_rad, rng, w)
    elif instr is Instruction.LOCATIONAL:
        pin(pen, rng, w)
    else:
        pen = with_level(BODIES[m.structure.value if m.structure else "stairs"], m.level_change, rng, w)
    mask = pen.mask()
    arrowish = m.bearing_rad is not None or m.first_leg_rad is not None or instr is Instruction.U_TURN
    if arrowish and rng.random() < 0.2:
        mask = outline(mask, rng)
    if rng.random() < 0.35:
        pen.image = Image.fromarray((mask * 255).astype(np.uint8))
        mask = panel(pen, rng).mask()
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


def _other_pictogram(pen: Pen, rng: np.random.Generator) -> None:
    """A pictogram outside the dictionary: toilets, a cup, a cross, a plane, a bus, a star."""
    kind = rng.choice(["figure", "figures", "cup", "cross", "plane", "bus", "star", "blob", "info"])
    w = uniform(rng, 0.06, 0.14)
    if kind == "figure":
        figure(pen, np.array([0.0, -0.42]), uniform(rng, 0.7, 0.85), uniform(rng, -0.3, 0.3))
    elif kind == "figures":
        figure(pen, np.array([-0.2, -0.42]), 0.8, 0.0)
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
        t = uniform(rng, 0.12, 0.2)
        pen.rect(-t, -0.4, t, 0.4)
        pen.rect(-0.4, -t, 0.4, t)
    elif kind == "plane":
        a = uniform(rng, 0, 2 * math.pi)
        d, n = direction(a), perp(direction(a))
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
    pen = Pen()
    kind = rng.random()
    if kind < 0.2:
        _other_pictogram(pen, rng)
        mask = pen.mask()
        if rng.random() < 0.3:
            pen.image = Image.fromarray((mask * 255).astype(np.uint8))
            mask = panel(pen, rng).mask()
        return mask
    if kind < 0.75:
        fonts = _fonts()
        font = _font(fonts[int(rng.integers(len(fonts)))], int(rng.integers(60, 100)))
        count = 1 if rng.random() < 0.7 else int(rng.integers(2, 4))
        text = "".join(CLUTTER_GLYPHS[int(rng.integers(len(CLUTTER_GLYPHS)))] for _ in range(count))
        stroke = int(rng.integers(0, 4)) if rng.random() < 0.3 else 0
        pen.draw.text((CANVAS / 2, CANVAS / 2), text, font=font, fill=255, anchor="mm", stroke_width=stroke, stroke_fill=255)
    elif kind < 0.85:
        # Bars and rules: a separator, the stub of a frame, a dash.
        a = uniform(rng, 0.2, 0.9)
        t = uniform(rng, 0.03, 0.2)
        if rng.random() < 0.5:
            pen.rect(-a / 2, -t / 2, a / 2, t / 2)
        else:
            pen.rect(-t / 2, -a / 2, t / 2, a / 2)
    elif kind < 0.93:
        # A frame corner or a hollow box.
        t = uniform(rng, 0.03, 0.1)
        pen.rect(-0.45, -0.45, 0.45, 0.45, radius=uniform(rng, 0, 0.1))
        pen.rect(-0.45 + t, -0.45 + t, 0.45 - t, 0.45 - t, fill=0)
        if rng.random() < 0.5:
            pen.rect(-0.5, -0.5, uniform(rng, -0.3, 0.5), uniform(rng, -0.3, 0.0), fill=0)
    else:
        # Specks and blotches.
        for _ in range(int(rng.integers(1, 5))):
            pen.disc((uniform(rng, -0.4, 0.4), uniform(rng, -0.4, 0.4)), uniform(rng, 0.03, 0.15))
    return pen.mask()


PHOTO_SHARE = 0.6
"""Share of :func:`augment_mask`'s views degraded as a whole photo is (:func:`photo_degrade`)."""


def augment_mask(mask: np.ndarray, rng: np.random.Generator, *, photo_share: float = PHOTO_SHARE) -> np.ndarray:
    """How a drawing looks after a camera, a rectification and a binarisation.

    A small rotation, shear and anisotropic scale (a rectified view is never exact), at
    times strokes thinned or thickened, a resampling to a small size (far signs are a few
    pixels tall), then either a light blur and noise (a frontal crop) or, for a share
    ``photo_share`` of views, what a whole photo does (:func:`photo_degrade`: motion blur,
    defocus, uneven light, noise, JPEG, a second resampling); last a threshold at a random
    level (thicker or thinner strokes than drawn) and the specks a row's blob finder drops.

    Args:
        mask: (S, S) float32 coverage in [0, 1], 1 = ink (S = 128 for the training art).
        rng: Source of every choice; the same state gives the same view.
        photo_share: Probability of the photo degradations, in [0, 1].

    Returns:
        (h, w) bool, the binarised shape at its small size.
    """
    size = mask.shape[0]
    angle = uniform(rng, -8.0, 8.0)
    shear = uniform(rng, -0.12, 0.12)
    sx, sy = math.exp(uniform(rng, -0.15, 0.15)), math.exp(uniform(rng, -0.15, 0.15))
    c = size / 2
    rot = cv2.getRotationMatrix2D((c, c), angle, 1.0)
    affine = np.array([[sx, shear, 0.0], [0.0, sy, 0.0]])
    full = np.vstack([rot, [0, 0, 1]]) @ np.vstack([affine, [0, 0, 1]])
    full[:2, 2] += np.array([c, c]) - full[:2, :2] @ np.array([c, c])
    warped = cv2.warpAffine(mask.astype(np.float32), full[:2], (size, size), flags=cv2.INTER_LINEAR, borderValue=0)
    if rng.random() < 0.25:
        # Strokes printed, lit or exposed thinner or bolder than drawn (up to ~4 % of the side).
        r = int(rng.integers(1, max(2, size // 24)))
        disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        warped = cv2.dilate(warped, disc) if rng.random() < 0.5 else cv2.erode(warped, disc)
    if rng.random() < photo_share:
        # A photo's symbols are 20 to 75 pixels tall (a board 0.4 to 1.7 times its drawn size).
        target = int(rng.integers(20, 64))
        small = cv2.resize(warped, (target, target), interpolation=cv2.INTER_AREA)
        small, level = photo_degrade(small, rng)
    else:
        target = int(rng.integers(12, 48))
        small = cv2.resize(warped, (target, target), interpolation=cv2.INTER_AREA)
        if rng.random() < 0.5:
            small = cv2.GaussianBlur(small, (0, 0), uniform(rng, 0.3, 1.0))
        small = small + rng.normal(0.0, uniform(rng, 0.0, 0.08), small.shape).astype(np.float32)
        level = uniform(rng, 0.35, 0.65)
    return drop_specks(small > level, max(3.0, 0.005 * small.shape[0] ** 2))


def motion_kernel(length_px: float, angle_rad: float) -> np.ndarray:
    """A straight motion-blur kernel: a segment of ``length_px`` at ``angle_rad``, sum 1.

    Returns:
        (k, k) float32, k odd; a 1-pixel kernel for lengths under one pixel.
    """
    if length_px < 1.0:
        return np.ones((1, 1), np.float32)
    half = float(length_px) / 2
    k = 2 * int(math.ceil(half)) + 1
    ts = np.linspace(-half, half, max(2, int(math.ceil(4 * length_px)) + 1))
    xs = k // 2 + ts * math.cos(angle_rad)
    ys = k // 2 - ts * math.sin(angle_rad)
    kernel = np.zeros((k, k), np.float32)
    x0, y0 = np.floor(xs).astype(int), np.floor(ys).astype(int)
    fx, fy = (xs - x0).astype(np.float32), (ys - y0).astype(np.float32)
    for dx, dy, wt in ((0, 0, (1 - fx) * (1 - fy)), (1, 0, fx * (1 - fy)), (0, 1, (1 - fx) * fy), (1, 1, fx * fy)):
        xi, yi = np.clip(x0 + dx, 0, k - 1), np.clip(y0 + dy, 0, k - 1)
        np.add.at(kernel, (yi, xi), wt)
    return kernel / kernel.sum()


def disc_kernel(radius_px: float) -> np.ndarray:
    """A defocus kernel: a disc of ``radius_px``, area-sampled (4 x 4 per pixel), sum 1."""
    r = max(0.5, float(radius_px))
    k = 2 * int(math.ceil(r)) + 1
    sub = (np.arange(4 * k, dtype=np.float32) + 0.5) / 4 - k / 2
    inside = (sub[None, :] ** 2 + sub[:, None] ** 2 <= r * r).astype(np.float32)
    kernel = inside.reshape(k, 4, k, 4).mean(axis=(1, 3))
    return kernel / kernel.sum()


def photo_degrade(small: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """What a handheld photo and its rectification do to a symbol's ink coverage.

    In the order a camera applies them: uneven light (a gain ramp across the symbol and the
    board's level shifted with it, plus a smooth low-frequency field that breaks thin
    strokes where it dips), motion blur (a segment of 4 to 30 % of the canvas side in any
    direction) or defocus (a disc of radius 1.5 to 6 %) or a slight softness, sensor noise, JPEG
    compression at quality 25 to 90, and a second resampling by 0.7 to 1.5 (the
    rectification). Blur sizes are relative to the canvas, as a photo's 3 to 15 pixels
    are to symbols 20 to 75 pixels tall.

    Args:
        small: (s, s) float32 ink coverage in [0, 1].
        rng: Source of every choice.

    Returns:
        The degraded soft image (float32, about [0, 1], possibly resized) and the level to
        threshold it at.
    """
    side = small.shape[0]
    ys, xs = np.mgrid[0:side, 0:side].astype(np.float32) / max(1, side - 1) - 0.5
    a = uniform(rng, 0.0, 2 * math.pi)
    ramp = xs * math.cos(a) + ys * math.sin(a)
    gain = 1.0 + uniform(rng, 0.0, 0.3) * ramp
    # Relative to the band's median board colour, a darker or lighter patch of board moves
    # towards or away from the ink (which way depends on dark-on-light or light-on-dark).
    soft = small * gain + uniform(rng, -0.6, 0.6) * (gain - 1.0)
    if rng.random() < 0.5:
        cells = int(rng.integers(2, 6))
        field = rng.normal(0.0, 1.0, (cells, cells)).astype(np.float32)
        soft = soft + uniform(rng, 0.0, 0.12) * cv2.resize(field, (side, side), interpolation=cv2.INTER_CUBIC)
    kind = rng.random()
    if kind < 0.45:
        kernel = motion_kernel(max(1.0, uniform(rng, 0.04, 0.3) * side), uniform(rng, 0.0, math.pi))
    elif kind < 0.8:
        kernel = disc_kernel(uniform(rng, 0.015, 0.06) * side)
    else:
        kernel = None
    if kernel is not None:
        soft = cv2.filter2D(soft, -1, kernel, borderType=cv2.BORDER_CONSTANT)
    soft = cv2.GaussianBlur(soft, (0, 0), uniform(rng, 0.3, 0.8))
    soft = soft + rng.normal(0.0, uniform(rng, 0.0, 0.08), soft.shape).astype(np.float32)
    if rng.random() < 0.6:
        contrast, base = uniform(rng, 60.0, 200.0), uniform(rng, 20.0, 50.0)
        grey = np.clip(np.rint(base + soft * contrast), 0, 255).astype(np.uint8)
        ok, data = cv2.imencode(".jpg", grey, [cv2.IMWRITE_JPEG_QUALITY, int(rng.integers(25, 90))])
        assert ok
        soft = (cv2.imdecode(data, cv2.IMREAD_GRAYSCALE).astype(np.float32) - base) / contrast
    out = max(8, int(round(side * math.exp(uniform(rng, math.log(0.7), math.log(1.5))))))
    soft = cv2.resize(soft, (out, out), interpolation=cv2.INTER_LINEAR)
    return soft, uniform(rng, 0.32, 0.68)


def drop_specks(mask: np.ndarray, min_area: float) -> np.ndarray:
    """``mask`` without its 8-connected components smaller than ``min_area`` pixels (what a
    row's blob finder drops before the classifier sees a shape)."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    keep = np.zeros(count, bool)
    keep[1:] = stats[1:, cv2.CC_STAT_AREA] >= min_area
    return keep[labels]
