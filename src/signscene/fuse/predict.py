"""Boards between keyframes: the fused sign tracks a frame sees, projected from its pose.

:func:`predict_boards` is what :meth:`~signscene.fuse.SceneBuilder.predict_signs` runs: no
detector call, only the tracks' fused centre, normal and size, the frame's pose and its depth.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from signscene.fuse.tracks import SignTrack
from signscene.geometry import invert, project_points, transform_points, world_from_sign_frame
from signscene.types import Detection, Frame, Intrinsics

__all__ = ["depth_on_plane", "predict_boards", "project_board", "view_box"]

_BORDER_PX = 3.0
"""A predicted board must lie this far inside the image: a cut-off board would be read cut off."""


def predict_boards(
    tracks: Sequence[SignTrack],
    frame: Frame,
    depth_m: np.ndarray,
    depth_k: Intrinsics,
    *,
    min_observations: int,
    max_depth_m: float,
    max_view_angle_deg: float,
    min_points: int,
    min_depth_agreement: float,
) -> list[Detection]:
    """The boards of ``tracks`` that ``frame`` sees, as ``"tracked"`` detections.

    A board is predicted when the sign detector confirmed it (``min_observations``), its face
    is toward the camera within ``max_view_angle_deg`` and ``max_depth_m``, its whole
    rectangle projects inside the image, and at least ``min_depth_agreement`` of the valid
    depth inside it lies on its plane (:func:`depth_on_plane`): a person or a pillar in front
    of it hides it.

    Args:
        tracks: the sign tracks so far (world frame).
        frame: the frame (pose and RGB intrinsics).
        depth_m: (h, w) float32 metres, 0 = invalid, at ``depth_k``'s resolution.
        depth_k: intrinsics of ``depth_m``.
        min_observations: detector observations a track needs.
        max_depth_m: farthest board predicted, metres.
        max_view_angle_deg: most oblique board predicted.
        min_points: fewest valid depth pixels inside a board to judge its visibility.
        min_depth_agreement: least fraction of those on the board's plane.

    Returns:
        One :class:`~signscene.types.Detection` per visible board, with the projected
        rectangle as its (H, W) mask at the RGB resolution and its bounds as the box.
    """
    k = frame.intrinsics
    camera_from_world = invert(frame.world_from_camera)
    eye = frame.world_from_camera[:3, 3]
    out = []
    for track in tracks:
        if track.detected < min_observations:
            continue
        to_eye = eye - track.center
        distance = float(np.linalg.norm(to_eye))
        if distance > max_depth_m or distance < 1e-6:
            continue
        if float(track.normal @ to_eye) / distance < np.cos(np.radians(max_view_angle_deg)):
            continue
        projected = project_board(track.center, track.normal, track.size, camera_from_world, k)
        if projected is None:
            continue
        uv, corners_c = projected
        # The box is the rectangle's own bounds: parsing rectifies the view by fitting the
        # board onto it, so a margin would shrink the board in its crop.
        box = (float(uv[:, 0].min()), float(uv[:, 1].min()), float(uv[:, 0].max()), float(uv[:, 1].max()))
        border = _BORDER_PX
        if box[0] <= border or box[1] <= border or box[2] >= k.width - border or box[3] >= k.height - border:
            continue
        filled = np.zeros((k.height, k.width), dtype=np.uint8)
        cv2.fillConvexPoly(filled, np.round(uv).astype(np.int32), 1)
        mask = filled.astype(bool)
        agreement = depth_on_plane(mask, depth_m, depth_k, corners_c, min_points=min_points)
        if agreement is None or agreement < min_depth_agreement:
            continue
        out.append(Detection(label="sign", box_xyxy=box, score=1.0, backend="tracked", mask=mask))
    return out


def project_board(
    center: np.ndarray, normal: np.ndarray, size: np.ndarray, camera_from_world: np.ndarray, k: Intrinsics
) -> tuple[np.ndarray, np.ndarray] | None:
    """A board rectangle's corners in a camera: (4, 2) pixels and (4, 3) camera-frame points,
    in order around the board from its top left (as the reader sees it); None when a corner
    is less than 0.1 m in front of the camera."""
    sign = world_from_sign_frame(center, normal)
    half_w, half_h = float(size[0]) / 2.0, float(size[1]) / 2.0
    corners_w = np.array([center + sign[:3, 1] * sy * half_w + sign[:3, 2] * sz * half_h for sy, sz in ((1, 1), (-1, 1), (-1, -1), (1, -1))])
    corners_c = transform_points(camera_from_world, corners_w)
    if (corners_c[:, 2] < 0.1).any():
        return None
    uv, _ = project_points(corners_c, k)
    return uv, corners_c


def depth_on_plane(
    mask: np.ndarray, depth: np.ndarray, k: Intrinsics, corners_c: np.ndarray, *, min_points: int
) -> float | None:
    """The fraction of the valid depth inside ``mask`` that lies on the plane through ``corners_c``.

    A depth pixel agrees within 3 % of the plane's depth along its ray, and at least 0.1 m.

    Args:
        mask: (H, W) bool at the RGB resolution.
        depth: (h, w) float32 metres, 0 = invalid.
        k: intrinsics of ``depth``.
        corners_c: (4, 3) board corners in the camera frame, in order around the board.
        min_points: fewest valid depth pixels inside the mask to judge.

    Returns:
        The fraction in 0..1, or None when fewer than ``min_points`` pixels have depth.
    """
    small = cv2.resize(mask.astype(np.uint8), (depth.shape[1], depth.shape[0]), interpolation=cv2.INTER_NEAREST).astype(bool)
    rows, cols = np.nonzero(small & (depth > 0))
    if len(rows) < min_points:
        return None
    normal = np.cross(corners_c[1] - corners_c[0], corners_c[3] - corners_c[0])
    normal = normal / np.linalg.norm(normal)
    rays = np.stack([(cols - k.cx) / k.fx, (rows - k.cy) / k.fy, np.ones(len(rows))], axis=1)
    along = rays @ normal
    with np.errstate(divide="ignore", invalid="ignore"):
        predicted = (corners_c[0] @ normal) / along  # depth (z) of the plane along each ray
    observed = depth[rows, cols]
    agree = np.abs(observed - predicted) <= np.maximum(0.1, 0.03 * np.abs(predicted))
    return float(np.mean(agree & np.isfinite(predicted)))


def view_box(
    detected: tuple[float, float, float, float],
    hidden: tuple[bool, bool, bool, bool],
    center: np.ndarray,
    normal: np.ndarray,
    size: np.ndarray,
    world_from_camera: np.ndarray,
    k: Intrinsics,
) -> tuple[float, float, float, float]:
    """The board's box in a view whose mask did not show all of it.

    Parsing fits the fused board onto a view's box (pose drift); a mask that stopped at a
    pillar is narrower than the board, and fitting the board onto it squeezes the rows and
    shifts them off their arrows. Each ``hidden`` side (reader's right, left, bottom, top) of
    ``detected`` is moved out to where the fused board (``center``, ``normal``, ``size``)
    projects in this camera; the sides the mask saw keep the detector's edge. A predicted
    view (every side hidden) gets the fused board's projection. Unchanged when the board
    does not project in front of the camera.
    """
    projected = project_board(center, normal, size, invert(world_from_camera), k)
    if projected is None:
        return detected
    uv = projected[0]
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    if all(hidden):
        return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
    box = list(detected)
    mid, half = (lo + hi) / 2.0, np.maximum((hi - lo) / 2.0, 1e-9)
    # Corners from the reader's top left, clockwise: the edges right, left, bottom and top.
    for side, (a, b) in enumerate(((1, 2), (0, 3), (2, 3), (0, 1))):
        if not hidden[side]:
            continue
        offset = ((uv[a] + uv[b]) / 2.0 - mid) / half
        axis = 0 if abs(offset[0]) >= abs(offset[1]) else 1
        if offset[axis] >= 0:
            box[2 + axis] = max(box[2 + axis], float(hi[axis]))
        else:
            box[axis] = min(box[axis], float(lo[axis]))
    return (box[0], box[1], box[2], box[3])
