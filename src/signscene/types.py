"""Core data types shared by every stage.

Conventions (stated once here and in the README):

* Transforms are 4x4 float64 arrays named ``a_from_b``: ``world_from_camera @ camera_from_sign
  == world_from_sign``.
* Camera frame: OpenCV (x right, y down, z forward). World frame: right-handed, z up.
* Units: metres, seconds, radians; other units are in the name (``depth_mm``, ``fov_deg``).
* Images are RGB ``uint8`` (H, W, 3); depth is ``float32`` metres (H, W) with 0 = invalid;
  confidence is ``uint8`` (H, W) in 0..2; masks are ``bool`` (H, W).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from signscene.errors import DataError
from signscene.instructions import Instruction, as_instruction

__all__ = ["Intrinsics", "Frame", "Detection", "Cue", "Failure"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Intrinsics:
    """Pinhole intrinsics of an image, OpenCV convention (pixel centres at integers).

    Attributes:
        fx: Focal length along image x, pixels.
        fy: Focal length along image y, pixels.
        cx: Principal point x, pixels.
        cy: Principal point y, pixels.
        width: Image width the intrinsics belong to, pixels.
        height: Image height the intrinsics belong to, pixels.

    Example:
        >>> k = Intrinsics(fx=500.0, fy=500.0, cx=319.5, cy=239.5, width=640, height=480)
        >>> k.scaled(320, 240).fx
        250.0
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "cx", "cy"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise DataError(f"intrinsics must be finite, got {value!r}", field=name)
        if self.fx <= 0 or self.fy <= 0:
            raise DataError(
                f"focal lengths must be positive, got fx={self.fx}, fy={self.fy}", field="fx/fy"
            )
        if self.width <= 0 or self.height <= 0:
            raise DataError(
                f"image size must be positive, got {self.width}x{self.height}", field="width/height"
            )

    @classmethod
    def from_matrix(cls, k: np.ndarray, *, width: int, height: int) -> Intrinsics:
        """Build from a 3x3 camera matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``."""
        k = np.asarray(k, dtype=np.float64)
        if k.shape != (3, 3):
            raise DataError(f"camera matrix must be 3x3, got shape {k.shape}")
        return cls(
            fx=float(k[0, 0]),
            fy=float(k[1, 1]),
            cx=float(k[0, 2]),
            cy=float(k[1, 2]),
            width=int(width),
            height=int(height),
        )

    @property
    def matrix(self) -> np.ndarray:
        """The 3x3 camera matrix K, float64."""
        return np.array(
            [[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]], dtype=np.float64
        )

    def scaled(self, width: int, height: int) -> Intrinsics:
        """Intrinsics of the same camera for an image resized to ``width`` x ``height``.

        Pixel centres are at integer coordinates, so a principal point maps as
        ``c' = (c + 0.5) * s - 0.5``.
        """
        sx = width / self.width
        sy = height / self.height
        return Intrinsics(
            fx=self.fx * sx,
            fy=self.fy * sy,
            cx=(self.cx + 0.5) * sx - 0.5,
            cy=(self.cy + 0.5) * sy - 0.5,
            width=int(width),
            height=int(height),
        )


def _check_pose(world_from_camera: np.ndarray) -> None:
    if world_from_camera.shape != (4, 4):
        raise DataError(
            f"world_from_camera must be 4x4, got shape {world_from_camera.shape}",
            field="world_from_camera",
        )
    if not np.all(np.isfinite(world_from_camera)):
        raise DataError("world_from_camera contains NaN or inf", field="world_from_camera")
    rotation = world_from_camera[:3, :3]
    if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-5) or np.linalg.det(rotation) < 0:
        raise DataError("world_from_camera rotation is not orthonormal", field="world_from_camera")
    if not np.allclose(world_from_camera[3], [0.0, 0.0, 0.0, 1.0]):
        raise DataError("world_from_camera last row must be [0, 0, 0, 1]", field="world_from_camera")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Frame:
    """One RGB-D observation with its camera pose.

    Attributes:
        index: Frame number within its sequence.
        timestamp: Seconds, on the recording's clock.
        rgb: (H, W, 3) uint8, RGB order.
        intrinsics: Intrinsics of ``rgb`` (width W, height H).
        world_from_camera: (4, 4) float64, OpenCV camera axes, z-up world.
        depth: (h, w) float32 metres, 0 = invalid, or None. May be lower resolution than
            ``rgb``; use ``intrinsics.scaled(w, h)`` for it.
        confidence: (h, w) uint8 in 0..2 (2 = best), same shape as ``depth``, or None.
    """

    index: int
    timestamp: float
    rgb: np.ndarray
    intrinsics: Intrinsics
    world_from_camera: np.ndarray
    depth: np.ndarray | None = None
    confidence: np.ndarray | None = None
    source: str = field(default="")

    def __post_init__(self) -> None:
        if self.rgb.ndim != 3 or self.rgb.shape[2] != 3 or self.rgb.dtype != np.uint8:
            raise DataError(
                f"rgb must be (H, W, 3) uint8, got {self.rgb.shape} {self.rgb.dtype}",
                path=self.source or None,
                field="rgb",
            )
        h, w = self.rgb.shape[:2]
        if (w, h) != (self.intrinsics.width, self.intrinsics.height):
            raise DataError(
                f"rgb is {w}x{h} but intrinsics are for "
                f"{self.intrinsics.width}x{self.intrinsics.height}",
                path=self.source or None,
                field="intrinsics",
            )
        if not math.isfinite(self.timestamp):
            raise DataError("timestamp is not finite", path=self.source or None, field="timestamp")
        _check_pose(np.asarray(self.world_from_camera))
        if self.depth is not None:
            if self.depth.ndim != 2 or self.depth.dtype != np.float32:
                raise DataError(
                    f"depth must be (h, w) float32 metres, got {self.depth.shape} {self.depth.dtype}",
                    path=self.source or None,
                    field="depth",
                )
        if self.confidence is not None:
            if self.depth is None or self.confidence.shape != self.depth.shape:
                raise DataError(
                    "confidence must have the same shape as depth",
                    path=self.source or None,
                    field="confidence",
                )
            if self.confidence.dtype != np.uint8:
                raise DataError(
                    f"confidence must be uint8, got {self.confidence.dtype}",
                    path=self.source or None,
                    field="confidence",
                )

    @property
    def depth_intrinsics(self) -> Intrinsics:
        """Intrinsics for ``depth`` (which may be smaller than ``rgb``)."""
        if self.depth is None:
            raise DataError("frame has no depth", path=self.source or None, field="depth")
        h, w = self.depth.shape
        if (w, h) == (self.intrinsics.width, self.intrinsics.height):
            return self.intrinsics
        return self.intrinsics.scaled(w, h)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Detection:
    """One object found in one frame by a perception backend.

    Attributes:
        label: ``"sign"``, or a structure class (``"escalator"``, ``"stairs"``, ``"lift"``,
            ``"travelator"``).
        box_xyxy: (x0, y0, x1, y1) float pixels of the RGB image.
        score: detector confidence in [0, 1].
        backend: name of the backend that made it (provenance).
        mask: (H, W) bool at the RGB resolution, or None.
        text: text read inside the box (OCR-based detectors), else empty.
        level_change: for escalators and stairs, where they lead relative to the floor the
            camera stands on: +1 up, -1 down, 0 unknown (or not a level change).
    """

    label: str
    box_xyxy: tuple[float, float, float, float]
    score: float
    backend: str
    mask: np.ndarray | None = None
    text: str = ""
    level_change: int = 0

    def __post_init__(self) -> None:
        x0, y0, x1, y1 = self.box_xyxy
        if not all(math.isfinite(v) for v in self.box_xyxy) or x1 < x0 or y1 < y0:
            raise DataError(f"box must be finite xyxy with x0<=x1, y0<=y1, got {self.box_xyxy}", field="box_xyxy")
        if not (0.0 <= self.score <= 1.0) or not math.isfinite(self.score):
            raise DataError(f"score must be in [0, 1], got {self.score}", field="score")
        if self.mask is not None and (self.mask.ndim != 2 or self.mask.dtype != np.bool_):
            raise DataError(f"mask must be (H, W) bool, got {self.mask.shape} {self.mask.dtype}", field="mask")
        if self.level_change not in (-1, 0, 1):
            raise DataError(f"level_change must be -1, 0 or 1, got {self.level_change!r}", field="level_change")


@dataclass(frozen=True, slots=True, kw_only=True)
class Cue:
    """One (location, instruction) pair read from a sign: the paper's (L_j, I_j).

    Attributes:
        location: the place name as written on the sign (cleaned, capped; untrusted text).
        instruction: what the sign says to do to reach it.
    """

    location: str
    instruction: Instruction

    def __post_init__(self) -> None:
        if not isinstance(self.location, str):
            raise DataError(f"location must be a string, got {type(self.location).__name__}", field="location")
        object.__setattr__(self, "instruction", as_instruction(self.instruction))

    def to_json_dict(self) -> dict[str, str]:
        return {"location": self.location, "instruction": self.instruction.value}


@dataclass(frozen=True, slots=True, kw_only=True)
class Failure:
    """One recorded failure of a stage: the run goes on (``--strict`` raises it instead).

    Attributes:
        stage: what failed (``"read"``, ``"signs"``, ``"match"``, ``"reason"``, ``"options"``...).
        frame: the frame index it failed on, or None for a failure of no one frame (a goal
            that matched no sign, a query's option).
        message: what went wrong, for a person.

    Example:
        >>> Failure(stage="read", frame=5, message="cannot decode image").to_json_dict()
        {'stage': 'read', 'frame': 5, 'message': 'cannot decode image'}
        >>> Failure(stage="match", frame=None, message="not on any sign").to_json_dict()
        {'stage': 'match', 'message': 'not on any sign'}
    """

    stage: str
    frame: str | int | None
    message: str

    def to_json_dict(self) -> dict[str, str | int]:
        """``{"stage", "frame", "message"}`` in that order; ``frame`` left out when None."""
        if self.frame is None:
            return {"stage": self.stage, "message": self.message}
        return {"stage": self.stage, "frame": self.frame, "message": self.message}
