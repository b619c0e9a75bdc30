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

__all__ = ["depth_on_plane", "predict_boards"]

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
        sign = world_from_sign_frame(track.center, track.normal)
        half_w, half_h = float(track.size[0]) / 2.0, float(track.size[1]) / 2.0
        corners_w = np.array(
            [track.center + sign[:3, 1] * sy * half_w + sign[:3, 2] * sz * half_h for sy, sz in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
        )
        corners_c = transform_points(camera_from_world, corners_w)
        if (corners_c[:, 2] < 0.1).any():
            continue
        uv, _ = project_points(corners_c, k)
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
