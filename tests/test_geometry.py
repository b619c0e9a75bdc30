"""Geometry: smoke, exception, cardinality and numerical-correctness tests, plus properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from signscene.errors import DataError
from signscene.geometry import (
    OPENGL_FROM_OPENCV,
    ZUP_FROM_YUP,
    backproject_depth,
    compose,
    fit_plane,
    flip_camera_convention,
    invert,
    pose_from_quaternion,
    project_points,
    quaternion_from_pose,
    quaternion_from_rotation,
    rotation_from_quaternion,
    se3,
    transform_points,
    world_from_sign_frame,
    yaw_rotation,
)
from signscene.types import Intrinsics

finite = st.floats(min_value=-10, max_value=10, allow_nan=False, allow_infinity=False)
quaternions = arrays(np.float64, 4, elements=st.floats(-1, 1, allow_nan=False)).filter(
    lambda q: np.linalg.norm(q) > 0.1
)
translations = arrays(np.float64, 3, elements=finite)
K = Intrinsics(fx=525.0, fy=520.0, cx=319.5, cy=239.5, width=640, height=480)


@st.composite
def transforms(draw: st.DrawFn) -> np.ndarray:
    return pose_from_quaternion(draw(translations), draw(quaternions))


# --- numerical correctness against hand-computed values -------------------------------------

def test_quaternion_known_rotations() -> None:
    s = np.sqrt(0.5)
    np.testing.assert_allclose(rotation_from_quaternion([0, 0, s, s]), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(rotation_from_quaternion([1, 0, 0, 0]), np.diag([1.0, -1.0, -1.0]), atol=1e-12)
    np.testing.assert_allclose(quaternion_from_rotation(yaw_rotation(np.pi / 2)), [0, 0, s, s], atol=1e-12)


def test_quaternion_is_normalised_first() -> None:
    np.testing.assert_allclose(rotation_from_quaternion([0, 0, 0, 5.0]), np.eye(3))


def test_transform_points_hand_computed() -> None:
    t = se3(yaw_rotation(np.pi / 2), [1.0, 0.0, 0.0])
    np.testing.assert_allclose(transform_points(t, np.array([[1.0, 0.0, 0.0]])), [[1.0, 1.0, 0.0]], atol=1e-12)


def test_compose_reads_like_a_chain() -> None:
    a_from_b = se3(np.eye(3), [1, 0, 0])
    b_from_c = se3(yaw_rotation(np.pi), [0, 2, 0])
    p_c = np.array([[1.0, 0.0, 0.0]])
    expected = transform_points(a_from_b, transform_points(b_from_c, p_c))
    np.testing.assert_allclose(transform_points(compose(a_from_b, b_from_c), p_c), expected, atol=1e-12)


def test_zup_from_yup_maps_axes() -> None:
    up_yup = np.array([[0.0, 1.0, 0.0]])
    np.testing.assert_allclose(transform_points(ZUP_FROM_YUP, up_yup), [[0, 0, 1]])
    assert np.isclose(np.linalg.det(ZUP_FROM_YUP[:3, :3]), 1.0)


def test_backproject_center_pixel() -> None:
    depth = np.zeros((480, 640), np.float32)
    depth[240, 320] = 2.0
    depth[0, 0] = np.nan
    points, pixels = backproject_depth(depth, K)
    assert points.shape == (1, 3) and pixels.tolist() == [[320, 240]]
    np.testing.assert_allclose(points[0], [0.5 / 525 * 2, 0.5 / 520 * 2, 2.0])


def test_backproject_mask_and_stride() -> None:
    depth = np.ones((4, 6), np.float32)
    k = K.scaled(6, 4)
    mask = np.zeros((4, 6), bool)
    mask[:, :3] = True
    points, pixels = backproject_depth(depth, k, mask, stride=2)
    assert len(points) == 4 and set(map(tuple, pixels.tolist())) == {(0, 0), (2, 0), (0, 2), (2, 2)}


def test_intrinsics_scaling_keeps_pixel_centres() -> None:
    # A point at the principal ray lands on cx in both resolutions; the image corner maps to the corner.
    small = K.scaled(320, 240)
    assert small.fx == pytest.approx(262.5) and small.cx == pytest.approx(159.5)
    lidar = Intrinsics(fx=1400, fy=1400, cx=959.5, cy=719.5, width=1920, height=1440).scaled(256, 192)
    assert lidar.cx == pytest.approx(127.5) and lidar.cy == pytest.approx(95.5)


def test_sign_frame_axes() -> None:
    # A sign facing -y (its face normal points toward a reader standing at -y): forward is +y.
    t = world_from_sign_frame(np.array([1.0, 2.0, 2.0]), np.array([0.0, -1.0, 0.0]))
    np.testing.assert_allclose(t[:3, 0], [0, 1, 0], atol=1e-12)  # forward: into the face
    np.testing.assert_allclose(t[:3, 1], [-1, 0, 0], atol=1e-12)  # reader's left
    np.testing.assert_allclose(t[:3, 2], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(t[:3, 3], [1, 2, 2])


def test_sign_frame_tilted_normal_is_levelled() -> None:
    n = np.array([-np.cos(0.3), 0.0, -np.sin(0.3)])  # hanging sign tilted down toward the reader
    t = world_from_sign_frame(np.zeros(3), n)
    np.testing.assert_allclose(t[:3, 0], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(t[:3, :3].T @ t[:3, :3], np.eye(3), atol=1e-12)


def test_fit_plane_hand_computed() -> None:
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-1, 1, 100), rng.uniform(-1, 1, 100), np.full(100, 3.0)])
    centroid, normal = fit_plane(pts)
    assert abs(centroid[2] - 3.0) < 1e-12 and abs(abs(normal[2]) - 1) < 1e-12


# --- exceptions ---------------------------------------------------------------------------

@pytest.mark.parametrize("q", [[0, 0, 0, 0], [np.nan, 0, 0, 1], [np.inf, 0, 0, 1]])
def test_bad_quaternion_raises(q: list[float]) -> None:
    with pytest.raises(DataError):
        rotation_from_quaternion(np.array(q, dtype=float))


def test_vertical_sign_normal_raises() -> None:
    with pytest.raises(DataError, match="vertical"):
        world_from_sign_frame(np.zeros(3), np.array([0.0, 0.0, 1.0]))


def test_backproject_resolution_mismatch_raises() -> None:
    with pytest.raises(DataError, match="scaled"):
        backproject_depth(np.ones((10, 10), np.float32), K)


@pytest.mark.parametrize("shape", [(3,), (2, 2), (4, 3, 1)])
def test_points_shape_checked(shape: tuple[int, ...]) -> None:
    with pytest.raises(DataError):
        transform_points(np.eye(4), np.zeros(shape))
    with pytest.raises(DataError):
        project_points(np.zeros(shape), K)


# --- properties ----------------------------------------------------------------------------

@given(transforms())
def test_invert_is_inverse(t: np.ndarray) -> None:
    np.testing.assert_allclose(t @ invert(t), np.eye(4), atol=1e-9)
    np.testing.assert_allclose(invert(invert(t)), t, atol=1e-9)


@given(quaternions)
def test_quaternion_round_trip_up_to_sign(q: np.ndarray) -> None:
    q = q / np.linalg.norm(q)
    back = quaternion_from_rotation(rotation_from_quaternion(q))
    assert np.allclose(back, q, atol=1e-9) or np.allclose(back, -q, atol=1e-9)
    assert back[3] >= 0


@given(transforms())
def test_pose_quaternion_round_trip(t: np.ndarray) -> None:
    translation, q = quaternion_from_pose(t)
    np.testing.assert_allclose(pose_from_quaternion(translation, q), t, atol=1e-9)


@given(transforms())
def test_camera_flip_is_involution(t: np.ndarray) -> None:
    np.testing.assert_array_equal(flip_camera_convention(flip_camera_convention(t)), t)
    np.testing.assert_array_equal(OPENGL_FROM_OPENCV @ OPENGL_FROM_OPENCV, np.eye(4))


@settings(max_examples=50)
@given(
    st.floats(0, 639), st.floats(0, 479), st.floats(0.1, 50.0, allow_nan=False)
)
def test_projection_round_trip(u: float, v: float, z: float) -> None:
    p = np.array([[(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z]])
    uv, in_front = project_points(p, K)
    assert in_front.all()
    np.testing.assert_allclose(uv[0], [u, v], atol=1e-6)


@settings(max_examples=30)
@given(transforms())
def test_backprojected_points_reproject_to_their_pixels(t: np.ndarray) -> None:
    rng = np.random.default_rng(1)
    k = K.scaled(32, 24)
    depth = rng.uniform(0.5, 5.0, size=(24, 32)).astype(np.float32)
    points, pixels = backproject_depth(depth, k)
    world = transform_points(t, points)
    uv, in_front = project_points(transform_points(invert(t), world), k)
    assert in_front.all()
    np.testing.assert_allclose(uv, pixels, atol=1e-6)


@given(st.floats(-np.pi, np.pi), st.floats(-0.5, 0.5))
def test_sign_frame_is_right_handed_and_opposes_normal(yaw: float, tilt: float) -> None:
    n = np.array([np.cos(yaw) * np.cos(tilt), np.sin(yaw) * np.cos(tilt), np.sin(tilt)])
    t = world_from_sign_frame(np.zeros(3), n)
    r = t[:3, :3]
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-9)
    assert np.linalg.det(r) == pytest.approx(1.0)
    assert r[:, 0] @ n < 0 and abs(r[2, 0]) < 1e-12
