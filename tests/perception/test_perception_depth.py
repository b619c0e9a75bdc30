from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from signscene.errors import ConfigError, DataError
from signscene.perception import DepthEstimate, create
from signscene.perception.depth import JointBilateralDepthEstimator, SensorDepthEstimator, joint_bilateral_upsample
from signscene.types import Frame, Intrinsics

FG_DEPTH = 1.5


def two_planes(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Depth and foreground mask at continuous pixel-edge coordinates (pixel i spans [i, i+1)) of 640x480.

    Background: a slanted plane (inverse depth affine in u, v, about 3 m). Foreground: a
    fronto-parallel box at 1.5 m whose edges do not fall on the low-resolution sample grid.
    """
    uu, vv = np.meshgrid(u, v)
    fg = (uu >= 250.3) & (uu < 430.7) & (vv >= 100.2) & (vv < 350.6)
    inverse_bg = 1 / 3.0 + 2e-4 * (uu - 320) + 1e-4 * (vv - 240)
    return np.where(fg, FG_DEPTH, 1 / inverse_bg).astype(np.float32), fg


def two_plane_frame(rgb_size: tuple[int, int], depth_size: tuple[int, int]) -> tuple[Frame, np.ndarray, np.ndarray]:
    (big_w, big_h), (w, h) = rgb_size, depth_size
    sx, sy = 640 / big_w, 480 / big_h
    truth, fg = two_planes((np.arange(big_w) + 0.5) * sx, (np.arange(big_h) + 0.5) * sy)
    rgb = np.zeros((big_h, big_w, 3), np.uint8)
    rgb[:] = (60, 120, 200)
    rgb[fg] = (200, 80, 40)
    depth, _ = two_planes((np.arange(w) + 0.5) * 640 / w, (np.arange(h) + 0.5) * 480 / h)
    k = Intrinsics(fx=500 / sx, fy=500 / sy, cx=(big_w - 1) / 2, cy=(big_h - 1) / 2, width=big_w, height=big_h)
    frame = Frame(index=0, timestamp=0.0, rgb=rgb, intrinsics=k, world_from_camera=np.eye(4), depth=depth,
                  confidence=np.full(depth.shape, 2, np.uint8))
    return frame, truth, fg


def edge_band(fg: np.ndarray, radius: int) -> np.ndarray:
    edges = cv2.Canny(fg.astype(np.uint8) * 255, 50, 100) > 0
    return cv2.dilate(edges.astype(np.uint8), np.ones((2 * radius + 1, 2 * radius + 1), np.uint8)) > 0


def interior(shape: tuple[int, int], border: int) -> np.ndarray:
    m = np.zeros(shape, bool)
    m[border:-border, border:-border] = True
    return m


@pytest.mark.parametrize(("rgb_size", "depth_size"), [((640, 480), (256, 192)), ((1920, 1440), (256, 192))])
def test_densify_keeps_edges_sharp_and_planes_exact(rgb_size: tuple[int, int], depth_size: tuple[int, int]) -> None:
    frame, truth, fg = two_plane_frame(rgb_size, depth_size)
    out = JointBilateralDepthEstimator().estimate_depth(frame)
    assert out.depth.shape == truth.shape and out.depth.dtype == np.float32
    scale = rgb_size[0] / depth_size[0]
    near_edge = edge_band(fg, int(np.ceil(2 * scale)))
    bilinear = cv2.resize(frame.depth, rgb_size, interpolation=cv2.INTER_LINEAR)
    err = np.abs(out.depth - truth)
    err_bilinear = np.abs(bilinear - truth)
    assert err[near_edge].mean() < 0.02 * err_bilinear[near_edge].mean()
    assert err[near_edge].mean() < 0.005
    # Flat regions (away from edges; the outermost half sample is held constant) within 1 mm.
    flat = ~near_edge & interior(truth.shape, int(np.ceil(scale)))
    assert err[flat].max() < 1e-3
    assert np.all(out.depth > 0)
    assert out.confidence is not None and np.allclose(out.confidence, 1.0)


def test_densify_drops_low_confidence_samples() -> None:
    frame, truth, fg = two_plane_frame((640, 480), (256, 192))
    depth = frame.depth.copy()
    confidence = frame.confidence.copy()
    depth[60:70, 20:40] = 0.3  # a wrong cluster the sensor marked as unreliable
    confidence[60:70, 20:40] = 0
    noisy = Frame(index=0, timestamp=0.0, rgb=frame.rgb, intrinsics=frame.intrinsics,
                  world_from_camera=frame.world_from_camera, depth=depth, confidence=confidence)
    region = np.zeros(truth.shape, bool)
    region[int(61 * 2.5) : int(69 * 2.5), int(21 * 2.5) : int(39 * 2.5)] = True
    kept = JointBilateralDepthEstimator(min_confidence=0).estimate_depth(noisy).depth
    dropped = JointBilateralDepthEstimator(min_confidence=1).estimate_depth(noisy).depth
    assert np.abs(kept[region] - 0.3).max() < 1e-3
    assert np.all(dropped[region] == 0)  # the hole is left invalid, not invented
    assert np.abs(dropped[~region & (dropped > 0)] - truth[~region & (dropped > 0)]).mean() < 2e-3


def test_densify_without_confidence_and_all_invalid() -> None:
    out, conf = joint_bilateral_upsample(np.zeros((3, 4), np.float32), np.zeros((6, 8, 3), np.uint8))
    assert out.shape == (6, 8) and not out.any() and conf is None
    depth = np.full((3, 4), np.nan, np.float32)
    depth[1, 2] = 2.0
    out, _ = joint_bilateral_upsample(depth, np.zeros((6, 8, 3), np.uint8))
    assert np.isfinite(out).all() and set(np.unique(out)) <= {0.0, 2.0} and (out == 2.0).any()


def test_sensor_same_resolution_is_identity() -> None:
    rgb = np.zeros((4, 6, 3), np.uint8)
    depth = np.arange(24, dtype=np.float32).reshape(4, 6)
    k = Intrinsics(fx=5, fy=5, cx=2.5, cy=1.5, width=6, height=4)
    frame = Frame(index=0, timestamp=0.0, rgb=rgb, intrinsics=k, world_from_camera=np.eye(4), depth=depth)
    out = SensorDepthEstimator().estimate_depth(frame)
    np.testing.assert_array_equal(out.depth, depth)
    assert out.confidence is None and out.provenance == "sensor"


def test_sensor_nearest_upsample_and_confidence() -> None:
    depth = np.array([[1.0, 2.0], [3.0, 0.0]], np.float32)
    conf = np.array([[2, 1], [0, 2]], np.uint8)
    k = Intrinsics(fx=5, fy=5, cx=1.5, cy=1.5, width=4, height=4)
    frame = Frame(index=0, timestamp=0.0, rgb=np.zeros((4, 4, 3), np.uint8), intrinsics=k,
                  world_from_camera=np.eye(4), depth=depth, confidence=conf)
    out = SensorDepthEstimator().estimate_depth(frame)
    np.testing.assert_array_equal(out.depth, np.kron(depth, np.ones((2, 2), np.float32)))
    assert out.confidence is not None
    np.testing.assert_array_equal(out.confidence, np.kron([[1.0, 0.5], [0.0, 0.0]], np.ones((2, 2))).astype(np.float32))
    strict = SensorDepthEstimator(min_confidence=2).estimate_depth(frame)
    np.testing.assert_array_equal(strict.depth[:2], [[1, 1, 0, 0], [1, 1, 0, 0]])


@pytest.mark.parametrize("name", ["sensor", "densify"])
def test_frame_without_depth_is_a_clear_error(name: str) -> None:
    k = Intrinsics(fx=5, fy=5, cx=1.5, cy=1.5, width=4, height=4)
    frame = Frame(index=12, timestamp=0.0, rgb=np.zeros((4, 4, 3), np.uint8), intrinsics=k, world_from_camera=np.eye(4))
    with pytest.raises(DataError, match=f"frame 12 has no depth, which the '{name}' backend needs"):
        create("depth", name).estimate_depth(frame)


def test_bad_options() -> None:
    with pytest.raises(ConfigError, match="min_confidence"):
        JointBilateralDepthEstimator(min_confidence=3)
    with pytest.raises(ConfigError, match="sigma_color"):
        JointBilateralDepthEstimator(sigma_color=0)


def test_depth_estimate_validates() -> None:
    with pytest.raises(DataError, match="float32"):
        DepthEstimate(depth=np.zeros((2, 2)), provenance="x")
    with pytest.raises(DataError, match="confidence"):
        DepthEstimate(depth=np.zeros((2, 2), np.float32), confidence=np.zeros((3, 2), np.float32))


@settings(max_examples=40, deadline=None)
@given(
    h=st.integers(1, 12), w=st.integers(1, 12), scale=st.integers(1, 4), value=st.floats(0.2, 50.0),
    seed=st.integers(0, 2**16),
)
def test_densify_of_constant_depth_is_constant_for_any_guide(h: int, w: int, scale: int, value: float, seed: int) -> None:
    guide = np.random.default_rng(seed).integers(0, 256, (h * scale, w * scale, 3), dtype=np.uint8)
    out, _ = joint_bilateral_upsample(np.full((h, w), value, np.float32), guide)
    np.testing.assert_allclose(out, value, rtol=1e-5)


@settings(max_examples=40, deadline=None)
@given(a=st.floats(-0.01, 0.01), b=st.floats(-0.01, 0.01), c=st.floats(0.1, 2.0), scale=st.integers(2, 5))
def test_densify_reproduces_planes_under_a_uniform_guide(a: float, b: float, c: float, scale: int) -> None:
    h, w = 10, 14
    vv, uu = np.mgrid[0:h, 0:w] + 0.5
    inverse = c + a * uu + b * vv
    if inverse.min() <= 0.05:
        return
    out, _ = joint_bilateral_upsample((1 / inverse).astype(np.float32), np.zeros((h * scale, w * scale, 3), np.uint8))
    big_v, big_u = (np.mgrid[0 : h * scale, 0 : w * scale] + 0.5) / scale
    truth = 1 / (c + a * big_u + b * big_v)
    inner = interior(out.shape, scale)
    np.testing.assert_allclose(out[inner], truth[inner], rtol=1e-4)
