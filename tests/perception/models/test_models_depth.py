"""Robust monocular-to-sensor depth alignment, and the Depth Anything adapter end to end."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from signscene.errors import BackendError, DataError
from signscene.perception.models.depth import align_depth

SCALE, SHIFT = 1.37, 0.42


def _synthetic(rng: np.random.Generator, outlier_fraction: float, noise_m: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    mono = rng.uniform(0.8, 8.0, size=(96, 128)).astype(np.float32)
    sensor = (SCALE * mono.astype(np.float64) + SHIFT + rng.normal(0, noise_m, mono.shape) * (noise_m > 0)).astype(np.float32)
    outliers = rng.random(mono.shape) < outlier_fraction
    sensor[outliers] = rng.uniform(0.3, 12.0, size=int(outliers.sum())).astype(np.float32)
    sensor[rng.random(mono.shape) < 0.1] = 0.0  # invalid samples are ignored
    return mono, sensor, outliers


def test_alignment_recovers_scale_and_shift_with_20_percent_outliers() -> None:
    mono, sensor, outliers = _synthetic(np.random.default_rng(3), 0.2)
    assert 0.18 < outliers.mean() < 0.22
    fit = align_depth(mono, sensor, rng=np.random.default_rng(0))
    assert fit.scale == pytest.approx(SCALE, abs=1e-3)
    assert fit.shift == pytest.approx(SHIFT, abs=1e-3)
    assert 0.75 < fit.inliers / fit.samples < 0.85
    assert fit.rmse_m < 0.05
    aligned = fit.apply(mono)
    assert aligned.dtype == np.float32
    np.testing.assert_allclose(aligned, SCALE * mono + SHIFT, rtol=1e-3)


def test_alignment_with_sensor_noise_and_repeatability() -> None:
    mono, sensor, _ = _synthetic(np.random.default_rng(4), 0.2, noise_m=0.01)
    fit = align_depth(mono, sensor, rng=np.random.default_rng(1))
    assert fit.scale == pytest.approx(SCALE, abs=5e-3) and fit.shift == pytest.approx(SHIFT, abs=2e-2)
    assert align_depth(mono, sensor, rng=np.random.default_rng(1)) == fit


def test_alignment_uses_the_valid_mask_and_rejects_bad_inputs() -> None:
    mono, sensor, outliers = _synthetic(np.random.default_rng(5), 0.5)
    fit = align_depth(mono, sensor, valid=~outliers, rng=np.random.default_rng(0))
    assert fit.inliers == fit.samples and fit.scale == pytest.approx(SCALE, abs=1e-4)
    with pytest.raises(DataError, match="valid sensor depth samples"):
        align_depth(mono, np.zeros_like(sensor), rng=np.random.default_rng(0))
    with pytest.raises(DataError, match="agree with the best monocular fit"):
        align_depth(mono, np.random.default_rng(6).uniform(0.5, 10, mono.shape).astype(np.float32), rng=np.random.default_rng(0))
    with pytest.raises(DataError, match="one shape"):
        align_depth(mono, sensor[:10], rng=np.random.default_rng(0))


def test_constant_monocular_depth_gives_a_scale_only_fit() -> None:
    mono = np.full((20, 20), 4.0, np.float32)
    fit = align_depth(mono, np.full((20, 20), 5.0, np.float32), rng=np.random.default_rng(0))
    assert (fit.scale, fit.shift) == (pytest.approx(1.25), 0.0)


def test_estimator_metric_depth_at_rgb_resolution(models_dir: Path) -> None:
    pytest.importorskip("torch")
    import tiny_models
    from scenes import make_frames
    from signscene.perception import create

    estimator = create("depth", "depth-anything", models_dir=str(models_dir), device="cpu")
    frames = make_frames(2, width=120, height=50, depth_size=None)
    estimates = estimator.estimate_depth_batch(frames)
    for est in estimates:
        assert est.depth.shape == (50, 120) and est.depth.dtype == np.float32
        assert np.all(est.depth > 0) and np.all(est.depth <= tiny_models.MAX_DEPTH_M + 1e-3)
        assert float(est.depth.std()) > 0.01
        assert est.provenance == "depth-anything(depth-anything-v2-metric-indoor-small), no sensor depth"
    np.testing.assert_allclose(estimator.estimate_depth(frames[1]).depth, estimates[1].depth, atol=1e-5)
    assert {"preprocess", "forward", "postprocess", "align"} <= set(estimator.timer.as_dict())


def test_estimator_aligns_to_sparse_sensor_depth(models_dir: Path) -> None:
    pytest.importorskip("torch")
    from scenes import make_frames
    from signscene.perception import create
    from signscene.types import Frame

    plain = make_frames(1, width=120, height=50, depth_size=None)[0]
    raw = create("depth", "depth-anything", models_dir=str(models_dir), align=False, device="cpu").estimate_depth(plain)
    assert raw.provenance.endswith(", no sensor depth")
    # LiDAR-like 60x25 depth: 2x the monocular depth + 0.3 m, a quarter of it wrong, some invalid.
    rng = np.random.default_rng(0)
    mono_lo = cv2.resize(raw.depth, (60, 25), interpolation=cv2.INTER_LINEAR)
    sensor = (2.0 * mono_lo + 0.3).astype(np.float32)
    bad = rng.random(sensor.shape) < 0.2
    sensor[bad] = rng.uniform(0.5, 15.0, int(bad.sum())).astype(np.float32)
    confidence = np.full(sensor.shape, 2, np.uint8)
    confidence[:2] = 0  # ignored at min_confidence=1
    sensor[:2] = 99.0
    frame = Frame(index=0, timestamp=0.0, rgb=plain.rgb, intrinsics=plain.intrinsics, world_from_camera=plain.world_from_camera,
                  depth=sensor, confidence=confidence)
    est = create("depth", "depth-anything", models_dir=str(models_dir), device="cpu").estimate_depth(frame)
    assert "aligned to sensor depth (scale=2.0000, shift=0.3000 m" in est.provenance
    assert est.depth.shape == (50, 120) and est.depth.dtype == np.float32
    np.testing.assert_allclose(est.depth, 2.0 * raw.depth + 0.3, rtol=1e-3)


def test_relative_depth_model_is_refused(tmp_path: Path) -> None:
    pytest.importorskip("torch")
    pytest.importorskip("transformers")
    import tiny_models
    from signscene.perception import create

    tiny_models.save_depth_anything(tmp_path / "relative", depth_type="relative")
    with pytest.raises(BackendError, match="relative depth, no metres"):
        create("depth", "depth-anything", model=str(tmp_path / "relative"), device="cpu")
