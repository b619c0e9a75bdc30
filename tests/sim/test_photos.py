"""Whole sim photos of one board: shapes, determinism, the true outline."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from signscene.errors import ConfigError
from signscene.sim.boards import random_board
from signscene.sim.photos import random_photo


def test_smoke_and_cardinality() -> None:
    rng = np.random.default_rng(0)
    photo = random_photo(rng, random_board(rng), size=(640, 480))
    assert photo.image.shape == (480, 640, 3) and photo.image.dtype == np.uint8
    assert photo.board_quad is not None and photo.board_quad.shape == (4, 2)
    assert photo.face_quad is not None and photo.face_quad.shape == (4, 2)
    assert photo.photo_from_board is not None and photo.photo_from_board.shape == (3, 3)
    assert abs(photo.yaw_deg) <= 30 and abs(photo.pitch_deg) <= 12


def test_deterministic_for_a_generator_state() -> None:
    a = random_photo(np.random.default_rng(3), random_board(np.random.default_rng(3)))
    b = random_photo(np.random.default_rng(3), random_board(np.random.default_rng(3)))
    assert np.array_equal(a.image, b.image) and np.array_equal(a.board_quad, b.board_quad)


@pytest.mark.parametrize("seed", range(8))
def test_the_board_lies_inside_the_frame_and_covers_a_realistic_share(seed: int) -> None:
    rng = np.random.default_rng(seed)
    photo = random_photo(rng, random_board(rng))
    quad = photo.board_quad
    assert quad is not None
    h, w = photo.image.shape[:2]
    assert quad[:, 0].min() >= 0 and quad[:, 0].max() <= w and quad[:, 1].min() >= 0 and quad[:, 1].max() <= h
    assert 0.05 <= cv2.contourArea(quad.astype(np.float32)) / (w * h) <= 0.6
    # Corners in reading order: top-left, top-right, bottom-right, bottom-left.
    assert quad[0, 0] < quad[1, 0] and quad[3, 0] < quad[2, 0] and quad[0, 1] < quad[3, 1] and quad[1, 1] < quad[2, 1]


def test_the_homography_maps_the_board_corners_to_the_quad() -> None:
    rng = np.random.default_rng(4)
    board = random_board(rng)
    photo = random_photo(rng, board)
    bh, bw = board.image.shape[:2]
    corners = np.array([[-0.5, -0.5], [bw - 0.5, -0.5], [bw - 0.5, bh - 0.5], [-0.5, bh - 0.5]])
    mapped = cv2.perspectiveTransform(corners[None], photo.photo_from_board)[0]
    np.testing.assert_allclose(mapped, photo.board_quad, atol=1e-6)


def test_without_a_board_and_bad_sizes() -> None:
    photo = random_photo(np.random.default_rng(1), None)
    assert photo.board_quad is None and photo.face_quad is None and photo.photo_from_board is None
    with pytest.raises(ConfigError, match="at least 64"):
        random_photo(np.random.default_rng(1), None, size=(32, 480))
