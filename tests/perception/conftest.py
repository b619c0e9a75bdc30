"""Synthetic scenes with exact ground truth for the perception backends."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np
import pytest
from PIL import Image, ImageDraw, ImageFont

from signscene.geometry import se3
from signscene.types import Frame, Intrinsics

FONT_PATH = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"

# Camera looking along world +x, level: camera x right = world -y, y down = world -z, z forward = world +x.
WORLD_FROM_LEVEL_CAMERA = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def rotation_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rotation_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class FloorScene:
    """A camera over a flat floor (z = 0) with a wall at x = ``wall_x``.

    ``path`` is the floor strip |y| <= path_half_width (grey), ``grass`` the rest of the
    floor (green), ``wall`` the wall; all (H, W) bool at the RGB resolution.
    """

    frame: Frame
    floor: np.ndarray
    path: np.ndarray
    grass: np.ndarray
    wall: np.ndarray


def make_floor_scene(
    *,
    width: int = 640,
    height: int = 480,
    depth_size: tuple[int, int] | None = (256, 192),
    camera_height: float = 1.5,
    pitch_deg: float = 20.0,
    roll_deg: float = 0.0,
    wall_x: float = 8.0,
    path_half_width: float = 1.0,
    path_center_y: float = 0.0,
    wall_rgb: tuple[int, int, int] = (200, 190, 170),
    seed: int = 0,
) -> FloorScene:
    k = Intrinsics(fx=500.0 * width / 640, fy=500.0 * width / 640, cx=(width - 1) / 2, cy=(height - 1) / 2,
                   width=width, height=height)
    rotation = WORLD_FROM_LEVEL_CAMERA @ rotation_x(-np.deg2rad(pitch_deg)) @ rotation_z(np.deg2rad(roll_deg))
    pose = se3(rotation, [0.0, 0.0, camera_height])

    def cast(kk: Intrinsics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        v, u = np.mgrid[0 : kk.height, 0 : kk.width].astype(np.float64)
        rays = np.stack([(u - kk.cx) / kk.fx, (v - kk.cy) / kk.fy, np.ones_like(u)], axis=-1)
        dirs = rays @ rotation.T  # world displacement per metre of camera depth
        with np.errstate(divide="ignore"):
            t_floor = np.where(dirs[..., 2] < -1e-9, -camera_height / np.minimum(dirs[..., 2], -1e-9), np.inf)
            t_wall = np.where(dirs[..., 0] > 1e-9, wall_x / np.maximum(dirs[..., 0], 1e-9), np.inf)
        t = np.minimum(t_floor, t_wall)
        hit = pose[:3, 3] + dirs * np.where(np.isfinite(t), t, 0.0)[..., None]
        return t, t_floor <= t_wall, hit

    t, floor, hit = cast(k)
    path = floor & (np.abs(hit[..., 1] - path_center_y) <= path_half_width)
    grass = floor & ~path
    wall = ~floor & np.isfinite(t)
    rng = np.random.default_rng(seed)
    rgb = np.empty((height, width, 3), np.float64)
    rgb[:] = wall_rgb
    rgb[grass] = (70, 140, 50)
    rgb[path] = (128, 128, 128)
    rgb += rng.normal(0.0, 8.0, size=rgb.shape)
    rgb = np.clip(rgb, 0, 255).astype(np.uint8)
    depth = confidence = None
    if depth_size is not None:
        td, _, _ = cast(k.scaled(*depth_size))
        depth = np.where(np.isfinite(td) & (td < 20.0), td, 0.0).astype(np.float32)
        confidence = np.where(depth > 0, 2, 0).astype(np.uint8)
    frame = Frame(index=3, timestamp=0.0, rgb=rgb, intrinsics=k, world_from_camera=pose, depth=depth,
                  confidence=confidence)
    return FloorScene(frame=frame, floor=floor, path=path, grass=grass, wall=wall)


@pytest.fixture
def floor_scene() -> Callable[..., FloorScene]:
    """Factory: ``floor_scene(**options)`` builds a :class:`FloorScene`."""
    return make_floor_scene


def textured_background(rng: np.random.Generator, height: int, width: int) -> np.ndarray:
    """Blotchy, noisy colour texture (a cluttered wall)."""
    import cv2

    blobs = rng.integers(60, 200, size=(height // 8, width // 8, 3)).astype(np.uint8)
    bg = cv2.resize(blobs, (width, height), interpolation=cv2.INTER_CUBIC).astype(np.int32)
    return np.clip(bg + rng.integers(-20, 20, size=(height, width, 3)), 0, 255).astype(np.uint8)


Board = tuple[tuple[int, int, int, int], tuple[int, int, int], tuple[str, ...]]


def draw_boards(boards: list[Board], *, seed: int = 0, size: tuple[int, int] = (640, 480),
                font_px: int = 18) -> tuple[Frame, list[tuple[float, float, float, float]]]:
    """Boards (inclusive pixel rectangle, RGB fill, text lines) drawn on a textured background.

    Returns the frame and each board's box in the xyxy convention (pixel i covers [i, i+1)).
    At fx = 500 px a 0.9 m x 0.35 m board with 0.1 m letters 3 m away spans about 150 x 60 px
    with 17 px letters, which is the scale used here.
    """
    width, height = size
    rng = np.random.default_rng(seed)
    im = Image.fromarray(textured_background(rng, height, width))
    draw = ImageDraw.Draw(im)
    font = ImageFont.truetype(str(FONT_PATH), font_px)
    for (x0, y0, x1, y1), colour, lines in boards:
        draw.rectangle((x0, y0, x1, y1), fill=colour)
        ink = (20, 20, 20) if sum(colour) > 450 else (255, 255, 255)
        step = (y1 - y0) / (len(lines) + 1)
        for i, line in enumerate(lines):
            tw = draw.textlength(line, font=font)
            draw.text(((x0 + x1) / 2 - tw / 2, y0 + step * (i + 1) - 0.6 * font_px), line, font=font, fill=ink)
    rgb = np.asarray(im, dtype=np.uint8).copy()
    k = Intrinsics(fx=500.0, fy=500.0, cx=(width - 1) / 2, cy=(height - 1) / 2, width=width, height=height)
    frame = Frame(index=0, timestamp=0.0, rgb=rgb, intrinsics=k, world_from_camera=np.eye(4))
    return frame, [(float(b[0][0]), float(b[0][1]), float(b[0][2] + 1), float(b[0][3] + 1)) for b in boards]


@pytest.fixture
def board_image() -> Callable[..., tuple[Frame, list[tuple[float, float, float, float]]]]:
    """Factory: ``board_image(boards, seed=..., size=...)`` (see :func:`draw_boards`)."""
    return draw_boards


def image_frame(rgb: np.ndarray, *, depth: np.ndarray | None = None) -> Frame:
    """A frame around an arbitrary image (identity pose, 500 px focal length)."""
    h, w = rgb.shape[:2]
    k = Intrinsics(fx=500.0, fy=500.0, cx=(w - 1) / 2, cy=(h - 1) / 2, width=w, height=h)
    return Frame(index=0, timestamp=0.0, rgb=rgb, intrinsics=k, world_from_camera=np.eye(4), depth=depth)


@pytest.fixture
def make_image_frame() -> Callable[..., Frame]:
    """Factory: ``make_image_frame(rgb, depth=None)``."""
    return image_frame
