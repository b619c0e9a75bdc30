"""A board's extent when parts of it are hidden: which sides of a detected board are its true
edges, and the fused extent of a track from the sides its observations saw.

A detector's board mask stops where the board stops *or* where something in front of it (a
pillar, a person) or the image border hides the rest. Averaging such masks' extents shrinks
the board: a 1.13 m board behind a pillar fused to 0.78 m, and every view predicted from that
size between keyframes cut the board's last letters off. :func:`hidden_sides` tells, from
the depth just outside the mask, which of the four sides were hidden; :func:`fused_extent`
averages each side over the observations that saw it, and where none did, takes the
outermost hidden one (a hidden side only ever shrinks the board, so that is the tightest
bound the observations give).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from signscene.geometry import world_from_sign_frame
from signscene.types import Intrinsics

__all__ = ["NO_SIDE_HIDDEN", "SignExtent", "fused_extent", "hidden_sides"]

NO_SIDE_HIDDEN = (False, False, False, False)
"""Sides in the order reader's right (-y), reader's left (+y), bottom (-z), top (+z)."""

_BAND_PX = 2
"""Depth pixels just outside the mask that tell what bounds it."""

_MIN_HIDDEN_FRACTION = 0.3
"""A side is hidden when at least this share of the pixels bounding it are in front of the board
or beyond the image border."""


def _in_front(observed: np.ndarray, plane_depth: np.ndarray) -> np.ndarray:
    """Depth nearer than the board's plane along the same ray: 3 % of its depth, at least 0.1 m
    (the tolerance :func:`~signscene.fuse.predict.depth_on_plane` uses)."""
    return observed < plane_depth - np.maximum(0.1, 0.03 * np.abs(plane_depth))


@dataclass(frozen=True, slots=True)
class SignExtent:
    """One observation's board edges in the world: the vertical edges as points (robust to
    the small changes of the fused normal), the horizontal ones as heights, and which sides
    were hidden (:data:`NO_SIDE_HIDDEN` order)."""

    right: np.ndarray
    left: np.ndarray
    bottom: float
    top: float
    hidden: tuple[bool, bool, bool, bool] = NO_SIDE_HIDDEN

    @classmethod
    def of(cls, center: np.ndarray, normal: np.ndarray, size: np.ndarray, hidden: tuple[bool, bool, bool, bool]) -> SignExtent:
        """The edges of a board rectangle (centre, outward normal, width x height)."""
        axis = world_from_sign_frame(center, normal)[:3, 1]
        half_w, half_h = float(size[0]) / 2.0, float(size[1]) / 2.0
        return cls(right=center - axis * half_w, left=center + axis * half_w, bottom=float(center[2]) - half_h,
                   top=float(center[2]) + half_h, hidden=hidden)


def hidden_sides(
    mask: np.ndarray, depth: np.ndarray, k: Intrinsics, sign_from_camera: np.ndarray,
    lo: np.ndarray, hi: np.ndarray,
) -> tuple[bool, bool, bool, bool]:
    """Which sides of a detected board the mask stops at something other than the board's edge.

    The pixels of a band just outside ``mask`` (and the mask's own pixels on the image border)
    are cast onto the board's plane and given to the side of the visible rectangle
    (``lo``..``hi``) they lie beyond. A side is hidden when at least 30 % of its pixels are
    nearer than the plane (an occluder) or lie on the image border; background behind the
    board, the wall it hangs on, its pole, and sky or far background without depth are not
    (an occluder is near, so it has depth).

    Args:
        mask: (h, w) bool board pixels at ``depth``'s resolution.
        depth: (h, w) float32 metres, 0 = invalid.
        k: intrinsics of ``depth``.
        sign_from_camera: (4, 4) the observed board's frame (x along its normal) from the camera's.
        lo, hi: (2,) the visible extent along the sign frame's y and z, metres.

    Returns:
        Four flags in :data:`NO_SIDE_HIDDEN` order.
    """
    h, w = mask.shape
    ring = cv2.dilate(mask.astype(np.uint8), np.ones((3, 3), np.uint8), iterations=_BAND_PX).astype(bool) & ~mask
    edge = np.zeros_like(mask)
    edge[[0, -1], :] = True
    edge[:, [0, -1]] = True
    rows, cols = np.nonzero(ring | (mask & edge))
    if len(rows) == 0:
        return NO_SIDE_HIDDEN
    camera_from_sign = np.linalg.inv(sign_from_camera)
    normal, origin = camera_from_sign[:3, 0], camera_from_sign[:3, 3]
    rays = np.stack([(cols - k.cx) / k.fx, (rows - k.cy) / k.fy, np.ones(len(rows))], axis=1)
    along = rays @ normal
    ok = np.abs(along) > 1e-6
    rays, rows, cols, along = rays[ok], rows[ok], cols[ok], along[ok]
    plane_depth = (origin @ normal) / along
    ok = plane_depth > 0
    rays, rows, cols, plane_depth = rays[ok], rows[ok], cols[ok], plane_depth[ok]
    if len(rows) == 0:
        return NO_SIDE_HIDDEN
    local = (rays * plane_depth[:, None]) @ sign_from_camera[:3, :3].T + sign_from_camera[:3, 3]
    y, z = local[:, 1], local[:, 2]
    beyond = np.stack([lo[0] - y, y - hi[0], lo[1] - z, z - hi[1]], axis=1)
    side = np.argmax(beyond, axis=1)
    observed = depth[rows, cols]
    hiding = mask[rows, cols] | ((observed > 0) & _in_front(observed, plane_depth))
    flags = []
    for s in range(4):
        on_side = side == s
        n = int(on_side.sum())
        flags.append(n >= 2 and float(hiding[on_side].mean()) >= _MIN_HIDDEN_FRACTION)
    return (flags[0], flags[1], flags[2], flags[3])


def fused_extent(center: np.ndarray, normal: np.ndarray, extents: Sequence[SignExtent]) -> tuple[np.ndarray, np.ndarray] | None:
    """The board's centre and (width, height) from its observations' edges.

    Each side is the mean over the observations that saw it, or the outermost of the hidden
    ones where none did. The centre keeps ``center``'s position along the normal (the plane);
    only its position in the plane moves. None when there are no extents or they contradict
    each other (a side beyond its opposite).
    """
    if not extents:
        return None
    axis = world_from_sign_frame(center, normal)[:3, 1]

    def side(values: list[float], hidden: list[bool], outward: float) -> float:
        seen = [v for v, hid in zip(values, hidden, strict=True) if not hid]
        if seen:
            return float(np.mean(seen))
        return outward * max(outward * v for v in values)

    right = side([float((e.right - center) @ axis) for e in extents], [e.hidden[0] for e in extents], -1.0)
    left = side([float((e.left - center) @ axis) for e in extents], [e.hidden[1] for e in extents], 1.0)
    bottom = side([e.bottom for e in extents], [e.hidden[2] for e in extents], -1.0)
    top = side([e.top for e in extents], [e.hidden[3] for e in extents], 1.0)
    if left <= right or top <= bottom:
        return None
    fused = center + axis * ((left + right) / 2.0)
    fused[2] = (top + bottom) / 2.0
    return fused, np.array([left - right, top - bottom])
