"""The perception protocols: one method each, one :class:`~signscene.types.Frame` in.

Every backend of a role implements one of these protocols and is chosen by name from
:mod:`signscene.perception.registry`. Outputs follow the package conventions: masks are
(H, W) bool at the RGB resolution, boxes are xyxy float pixels of the RGB image with pixel
``i`` covering ``[i, i + 1)`` (so a one-pixel mask at column 3 has ``x0 = 3, x1 = 4``), depth
is float32 metres with 0 = invalid, and every :class:`~signscene.types.Detection` names the
backend that made it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol, runtime_checkable

import cv2
import numpy as np

from signscene.errors import DataError
from signscene.geometry import invert
from signscene.types import Detection, Frame

__all__ = [
    "SIGN_LABEL",
    "STRUCTURE_LABELS",
    "Role",
    "DepthEstimate",
    "SignDetector",
    "StructureDetector",
    "PathSegmenter",
    "DepthEstimator",
    "MaskRefiner",
    "box_from_mask",
    "require_depth",
    "resize_mask",
    "seen_pixels",
]

SIGN_LABEL = "sign"
"""The label of every detection a :class:`SignDetector` returns."""

STRUCTURE_LABELS = ("escalator", "stairs", "lift", "travelator")
"""The labels a :class:`StructureDetector` may return (the sign dictionary's structures)."""


class Role(StrEnum):
    """What a backend does; the first half of its registry key."""

    SIGNS = "signs"
    """:class:`SignDetector`: sign boards, with masks and OCR text."""
    STRUCTURES = "structures"
    """:class:`StructureDetector`: escalators, stairs, lifts, travelators."""
    PATHS = "paths"
    """:class:`PathSegmenter`: the traversable area as a mask."""
    DEPTH = "depth"
    """:class:`DepthEstimator`: dense metric depth at the RGB resolution."""
    MASKS = "masks"
    """:class:`MaskRefiner`: masks for detections that only have boxes."""


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class DepthEstimate:
    """Dense metric depth aligned with a frame's RGB image.

    Attributes:
        depth: (H, W) float32 metres along the camera z axis, at the RGB resolution;
            0 = invalid.
        confidence: (H, W) float32 in [0, 1] (1 = best), or None when the backend has none.
        provenance: How the depth was made, e.g. ``"sensor"`` or
            ``"densify(joint-bilateral, min_confidence=1)"``.
    """

    depth: np.ndarray
    confidence: np.ndarray | None = None
    provenance: str = ""

    def __post_init__(self) -> None:
        if self.depth.ndim != 2 or self.depth.dtype != np.float32:
            raise DataError(f"depth must be (H, W) float32, got {self.depth.shape} {self.depth.dtype}", field="depth")
        if self.confidence is not None and (
            self.confidence.shape != self.depth.shape or self.confidence.dtype != np.float32
        ):
            raise DataError(
                f"confidence must be float32 of depth's shape {self.depth.shape}, "
                f"got {self.confidence.shape} {self.confidence.dtype}",
                field="confidence",
            )


@runtime_checkable
class SignDetector(Protocol):
    """Finds sign boards in a frame."""

    def detect_signs(self, frame: Frame) -> list[Detection]:
        """Sign boards seen in ``frame``.

        Returns:
            One :class:`Detection` per board: label ``"sign"``, box and (H, W) bool mask at the
            RGB resolution, and the board's text (lines top to bottom, ``"\\n"``-joined) when
            the backend reads it.
        """
        ...


@runtime_checkable
class StructureDetector(Protocol):
    """Finds navigational structures in a frame."""

    def detect_structures(self, frame: Frame) -> list[Detection]:
        """Structures seen in ``frame``, labelled with one of :data:`STRUCTURE_LABELS`."""
        ...


@runtime_checkable
class PathSegmenter(Protocol):
    """Segments the traversable area (paths, corridors, floors) of a frame."""

    def segment_paths(self, frame: Frame) -> np.ndarray:
        """(H, W) bool at the RGB resolution, True on traversable pixels."""
        ...


@runtime_checkable
class DepthEstimator(Protocol):
    """Estimates dense metric depth for a frame."""

    def estimate_depth(self, frame: Frame) -> DepthEstimate:
        """Depth at the RGB resolution (see :class:`DepthEstimate`)."""
        ...


@runtime_checkable
class MaskRefiner(Protocol):
    """Turns detections (boxes, or coarse masks) into object masks."""

    def refine_masks(self, frame: Frame, detections: Sequence[Detection]) -> list[Detection]:
        """The same detections, in order, each with an (H, W) bool mask at the RGB resolution."""
        ...


def require_depth(frame: Frame, backend: str) -> np.ndarray:
    """``frame.depth``, or a DataError that names the frame, the backend and the fix."""
    if frame.depth is None:
        raise DataError(
            f"frame {frame.index} has no depth, which the {backend!r} backend needs; use a scenario "
            "with depth/ (or run a depth estimator first and pass its depth in the frame)",
            path=frame.source or None,
            field="depth",
        )
    return frame.depth


def box_from_mask(mask: np.ndarray) -> tuple[float, float, float, float] | None:
    """Tight xyxy box of a (H, W) bool mask, pixel ``i`` covering ``[i, i + 1)``; None if empty.

    >>> m = np.zeros((4, 6), bool); m[1:3, 2:5] = True
    >>> box_from_mask(m)
    (2.0, 1.0, 5.0, 3.0)
    """
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    return (float(cols[0]), float(rows[0]), float(cols[-1] + 1), float(rows[-1] + 1))


def resize_mask(mask: np.ndarray, width: int, height: int) -> np.ndarray:
    """Nearest-neighbour resize of a (h, w) bool mask to (height, width), pixel centres aligned."""
    if mask.shape == (height, width):
        return mask.astype(bool, copy=False)
    resized = cv2.resize(mask.astype(np.uint8), (width, height), interpolation=cv2.INTER_NEAREST_EXACT)
    return resized.astype(bool)


def seen_pixels(frame: Frame, world: np.ndarray, *, slack_m: float, slack_per_m: float = 0.05
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where ``frame``'s camera sees world points (..., 3): RGB pixels and whether it sees them there.

    A point is seen when it lies at least 0.1 m in front of the camera, inside the image, and,
    when the frame has depth, the depth measured at its pixel is valid and within
    ``slack_m + slack_per_m * z`` of its distance z along the optical axis (not hidden behind
    something nearer, not a hole).

    Returns:
        (u, v, seen): float RGB pixel coordinates and bool, each of the points' leading shape.
    """
    camera_from_world = invert(np.asarray(frame.world_from_camera, dtype=np.float64))
    cam = world @ camera_from_world[:3, :3].T + camera_from_world[:3, 3]
    k = frame.intrinsics
    front = cam[..., 2] > 0.1
    z = np.where(front, cam[..., 2], 1.0)
    u = k.fx * cam[..., 0] / z + k.cx
    v = k.fy * cam[..., 1] / z + k.cy
    seen = front & (u >= 0) & (u <= k.width - 1) & (v >= 0) & (v <= k.height - 1)
    if frame.depth is not None:
        kd = k.scaled(frame.depth.shape[1], frame.depth.shape[0])
        ud = np.clip(np.round(kd.fx * cam[..., 0] / z + kd.cx), 0, kd.width - 1).astype(np.int64)
        vd = np.clip(np.round(kd.fy * cam[..., 1] / z + kd.cy), 0, kd.height - 1).astype(np.int64)
        measured = frame.depth[vd, ud]
        seen &= (measured > 0) & (np.abs(measured - z) <= slack_m + slack_per_m * z)
    return u, v, seen
