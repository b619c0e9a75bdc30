"""Simple world objects: oriented boxes, walls and props (frozen, JSON round trip)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from shapely.geometry import Polygon

from signscene.geometry import se3, transform_points, yaw_rotation
from signscene.sim.envs import PropKind, Rgb

__all__ = ["Vec2", "Vec3", "as_vec2", "as_vec3", "OrientedBox", "Wall", "Prop"]

Vec2 = tuple[float, float]
"""A 2D point, metres."""
Vec3 = tuple[float, float, float]
"""A 3D point, metres."""


def as_vec2(value: Any) -> Vec2:
    """Two floats from any length-2 sequence (e.g. a JSON list)."""
    x, y = (float(v) for v in value)
    return (x, y)


def as_vec3(value: Any) -> Vec3:
    """Three floats from any length-3 sequence."""
    x, y, z = (float(v) for v in value)
    return (x, y, z)


@dataclass(frozen=True, slots=True, kw_only=True)
class OrientedBox:
    """A box with a vertical axis: centre, edge lengths, yaw about world +z.

    Attributes:
        centre: (x, y, z) world, metres.
        size: Edge lengths along the box's own x (length), y (width), z (height), metres.
        yaw_rad: Rotation of the box's x axis from world +x, counter-clockwise seen from above.

    Example:
        >>> box = OrientedBox(centre=(0.0, 0.0, 1.0), size=(2.0, 1.0, 2.0), yaw_rad=0.0)
        >>> box.contains(np.array([[0.9, 0.4, 1.5], [1.1, 0.0, 1.0]])).tolist()
        [True, False]
    """

    centre: Vec3
    size: Vec3
    yaw_rad: float

    @property
    def world_from_box(self) -> np.ndarray:
        """(4, 4) transform from box coordinates (origin at the centre) to the world."""
        return se3(yaw_rotation(self.yaw_rad), np.asarray(self.centre))

    @property
    def axis_x(self) -> np.ndarray:
        """(2,) unit vector of the box's length axis in the world's xy plane."""
        return np.array([math.cos(self.yaw_rad), math.sin(self.yaw_rad)])

    def corners(self) -> np.ndarray:
        """(8, 3) world corners."""
        half = np.asarray(self.size) / 2.0
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return transform_points(self.world_from_box, signs * half)

    def footprint(self) -> Polygon:
        """The box's outline on the floor (xy), as a polygon."""
        c = self.corners()
        return Polygon(c[[0, 2, 6, 4], :2])

    def contains(self, points: np.ndarray, *, margin_m: float = 0.0) -> np.ndarray:
        """(N,) bool: which (N, 3) world points lie inside the box grown by ``margin_m``."""
        local = transform_points(np.linalg.inv(self.world_from_box), np.atleast_2d(points))
        half = np.asarray(self.size) / 2.0 + margin_m
        return np.all(np.abs(local) <= half, axis=1)

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"centre": list(self.centre), "size": list(self.size), "yaw_rad": self.yaw_rad}

    @classmethod
    def from_json_dict(cls, data: dict[str, Any]) -> OrientedBox:
        """Inverse of :meth:`to_json_dict`."""
        return cls(centre=as_vec3(data["centre"]), size=as_vec3(data["size"]), yaw_rad=float(data["yaw_rad"]))


@dataclass(frozen=True, slots=True, kw_only=True)
class Wall:
    """A straight wall from the floor up to ``height_m``; the walkable side is on its left.

    Attributes:
        id: Index in ``World.walls``.
        start_xy: First end, world xy.
        end_xy: Second end; walking from start to end, the walkable area is on the left.
        height_m: Height, metres.
        bottom_m: Height of the wall's foot (0, or below 0 around a floor opening).
    """

    id: int
    start_xy: Vec2
    end_xy: Vec2
    height_m: float
    bottom_m: float = 0.0

    @property
    def length_m(self) -> float:
        """Length, metres."""
        return math.dist(self.start_xy, self.end_xy)

    @property
    def inward_normal(self) -> np.ndarray:
        """(2,) unit normal pointing into the walkable side."""
        d = np.subtract(self.end_xy, self.start_xy)
        d = d / np.linalg.norm(d)
        return np.array([-d[1], d[0]])

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"id": self.id, "start_xy": list(self.start_xy), "end_xy": list(self.end_xy),
                "height_m": self.height_m, "bottom_m": self.bottom_m}

    @classmethod
    def from_json_dict(cls, data: dict[str, Any]) -> Wall:
        """Inverse of :meth:`to_json_dict`."""
        return cls(id=int(data["id"]), start_xy=as_vec2(data["start_xy"]), end_xy=as_vec2(data["end_xy"]),
                   height_m=float(data["height_m"]), bottom_m=float(data["bottom_m"]))


@dataclass(frozen=True, slots=True, kw_only=True)
class Prop:
    """Clutter: pillars, benches, planters, bins, posters, trees, lamps, buildings.

    Attributes:
        id: Index in ``World.props``.
        kind: What it is (decides its mesh).
        box: Its oriented bounding box.
        rgb: Main colour.
        label: Text shown on it (posters), else empty.
    """

    id: int
    kind: PropKind
    box: OrientedBox
    rgb: Rgb
    label: str = ""

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"id": self.id, "kind": self.kind.value, "box": self.box.to_json_dict(),
                "rgb": list(self.rgb), "label": self.label}

    @classmethod
    def from_json_dict(cls, data: dict[str, Any]) -> Prop:
        """Inverse of :meth:`to_json_dict`."""
        r, g, b = (int(v) for v in data["rgb"])
        return cls(id=int(data["id"]), kind=PropKind(data["kind"]),
                   box=OrientedBox.from_json_dict(data["box"]), rgb=(r, g, b),
                   label=str(data["label"]))
