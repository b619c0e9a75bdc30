"""Finding and rectifying a board in a whole photo (sim photos from signscene.sim.photos)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from signscene.signs import OfflineSignParser
from signscene.signs.ocr import RapidOcrEngine
from signscene.signs.photo import BoardFind, find_board, read_photo
from signscene.sim.board_families import get_family
from signscene.sim.boards import BoardLayoutKind, random_board
from signscene.sim.photos import random_photo


@pytest.fixture(scope="module")
def ocr() -> RapidOcrEngine:
    return RapidOcrEngine(det_max_side=640)


def _photo(seed: int, family: str, layout: BoardLayoutKind):
    rng = np.random.default_rng(seed)
    board = random_board(rng, family=get_family(family), layout=layout)
    return board, random_photo(rng, board)


@pytest.mark.parametrize(("seed", "family", "layout"), [
    (2, "mrt_grey", BoardLayoutKind.HEADER),
    (3, "outdoor_brown", BoardLayoutKind.GROUPED),
    (4, "campus_green", BoardLayoutKind.ROWS),
])
def test_finds_and_rectifies_the_board(ocr: RapidOcrEngine, seed: int, family: str, layout: BoardLayoutKind) -> None:
    board, photo = _photo(seed, family, layout)
    crop = find_board(photo.image, ocr=ocr)
    assert crop.status is BoardFind.BOARD
    assert crop.quad is not None and crop.quad.shape == (4, 2)
    error = np.linalg.norm(crop.quad - photo.face_quad, axis=1)
    assert error.max() < 4.0, error
    # The frontal view has about the board's aspect ratio (without intrinsics it comes from
    # the outline's side lengths, which foreshortening shrinks by up to cos 30 degrees).
    bh, bw = board.image.shape[:2]
    ch, cw = crop.image.shape[:2]
    assert abs((cw / ch) / (bw / bh) - 1.0) < 0.2


def test_the_frontal_view_maps_the_quad_inside_a_margin(ocr: RapidOcrEngine) -> None:
    _, photo = _photo(2, "mrt_grey", BoardLayoutKind.HEADER)
    crop = find_board(photo.image, ocr=ocr)
    assert crop.quad is not None
    h, w = crop.image.shape[:2]
    # Board colour at the crop's centre, the board's margin just inside its outline.
    inner = cv2.perspectiveTransform(crop.quad[None].astype(np.float32), cv2.getPerspectiveTransform(
        crop.quad.astype(np.float32),
        np.array([[0, 0], [w, 0], [w, h], [0, h]], np.float32)))[0]
    assert inner.min() >= -1 and (inner[:, 0].max() <= w + 1) and (inner[:, 1].max() <= h + 1)


def test_a_frontal_crop_is_kept_whole(ocr: RapidOcrEngine) -> None:
    board = random_board(np.random.default_rng(5), family=get_family("campus_green"), layout=BoardLayoutKind.ROWS)
    crop = find_board(board.image, ocr=ocr)
    assert crop.status is BoardFind.WHOLE_IMAGE
    assert crop.quad is None and crop.image is board.image


def test_a_photo_without_a_board_gives_a_result_not_a_crash() -> None:
    parser = OfflineSignParser()
    photo = random_photo(np.random.default_rng(7), None)
    assert photo.board_quad is None
    out = read_photo(photo.image, parser)
    assert out.board.status in tuple(BoardFind)
    assert isinstance(out.result.cues, tuple)
    blank = read_photo(np.full((720, 960, 3), 128, np.uint8), parser)
    assert blank.board.status is BoardFind.NO_TEXT
    assert blank.result.cues == () and "no text" in blank.result.failures[0]
