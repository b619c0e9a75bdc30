"""Whole photos of one sign board in a cluttered scene, with the board's true outline.

:func:`random_photo` paints a procedural background (a wall gradient, a floor, doors and
panels, a tiled or noisy texture, posters with text in other colours and a picture poster),
warps a :class:`~signscene.sim.boards.PaintedBoard` into it by a homography seen up to
30 degrees off-axis (yaw, and some pitch and roll), covering 10 to 50 percent of the frame,
then degrades the frame as a handheld camera would: uneven light (a brightness gradient and
a vignette, a colour cast), motion or defocus blur, sensor noise and JPEG compression.
Benchmarks and tests measure finding, rectifying and reading boards on these photos
(:func:`signscene.signs.photo.parse_sign_image`).

Pixel convention: pixel centres at integer coordinates; :attr:`SignPhoto.board_quad` holds
the board's outer corners (the edges of its texture, texture coordinates ``(-0.5, -0.5)``
to ``(w - 0.5, h - 0.5)``) in photo pixels.

Example:
    >>> from signscene.sim.boards import random_board
    >>> rng = np.random.default_rng(0)
    >>> photo = random_photo(rng, random_board(rng))
    >>> photo.image.shape, photo.board_quad.shape
    ((720, 960, 3), (4, 2))
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from signscene.errors import ConfigError, DataError
from signscene.signs.synthetic import warp_texture
from signscene.sim.boards import PaintedBoard

__all__ = ["SignPhoto", "random_photo"]

_MAX_YAW_DEG, _MAX_PITCH_DEG, _MAX_ROLL_DEG = 30.0, 12.0, 3.0
_HFOV_DEG = 62.0
_SUPERSAMPLE = 4
_FONTS = ("DejaVuSans.ttf", "DejaVuSans-Bold.ttf", "DejaVuSerif.ttf", "DejaVuSansMono.ttf")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SignPhoto:
    """A photo and where its board is.

    Attributes:
        image: (H, W, 3) uint8 RGB photo.
        board_quad: (4, 2) float64 board corners in photo pixels (top-left, top-right,
            bottom-right, bottom-left, as the reader sees the board), or None for a photo
            without a board.
        face_quad: (4, 2) float64 corners of the board's face inside its mounting frame (the
            same as ``board_quad`` for a board without one), or None.
        photo_from_board: (3, 3) homography from board texture pixels to photo pixels, or None.
        yaw_deg: Rotation of the board about its vertical axis away from head-on.
        pitch_deg: Rotation about its horizontal axis.
    """

    image: np.ndarray
    board_quad: np.ndarray | None
    face_quad: np.ndarray | None
    photo_from_board: np.ndarray | None
    yaw_deg: float = 0.0
    pitch_deg: float = 0.0


@functools.lru_cache(maxsize=64)
def _font(name: str, size_px: int) -> ImageFont.FreeTypeFont:
    import matplotlib

    path = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / name
    if not path.is_file():
        raise DataError("matplotlib's bundled font is missing; reinstall matplotlib", path=path)
    return ImageFont.truetype(str(path), size=size_px)


def _colour(rng: np.random.Generator, lo: int = 0, hi: int = 256) -> tuple[int, int, int]:
    r, g, b = (int(v) for v in rng.integers(lo, hi, 3))
    return (r, g, b)


def _word(rng: np.random.Generator) -> str:
    letters = "ABCDEFGHIJKLMNOPRSTUWY" if rng.random() < 0.5 else "abcdefghiklmnoprstuvwy"
    return "".join(letters[int(i)] for i in rng.integers(0, len(letters), int(rng.integers(2, 9))))


def _texture(rng: np.random.Generator, shape: tuple[int, int], amplitude: float) -> np.ndarray:
    """(h, w) float32 zero-mean texture: low-frequency noise, tiles or stripes."""
    h, w = shape
    kind = int(rng.integers(3))
    if kind == 0:
        cells = rng.normal(0.0, 1.0, (int(rng.integers(4, 40)), int(rng.integers(4, 40)))).astype(np.float32)
        out = cv2.resize(cells, (w, h), interpolation=cv2.INTER_CUBIC)
        out += rng.normal(0.0, 0.3, (h, w)).astype(np.float32)
    elif kind == 1:
        step = int(rng.integers(24, 90))
        out = np.zeros((h, w), np.float32)
        out[:: step, :] = -3.0
        out[:, :: step] = -3.0
        out = cv2.GaussianBlur(out, (0, 0), 0.8)
    else:
        period = float(rng.uniform(6, 40))
        ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
        angle = float(rng.uniform(0, math.pi))
        out = np.sin((xs * math.cos(angle) + ys * math.sin(angle)) * 2 * math.pi / period)
    return (out * amplitude).astype(np.float32)


def _poster(rng: np.random.Generator, size: tuple[int, int]) -> Image.Image:
    """A non-sign poster: a page with words in other colours, sometimes a picture."""
    w, h = size
    page = Image.new("RGB", (w, h), _colour(rng, 120, 256) if rng.random() < 0.6 else _colour(rng))
    draw = ImageDraw.Draw(page)
    if rng.random() < 0.6:
        for _ in range(int(rng.integers(2, 7))):
            cx, cy, rad = rng.uniform(0, w), rng.uniform(0, h), rng.uniform(0.05, 0.3) * min(w, h)
            box = (cx - rad, cy - rad, cx + rad, cy + rad)
            if rng.random() < 0.5:
                draw.ellipse(box, fill=_colour(rng))
            else:
                draw.rectangle(box, fill=_colour(rng))
    y = float(rng.uniform(0.03, 0.15)) * h
    while y < h * 0.9:
        px = int(rng.integers(10, 40))
        font = _font(_FONTS[int(rng.integers(len(_FONTS)))], px)
        text = " ".join(_word(rng) for _ in range(int(rng.integers(1, 5))))
        draw.text((float(rng.uniform(0.03, 0.2)) * w, y), text, font=font, fill=_colour(rng))
        y += px * float(rng.uniform(1.2, 2.5))
    return page


def _background(rng: np.random.Generator, size: tuple[int, int]) -> np.ndarray:
    """(H, W, 3) uint8 procedural indoor clutter."""
    w, h = size
    top, bottom = np.array(_colour(rng, 40, 240), np.float32), np.array(_colour(rng, 40, 240), np.float32)
    t = np.linspace(0.0, 1.0, h, dtype=np.float32)[:, None, None]
    img = np.broadcast_to(top * (1 - t) + bottom * t, (h, w, 3)).copy()
    img += _texture(rng, (h, w), float(rng.uniform(2, 14)))[..., None]
    if rng.random() < 0.7:  # a floor
        horizon = int(h * rng.uniform(0.65, 0.9))
        img[horizon:] = np.array(_colour(rng, 30, 200), np.float32) + _texture(rng, (h - horizon, w), 8.0)[..., None]
    canvas = Image.fromarray(np.clip(img, 0, 255).astype(np.uint8))
    draw = ImageDraw.Draw(canvas)
    for _ in range(int(rng.integers(3, 12))):  # doors, windows, panels, ducts
        x0, y0 = rng.uniform(-0.1, 1.0) * w, rng.uniform(-0.1, 1.0) * h
        x1, y1 = x0 + rng.uniform(0.03, 0.4) * w, y0 + rng.uniform(0.03, 0.6) * h
        outline = _colour(rng) if rng.random() < 0.4 else None
        draw.rectangle((x0, y0, x1, y1), fill=_colour(rng, 20, 250), outline=outline,
                       width=int(rng.integers(1, 6)))
    for _ in range(int(rng.integers(1, 4))):  # posters with text
        pw, ph = int(rng.uniform(0.1, 0.3) * w), int(rng.uniform(0.15, 0.45) * h)
        poster = _poster(rng, (pw, ph))
        canvas.paste(poster, (int(rng.uniform(-0.05, 0.95) * w), int(rng.uniform(-0.05, 0.9) * h)))
    return np.asarray(canvas, np.uint8).copy()


def _rotation(yaw: float, pitch: float, roll: float) -> np.ndarray:
    cy, sy, cp, sp, cr, sr = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch), math.cos(roll), math.sin(roll)
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    rz = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    return rz @ rx @ ry


def _board_homography(rng: np.random.Generator, board_wh: tuple[int, int], size: tuple[int, int],
                      yaw: float, pitch: float, roll: float) -> np.ndarray:
    """photo_from_board: the board seen rotated, scaled to a realistic share of the frame."""
    bw, bh = board_wh
    w, h = size
    f = (w / 2) / math.tan(math.radians(_HFOV_DEG) / 2)
    rot = _rotation(yaw, pitch, roll)
    # Board plane: texture (u, v) -> 3D (u - cx, v - cy, 0) rotated, at depth f * max side.
    depth = f * max(bw, bh) / min(w, h) * 1.5
    centre = np.array([(bw - 1) / 2, (bh - 1) / 2])
    k = np.array([[f, 0, 0], [0, f, 0], [0, 0, 1.0]])
    plane = np.array([[1, 0, -centre[0]], [0, 1, -centre[1]], [0, 0, 0.0]])
    plane = rot @ plane + np.array([[0, 0, 0], [0, 0, 0], [0, 0, depth]])
    projected = k @ plane
    corners = np.array([[-0.5, -0.5, 1], [bw - 0.5, -0.5, 1], [bw - 0.5, bh - 0.5, 1], [-0.5, bh - 0.5, 1]]).T
    uv = projected @ corners
    uv = (uv[:2] / uv[2]).T
    span = uv.max(axis=0) - uv.min(axis=0)
    share = float(rng.uniform(0.1, 0.5))  # of the frame's area
    scale = math.sqrt(share * w * h / (span[0] * span[1]))
    scale = min(scale, 0.92 * w / span[0], 0.92 * h / span[1])
    span_px = span * scale
    low = uv.min(axis=0) * scale
    x0 = rng.uniform(0.03 * w, max(0.03 * w, 0.97 * w - span_px[0]))
    y0 = rng.uniform(0.03 * h, max(0.03 * h, 0.97 * h - span_px[1]))
    place = np.array([[scale, 0, x0 - low[0]], [0, scale, y0 - low[1]], [0, 0, 1.0]])
    out = place @ projected
    return out / out[2, 2]


def _warp_in(frame: np.ndarray, texture: np.ndarray, photo_from_board: np.ndarray, quad: np.ndarray) -> np.ndarray:
    """Draw the texture through the homography, anti-aliased (inverse of rectification)."""
    th, tw = texture.shape[:2]
    h, w = frame.shape[:2]
    # Texture pixels per photo pixel along the board's edges: shrink to about 2x first.
    density = max(tw / max(1e-6, np.linalg.norm(quad[1] - quad[0])),
                  tw / max(1e-6, np.linalg.norm(quad[2] - quad[3])),
                  th / max(1e-6, np.linalg.norm(quad[3] - quad[0])),
                  th / max(1e-6, np.linalg.norm(quad[2] - quad[1])))
    warped = warp_texture(texture, photo_from_board, density, (w, h))
    coverage = np.zeros((h * _SUPERSAMPLE, w * _SUPERSAMPLE), np.uint8)
    polygon = np.round((quad + 0.5) * _SUPERSAMPLE - 0.5).astype(np.int32)
    cv2.fillPoly(coverage, [polygon], 255)
    alpha = cv2.resize(coverage, (w, h), interpolation=cv2.INTER_AREA).astype(np.float32)[..., None] / 255.0
    return frame.astype(np.float32) * (1.0 - alpha) + warped.astype(np.float32) * alpha


def _framed(rng: np.random.Generator, board: np.ndarray) -> tuple[np.ndarray, int]:
    """The board, sometimes with a thin mounting frame of another colour around its edge,
    and the frame's width in texture pixels (0: none)."""
    if rng.random() < 0.5:
        return board, 0
    out = board.copy()
    t = max(1, round(min(board.shape[:2]) * float(rng.uniform(0.005, 0.02))))
    c = np.array(_colour(rng, 60, 220), np.uint8)
    out[:t], out[-t:], out[:, :t], out[:, -t:] = c, c, c, c
    return out, t


def _light(rng: np.random.Generator, img: np.ndarray) -> np.ndarray:
    """Uneven light: a brightness gradient, a vignette and a colour cast."""
    h, w = img.shape[:2]
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    angle = float(rng.uniform(0, 2 * math.pi))
    ramp = ((xs / w - 0.5) * math.cos(angle) + (ys / h - 0.5) * math.sin(angle))
    gain = float(rng.uniform(0.75, 1.1)) + float(rng.uniform(0.0, 0.6)) * ramp
    r2 = ((xs - w / 2) / (w / 2)) ** 2 + ((ys - h / 2) / (h / 2)) ** 2
    gain *= 1.0 - float(rng.uniform(0.0, 0.3)) * r2 / 2
    cast = rng.uniform(0.9, 1.1, 3).astype(np.float32)
    return img * np.clip(gain, 0.25, 1.4)[..., None] * cast


def _blur(rng: np.random.Generator, img: np.ndarray) -> np.ndarray:
    """Motion blur (a short line kernel) or defocus (a small disc), sometimes neither."""
    kind = rng.random()
    if kind < 0.45:
        length = float(rng.uniform(1.5, 5.0))
        angle = float(rng.uniform(0, math.pi))
        n = int(math.ceil(length)) | 1
        kernel = np.zeros((n * 4 + 1, n * 4 + 1), np.float32)
        c = n * 2
        dx, dy = math.cos(angle) * length * 2, math.sin(angle) * length * 2
        cv2.line(kernel, (round(c - dx), round(c - dy)), (round(c + dx), round(c + dy)), 1.0, 1, cv2.LINE_AA)
        kernel = cv2.resize(kernel, (2 * n + 1, 2 * n + 1), interpolation=cv2.INTER_AREA)
        return cv2.filter2D(img, -1, kernel / kernel.sum())
    if kind < 0.85:
        radius = float(rng.uniform(0.6, 1.8))
        n = int(math.ceil(radius)) * 2 + 1
        kernel = np.zeros((n * 4, n * 4), np.float32)
        cv2.circle(kernel, (n * 2, n * 2), round(radius * 4), 1.0, -1, cv2.LINE_AA)
        kernel = cv2.resize(kernel, (n, n), interpolation=cv2.INTER_AREA)
        return cv2.filter2D(img, -1, kernel / kernel.sum())
    return cv2.GaussianBlur(img, (0, 0), 0.5)


def _jpeg(rng: np.random.Generator, rgb: np.ndarray) -> np.ndarray:
    quality = int(rng.integers(40, 90))
    ok, data = cv2.imencode(".jpg", rgb[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, quality])
    assert ok
    return cv2.imdecode(data, cv2.IMREAD_COLOR)[..., ::-1].copy()


def random_photo(rng: np.random.Generator, board: PaintedBoard | None, size: tuple[int, int] = (960, 720)) -> SignPhoto:
    """A photo of ``board`` in a cluttered scene (or of the scene alone when ``board`` is None).

    Args:
        rng: The only source of randomness; the same state gives the same photo.
        board: The board to show, or None for a photo without one.
        size: Photo (width, height) in pixels, each at least 64.

    Returns:
        The photo and the board's true outline.

    Raises:
        ConfigError: ``size`` is too small.
    """
    w, h = (int(v) for v in size)
    if w < 64 or h < 64:
        raise ConfigError(f"a photo must be at least 64x64 pixels, got {w}x{h}")
    frame = _background(rng, (w, h)).astype(np.float32)
    quad = face = homography = None
    yaw = pitch = 0.0
    if board is not None:
        texture, frame_px = _framed(rng, board.image)
        th, tw = texture.shape[:2]
        yaw = float(rng.uniform(-_MAX_YAW_DEG, _MAX_YAW_DEG))
        pitch = float(rng.uniform(-_MAX_PITCH_DEG, _MAX_PITCH_DEG))
        roll = float(rng.uniform(-_MAX_ROLL_DEG, _MAX_ROLL_DEG))
        homography = _board_homography(rng, (tw, th), (w, h), math.radians(yaw), math.radians(pitch), math.radians(roll))
        corners = np.array([[-0.5, -0.5], [tw - 0.5, -0.5], [tw - 0.5, th - 0.5], [-0.5, th - 0.5]])
        quad = cv2.perspectiveTransform(corners[None], homography)[0]
        inset = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * frame_px
        face = cv2.perspectiveTransform((corners + inset)[None], homography)[0]
        frame = _warp_in(frame, texture, homography, quad)
    frame = _light(rng, frame)
    frame = _blur(rng, frame)
    sigma = float(rng.uniform(1.5, 5.0))
    frame = frame + rng.normal(0.0, 1.0, frame.shape).astype(np.float32) * (sigma + 0.02 * np.sqrt(np.maximum(frame, 0)) * sigma)
    rgb = _jpeg(rng, np.clip(np.rint(frame), 0, 255).astype(np.uint8))
    return SignPhoto(image=rgb, board_quad=quad, face_quad=face, photo_from_board=homography, yaw_deg=yaw,
                     pitch_deg=pitch)
