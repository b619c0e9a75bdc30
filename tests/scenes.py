"""Small synthetic scenes with analytic ground truth, shared by tests (import as `scenes`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from signscene.geometry import se3, yaw_rotation
from signscene.io import Query, QueryOption, ScenarioWriter
from signscene.io.signgapore import ImuData
from signscene.types import Frame, Intrinsics

# Camera looking along world +x, level: OpenCV axes x right = world -y, y down = world -z, z fwd = world +x.
WORLD_FROM_LEVEL_CAMERA = np.array(
    [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
)


def level_camera_pose(x: float, y: float, height: float, yaw: float) -> np.ndarray:
    """world_from_camera of an upright camera at (x, y, height) looking along heading ``yaw``."""
    return se3(yaw_rotation(yaw) @ WORLD_FROM_LEVEL_CAMERA, [x, y, height])


def floor_depth(intrinsics: Intrinsics, height: float) -> np.ndarray:
    """Depth (float32 m, multiple of 1 mm) of a level camera at ``height`` over an infinite floor."""
    v = np.arange(intrinsics.height, dtype=np.float64)[:, None]
    ray_down = (v - intrinsics.cy) / intrinsics.fy  # y/z of the ray
    with np.errstate(divide="ignore"):
        z = np.where(ray_down > 1e-3, height / np.maximum(ray_down, 1e-3), 0.0)
    z = np.where(z < 20.0, z, 0.0)
    z = np.broadcast_to(z, (intrinsics.height, intrinsics.width))
    return (np.rint(z * 1000.0) / 1000.0).astype(np.float32)


def make_frames(n: int = 4, *, width: int = 64, height: int = 48, depth_size: tuple[int, int] | None = (32, 24), seed: int = 0) -> list[Frame]:
    rng = np.random.default_rng(seed)
    k = Intrinsics(fx=50.0, fy=50.0, cx=(width - 1) / 2, cy=(height - 1) / 2, width=width, height=height)
    frames = []
    for i in range(n):
        pose = level_camera_pose(0.3 * i, 0.1 * i, 1.5, 0.2 * i)
        depth = conf = None
        if depth_size is not None:
            kd = k.scaled(*depth_size)
            depth = floor_depth(kd, 1.5)
            conf = np.full(depth.shape, 2, dtype=np.uint8)
            conf[depth == 0] = 0
        frames.append(
            Frame(
                index=i,
                timestamp=10.0 + i / 30.0,
                rgb=rng.integers(0, 256, size=(height, width, 3), dtype=np.uint8),
                intrinsics=k,
                world_from_camera=pose,
                depth=depth,
                confidence=conf,
            )
        )
    return frames


def write_scenario(root: Path, frames: list[Frame], *, query: Query | None = None, imu: bool = True) -> Path:
    with ScenarioWriter(root, intrinsics=frames[0].intrinsics) as writer:
        for f in frames:
            writer.write_frame(f)
        if imu:
            t = np.array([f.timestamp for f in frames])
            writer.write_imu(ImuData(timestamps=t, accel=np.tile([0.0, -9.81, 0.0], (len(t), 1)), gyro=np.zeros((len(t), 3))))
        if query is not None:
            writer.write_query(query)
    return root
