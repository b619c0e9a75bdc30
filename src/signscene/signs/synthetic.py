"""Synthetic views of a sign board with known geometry, for tests and benchmarks.

:func:`paint_board` is the inverse of :func:`signscene.signs.rectify.rectify_view`: it draws
a board texture (the reader's head-on view, row 0 the top edge, column 0 the reader's left
edge) into a camera frame with a pinhole projection. :func:`camera_viewing` places a camera
in front of a board at a given angle and distance; :func:`degrade` adds blur and noise.

Example:
    >>> from signscene.types import Intrinsics
    >>> k = Intrinsics(fx=300.0, fy=300.0, cx=159.5, cy=119.5, width=320, height=240)
    >>> camera = camera_viewing(np.eye(4), angle_deg=45.0, distance_m=3.0)
    >>> texture = np.full((40, 80, 3), 200, np.uint8)
    >>> frame = paint_board(np.zeros((240, 320, 3), np.uint8), texture, k, camera, np.eye(4), (1.0, 0.5))
    >>> bool(frame[120, 160].max() == 200)
    True
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from signscene.errors import DataError
from signscene.geometry import se3
from signscene.signs.rectify import frame_px_per_output_px, project_board
from signscene.types import Intrinsics

__all__ = ["camera_viewing", "degrade", "paint_board", "warp_texture"]


def camera_viewing(
    world_from_sign: np.ndarray,
    *,
    angle_deg: float,
    distance_m: float,
    height_offset_m: float = 0.0,
) -> np.ndarray:
    """An upright OpenCV camera looking at the board's centre from in front of it.

    Args:
        world_from_sign: (4, 4) board pose (+x into the face, +z up).
        angle_deg: Rotation of the viewpoint about the board's vertical axis, away from
            head-on; positive moves the camera to the reader's left (sign +y).
        distance_m: Camera-to-centre distance.
        height_offset_m: Camera height above the board centre (negative: below).

    Returns:
        (4, 4) ``world_from_camera``.
    """
    a = math.radians(angle_deg)
    horizontal = math.sqrt(max(distance_m**2 - height_offset_m**2, 1e-12))
    position_sign = np.array([-horizontal * math.cos(a), horizontal * math.sin(a), height_offset_m])
    forward = -position_sign / np.linalg.norm(position_sign)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    sign_from_camera = se3(np.stack([right, down, forward], axis=1), position_sign)
    return np.asarray(world_from_sign, dtype=np.float64) @ sign_from_camera


def warp_texture(texture: np.ndarray, frame_from_texture: np.ndarray, density: float, size: tuple[int, int]) -> np.ndarray:
    """Warp a texture into a frame through a homography, without aliasing.

    Args:
        texture: (th, tw, C) image.
        frame_from_texture: 3x3 homography, texture pixels to frame pixels.
        density: Texture pixels per frame pixel (at its least over the board); above 2 the
            texture is first shrunk to about 2x the frame's sampling, so the warp averages.
        size: (width, height) of the frame.

    Returns:
        (height, width, C) the warped texture (edges replicated outside the board).
    """
    th, tw = texture.shape[:2]
    if density > 2.0:
        factor = 2.0 / density
        small = (max(2, round(tw * factor)), max(2, round(th * factor)))
        texture = cv2.resize(texture, small, interpolation=cv2.INTER_AREA)
        fx, fy = small[0] / tw, small[1] / th
        # Pixel centres are at integers: x' = (x + 0.5) * f - 0.5.
        small_from_texture = np.array([[fx, 0.0, 0.5 * fx - 0.5], [0.0, fy, 0.5 * fy - 0.5], [0.0, 0.0, 1.0]])
        frame_from_texture = frame_from_texture @ np.linalg.inv(small_from_texture)
    return cv2.warpPerspective(texture, frame_from_texture, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def paint_board(
    frame_rgb: np.ndarray,
    texture: np.ndarray,
    intrinsics: Intrinsics,
    world_from_camera: np.ndarray,
    world_from_sign: np.ndarray,
    size_m: tuple[float, float],
) -> np.ndarray:
    """Draw a board texture into a frame (anti-aliased), returning a new frame.

    Args:
        frame_rgb: (H, W, 3) uint8 background, the size of ``intrinsics``.
        texture: (h, w, 3) uint8 board face covering exactly ``size_m``.
        intrinsics: The frame's intrinsics.
        world_from_camera: (4, 4) OpenCV camera pose.
        world_from_sign: (4, 4) board pose.
        size_m: Board (width, height), metres.

    Raises:
        DataError: The board is behind the camera.
    """
    uv, in_front = project_board(intrinsics, world_from_camera, world_from_sign, size_m)
    if not in_front:
        raise DataError("the board is behind the camera")
    th, tw = texture.shape[:2]
    corners = np.array([[-0.5, -0.5], [tw - 0.5, -0.5], [tw - 0.5, th - 0.5], [-0.5, th - 0.5]], np.float32)
    frame_from_texture = cv2.getPerspectiveTransform(corners, uv.astype(np.float32)).astype(np.float64)
    density = frame_px_per_output_px(np.linalg.inv(frame_from_texture), corners.astype(np.float64))
    h, w = frame_rgb.shape[:2]
    warped = warp_texture(texture, frame_from_texture, density, (w, h))
    big = 4
    coverage = np.zeros((h * big, w * big), np.uint8)
    polygon = np.round((uv + 0.5) * big - 0.5).astype(np.int32)
    cv2.fillPoly(coverage, [polygon], 255)
    alpha = cv2.resize(coverage, (w, h), interpolation=cv2.INTER_AREA).astype(np.float32)[..., None] / 255.0
    out = frame_rgb.astype(np.float32) * (1.0 - alpha) + warped.astype(np.float32) * alpha
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def degrade(rgb: np.ndarray, rng: np.random.Generator, *, blur_px: float = 0.0, noise: float = 0.0) -> np.ndarray:
    """Gaussian blur (sigma ``blur_px``) then Gaussian noise (sigma ``noise`` grey levels)."""
    out = rgb.astype(np.float32)
    if blur_px > 0:
        out = cv2.GaussianBlur(out, (0, 0), blur_px)
    if noise > 0:
        out += rng.normal(0.0, noise, out.shape).astype(np.float32)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)
