"""Recordings held on the side: the image's up direction from gravity, and turning frames upright.

A phone held in portrait records its frames in the sensor's landscape orientation, so the
world appears turned by 90 degrees in them: text runs vertically and the floor is at one side.
The poses say which way is up: world up (+z) seen from the camera. :func:`upright_turns`
finds the quarter turns that bring it to the top of the image, and the ``turn_*`` functions
turn a frame's pixels, intrinsics, pose and image points together, so that the turned frame
is the view of an upright camera at the same place (OpenCV axes, x right, y down, z forward).

One counter-clockwise quarter turn (``numpy.rot90(image, 1)``) of a ``W`` x ``H`` image maps
pixel ``(u, v)`` to ``(v, W - 1 - u)`` in a ``H`` x ``W`` image; camera axes become
``x' = y, y' = -x, z' = z``.
"""

from __future__ import annotations

import numpy as np

from signscene.types import Intrinsics

__all__ = ["upright_turns", "turn_image", "turn_intrinsics", "turn_pose", "turn_point"]

# turned_from_camera of one counter-clockwise quarter turn of the image.
_TURNED_FROM_CAMERA = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def upright_turns(world_from_camera: np.ndarray, *, min_tilt: float = 0.3) -> int:
    """Counter-clockwise quarter turns (0..3) that put world up (+z) at the top of the images.

    Args:
        world_from_camera: (N, 4, 4) float64 poses, OpenCV camera axes, z-up world.
        min_tilt: the mean image-plane length of world up (0..1) below which the camera looks
            too far up or down to tell; the frames are then left as they are (0).

    Returns:
        ``k`` for ``numpy.rot90(image, k)``: 1 or 3 for a recording held on its side, 0 for
        upright ones. Upside-down frames are not turned (0): poses read with the wrong camera
        convention look the same, and the gravity check of the reader reports those.

    >>> from signscene.geometry import se3
    >>> level = se3(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]), [0, 0, 1.5])
    >>> upright_turns(level[None]), upright_turns((level @ turn_pose(np.eye(4), 3))[None])
    (0, 1)
    """
    up = np.asarray(world_from_camera)[:, 2, :2]  # world +z in camera coordinates, image-plane part
    mean = up.mean(axis=0)
    if float(np.linalg.norm(mean)) < min_tilt:
        return 0
    best, best_y = 0, -mean[1]
    x, y = float(mean[0]), float(mean[1])
    for k in range(1, 4):
        x, y = y, -x
        if -y > best_y + 1e-9:
            best, best_y = k, -y
    return 0 if best == 2 else best


def turn_image(image: np.ndarray, turns: int) -> np.ndarray:
    """``image`` (H, W, ...) turned counter-clockwise ``turns`` quarter turns (a contiguous copy)."""
    return np.ascontiguousarray(np.rot90(image, turns % 4))


def turn_intrinsics(k: Intrinsics, turns: int) -> Intrinsics:
    """Intrinsics of the turned image (pixel centres at integers).

    >>> k = Intrinsics(fx=500.0, fy=510.0, cx=300.0, cy=200.0, width=640, height=480)
    >>> turned = turn_intrinsics(k, 1)
    >>> (turned.fx, turned.fy, turned.cx, turned.cy, turned.width, turned.height)
    (510.0, 500.0, 200.0, 339.0, 480, 640)
    """
    for _ in range(turns % 4):
        k = Intrinsics(fx=k.fy, fy=k.fx, cx=k.cy, cy=k.width - 1 - k.cx, width=k.height, height=k.width)
    return k


def turn_pose(world_from_camera: np.ndarray, turns: int) -> np.ndarray:
    """``world_from_turned``: (..., 4, 4) poses of the camera whose image is turned ``turns`` times."""
    camera_from_turned = np.eye(4)
    camera_from_turned[:3, :3] = np.linalg.matrix_power(_TURNED_FROM_CAMERA, turns % 4).T
    return np.asarray(world_from_camera) @ camera_from_turned


def turn_point(point_uv: tuple[float, float], width: int, height: int, turns: int) -> tuple[float, float]:
    """Pixel ``(u, v)`` of a ``width`` x ``height`` image, in the image turned ``turns`` times.

    >>> turn_point((10.0, 2.0), 64, 48, 1)
    (2.0, 53.0)
    """
    u, v = float(point_uv[0]), float(point_uv[1])
    w, h = width, height
    for _ in range(turns % 4):
        u, v, w, h = v, w - 1 - u, h, w
    return (u, v)
