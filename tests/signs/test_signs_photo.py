"""Finding and rectifying a board in a whole photo (sim photos from signscene.sim.photos)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from signscene.signs import OfflineSignParser
from signscene.signs.board import BoardFind, find_board
from signscene.signs.ocr import RapidOcrEngine
from signscene.signs.photo import read_photo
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


def test_the_frontal_view_shows_the_board(ocr: RapidOcrEngine) -> None:
    board, photo = _photo(3, "outdoor_brown", BoardLayoutKind.GROUPED)
    crop = find_board(photo.image, ocr=ocr)
    h, w = crop.image.shape[:2]
    # The board fills the crop but for a margin of 3% of its size on every side.
    mx, my = round(w * 0.03 / 1.06), round(h * 0.03 / 1.06)
    inner = cv2.cvtColor(crop.image[my : h - my, mx : w - mx], cv2.COLOR_RGB2GRAY).astype(np.float64)
    bh, bw = board.image.shape[:2]
    inner = cv2.resize(inner, (bw, bh), interpolation=cv2.INTER_AREA)
    truth = cv2.cvtColor(board.image, cv2.COLOR_RGB2GRAY).astype(np.float64)
    truth = cv2.GaussianBlur(truth, (0, 0), 2.0)
    inner = cv2.GaussianBlur(inner, (0, 0), 2.0)
    correlation = np.corrcoef(inner.ravel(), truth.ravel())[0, 1]
    flipped = np.corrcoef(inner[::-1].ravel(), truth.ravel())[0, 1]
    # Uneven light and blur lower it; a crop of the wrong thing or upside down is near 0.
    assert correlation > 0.6 and flipped < correlation - 0.4, (correlation, flipped)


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


def _scene(light_falloff: float, poster: bool) -> tuple[np.ndarray, np.ndarray]:
    """A 960x720 photo drawn here: a white board with a dark header band, lit from the left
    (brightness falling by ``light_falloff`` of itself towards the right edge), and optionally
    a poster with many small lines of several sizes and colours. Returns it and the board's
    corners (top-left, top-right, bottom-right, bottom-left; pixel edges)."""
    img = np.zeros((720, 960, 3), np.uint8)
    img[:] = (90, 120, 160)
    x0, y0, x1, y1 = 300, 200, 860, 600
    header = 280
    img[y0:header, x0:x1] = (150, 30, 30)
    img[header:y1, x0:x1] = (245, 245, 240)
    font = cv2.FONT_HERSHEY_DUPLEX
    cv2.putText(img, "ZONE B LEVEL 2", (x0 + 30, y0 + 55), font, 1.3, (255, 255, 255), 2, cv2.LINE_AA)
    for k, name in enumerate(("TOWER C", "LEVEL 3 CAFE", "TAXI STAND")):
        cv2.putText(img, name, (x0 + 30, header + 75 + 100 * k), font, 1.4, (20, 20, 20), 2, cv2.LINE_AA)
    ramp = 1.0 - light_falloff * np.clip((np.arange(960) - x0) / (x1 - x0), 0.0, 1.0)
    img = (img.astype(np.float64) * ramp[None, :, None]).astype(np.uint8)
    if poster:
        img[60:420, 20:260] = (230, 210, 120)
        for k, (scale, colour) in enumerate([(0.5, (200, 30, 30)), (0.9, (30, 30, 200)), (0.6, (20, 120, 20)),
                                             (0.45, (90, 20, 90)), (1.0, (200, 30, 30)), (0.5, (30, 30, 30)),
                                             (0.7, (20, 20, 160))]):
            cv2.putText(img, ["sale now", "BIG EVENT", "open daily", "terms apply", "NEW", "win prizes", "visit us"][k],
                        (35, 100 + 45 * k), cv2.FONT_HERSHEY_SIMPLEX, scale, colour, 2, cv2.LINE_AA)
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], np.float64) - 0.5
    return img, corners


@pytest.mark.parametrize(("falloff", "poster"), [(0.0, True), (0.4, False), (0.4, True)])
def test_finds_the_whole_board_under_falling_light_and_beside_a_busier_poster(
    ocr: RapidOcrEngine, falloff: float, poster: bool
) -> None:
    # 40 % less light at the right edge takes the board's far side (and its header band's)
    # well past one colour threshold of the near side; the poster holds more lines than the
    # board, but less text in lines of one size.
    image, corners = _scene(falloff, poster)
    crop = find_board(image, ocr=ocr)
    assert crop.status is BoardFind.BOARD and crop.quad is not None
    assert np.linalg.norm(crop.quad - corners, axis=1).max() < 4.0, crop.quad


def test_largest_quad_takes_the_corners_not_a_step_in_the_outline() -> None:
    from signscene.signs.outline import largest_quad

    # A header band 2 px wider than the body makes a step on the right side.
    polygon = np.array([[0, 0], [102, 0], [102, 30], [100, 32], [100, 100], [0, 100]], np.float64)
    quad = largest_quad(polygon)
    assert {tuple(p) for p in quad} == {(0.0, 0.0), (102.0, 0.0), (100.0, 100.0), (0.0, 100.0)}
