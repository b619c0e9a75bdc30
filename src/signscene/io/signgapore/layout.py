"""File names and columns of the layout, and the small types shared by its reader and writer."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

__all__ = [
    "DEPTH_SUFFIXES",
    "IMAGE_SUFFIXES",
    "IMU_HEADER",
    "ODOMETRY_HEADER",
    "CameraConvention",
    "GravityCheck",
    "ImuData",
]

ODOMETRY_HEADER = ["timestamp", "frame", "x", "y", "z", "qx", "qy", "qz", "qw"]
IMU_HEADER = ["timestamp", "ax", "ay", "az", "gx", "gy", "gz"]
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
DEPTH_SUFFIXES = (".png", ".npy")


class CameraConvention(StrEnum):
    """Camera axes of the poses stored in ``odometry.csv``."""

    OPENCV = "opencv"
    """x right, y down, z forward (what Stray Scanner's own tools assume)."""
    OPENGL = "opengl"
    """x right, y up, z backward (ARKit's native camera axes)."""


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ImuData:
    """IMU samples: ``timestamps`` (M,) s, ``accel`` (M, 3) m/s^2, ``gyro`` (M, 3) rad/s, device frame."""

    timestamps: np.ndarray
    accel: np.ndarray
    gyro: np.ndarray


@dataclass(frozen=True, slots=True, kw_only=True)
class GravityCheck:
    """Result of checking the camera convention against the floor seen in depth.

    Attributes:
        ok: the floor lies below the camera along gravity.
        floor_offset_m: median height of bottom-of-image points relative to the camera
            (negative when the floor is below, as it should be).
        frames_used: how many frames had enough depth to judge.
    """

    ok: bool
    floor_offset_m: float
    frames_used: int
