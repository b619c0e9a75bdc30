"""A triangle soup with per-face instance id, material, texture frame and tint.

Every face carries a texture frame ``(origin, u_axis, v_axis)`` in world coordinates: a
point ``p`` on the face has texture coordinates ``((p - origin) . u_axis, (p - origin) .
v_axis)`` metres, ``v`` running down the image. Faces are rendered two-sided.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from signscene.sim.textures import TextureAtlas

__all__ = ["SceneMesh", "MeshBuilder"]

_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SceneMesh:
    """A world's triangles with everything the renderer looks up per face.

    Attributes:
        vertices: (V, 3) float64 world coordinates.
        faces: (F, 3) int64 vertex indices.
        face_instance: (F,) int32 instance ids (see :mod:`signscene.sim.instances`).
        face_material: (F,) int32 material ids into ``atlas``.
        face_uv: (F, 3, 3) float32 texture frame rows (origin, u axis, v axis).
        face_tint: (F, 3) float32 colour multiplier.
        atlas: The materials' textures.
        emissive: (M,) float32 per material, the least shading factor it gets (lit panels,
            back-lit sign faces); 0 for ordinary materials.
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_instance: np.ndarray
    face_material: np.ndarray
    face_uv: np.ndarray
    face_tint: np.ndarray
    atlas: TextureAtlas
    emissive: np.ndarray


class MeshBuilder:
    """Accumulates faces; world-frame helpers for quads, floor polygons and boxes."""

    def __init__(self) -> None:
        self._vertices: list[np.ndarray] = []
        self._faces: list[np.ndarray] = []
        self._instance: list[np.ndarray] = []
        self._material: list[np.ndarray] = []
        self._uv: list[np.ndarray] = []
        self._tint: list[np.ndarray] = []
        self._count = 0

    def triangles(self, vertices: np.ndarray, faces: np.ndarray, *, material: int, instance: int,
                  uv: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
                  tint: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> None:
        """Add (n, 3) vertices and (m, 3) faces with one material, instance and frame.

        ``uv`` defaults to the world xy plane (floors): origin 0, u = +x, v = +y.
        """
        vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
        faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
        if len(faces) == 0:
            return
        if uv is None:
            uv = (np.zeros(3), np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
        m = len(faces)
        self._vertices.append(vertices)
        self._faces.append(faces + self._count)
        self._count += len(vertices)
        self._instance.append(np.full(m, instance, dtype=np.int32))
        self._material.append(np.full(m, material, dtype=np.int32))
        frame = np.stack([np.asarray(a, dtype=np.float64) for a in uv]).astype(np.float32)
        self._uv.append(np.broadcast_to(frame, (m, 3, 3)))
        self._tint.append(np.broadcast_to(np.asarray(tint, dtype=np.float32), (m, 3)))

    def quad(self, corners: np.ndarray, *, material: int, instance: int,
             uv: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
             tint: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> None:
        """A planar quad from (4, 3) corners in order around it.

        Without ``uv`` the frame is the first corner, u along corner 0->1, v along 0->3.
        """
        c = np.asarray(corners, dtype=np.float64)
        if np.linalg.norm(np.cross(c[1] - c[0], c[3] - c[0])) < 1e-10 and \
                np.linalg.norm(np.cross(c[2] - c[1], c[3] - c[2])) < 1e-10:
            return
        if uv is None:
            u = c[1] - c[0]
            v = c[3] - c[0]
            uv = (c[0], u / max(np.linalg.norm(u), 1e-12), v / max(np.linalg.norm(v), 1e-12))
        self.triangles(c, np.array([[0, 1, 2], [0, 2, 3]]), material=material, instance=instance,
                       uv=uv, tint=tint)

    def wall_quad(self, a: np.ndarray, b: np.ndarray, z0: float, z1: float, *, material: int,
                  instance: int, tint: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> None:
        """A vertical quad over the segment a -> b (xy) from height z0 to z1; v runs down."""
        a = np.asarray(a, dtype=np.float64)
        b = np.asarray(b, dtype=np.float64)
        t = np.array([b[0] - a[0], b[1] - a[1], 0.0])
        length = np.linalg.norm(t)
        if length < 1e-9 or z1 <= z0:
            return
        corners = np.array([[a[0], a[1], z0], [b[0], b[1], z0], [b[0], b[1], z1], [a[0], a[1], z1]])
        uv = (np.array([a[0], a[1], 0.0]), t / length, -_UP)
        self.quad(corners, material=material, instance=instance, uv=uv, tint=tint)

    def polygon(self, geometry: BaseGeometry, z: float, *, material: int, instance: int,
                tint: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> None:
        """A horizontal (multi)polygon at height ``z``, triangulated with its holes."""
        if geometry.is_empty:
            return
        tris = shapely.constrained_delaunay_triangles(geometry)
        coords = shapely.get_coordinates(shapely.get_parts(tris))
        if len(coords) == 0:
            return
        xy = coords.reshape(-1, 4, 2)[:, :3].reshape(-1, 2)
        vertices = np.column_stack([xy, np.full(len(xy), z)])
        faces = np.arange(len(vertices)).reshape(-1, 3)
        self.triangles(vertices, faces, material=material, instance=instance, tint=tint)

    def box(self, world_from_box: np.ndarray, size: tuple[float, float, float], *, material: int,
            instance: int, tint: tuple[float, float, float] = (1.0, 1.0, 1.0),
            top_material: int | None = None, bottom: bool = False) -> None:
        """An oriented box (centre-origin frame ``world_from_box``, edge lengths ``size``)."""
        h = np.asarray(size, dtype=np.float64) / 2.0
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
        c = local @ world_from_box[:3, :3].T + world_from_box[:3, 3]
        sides = [(0, 4, 5, 1), (4, 6, 7, 5), (6, 2, 3, 7), (2, 0, 1, 3)]
        for k in sides:
            q = c[list(k)]
            a, b = q[0], q[1]
            self.wall_quad(a[:2], b[:2], float(a[2]), float(q[2][2]), material=material,
                           instance=instance, tint=tint)
        top = c[[1, 5, 7, 3]]
        self.quad(top, material=material if top_material is None else top_material,
                  instance=instance, uv=(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0])),
                  tint=tint)
        if bottom:
            self.quad(c[[0, 2, 6, 4]], material=material, instance=instance, tint=tint)

    def build(self, atlas: TextureAtlas, emissive: np.ndarray) -> SceneMesh:
        """Concatenate everything added so far."""
        return SceneMesh(
            vertices=np.concatenate(self._vertices),
            faces=np.concatenate(self._faces),
            face_instance=np.concatenate(self._instance),
            face_material=np.concatenate(self._material),
            face_uv=np.concatenate(self._uv).astype(np.float32),
            face_tint=np.concatenate(self._tint).astype(np.float32),
            atlas=atlas,
            emissive=np.asarray(emissive, dtype=np.float32),
        )
