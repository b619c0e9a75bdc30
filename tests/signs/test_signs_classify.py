"""Symbol classifier: every prototype, several sizes, mild blur and noise."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from signscene.errors import ConfigError, DataError
from signscene.instructions import Instruction
from signscene.signs.classify import SymbolClassifier, binarize_symbol, shape_vector
from signscene.symbols import draw_symbol


@pytest.fixture(scope="module")
def classifier() -> SymbolClassifier:
    return SymbolClassifier()


def _rendered(instr: Instruction, size: int, rng: np.random.Generator, *, blur: float, noise: float, dark: bool) -> np.ndarray:
    ink, board = ((20, 20, 24), (240, 240, 235)) if dark else ((255, 255, 255), (0, 60, 120))
    img = draw_symbol(instr, size, color=ink, background=board)[..., :3]
    pad = max(3, size // 6)
    img = cv2.copyMakeBorder(img, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=board)
    out = img.astype(np.float32)
    if blur:
        out = cv2.GaussianBlur(out, (0, 0), blur)
    out += rng.normal(0.0, noise, out.shape).astype(np.float32)
    return np.clip(out, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("size", [20, 28, 40, 64])
def test_every_prototype_is_recognised_with_blur_and_noise(classifier: SymbolClassifier, size: int) -> None:
    rng = np.random.default_rng(size)
    wrong = []
    for instr in Instruction:
        for blur, dark in ((0.0, False), (0.6, True), (0.9, False)):
            match = classifier.classify_image(_rendered(instr, size, rng, blur=blur, noise=4.0, dark=dark))
            assert match is not None
            if match.instruction is not instr:
                wrong.append((instr.value, blur, match.instruction.value))
    assert wrong == []


def test_clean_prototype_scores_high_with_a_margin(classifier: SymbolClassifier) -> None:
    for instr in Instruction:
        match = classifier.classify(draw_symbol(instr, 48)[..., 3] > 127)
        assert match is not None
        assert match.instruction is instr
        assert match.score > 0.9
        assert match.margin > 0.3
        assert match.runner_up is not instr


def test_mirror_images_are_different_symbols(classifier: SymbolClassifier) -> None:
    left = draw_symbol(Instruction.LEFT, 40)[..., 3] > 127
    match = classifier.classify(left[:, ::-1])
    assert match is not None and match.instruction is Instruction.RIGHT


def test_scale_invariance_of_the_descriptor() -> None:
    a = shape_vector(draw_symbol(Instruction.UP_ESCALATOR, 64)[..., 3])
    b = shape_vector(draw_symbol(Instruction.UP_ESCALATOR, 128)[..., 3])
    assert a is not None and b is not None
    assert a.shape == (32 * 32,)
    assert float(a @ b) > 0.95


def test_empty_mask_gives_no_match(classifier: SymbolClassifier) -> None:
    assert classifier.classify(np.zeros((10, 10), bool)) is None
    assert shape_vector(np.zeros((5, 5), np.uint8)) is None


def test_restricted_symbol_set() -> None:
    arrows = SymbolClassifier(symbols=(Instruction.LEFT, Instruction.RIGHT))
    match = arrows.classify(draw_symbol(Instruction.FORWARD_LEFT, 40)[..., 3] > 127)
    assert match is not None and match.instruction in (Instruction.LEFT, Instruction.RIGHT)


def test_bad_inputs() -> None:
    with pytest.raises(ConfigError):
        SymbolClassifier(symbols=())
    with pytest.raises(DataError):
        shape_vector(np.zeros((3, 3, 3)))
    with pytest.raises(DataError):
        binarize_symbol(np.zeros((8, 8), np.uint8))
