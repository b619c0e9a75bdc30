"""Depth from the sensor: as recorded, or densified edge-aware to the RGB resolution.

Phone LiDAR depth is much coarser than the RGB image (256x192 under 1920x1440 on an iPhone).
:class:`SensorDepthEstimator` only aligns it (nearest neighbour, so no depth is invented);
:class:`JointBilateralDepthEstimator` upsamples it with joint bilateral upsampling (Kopf et
al. 2007) guided by the RGB image, so depth edges follow colour edges instead of being
smeared over several RGB pixels.
"""

from __future__ import annotations

import cv2
import numpy as np

from signscene.errors import ConfigError
from signscene.perception.base import DepthEstimate, require_depth
from signscene.types import Frame

__all__ = ["SensorDepthEstimator", "JointBilateralDepthEstimator", "joint_bilateral_upsample"]

_CONFIDENCE_MAX = 2.0
_RANGE_WEIGHT_FLOOR = 1e-6


def _check_min_confidence(min_confidence: int) -> int:
    if not 0 <= int(min_confidence) <= 2:
        raise ConfigError(f"min_confidence must be 0, 1 or 2 (the sensor's confidence levels), got {min_confidence}")
    return int(min_confidence)


class SensorDepthEstimator:
    """The frame's own depth, nearest-upsampled to the RGB resolution when it is smaller.

    Args:
        min_confidence: Samples whose confidence is below this (0..2) become invalid (0);
            the default 0 keeps the depth as recorded.
    """

    name = "sensor"

    def __init__(self, *, min_confidence: int = 0) -> None:
        self.min_confidence = _check_min_confidence(min_confidence)

    def estimate_depth(self, frame: Frame) -> DepthEstimate:
        """Depth at the RGB resolution; confidence is the sensor's level / 2, or None."""
        depth = require_depth(frame, self.name)
        valid = np.isfinite(depth) & (depth > 0)
        if frame.confidence is not None:
            valid &= frame.confidence >= self.min_confidence
        depth = np.where(valid, depth, np.float32(0.0)).astype(np.float32)
        size = (frame.intrinsics.width, frame.intrinsics.height)
        if depth.shape[::-1] != size:
            depth = cv2.resize(depth, size, interpolation=cv2.INTER_NEAREST_EXACT)
        confidence = None
        if frame.confidence is not None:
            confidence = cv2.resize(frame.confidence, size, interpolation=cv2.INTER_NEAREST_EXACT)
            confidence = np.where(depth > 0, confidence.astype(np.float32) / _CONFIDENCE_MAX, np.float32(0.0))
        provenance = "sensor" if self.min_confidence == 0 else f"sensor(min_confidence={self.min_confidence})"
        return DepthEstimate(depth=depth, confidence=confidence, provenance=provenance)


class JointBilateralDepthEstimator:
    """Sensor depth densified to the RGB resolution by joint bilateral upsampling.

    Each RGB pixel takes a weighted mean of the (inverse) depth of the 2x2 low-resolution
    samples around it: bilinear spatial weights times a Gaussian of the colour difference
    between the pixel and each sample's position in the RGB image. Samples across a colour
    edge get almost no weight, so the depth edge stays where the colour edge is. Inverse
    depth is interpolated because it is affine in pixel coordinates on any plane, so planar
    surfaces are reproduced exactly.

    Args:
        min_confidence: Samples with confidence below this (0..2) are dropped before
            upsampling (ignored when the frame has no confidence).
        sigma_color: Colour difference (RGB, 0..255 units, Euclidean) at which a sample's
            weight falls to exp(-1/2).

    Example:
        >>> est = JointBilateralDepthEstimator(min_confidence=1, sigma_color=12.0)
        >>> est.provenance
        'densify(joint-bilateral, min_confidence=1, sigma_color=12)'
    """

    name = "densify"

    def __init__(self, *, min_confidence: int = 1, sigma_color: float = 12.0) -> None:
        self.min_confidence = _check_min_confidence(min_confidence)
        if not sigma_color > 0:
            raise ConfigError(f"sigma_color must be positive, got {sigma_color}")
        self.sigma_color = float(sigma_color)

    @property
    def provenance(self) -> str:
        return f"densify(joint-bilateral, min_confidence={self.min_confidence}, sigma_color={self.sigma_color:g})"

    def estimate_depth(self, frame: Frame) -> DepthEstimate:
        """Dense depth at the RGB resolution; confidence is the interpolated sensor level / 2."""
        depth = require_depth(frame, self.name)
        valid = np.isfinite(depth) & (depth > 0)
        if frame.confidence is not None:
            valid &= frame.confidence >= self.min_confidence
        confidence = None if frame.confidence is None else frame.confidence.astype(np.float32) / _CONFIDENCE_MAX
        dense, dense_conf = joint_bilateral_upsample(
            depth, frame.rgb, valid=valid, confidence=confidence, sigma_color=self.sigma_color
        )
        return DepthEstimate(depth=dense, confidence=dense_conf, provenance=self.provenance)


def _taps(n_out: int, n_in: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each output index: the two input indices around it and the weight of the second."""
    x = (np.arange(n_out, dtype=np.float64) + 0.5) * (n_in / n_out) - 0.5
    x0 = np.floor(x)
    frac = (x - x0).astype(np.float32)
    i0 = np.clip(x0, 0, n_in - 1).astype(np.float32)
    i1 = np.clip(x0 + 1, 0, n_in - 1).astype(np.float32)
    return i0, i1, frac


def joint_bilateral_upsample(
    depth: np.ndarray,
    guide_rgb: np.ndarray,
    *,
    valid: np.ndarray | None = None,
    confidence: np.ndarray | None = None,
    sigma_color: float = 12.0,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Upsample (h, w) depth to the (H, W) resolution of ``guide_rgb``, edge-aware.

    Args:
        depth: (h, w) float metres; 0 or non-finite = invalid.
        guide_rgb: (H, W, 3) uint8 RGB image of the same view.
        valid: optional (h, w) bool; samples where it is False are ignored.
        confidence: optional (h, w) float in [0, 1], interpolated with the same weights.
        sigma_color: Gaussian width of the colour weight, 0..255 RGB units (Euclidean).

    Returns:
        depth: (H, W) float32 metres, 0 where no valid sample is near. Within half a
            low-resolution pixel of the image border the nearest samples are held constant.
        confidence: (H, W) float32 in [0, 1] (0 where depth is 0), or None.

    Example:
        >>> d = np.full((2, 2), 2.0, np.float32)
        >>> out, _ = joint_bilateral_upsample(d, np.zeros((4, 4, 3), np.uint8))
        >>> out.shape, float(out[1, 2])
        ((4, 4), 2.0)
    """
    h, w = depth.shape
    big_h, big_w = guide_rgb.shape[:2]
    ok = np.isfinite(depth) & (depth > 0)
    if valid is not None:
        ok &= valid
    inverse = np.zeros((h, w), np.float32)
    np.divide(1.0, depth, out=inverse, where=ok)
    # A depth sample sits at its pixel centre; its colour is the guide's at that point.
    guide = np.ascontiguousarray(guide_rgb, dtype=np.uint8)
    guide_lo = cv2.resize(guide, (w, h), interpolation=cv2.INTER_LINEAR) if (h, w) != (big_h, big_w) else guide
    # exp(-d^2 / (2 sigma^2)) = prod over channels of exp(-d_c^2 / (2 sigma^2)): a log-weight
    # table per channel difference keeps the per-pixel work in cv2's uint8/float kernels.
    log_weight_table = (-0.5 * (np.arange(256, dtype=np.float32) / np.float32(sigma_color)) ** 2).reshape(1, 256)
    channel_sum = np.ones((1, 3), np.float32)
    row0, row1, row_frac = _taps(big_h, h)
    col0, col1, col_frac = _taps(big_w, w)
    num = np.zeros((big_h, big_w), np.float32)
    den = np.zeros((big_h, big_w), np.float32)
    conf_lo = None if confidence is None else np.where(ok, confidence, 0).astype(np.float32)
    conf_num = None if conf_lo is None else np.zeros((big_h, big_w), np.float32)
    for row_idx, row_w in ((row0, 1.0 - row_frac), (row1, row_frac)):
        map_y = np.broadcast_to(row_idx[:, None], (big_h, big_w))
        for col_idx, col_w in ((col0, 1.0 - col_frac), (col1, col_frac)):
            map_x = np.broadcast_to(col_idx[None, :], (big_h, big_w))
            map_xy, _ = cv2.convertMaps(np.ascontiguousarray(map_x), np.ascontiguousarray(map_y), cv2.CV_16SC2, nninterpolation=True)
            sample = cv2.remap(inverse, map_xy, None, cv2.INTER_NEAREST)
            colour = cv2.remap(guide_lo, map_xy, None, cv2.INTER_NEAREST)
            log_w = cv2.transform(cv2.LUT(cv2.absdiff(guide, colour), log_weight_table), channel_sum)
            weight = cv2.exp(log_w)
            weight += _RANGE_WEIGHT_FLOOR
            weight *= row_w[:, None]
            weight *= col_w[None, :]
            weight *= sample > 0
            den += weight
            num += weight * sample
            if conf_num is not None:
                assert conf_lo is not None
                conf_num += weight * cv2.remap(conf_lo, map_xy, None, cv2.INTER_NEAREST)
    out = np.zeros((big_h, big_w), np.float32)
    np.divide(den, num, out=out, where=(den > 1e-12) & (num > 0))
    out_conf = None
    if conf_num is not None:
        out_conf = np.zeros((big_h, big_w), np.float32)
        np.divide(conf_num, den, out=out_conf, where=out > 0)
    return out, out_conf
