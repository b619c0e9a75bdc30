"""What a render is: :class:`TopDownMap` (the picture and its vector layer) and its parts.

:class:`MapFrame` is the one place where the axes flip between the sign frame (+x forward,
+y left) and image pixels (up, left). :func:`~signscene.map.render.render_sign_map` makes these.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PIL import Image

__all__ = ["MapFrame", "Candidate", "StructureBox", "TopDownMap"]


@dataclass(frozen=True, slots=True, kw_only=True)
class MapFrame:
    """Pixel <-> sign-frame mapping of a render: the one place where the axes flip.

    The sign sits at pixel ``(cx, cy)``; ``metres_per_px`` is the scale. Sign +x (forward)
    is image up (decreasing row), sign +y (left) is image left (decreasing column).
    """

    width: int
    height: int
    metres_per_px: float

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2

    def to_pixel(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) sign-frame (x, y) metres -> (N, 2) pixel (col, row)."""
        xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        return np.stack([self.cx - xy[:, 1] / self.metres_per_px, self.cy - xy[:, 0] / self.metres_per_px], axis=1)

    def to_sign(self, px: np.ndarray) -> np.ndarray:
        """(N, 2) pixel (col, row) -> (N, 2) sign-frame (x, y) metres."""
        px = np.atleast_2d(np.asarray(px, dtype=np.float64))
        return np.stack([(self.cy - px[:, 1]) * self.metres_per_px, (self.cx - px[:, 0]) * self.metres_per_px], axis=1)


@dataclass(frozen=True, slots=True, kw_only=True)
class Candidate:
    """A lettered frontier candidate (a path a directional instruction may refer to)."""

    label: str
    xy_sign: tuple[float, float]
    world: tuple[float, float, float]
    pixel: tuple[float, float]

    @property
    def bearing_rad(self) -> float:
        """Direction from the sign, sign frame (forward 0, left +pi/2)."""
        return float(np.arctan2(self.xy_sign[1], self.xy_sign[0]))


@dataclass(frozen=True, slots=True, kw_only=True)
class StructureBox:
    """A structure as drawn: label ("escalator 1"), class, footprint, centre and level change
    (+1 up, -1 down, 0 unknown or none)."""

    label: str
    cls: str
    corners_sign: tuple[tuple[float, float], ...]
    center_sign: tuple[float, float]
    world: tuple[float, float, float]
    score: float
    level_change: int = 0


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class TopDownMap:
    """A rendered M_2D: the picture and its vector layer.

    Attributes:
        sign_id: the sign the map is centred on.
        world_from_sign: (4, 4) that sign's pose.
        frame: pixel <-> sign-frame mapping.
        image: (H, W, 3) uint8 RGB picture.
        candidates: lettered frontier candidates.
        structures: labelled structure boxes.
        polygon_sign: (N, 2) simplified path polygon, sign frame, metres.
        floor_z: height of the floor used to lift 2D points to 3D, world metres.
    """

    sign_id: int
    world_from_sign: np.ndarray
    frame: MapFrame
    image: np.ndarray
    candidates: tuple[Candidate, ...]
    structures: tuple[StructureBox, ...]
    polygon_sign: np.ndarray
    floor_z: float

    def labels(self) -> tuple[str, ...]:
        return tuple(c.label for c in self.candidates) + tuple(s.label for s in self.structures)

    def position_of(self, label: str) -> tuple[float, float, float]:
        """World position of a candidate letter or a structure label."""
        for c in self.candidates:
            if c.label == label:
                return c.world
        for s in self.structures:
            if s.label == label:
                return s.world
        raise KeyError(f"{label!r} is not on this map; labels are {list(self.labels())}")

    def save_png(self, path: str) -> None:
        Image.fromarray(self.image).save(path, optimize=False, compress_level=6)

    def to_json_dict(self) -> dict[str, object]:
        return {
            "sign_id": self.sign_id,
            "metres_per_px": self.frame.metres_per_px,
            "size": [self.frame.width, self.frame.height],
            "candidates": [
                {"label": c.label, "xy_sign": list(c.xy_sign), "position": list(c.world), "pixel": list(c.pixel)}
                for c in self.candidates
            ],
            "structures": [
                {"label": s.label, "class": s.cls, "center_sign": list(s.center_sign), "position": list(s.world), "score": s.score}
                for s in self.structures
            ],
        }
