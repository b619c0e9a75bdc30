"""A tiny analytic ray caster for tests: floor, sign boards and boxes, exact depth."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from signscene.geometry import world_from_sign_frame
from signscene.types import Intrinsics


@dataclass(frozen=True)
class Board:
    center: np.ndarray
    face_normal: np.ndarray  # outward, toward the reader
    width: float
    height: float


@dataclass(frozen=True)
class Box:
    center: np.ndarray
    size: np.ndarray  # along its yaw-rotated x, y and world z
    yaw: float


def rays(k: Intrinsics, world_from_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    v, u = np.mgrid[0 : k.height, 0 : k.width]
    d = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u, dtype=float)], axis=-1)
    return world_from_camera[:3, 3], d @ world_from_camera[:3, :3].T  # t is z-depth since d_cam.z = 1


def cast(
    k: Intrinsics, world_from_camera: np.ndarray, *, boards: list[Board] = (), boxes: list[Box] = (), floor: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Depth (H, W) float32 and ids (H, W): 0 none, 1 floor, 10+i board i, 20+i box i."""
    o, d = rays(k, world_from_camera)
    depth = np.full(d.shape[:2], np.inf)
    ids = np.zeros(d.shape[:2], dtype=np.int32)
    if floor:
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -o[2] / d[..., 2]
        hit = (d[..., 2] < -1e-9) & (t > 0) & (t < depth)
        depth[hit], ids[hit] = t[hit], 1
    for i, b in enumerate(boards):
        frame = world_from_sign_frame(b.center, b.face_normal)
        n = np.asarray(b.face_normal, float) / np.linalg.norm(b.face_normal)
        denom = d @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((b.center - o) @ n) / denom
        p = o + d * t[..., None] - b.center
        ly, lz = p @ frame[:3, 1], p @ frame[:3, 2]
        hit = (np.abs(denom) > 1e-9) & (t > 0) & (t < depth) & (np.abs(ly) <= b.width / 2) & (np.abs(lz) <= b.height / 2)
        depth[hit], ids[hit] = t[hit], 10 + i
    for i, bx in enumerate(boxes):
        c, s = np.cos(bx.yaw), np.sin(bx.yaw)
        r = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
        ol = (o - bx.center) @ r
        dl = d @ r
        half = bx.size / 2
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (-half - ol) / dl
            t2 = (half - ol) / dl
        tmin = np.nanmax(np.minimum(t1, t2), axis=-1)
        tmax = np.nanmin(np.maximum(t1, t2), axis=-1)
        hit = (tmax >= tmin) & (tmin > 0) & (tmin < depth)
        depth[hit], ids[hit] = tmin[hit], 20 + i
    depth[~np.isfinite(depth)] = 0.0
    return depth.astype(np.float32), ids
