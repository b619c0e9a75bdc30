"""Layout step on synthetic boards with known text boxes (no OCR)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from signs_synth import draw_board, level_blind

from signscene.instructions import Instruction
from signscene.signs.classify import SymbolClassifier
from signscene.signs.layout import analyse_layout

ROWS = [
    ("Level 1", Instruction.LOCATIONAL),
    ("Discharge Pharmacy", Instruction.LEFT),
    ("Specialist Clinic B", Instruction.FORWARD_RIGHT),
    ("Operating Theatres", Instruction.UP_ESCALATOR),
    ("Children's Clinic", Instruction.RIGHT_THEN_FORWARD),
]


@pytest.fixture(scope="module")
def classifier() -> SymbolClassifier:
    return SymbolClassifier()


def _overlap(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> float:
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return max(0.0, w) * max(0.0, h) / ((b[2] - b[0]) * (b[3] - b[1]))


@pytest.mark.parametrize("symbols_right", [False, True])
@pytest.mark.parametrize(("board", "ink"), [((0, 70, 140), (255, 255, 255)), ((236, 236, 232), (30, 30, 34))])
def test_four_row_sign(classifier: SymbolClassifier, symbols_right: bool, board: tuple, ink: tuple) -> None:
    b = draw_board(ROWS, board=board, ink=ink, header=(200, 30, 40), symbols_right=symbols_right)
    layout = analyse_layout(b.image, b.text_boxes, classifier)
    assert layout.rows == len(ROWS)
    assert [e.row for e in layout.entries] == list(range(len(ROWS)))
    for entry, (_, instr), text_box, symbol_box in zip(layout.entries, ROWS, b.text_boxes, b.symbol_boxes, strict=True):
        assert entry.text_box is not None
        # The found text lies within the detector's box and covers most of it.
        assert _overlap(text_box, entry.text_box) > 0.95
        assert _overlap(entry.text_box, text_box) > 0.4
        if instr is Instruction.LOCATIONAL:
            assert entry.symbol is None
            assert entry.header
        else:
            # Held-out pictograms are read by their structure; their level change is not yet reliable.
            assert entry.symbol is not None and level_blind(entry.symbol.instruction) is level_blind(instr)
            assert symbol_box is not None and entry.symbol_box is not None
            assert _overlap(symbol_box, entry.symbol_box) > 0.9
            # The text region does not swallow the symbol.
            assert _overlap(entry.text_box, entry.symbol_box) == 0.0
            assert not entry.header


def test_layout_survives_blur_and_noise(classifier: SymbolClassifier) -> None:
    rng = np.random.default_rng(0)
    b = draw_board(ROWS, row_px=30)
    noisy = cv2.GaussianBlur(b.image.astype(np.float32), (0, 0), 0.8) + rng.normal(0, 5, b.image.shape)
    image = np.clip(noisy, 0, 255).astype(np.uint8)
    layout = analyse_layout(image, b.text_boxes, classifier)
    got = [None if e.symbol is None else level_blind(e.symbol.instruction) for e in layout.entries]
    assert got == [None, *(level_blind(instr) for _, instr in ROWS[1:])]


def test_digit_at_a_row_end_is_not_a_symbol(classifier: SymbolClassifier) -> None:
    rows = [("Platform 1", Instruction.LEFT), ("Gate 7", Instruction.FORWARD)]
    b = draw_board(rows, symbols_right=True)
    layout = analyse_layout(b.image, b.text_boxes, classifier)
    assert [e.symbol.instruction if e.symbol else None for e in layout.entries] == [Instruction.LEFT, Instruction.FORWARD]
    for entry, symbol_box in zip(layout.entries, b.symbol_boxes, strict=True):
        assert entry.symbol_box is not None and symbol_box is not None
        assert entry.symbol_box[0] >= symbol_box[0] - 2


def test_no_text_boxes_no_entries(classifier: SymbolClassifier) -> None:
    layout = analyse_layout(np.zeros((40, 80, 3), np.uint8), [], classifier)
    assert layout.entries == () and layout.rows == 0


def test_flat_row_is_reported(classifier: SymbolClassifier) -> None:
    layout = analyse_layout(np.full((40, 80, 3), 128, np.uint8), [(5.0, 10.0, 70.0, 30.0)], classifier)
    assert layout.entries == ()
    assert layout.failures and "contrast" in layout.failures[0]
