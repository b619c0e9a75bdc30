"""Geometry fits of fused points: the board plane (RANSAC) and a structure's gravity-aligned box."""

from __future__ import annotations

import cv2
import numpy as np

from signscene.errors import DataError

__all__ = ["fit_plane_ransac", "oriented_box_gravity"]


def fit_plane_ransac(
    points: np.ndarray, *, inlier_m: float, rng: np.random.Generator, iterations: int = 64
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Robust plane through (N, 3) points: RANSAC on triples, then least squares on inliers.

    Returns:
        centroid: (3,) mean of the inliers.
        normal: (3,) unit normal (sign arbitrary).
        inliers: (N,) bool.
    """
    n = len(points)
    if n < 3:
        raise DataError(f"plane fit needs at least 3 points, got {n}")
    best = np.ones(n, dtype=bool)
    best_count = -1
    if n > 3:
        idx = rng.integers(0, n, size=(iterations, 3))
        a, b, c = points[idx[:, 0]], points[idx[:, 1]], points[idx[:, 2]]
        normals = np.cross(b - a, c - a)
        norms = np.linalg.norm(normals, axis=1)
        ok = norms > 1e-9
        normals = normals[ok] / norms[ok, None]
        offsets = np.einsum("ij,ij->i", normals, a[ok])
        for nrm, off in zip(normals, offsets, strict=True):
            inl = np.abs(points @ nrm - off) < inlier_m
            count = int(inl.sum())
            if count > best_count:
                best, best_count = inl, count
    if best.sum() < 3:
        best = np.ones(n, dtype=bool)
    inl_pts = points[best]
    centroid = inl_pts.mean(axis=0)
    _, _, vt = np.linalg.svd(inl_pts - centroid, full_matrices=False)
    normal = vt[2] / np.linalg.norm(vt[2])
    return centroid, normal, best


def oriented_box_gravity(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Gravity-aligned oriented box of (N, 3) world points.

    Yaw from the minimum-area rectangle of the top-down footprint; z extent from the 1st to
    99th height percentile. The box's x axis is its longer side; yaw in (-pi/2, pi/2].

    Returns:
        center (3,), size (3,) along the box's x, y and world z, yaw (radians).
    """
    if len(points) < 3:
        raise DataError(f"oriented box needs at least 3 points, got {len(points)}")
    (cx, cy), (w, h), angle_deg = cv2.minAreaRect(points[:, :2].astype(np.float32))
    yaw = np.deg2rad(angle_deg)
    if h > w:
        w, h = h, w
        yaw += np.pi / 2
    yaw = float(np.arctan2(np.sin(2 * yaw), np.cos(2 * yaw)) / 2)  # the box is symmetric under pi
    if yaw <= -np.pi / 2 + 1e-12:
        yaw += np.pi
    z0, z1 = np.percentile(points[:, 2], [1, 99])
    return np.array([cx, cy, (z0 + z1) / 2]), np.array([w, h, z1 - z0]), yaw
