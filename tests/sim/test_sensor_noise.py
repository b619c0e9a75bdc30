from __future__ import annotations

import numpy as np

from scenes import level_camera_pose
from signscene.geometry import yaw_rotation
from signscene.sim.sensor_noise import (
    GRAVITY_M_S2,
    DriftModel,
    LidarModel,
    apply_drift,
    lidar_depth,
    synthesize_imu,
)


def test_lidar_depth_resolution_noise_and_confidence() -> None:
    depth = np.full((480, 640), 2.0, np.float32)
    depth[:, 320:] = 8.0  # far half: low confidence
    depth[:10] = 0.0  # no return
    d, c = lidar_depth(depth, LidarModel(), np.random.default_rng(0))
    assert d.shape == (192, 256) and d.dtype == np.float32 and c.dtype == np.uint8
    near = d[50:150, 20:100]
    assert abs(float(near.mean()) - 2.0) < 0.005 and 0.005 < float(near.std()) < 0.03
    assert (c[50:150, 20:100] == 2).all() and (c[50:150, 150:250] == 1).all()
    assert (d[:3] == 0).all() and (c[:3] == 0).all()
    assert (c[50:150, 127:129] <= 1).all()  # the depth edge


def test_lidar_depth_deterministic() -> None:
    depth = np.random.default_rng(1).uniform(0.5, 6, (96, 128)).astype(np.float32)
    a = lidar_depth(depth, LidarModel(width=64, height=48), np.random.default_rng(3))
    b = lidar_depth(depth, LidarModel(width=64, height=48), np.random.default_rng(3))
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_drift_keeps_first_pose_and_gravity() -> None:
    poses = np.stack([level_camera_pose(0.1 * i, 0.0, 1.5, 0.0) for i in range(100)])
    drifted = apply_drift(poses, DriftModel(position_m_per_sqrt_m=0.02, yaw_rad_per_sqrt_m=0.01), np.random.default_rng(0))
    np.testing.assert_allclose(drifted[0], poses[0], atol=1e-12)
    # Gravity is exact: camera y (down) stays horizontal-free of tilt.
    np.testing.assert_allclose(drifted[:, 2, 1], poses[:, 2, 1], atol=1e-12)
    err = np.linalg.norm(drifted[-1, :3, 3] - poses[-1, :3, 3])
    assert 0.0 < err < 0.5


def test_imu_at_rest_reads_gravity_in_camera_frame() -> None:
    poses = np.stack([level_camera_pose(0.0, 0.0, 1.5, 0.3)] * 10)
    accel, gyro = synthesize_imu(np.arange(10) / 30, poses, np.random.default_rng(0), accel_noise_m_s2=0, gyro_noise_rad_s=0)
    # Level camera: world up is camera -y.
    np.testing.assert_allclose(accel, np.tile([0.0, -GRAVITY_M_S2, 0.0], (10, 1)), atol=1e-9)
    np.testing.assert_allclose(gyro, 0.0, atol=1e-12)


def test_imu_gyro_of_constant_yaw_rate() -> None:
    t = np.arange(30) / 30.0
    rate = 0.5
    poses = np.stack([level_camera_pose(0.0, 0.0, 1.5, rate * ti) for ti in t])
    _, gyro = synthesize_imu(t, poses, np.random.default_rng(0), accel_noise_m_s2=0, gyro_noise_rad_s=0)
    # Yaw about world +z is rotation about camera -y for a level camera.
    np.testing.assert_allclose(gyro, np.tile([0.0, -rate, 0.0], (30, 1)), atol=1e-9)
    assert yaw_rotation(0).shape == (3, 3)
