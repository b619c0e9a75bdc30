from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib
import numpy as np
import pytest
from PIL import Image, ImageDraw, ImageFont

from signscene.errors import ConfigError
from signscene.perception import SignDetector, create
from signscene.perception.signs_ocr import OcrSignDetector


FONT_PATH = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"


def box_iou(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


def box_mask(box: tuple[float, ...], shape: tuple[int, int]) -> np.ndarray:
    m = np.zeros(shape, bool)
    m[int(box[1]) : int(box[3]), int(box[0]) : int(box[2])] = True
    return m


@pytest.fixture(scope="module")
def detector() -> OcrSignDetector:
    """The detector with every line read, so the tests can check the text too."""
    return OcrSignDetector(read_all_text=True)


TWO_BOARDS = [
    ((80, 100, 250, 160), (20, 60, 160), ("Pharmacy",)),
    ((380, 230, 530, 290), (20, 120, 40), ("Exit B",)),
]


@pytest.mark.parametrize("seed", [0, 1])
def test_two_boards_found_with_masks_and_text(detector: OcrSignDetector, board_image: Callable, seed: int) -> None:
    frame, truth = board_image(TWO_BOARDS, seed=seed)
    found = detector.detect_signs(frame)
    assert len(found) == 2
    for det, box, (_, _, lines) in zip(found, truth, TWO_BOARDS, strict=True):
        assert det.label == "sign" and det.backend == "ocr" and 0 < det.score <= 1
        assert box_iou(det.box_xyxy, box) >= 0.7
        assert det.mask is not None and det.mask.shape == frame.rgb.shape[:2] and det.mask.dtype == np.bool_
        truth_mask = box_mask(box, det.mask.shape)
        assert (det.mask & truth_mask).sum() / (det.mask | truth_mask).sum() >= 0.85
        assert det.text == lines[0]


def test_lines_of_one_board_grouped_neighbours_apart(detector: OcrSignDetector, board_image: Callable) -> None:
    boards = [
        ((60, 60, 240, 150), (20, 60, 160), ("Pharmacy", "Level 2")),
        ((255, 60, 400, 150), (20, 120, 40), ("Exit B",)),  # 15 px from the first
        ((420, 300, 600, 400), (235, 235, 235), ("Toilets", "Lifts", "Taxi")),  # dark text on white
    ]
    frame, truth = board_image(boards, seed=2)
    found = detector.detect_signs(frame)
    assert len(found) == 3
    for det, box in zip(found, truth, strict=True):
        assert box_iou(det.box_xyxy, box) >= 0.7
    assert [d.text for d in found] == ["Pharmacy\nLevel 2", "Exit B", "Toilets\nLifts\nTaxi"]


def test_text_without_board_has_lower_score(detector: OcrSignDetector, board_image: Callable) -> None:
    frame, _ = board_image([((80, 100, 250, 160), (20, 60, 160), ("Pharmacy",))], seed=0)
    rgb = frame.rgb.copy()
    # The same word printed straight on the cluttered wall, no board around it.
    im = Image.fromarray(rgb)
    ImageDraw.Draw(im).text((380, 300), "Pharmacy", font=ImageFont.truetype(str(FONT_PATH), 18), fill=(255, 255, 255))
    frame2 = type(frame)(index=0, timestamp=0.0, rgb=np.asarray(im).copy(), intrinsics=frame.intrinsics,
                         world_from_camera=frame.world_from_camera)
    found = detector.detect_signs(frame2)
    on_board = [d for d in found if d.box_xyxy[1] < 200]
    bare = [d for d in found if d.box_xyxy[1] >= 200]
    assert len(on_board) == 1
    assert len(bare) == 1 and bare[0].text == "Pharmacy"
    assert bare[0].score < 0.8 * on_board[0].score


def test_by_default_only_text_without_a_board_is_read(detector: OcrSignDetector, board_image: Callable) -> None:
    """The default reads only what decides (a group without board evidence must read as a
    word): the same detections as with every line read, boards' text left empty."""
    frame, _ = board_image([((80, 100, 250, 160), (20, 60, 160), ("Pharmacy",))], seed=0)
    im = Image.fromarray(frame.rgb.copy())
    ImageDraw.Draw(im).text((380, 300), "Pharmacy", font=ImageFont.truetype(str(FONT_PATH), 18), fill=(255, 255, 255))
    frame2 = type(frame)(index=0, timestamp=0.0, rgb=np.asarray(im).copy(), intrinsics=frame.intrinsics,
                         world_from_camera=frame.world_from_camera)
    every = detector.detect_signs(frame2)
    default = OcrSignDetector().detect_signs(frame2)
    assert [(d.box_xyxy, d.score) for d in default] == [(d.box_xyxy, d.score) for d in every]
    assert all(np.array_equal(a.mask, b.mask) for a, b in zip(default, every, strict=True))
    assert [d.text for d in every] == ["Pharmacy", "Pharmacy"]
    assert [d.text for d in default] == ["", "Pharmacy"]  # the board's text is the parser's to read
    assert sorted(line.text for line in OcrSignDetector().read_lines(frame2.rgb)) == ["Pharmacy", "Pharmacy"]  # every line read


def test_recognition_off(board_image: Callable) -> None:
    frame, truth = board_image(TWO_BOARDS, seed=0)
    found = create("signs", "ocr", recognize=False).detect_signs(frame)
    assert len(found) == 2 and all(d.text == "" for d in found)


@pytest.mark.parametrize(
    "rgb",
    [
        np.zeros((480, 640, 3), np.uint8),
        np.full((480, 640, 3), 128, np.uint8),
        np.zeros((1, 1, 3), np.uint8),
        np.random.default_rng(0).integers(0, 256, (12, 9, 3), dtype=np.uint8),
        np.random.default_rng(1).integers(0, 256, (3, 500, 3), dtype=np.uint8),
    ],
    ids=["blank", "grey", "1x1", "tiny", "sliver"],
)
def test_degenerate_images_give_nothing(detector: OcrSignDetector, make_image_frame: Callable, rgb: np.ndarray) -> None:
    assert detector.detect_signs(make_image_frame(rgb)) == []


def test_huge_image(detector: OcrSignDetector, board_image: Callable, make_image_frame: Callable) -> None:
    frame, truth = board_image(TWO_BOARDS, seed=0)
    big = np.ascontiguousarray(np.kron(frame.rgb, np.ones((5, 5, 1), np.uint8)))  # 3200 x 2400
    found = detector.detect_signs(make_image_frame(big))
    assert len(found) == 2
    for det, box in zip(found, truth, strict=True):
        assert box_iou(det.box_xyxy, tuple(5 * v for v in box)) >= 0.7
        assert det.mask is not None and det.mask.shape == big.shape[:2]


def test_protocol_and_options() -> None:
    assert isinstance(OcrSignDetector(recognize=False), SignDetector)
    with pytest.raises(ConfigError):
        OcrSignDetector(det_max_side=8)


def test_two_tone_board_is_one_sign(detector: OcrSignDetector, board_image: Callable) -> None:
    # A dark header bar directly above a lighter body, as on many directory signs.
    frame, _ = board_image([((200, 100, 420, 130), (10, 40, 90), ("Zone A",)),
                            ((200, 131, 420, 260), (30, 90, 170), ("Pharmacy", "Radiology", "Exit"))], seed=4)
    found = detector.detect_signs(frame)
    assert len(found) == 1
    assert box_iou(found[0].box_xyxy, (200.0, 100.0, 421.0, 261.0)) >= 0.85
    assert found[0].text.split("\n") == ["Zone A", "Pharmacy", "Radiology", "Exit"]


def test_board_cut_by_the_image_border(detector: OcrSignDetector, board_image: Callable) -> None:
    frame, _ = board_image([((-60, 200, 150, 270), (150, 20, 30), ("Toilets",))], seed=5)
    (sign,) = detector.detect_signs(frame)
    assert box_iou(sign.box_xyxy, (0.0, 200.0, 151.0, 271.0)) >= 0.8
    assert sign.score > 0.6  # board evidence although the board leaves the image


def test_light_board_on_light_wall_with_outline(detector: OcrSignDetector, make_image_frame: Callable) -> None:
    rng = np.random.default_rng(6)
    rgb = np.clip(rng.normal(228, 3, (480, 640, 3)), 0, 255).astype(np.uint8)  # off-white wall
    im = Image.fromarray(rgb)
    draw = ImageDraw.Draw(im)
    draw.rectangle((220, 180, 420, 300), fill=(240, 240, 240), outline=(150, 150, 150), width=2)
    font = ImageFont.truetype(str(FONT_PATH), 18)
    for i, line in enumerate(("Level 3", "Cafeteria")):
        draw.text((240, 205 + 40 * i), line, font=font, fill=(30, 30, 30))
    (sign,) = detector.detect_signs(make_image_frame(np.asarray(im).copy()))
    assert box_iou(sign.box_xyxy, (220.0, 180.0, 421.0, 301.0)) >= 0.8
    assert sign.text == "Level 3\nCafeteria"
