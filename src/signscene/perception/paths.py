"""Traversable-area masks without learned weights.

Two classical segmenters with different failure modes, so the difference can be measured:

* :class:`GeometricPathSegmenter` marks everything on the gravity-aligned ground plane. It
  cannot tell a path from flat grass beside it, or a road from a pavement at the same height.
* :class:`SeededPathSegmenter` grows a region from points at the bottom of the image (where a
  robot standing on a path sees it) through similar Lab colour, blocked where depth normals
  are not vertical: the classical analogue of prompting a segmenter with bottom points, as
  GeNIE does with SAM2. It follows the path the robot stands on and stops at the grass.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from signscene.errors import ConfigError, DataError
from signscene.perception.base import require_depth, resize_mask
from signscene.types import Frame, Intrinsics

__all__ = ["GeometricPathSegmenter", "SeededPathSegmenter", "GroundPlane", "fit_ground_plane", "vegetation_mask"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class GroundPlane:
    """The plane ``normal . p + offset = 0`` in the world frame.

    Attributes:
        normal: (3,) float64 unit normal, world frame, pointing up (z > 0).
        offset: metres; the plane's height at the world origin is ``-offset / normal[2]``.
        inliers: number of points that supported it.
    """

    normal: np.ndarray
    offset: float
    inliers: int


def _camera_rays(intrinsics: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel (x/z, y/z) of the camera rays, each (H, W) float64."""
    u = (np.arange(intrinsics.width, dtype=np.float64) - intrinsics.cx) / intrinsics.fx
    v = (np.arange(intrinsics.height, dtype=np.float64) - intrinsics.cy) / intrinsics.fy
    return np.broadcast_to(u[None, :], (intrinsics.height, intrinsics.width)), np.broadcast_to(
        v[:, None], (intrinsics.height, intrinsics.width)
    )


def fit_ground_plane(
    points_world: np.ndarray,
    *,
    rng: np.random.Generator,
    iterations: int = 200,
    inlier_threshold_m: float = 0.03,
    max_tilt_deg: float = 10.0,
    min_inliers: int = 50,
) -> GroundPlane | None:
    """RANSAC plane through (N, 3) world points whose normal is within ``max_tilt_deg`` of +z.

    Returns:
        The plane with most inliers, refined by least squares on them, or None when no
        near-horizontal plane has ``min_inliers`` support.
    """
    p = np.asarray(points_world, dtype=np.float64)
    if len(p) < max(3, min_inliers):
        return None
    cos_tilt = np.cos(np.deg2rad(max_tilt_deg))
    triples = p[rng.integers(0, len(p), size=(iterations, 3))]
    normals = np.cross(triples[:, 1] - triples[:, 0], triples[:, 2] - triples[:, 0])
    norms = np.linalg.norm(normals, axis=1)
    keep = norms > 1e-9
    normals = normals[keep] / norms[keep, None]
    normals *= np.sign(normals[:, 2:3] + 1e-12)
    keep_tilt = normals[:, 2] >= cos_tilt
    normals = normals[keep_tilt]
    if len(normals) == 0:
        return None
    offsets = -np.einsum("ij,ij->i", normals, triples[keep][keep_tilt, 0])
    scored = p if len(p) <= 4000 else p[rng.choice(len(p), size=4000, replace=False)]
    counts = (np.abs(scored @ normals.T + offsets) < inlier_threshold_m).sum(axis=0)
    best = int(np.argmax(counts))
    normal, offset = normals[best], float(offsets[best])
    for _ in range(2):
        inliers = np.abs(p @ normal + offset) < inlier_threshold_m
        if inliers.sum() < 3:
            break
        support = p[inliers]
        centroid = support.mean(axis=0)
        _, _, vt = np.linalg.svd(support - centroid, full_matrices=False)
        refined = vt[2] * np.sign(vt[2][2] + 1e-12)
        if refined[2] < cos_tilt:
            break
        normal, offset = refined, -float(refined @ centroid)
    count = int((np.abs(p @ normal + offset) < inlier_threshold_m).sum())
    if count < min_inliers:
        return None
    return GroundPlane(normal=normal, offset=offset, inliers=count)


class GeometricPathSegmenter:
    """Pixels within a height band of the gravity-aligned ground plane, found in depth.

    Depth is back-projected to the world (z up) with ``frame.world_from_camera``; RANSAC finds
    the near-horizontal plane with most support among points below the camera; every depth
    pixel within ``height_band_m`` of it is marked, and the mask is resized (nearest) from
    the depth to the RGB resolution.

    Args:
        seed: Seed of the RANSAC sampler (results are deterministic for a seed).
        height_band_m: Half-width of the band around the plane that counts as ground.
        inlier_threshold_m: RANSAC inlier distance.
        max_tilt_deg: Largest angle between the plane normal and world up.
        iterations: RANSAC hypotheses.
        max_depth_m: Depth beyond this is ignored (too noisy to judge height).
        min_camera_height_m: Only points at least this far below the camera may be ground.
        min_inliers: A plane needs this many supporting depth pixels, else no ground.
    """

    name = "geometric"

    def __init__(
        self,
        *,
        seed: int = 0,
        height_band_m: float = 0.05,
        inlier_threshold_m: float = 0.03,
        max_tilt_deg: float = 10.0,
        iterations: int = 200,
        max_depth_m: float = 10.0,
        min_camera_height_m: float = 0.2,
        min_inliers: int = 50,
    ) -> None:
        for option, value in (
            ("height_band_m", height_band_m),
            ("inlier_threshold_m", inlier_threshold_m),
            ("max_depth_m", max_depth_m),
        ):
            if not value > 0:
                raise ConfigError(f"{option} must be positive, got {value}")
        if not 0 <= max_tilt_deg < 90:
            raise ConfigError(f"max_tilt_deg must be in [0, 90), got {max_tilt_deg}")
        if iterations < 1 or min_inliers < 3:
            raise ConfigError(f"need iterations >= 1 and min_inliers >= 3, got {iterations}, {min_inliers}")
        self.seed = int(seed)
        self.height_band_m = float(height_band_m)
        self.inlier_threshold_m = float(inlier_threshold_m)
        self.max_tilt_deg = float(max_tilt_deg)
        self.iterations = int(iterations)
        self.max_depth_m = float(max_depth_m)
        self.min_camera_height_m = float(min_camera_height_m)
        self.min_inliers = int(min_inliers)

    def ground_plane(self, frame: Frame) -> GroundPlane | None:
        """The world-frame ground plane of ``frame``, or None if its depth shows none."""
        depth = require_depth(frame, self.name)
        plane, _ = self._fit(frame, depth)
        return plane

    def _fit(self, frame: Frame, depth: np.ndarray) -> tuple[GroundPlane | None, np.ndarray]:
        k = frame.depth_intrinsics
        ray_x, ray_y = _camera_rays(k)
        z = depth.astype(np.float64)
        valid = np.isfinite(z) & (z > 0) & (z <= self.max_depth_m)
        world_from_camera = np.asarray(frame.world_from_camera, dtype=np.float64)
        rotation, camera_position = world_from_camera[:3, :3], world_from_camera[:3, 3]
        # Height above the camera of each pixel's point: z * (R[2] . ray).
        height = z * (rotation[2, 0] * ray_x + rotation[2, 1] * ray_y + rotation[2, 2])
        candidates = valid & (height <= -self.min_camera_height_m)
        rng = np.random.default_rng(self.seed)
        idx = np.flatnonzero(candidates)
        if len(idx) > 20000:
            idx = rng.choice(idx, size=20000, replace=False)
        zc = z.ravel()[idx]
        points_camera = np.stack([ray_x.ravel()[idx] * zc, ray_y.ravel()[idx] * zc, zc], axis=1)
        points_world = points_camera @ rotation.T + camera_position
        plane = fit_ground_plane(
            points_world,
            rng=rng,
            iterations=self.iterations,
            inlier_threshold_m=self.inlier_threshold_m,
            max_tilt_deg=self.max_tilt_deg,
            min_inliers=self.min_inliers,
        )
        if plane is None:
            return None, np.zeros(depth.shape, bool)
        # Plane in camera coordinates: n_c . x_c + d_c = 0 with n_c = R^T n, d_c = d + n . t.
        n_cam = rotation.T @ plane.normal
        d_cam = plane.offset + float(plane.normal @ camera_position)
        distance = z * (n_cam[0] * ray_x + n_cam[1] * ray_y + n_cam[2]) + d_cam
        return plane, valid & (np.abs(distance) <= self.height_band_m)

    def segment_paths(self, frame: Frame) -> np.ndarray:
        """(H, W) bool at the RGB resolution: pixels on the ground plane.

        Raises:
            DataError: the frame has no depth.
        """
        depth = require_depth(frame, self.name)
        plane, mask = self._fit(frame, depth)
        if plane is None:
            log.debug("frame %d: no near-horizontal ground plane in depth", frame.index)
        return resize_mask(mask, frame.intrinsics.width, frame.intrinsics.height)


def _vertical_normals(frame: Frame, depth: np.ndarray, step: int) -> tuple[np.ndarray, np.ndarray]:
    """|n_z| of the world-frame surface normal per depth pixel, and where it is defined."""
    k = frame.depth_intrinsics
    ray_x, ray_y = _camera_rays(k)
    z = cv2.medianBlur(depth.astype(np.float32), 5).astype(np.float64)
    points = np.stack([ray_x * z, ray_y * z, z], axis=-1)
    ok = np.isfinite(z) & (z > 0)
    du = np.zeros_like(points)
    dv = np.zeros_like(points)
    du[:, step:-step] = points[:, 2 * step :] - points[:, : -2 * step]
    dv[step:-step] = points[2 * step :] - points[: -2 * step]
    ok_u = np.zeros_like(ok)
    ok_v = np.zeros_like(ok)
    ok_u[:, step:-step] = ok[:, 2 * step :] & ok[:, : -2 * step]
    ok_v[step:-step] = ok[2 * step :] & ok[: -2 * step]
    normal = np.cross(du, dv)
    length = np.linalg.norm(normal, axis=-1)
    defined = ok & ok_u & ok_v & (length > 1e-12)
    rotation = np.asarray(frame.world_from_camera, dtype=np.float64)[:3, :3]
    n_up = normal @ rotation[2]
    vertical = np.zeros(depth.shape, np.float64)
    np.divide(np.abs(n_up), length, out=vertical, where=defined)
    return vertical, defined


def vegetation_mask(rgb: np.ndarray, min_exg: float = 0.1, *, min_brightness: int = 60) -> np.ndarray:
    """(H, W) bool: pixels whose normalised excess green ``(2G - R - B) / (R + G + B)``
    exceeds ``min_exg``; pixels darker than ``min_brightness`` (sum of channels) never are.

    >>> vegetation_mask(np.array([[[60, 140, 50], [128, 128, 128]]], np.uint8)).tolist()
    [[True, False]]
    """
    c = rgb.astype(np.float32)
    total = c.sum(axis=2)
    exg = (2.0 * c[..., 1] - c[..., 0] - c[..., 2]) / np.maximum(total, 1.0)
    return (exg > min_exg) & (total > min_brightness)


class SeededPathSegmenter:
    """Region growing from seeds at the bottom of the image, in Lab colour and normal space.

    The image is downscaled to ``work_width`` and smoothed; from each seed, ``cv2.floodFill``
    grows through neighbours whose Lab colour differs by less than ``color_tolerance`` (L
    twice as loose, for shading), and never enters a barrier: pixels whose chroma-weighted Lab
    distance to the seed's colour exceeds ``max_color_distance``, or (with ``use_depth``)
    whose depth normal is more than ``max_normal_deg`` from vertical, or (with
    ``exclude_vegetation``) that are vegetation by the normalised excess-green index
    ``(2G - R - B) / (R + G + B) > vegetation_exg`` (Woebbecke et al. 1995). The last is what
    keeps an outdoor path apart from the flat lawn beside it, which geometry cannot: a seed
    that lands on grass (the camera looking aside) grows nothing. The union of the grown
    regions, closed to fill small holes (markings, specks), is resized to the RGB resolution.

    Args:
        seed_points: Seeds as (x, y) fractions of the image width and height.
        color_tolerance: Largest Lab step between neighbours (OpenCV 8-bit Lab units).
        max_color_distance: Largest Lab distance to the seed's colour (L weighted by 1/2).
        use_depth: Block growth where depth normals are not vertical; the frame must have
            depth. With False, colour alone decides.
        max_normal_deg: Largest angle between a surface normal and world up.
        work_width: Width the image is processed at (smaller is faster and smoother).
        close_px: Size of the closing that fills holes, in work pixels (0 = none).
        exclude_vegetation: Vegetation pixels are barriers (turn off for green floors).
        vegetation_exg: Excess-green threshold above which a pixel is vegetation.
    """

    name = "seeded"

    def __init__(
        self,
        *,
        seed_points: Sequence[tuple[float, float]] = ((0.5, 0.95), (0.4, 0.95), (0.6, 0.95)),
        color_tolerance: float = 4.0,
        max_color_distance: float = 30.0,
        use_depth: bool = True,
        max_normal_deg: float = 25.0,
        work_width: int = 320,
        close_px: int = 5,
        exclude_vegetation: bool = True,
        vegetation_exg: float = 0.1,
    ) -> None:
        points = tuple((float(x), float(y)) for x, y in seed_points)
        if not points or not all(0.0 <= x <= 1.0 and 0.0 <= y <= 1.0 for x, y in points):
            raise ConfigError(f"seed_points must be (x, y) fractions in [0, 1], got {seed_points!r}")
        if not color_tolerance >= 0 or not max_color_distance > 0:
            raise ConfigError("color_tolerance must be >= 0 and max_color_distance > 0")
        if not 0 < max_normal_deg < 90:
            raise ConfigError(f"max_normal_deg must be in (0, 90), got {max_normal_deg}")
        if work_width < 16:
            raise ConfigError(f"work_width must be at least 16, got {work_width}")
        self.seed_points = points
        self.color_tolerance = float(color_tolerance)
        self.max_color_distance = float(max_color_distance)
        self.use_depth = bool(use_depth)
        self.max_normal_deg = float(max_normal_deg)
        self.work_width = int(work_width)
        self.close_px = int(close_px)
        if not -1.0 < vegetation_exg < 2.0:
            raise ConfigError(f"vegetation_exg must be in (-1, 2), got {vegetation_exg}")
        self.exclude_vegetation = bool(exclude_vegetation)
        self.vegetation_exg = float(vegetation_exg)

    def segment_paths(self, frame: Frame) -> np.ndarray:
        """(H, W) bool at the RGB resolution: the region grown from the seeds.

        Raises:
            DataError: ``use_depth`` is set and the frame has no depth.
        """
        if self.use_depth and frame.depth is None:
            raise DataError(
                f"frame {frame.index} has no depth, which the 'seeded' path segmenter needs for normals; "
                "pass use_depth=False to grow by colour alone",
                path=frame.source or None,
                field="depth",
            )
        big_h, big_w = frame.rgb.shape[:2]
        scale = min(1.0, self.work_width / big_w)
        w, h = max(1, round(big_w * scale)), max(1, round(big_h * scale))
        small = cv2.resize(frame.rgb, (w, h), interpolation=cv2.INTER_AREA) if (w, h) != (big_w, big_h) else frame.rgb
        small = cv2.GaussianBlur(small, (5, 5), 0)
        lab = cv2.cvtColor(small, cv2.COLOR_RGB2Lab)
        lab_f = lab.astype(np.float32)
        barrier = vegetation_mask(small, self.vegetation_exg) if self.exclude_vegetation else np.zeros((h, w), bool)
        if self.use_depth:
            assert frame.depth is not None
            step = max(1, min(frame.depth.shape) // 100)
            vertical, defined = _vertical_normals(frame, frame.depth, step)
            steep = defined & (vertical < np.cos(np.deg2rad(self.max_normal_deg)))
            barrier |= resize_mask(steep, w, h)
        region = np.zeros((h, w), bool)
        tol = self.color_tolerance
        for fx, fy in self.seed_points:
            x = min(w - 1, int(fx * (w - 1) + 0.5))
            y = min(h - 1, int(fy * (h - 1) + 0.5))
            if barrier[y, x] or region[y, x]:
                continue
            y0, y1, x0, x1 = max(0, y - 3), min(h, y + 4), max(0, x - 3), min(w, x + 4)
            seed_colour = np.median(lab_f[y0:y1, x0:x1].reshape(-1, 3), axis=0)
            delta = lab_f - seed_colour
            delta[..., 0] *= 0.5
            far = np.einsum("ijk,ijk->ij", delta, delta) > self.max_color_distance**2
            mask = np.zeros((h + 2, w + 2), np.uint8)
            mask[1:-1, 1:-1] = barrier | far | region
            if mask[y + 1, x + 1]:
                continue
            flags = 4 | cv2.FLOODFILL_MASK_ONLY | (255 << 8)
            cv2.floodFill(lab, mask, (x, y), (0, 0, 0), (2 * tol, tol, tol), (2 * tol, tol, tol), flags)
            region |= mask[1:-1, 1:-1] == 255
        if self.close_px > 1 and region.any():
            kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (self.close_px, self.close_px))
            region = cv2.morphologyEx(region.astype(np.uint8), cv2.MORPH_CLOSE, kernel).astype(bool)
        return resize_mask(region, big_w, big_h)
