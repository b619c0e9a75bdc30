"""The classifier's training augmentation: what a camera, a photo and a binarisation do to a drawing.

Cheap checks on shapes drawn here (a ring, a bar, an impulse), never on the simulator's art.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from signscene.signs.symbol_art import augment_mask, disc_kernel, drop_specks, motion_kernel, photo_degrade


def _ring(thickness_px: int = 5) -> np.ndarray:
    """A thin outline, as an outlined arrow's edge is: (128, 128) float32 coverage."""
    ring = np.zeros((128, 128), np.float32)
    cv2.circle(ring, (64, 64), 44, 1.0, thickness_px)
    return ring


def _pieces(mask: np.ndarray) -> int:
    return cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)[0] - 1


def test_augment_mask_is_deterministic_for_a_seed() -> None:
    ring = _ring()
    for seed in range(8):
        a = augment_mask(ring, np.random.default_rng(seed), photo_share=1.0)
        b = augment_mask(ring, np.random.default_rng(seed), photo_share=1.0)
        assert a.dtype == bool and a.ndim == 2
        np.testing.assert_array_equal(a, b)
    views = {augment_mask(ring, np.random.default_rng(s), photo_share=1.0).tobytes() for s in range(8)}
    assert len(views) == 8


def test_photo_degradation_breaks_thin_outlines_more_often() -> None:
    ring = _ring()
    seeds = range(60)
    broken = {share: sum(_pieces(augment_mask(ring, np.random.default_rng(s), photo_share=share)) >= 2 for s in seeds)
              for share in (0.0, 1.0)}
    # Seeds 0..59: 2 of 60 crop-like views of the ring come apart, 26 of 60 photo-like ones.
    assert broken[1.0] >= 15
    assert broken[1.0] >= broken[0.0] + 10


def test_photo_degrade_blurs_and_softens() -> None:
    bar = np.zeros((40, 40), np.float32)
    bar[16:24, 8:32] = 1.0
    soft, level = photo_degrade(bar, np.random.default_rng(3))
    assert soft.dtype == np.float32 and soft.ndim == 2
    assert 8 <= soft.shape[0] == soft.shape[1] <= 60
    assert 0.3 <= level <= 0.7
    # Blur leaves intermediate values along the edges that the clean bar does not have.
    assert np.mean((soft > 0.15) & (soft < 0.85)) > 0.05


@pytest.mark.parametrize(("angle", "axis"), [(0.0, 1), (math.pi / 2, 0)])
def test_motion_kernel_is_a_segment_along_its_angle(angle: float, axis: int) -> None:
    k = motion_kernel(6.0, angle)
    assert k.shape == (7, 7)
    np.testing.assert_allclose(k.sum(), 1.0, atol=1e-6)
    # All of the weight on the centre row (horizontal) or column (vertical), spread over 7 px.
    np.testing.assert_allclose(k.sum(axis=axis)[3], 1.0, atol=1e-6)
    assert np.count_nonzero(k.sum(axis=1 - axis) > 0.05) == 7


def test_disc_kernel_is_round_and_normalised() -> None:
    k = disc_kernel(2.0)
    assert k.shape == (5, 5)
    np.testing.assert_allclose(k.sum(), 1.0, atol=1e-6)
    np.testing.assert_allclose(k, k.T, atol=1e-7)
    np.testing.assert_allclose(k, k[::-1], atol=1e-7)
    assert k[2, 2] > k[0, 2] > k[0, 0] == 0.0
    assert motion_kernel(0.5, 1.0).shape == (1, 1)


def test_drop_specks_keeps_only_large_pieces() -> None:
    m = np.zeros((20, 20), bool)
    m[2:8, 2:8] = True  # 36 px
    m[15, 15] = True  # a speck
    m[12:14, 2:4] = True  # 4 px
    out = drop_specks(m, 5.0)
    assert _pieces(out) == 1 and out[2:8, 2:8].all() and not out[15, 15] and not out[12:14, 2:4].any()
