"""Sensor models for simulated recordings: iPhone-like LiDAR depth, odometry drift, IMU.

Each takes what a perfect renderer gives and an explicit ``np.random.Generator``, and returns
what a hand-held Stray Scanner recording would store.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from signscene.geometry import se3, yaw_rotation

__all__ = ["LidarModel", "lidar_depth", "DriftModel", "apply_drift", "synthesize_imu", "GRAVITY_M_S2"]

GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True, slots=True, kw_only=True)
class LidarModel:
    """An iPhone-like depth sensor: low resolution, range-dependent noise, confidence.

    Attributes:
        width: depth image width, pixels (iPhone LiDAR: 256).
        height: depth image height, pixels (iPhone LiDAR: 192).
        noise_m: noise standard deviation at 0 m.
        noise_per_m2: extra standard deviation per squared metre of range.
        max_range_m: beyond this, depth is 0 (invalid) and confidence 0.
        low_confidence_range_m: beyond this, confidence is 1.
        edge_gradient: relative depth jump between neighbours that marks an edge (confidence 1).
    """

    width: int = 256
    height: int = 192
    noise_m: float = 0.005
    noise_per_m2: float = 0.002
    max_range_m: float = 12.0
    low_confidence_range_m: float = 5.0
    edge_gradient: float = 0.08


def lidar_depth(depth_m: np.ndarray, model: LidarModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Degrade dense depth (H, W) to the sensor's resolution, noise and confidence.

    Downsampling takes the nearest sample (no mixing across depth edges, as a real sensor
    returns one surface per pixel).

    Returns:
        depth: (height, width) float32 metres, 0 = invalid.
        confidence: (height, width) uint8 in 0..2.
    """
    small = cv2.resize(depth_m.astype(np.float32), (model.width, model.height), interpolation=cv2.INTER_NEAREST)
    valid = np.isfinite(small) & (small > 0) & (small <= model.max_range_m)
    sigma = model.noise_m + model.noise_per_m2 * small**2
    noisy = small + rng.standard_normal(small.shape).astype(np.float32) * sigma.astype(np.float32)
    noisy = np.where(valid & (noisy > 0), noisy, 0.0).astype(np.float32)
    confidence = np.full(small.shape, 2, dtype=np.uint8)
    padded = np.pad(small, 1, mode="edge")
    jump = np.zeros_like(small)
    for dy, dx in ((0, 1), (1, 0), (2, 1), (1, 2)):
        jump = np.maximum(jump, np.abs(padded[dy : dy + small.shape[0], dx : dx + small.shape[1]] - small))
    edge = jump > model.edge_gradient * np.maximum(small, 1e-3)
    confidence[edge | (small > model.low_confidence_range_m)] = 1
    confidence[noisy == 0] = 0
    return noisy, confidence


@dataclass(frozen=True, slots=True, kw_only=True)
class DriftModel:
    """Visual-inertial odometry drift as a random walk driven by distance travelled.

    Attributes:
        position_m_per_sqrt_m: position random-walk density (m per sqrt(m) travelled).
        yaw_rad_per_sqrt_m: yaw random-walk density (rad per sqrt(m) travelled).
    """

    position_m_per_sqrt_m: float = 0.01
    yaw_rad_per_sqrt_m: float = 0.002


def apply_drift(world_from_camera: np.ndarray, model: DriftModel, rng: np.random.Generator) -> np.ndarray:
    """Add odometry drift to true poses (N, 4, 4); the first pose is kept exact.

    The error is a rigid transform about the first pose that grows as a random walk (yaw about
    gravity, and horizontal and vertical position), so gravity stays exact as in VIO.
    """
    poses = np.asarray(world_from_camera, dtype=np.float64)
    n = len(poses)
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    scale = np.sqrt(np.maximum(steps, 0.0))[:, None]
    dp = np.vstack([np.zeros((1, 3)), np.cumsum(rng.standard_normal((n - 1, 3)) * scale * model.position_m_per_sqrt_m, axis=0)])
    dyaw = np.concatenate([[0.0], np.cumsum(rng.standard_normal(n - 1) * scale[:, 0] * model.yaw_rad_per_sqrt_m)])
    origin = poses[0, :3, 3]
    out = np.empty_like(poses)
    for i in range(n):
        # Rotate about the start so the error does not depend on where the world origin is.
        drift = se3(yaw_rotation(dyaw[i]), origin + dp[i]) @ se3(np.eye(3), -origin)
        out[i] = drift @ poses[i]
    return out


def synthesize_imu(
    timestamps: np.ndarray,
    world_from_camera: np.ndarray,
    rng: np.random.Generator,
    *,
    accel_noise_m_s2: float = 0.02,
    gyro_noise_rad_s: float = 0.002,
) -> tuple[np.ndarray, np.ndarray]:
    """Accelerometer (specific force) and gyroscope readings in the camera frame.

    At rest the accelerometer reads +g along world up expressed in the camera frame.

    Returns:
        accel: (N, 3) m/s^2. gyro: (N, 3) rad/s.
    """
    t = np.asarray(timestamps, dtype=np.float64)
    p = world_from_camera[:, :3, 3]
    r = world_from_camera[:, :3, :3]
    n = len(t)
    if n >= 3:
        vel = np.gradient(p, t, axis=0)
        acc_world = np.gradient(vel, t, axis=0)
    else:
        acc_world = np.zeros((n, 3))
    specific_force_world = acc_world + np.array([0.0, 0.0, GRAVITY_M_S2])
    accel = np.einsum("nji,nj->ni", r, specific_force_world)
    gyro = np.zeros((n, 3))
    for i in range(n - 1):
        dt = t[i + 1] - t[i]
        rel = r[i].T @ r[i + 1]
        angle = np.arccos(np.clip((np.trace(rel) - 1) / 2, -1.0, 1.0))
        if angle > 1e-12 and dt > 0:
            axis = np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]]) / (2 * np.sin(angle))
            gyro[i] = axis * angle / dt
    if n >= 2:
        gyro[-1] = gyro[-2]
    accel += rng.standard_normal(accel.shape) * accel_noise_m_s2
    gyro += rng.standard_normal(gyro.shape) * gyro_noise_rad_s
    return accel, gyro
