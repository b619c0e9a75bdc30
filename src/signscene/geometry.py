"""Rigid-body geometry, camera models and the sign frame. Pure numpy.

Transforms are 4x4 float64 arrays named ``a_from_b`` (points in frame b to frame a).
Quaternions are scalar-last ``(qx, qy, qz, qw)``, as in the SiGNgapore ``odometry.csv``.
Cameras use the OpenCV axes (x right, y down, z forward); the world is z up.
"""

from __future__ import annotations

import numpy as np

from signscene.errors import DataError
from signscene.types import Intrinsics

__all__ = [
    "OPENGL_FROM_OPENCV",
    "ZUP_FROM_YUP",
    "se3",
    "compose",
    "invert",
    "transform_points",
    "rotation_from_quaternion",
    "quaternion_from_rotation",
    "pose_from_quaternion",
    "quaternion_from_pose",
    "flip_camera_convention",
    "backproject_depth",
    "project_points",
    "world_from_sign_frame",
    "fit_plane",
    "yaw_rotation",
]

OPENGL_FROM_OPENCV = np.diag([1.0, -1.0, -1.0, 1.0])
"""Camera axes change: OpenCV (x right, y down, z forward) to OpenGL/ARKit (x right, y up,
z backward). It is its own inverse."""

ZUP_FROM_YUP = np.array(
    [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, -1.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
)
"""World axes change: a y-up world (ARKit: x right, y up, z toward the viewer) to our z-up
world (x, -z, y). Right-handed, determinant +1."""


def se3(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Assemble a 4x4 transform from a (3, 3) rotation and a (3,) translation.

    >>> se3(np.eye(3), [1, 2, 3])[:3, 3].tolist()
    [1.0, 2.0, 3.0]
    """
    out = np.eye(4)
    out[:3, :3] = np.asarray(rotation, dtype=np.float64)
    out[:3, 3] = np.asarray(translation, dtype=np.float64).reshape(3)
    return out


def compose(*transforms: np.ndarray) -> np.ndarray:
    """Chain transforms left to right: ``compose(a_from_b, b_from_c) == a_from_c``."""
    out = np.eye(4)
    for t in transforms:
        out = out @ np.asarray(t, dtype=np.float64)
    return out


def invert(a_from_b: np.ndarray) -> np.ndarray:
    """Invert a rigid transform exactly (transpose the rotation): returns ``b_from_a``."""
    a_from_b = np.asarray(a_from_b, dtype=np.float64)
    rotation_t = a_from_b[:3, :3].T
    return se3(rotation_t, -rotation_t @ a_from_b[:3, 3])


def transform_points(a_from_b: np.ndarray, points_b: np.ndarray) -> np.ndarray:
    """Map (N, 3) points from frame b to frame a. Returns (N, 3) float64.

    >>> transform_points(se3(np.eye(3), [0, 0, 1]), np.zeros((1, 3))).tolist()
    [[0.0, 0.0, 1.0]]
    """
    points_b = np.asarray(points_b, dtype=np.float64)
    if points_b.ndim != 2 or points_b.shape[1] != 3:
        raise DataError(f"points must be (N, 3), got shape {points_b.shape}")
    return points_b @ a_from_b[:3, :3].T + a_from_b[:3, 3]


def rotation_from_quaternion(q_xyzw: np.ndarray) -> np.ndarray:
    """(3, 3) rotation from a scalar-last quaternion; it is normalised first.

    Raises:
        DataError: if the quaternion is zero or not finite.
    """
    q = np.asarray(q_xyzw, dtype=np.float64).reshape(4)
    norm = float(np.linalg.norm(q))
    if not np.isfinite(norm) or norm < 1e-9:
        raise DataError(f"quaternion must be finite and non-zero, got {q.tolist()}")
    x, y, z, w = q / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def quaternion_from_rotation(rotation: np.ndarray) -> np.ndarray:
    """Scalar-last unit quaternion of a (3, 3) rotation, with ``qw >= 0``.

    Uses the numerically stable branch on the largest diagonal term.
    """
    m = np.asarray(rotation, dtype=np.float64)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = np.array([(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4])
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array([s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s])
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = np.array([(m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = np.array([(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s])
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def pose_from_quaternion(translation: np.ndarray, q_xyzw: np.ndarray) -> np.ndarray:
    """4x4 transform from a translation (3,) and a scalar-last quaternion (4,)."""
    return se3(rotation_from_quaternion(q_xyzw), translation)


def quaternion_from_pose(a_from_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split a 4x4 transform into (translation (3,), scalar-last quaternion (4,))."""
    return np.asarray(a_from_b[:3, 3], dtype=np.float64).copy(), quaternion_from_rotation(a_from_b[:3, :3])


def flip_camera_convention(world_from_camera: np.ndarray) -> np.ndarray:
    """Switch a camera pose between OpenCV and OpenGL camera axes (an involution)."""
    return np.asarray(world_from_camera, dtype=np.float64) @ OPENGL_FROM_OPENCV


def backproject_depth(
    depth: np.ndarray,
    intrinsics: Intrinsics,
    mask: np.ndarray | None = None,
    *,
    stride: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """Back-project valid depth pixels to 3D points in the camera frame.

    Args:
        depth: (H, W) float metres, 0 or non-finite = invalid.
        intrinsics: Intrinsics for ``depth``'s resolution (W, H).
        mask: optional (H, W) bool; only pixels where it is True are used.
        stride: take every ``stride``-th row and column.

    Returns:
        points: (N, 3) float64, OpenCV camera frame, metres.
        pixels: (N, 2) int64 ``(u, v)`` pixel coordinates of the points.
    """
    depth = np.asarray(depth)
    if depth.ndim != 2:
        raise DataError(f"depth must be (H, W), got shape {depth.shape}", field="depth")
    h, w = depth.shape
    if (w, h) != (intrinsics.width, intrinsics.height):
        raise DataError(
            f"depth is {w}x{h} but intrinsics are for {intrinsics.width}x{intrinsics.height}; "
            "use intrinsics.scaled(w, h)",
            field="intrinsics",
        )
    vs, us = np.mgrid[0:h:stride, 0:w:stride]
    z = depth[::stride, ::stride].astype(np.float64)
    valid = np.isfinite(z) & (z > 0)
    if mask is not None:
        if mask.shape != depth.shape:
            raise DataError(f"mask shape {mask.shape} differs from depth {depth.shape}", field="mask")
        valid &= mask[::stride, ::stride]
    u = us[valid]
    v = vs[valid]
    z = z[valid]
    x = (u - intrinsics.cx) / intrinsics.fx * z
    y = (v - intrinsics.cy) / intrinsics.fy * z
    return np.stack([x, y, z], axis=1), np.stack([u, v], axis=1).astype(np.int64)


def project_points(points_camera: np.ndarray, intrinsics: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Project (N, 3) camera-frame points to pixels.

    Returns:
        uv: (N, 2) float64 pixel coordinates (meaningless where not ``in_front``).
        in_front: (N,) bool, z > 1e-9.
    """
    p = np.asarray(points_camera, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise DataError(f"points must be (N, 3), got shape {p.shape}")
    z = p[:, 2]
    in_front = z > 1e-9
    safe_z = np.where(in_front, z, 1.0)
    u = intrinsics.fx * p[:, 0] / safe_z + intrinsics.cx
    v = intrinsics.fy * p[:, 1] / safe_z + intrinsics.cy
    return np.stack([u, v], axis=1), in_front


def world_from_sign_frame(
    centre: np.ndarray,
    face_normal: np.ndarray,
    *,
    up: np.ndarray = np.array([0.0, 0.0, 1.0]),
    max_tilt_deg: float = 80.0,
) -> np.ndarray:
    """The sign frame (the paper's pose p) from the board centre and the face's normal.

    +x is the reader's forward: horizontal, from the reader into the sign face (opposite the
    outward ``face_normal``); +z is ``up``; +y = z x x is the reader's left.

    Args:
        centre: (3,) board centre, world frame.
        face_normal: (3,) outward normal of the face being read (points toward the reader).
        up: (3,) world up (against gravity).
        max_tilt_deg: boards whose normal is within ``90 - max_tilt_deg`` degrees of vertical
            have no defined forward and are rejected.

    Returns:
        (4, 4) ``world_from_sign``.

    >>> t = world_from_sign_frame(np.zeros(3), np.array([0.0, -1.0, 0.0]))
    >>> (t[:3, 0] + 0.0).round(6).tolist(), (t[:3, 1] + 0.0).round(6).tolist()
    ([0.0, 1.0, 0.0], [-1.0, 0.0, 0.0])
    """
    up = np.asarray(up, dtype=np.float64)
    up = up / np.linalg.norm(up)
    n = np.asarray(face_normal, dtype=np.float64)
    n_norm = float(np.linalg.norm(n))
    if not np.isfinite(n_norm) or n_norm < 1e-9:
        raise DataError(f"sign normal must be finite and non-zero, got {n.tolist()}", field="normal")
    forward = -n / n_norm
    forward = forward - up * float(forward @ up)
    horizontal = float(np.linalg.norm(forward))
    if horizontal < np.cos(np.deg2rad(max_tilt_deg)):
        raise DataError(
            f"sign normal {n.tolist()} is too close to vertical to define a forward direction",
            field="normal",
        )
    x = forward / horizontal
    z = up
    y = np.cross(z, x)
    return se3(np.stack([x, y, z], axis=1), np.asarray(centre, dtype=np.float64))


def fit_plane(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares plane through (N, 3) points (N >= 3).

    Returns:
        centroid: (3,)
        normal: (3,) unit normal (sign arbitrary; orient it with the caller's viewpoint).
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 3:
        raise DataError(f"plane fit needs (N>=3, 3) points, got shape {p.shape}")
    centroid = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - centroid, full_matrices=False)
    return centroid, vt[2] / np.linalg.norm(vt[2])


def yaw_rotation(yaw: float) -> np.ndarray:
    """(3, 3) rotation about world +z by ``yaw`` radians (counter-clockwise seen from above)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
