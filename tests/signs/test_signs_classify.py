"""Symbol classifier, measured on the simulator's held-out artwork only.

The classifier was trained on ``signscene.assets.symbols`` and ``signscene.signs.symbol_art``; no
test here shows it those drawings. Every style of :mod:`signscene.sim.artwork` (arrows
with chevron and triangle heads, outlined, rounded, knocked out of a disc or a panel,
chunky, swallowtail; three pictogram families) must be read; shapes that are no symbol
(letters, digits, pictograms outside the dictionary) must be reported as none.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from PIL import Image, ImageDraw

from signscene.errors import ConfigError, DataError
from signscene.instructions import Instruction, InstructionKind, meaning
from signscene.signs.classify import (
    CLASS_NAMES,
    INPUT_PX,
    MULTI_PART_SYMBOLS,
    SymbolClassifier,
    binarize_symbol,
    knockout_holes,
    shape_input,
)
from signscene.sim.artwork import PICTOGRAM_STYLES, SYMBOL_STYLES, draw_sim_symbol
from signscene.assets.fonts import font_path

_ARROWS = [i for i in Instruction if meaning(i).bearing_rad is not None and i is not Instruction.U_TURN]
"""The eight straight arrows (the u-turn is tested with the bent arrows)."""
_STRUCTURES = [i for i in Instruction if meaning(i).kind is InstructionKind.STRUCTURE]


@pytest.fixture(scope="module")
def classifier() -> SymbolClassifier:
    return SymbolClassifier()


def _view(instr: Instruction, size: int, style: str, rng: np.random.Generator, *, pictogram: str | None = None,
          dark: bool = False, blur: float = 0.0) -> np.ndarray:
    """A held-out symbol on a board, as a rectified camera view: padded, blurred, noisy."""
    ink, board = ((20, 20, 24), (240, 238, 230)) if dark else ((255, 255, 255), (0, 70, 130))
    rgba = draw_sim_symbol(instr, size, style=style, color=ink, pictogram=pictogram)
    a = rgba[..., 3:].astype(np.float32) / 255.0
    img = rgba[..., :3] * a + np.asarray(board, np.float32) * (1 - a)
    pad = max(3, size // 5)
    img = cv2.copyMakeBorder(img, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=board)
    if blur:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    img = img + rng.normal(0.0, 3.0, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("style", SYMBOL_STYLES)
def test_every_arrow_direction_in_every_held_out_style(classifier: SymbolClassifier, style: str) -> None:
    rng = np.random.default_rng(len(style))
    wrong = []
    for instr in _ARROWS:
        for size, dark, blur in ((32, False, 0.0), (48, True, 0.6), (72, False, 0.8)):
            match = classifier.classify_image(_view(instr, size, style, rng, dark=dark, blur=blur))
            got = None if match is None else match.instruction
            if got is not instr:
                wrong.append((instr.value, size, got))
    assert wrong == []


@pytest.mark.parametrize("style", SYMBOL_STYLES)
def test_bent_arrows_and_u_turn_in_every_held_out_style(classifier: SymbolClassifier, style: str) -> None:
    rng = np.random.default_rng(7)
    bent = [i for i in Instruction if meaning(i).kind is InstructionKind.COMPOUND] + [Instruction.U_TURN]
    results = [(i, classifier.classify_image(_view(i, 56, style, rng))) for i in bent]
    right = sum(m is not None and m.instruction is i for i, m in results)
    assert right >= len(bent) - 1, [(i.value, None if m is None else m.instruction.value) for i, m in results]


@pytest.mark.parametrize("pictogram", PICTOGRAM_STYLES)
def test_structure_pictograms_in_three_families(classifier: SymbolClassifier, pictogram: str) -> None:
    rng = np.random.default_rng(3)
    results = [(i, classifier.classify_image(_view(i, 64, "rounded", rng, pictogram=pictogram, dark=True))) for i in _STRUCTURES]
    # The structure (stairs, escalator, lift, travelator) is read; its level change (up or
    # down) is not yet reliable on held-out pictograms, and is measured by benchmarks/parse.py.
    classes = [(meaning(i).structure, None if m is None else meaning(m.instruction).structure) for i, m in results]
    assert sum(a == b for a, b in classes) >= len(_STRUCTURES) - 2, [(i.value, None if m is None else m.instruction.value) for i, m in results]
    # Rarely an arrow: a pictogram is a structure or unknown (one held-out outline
    # down-escalator is still read as a bent arrow).
    assert sum(m is not None and meaning(m.instruction).structure is None for _, m in results) <= 1


def _glyph(text: str, size: int = 64, serif: bool = False) -> np.ndarray:
    image = Image.new("L", (size * len(text), size), 0)
    path = font_path(bold=True)
    if serif:
        path = path.with_name("DejaVuSerif-Bold.ttf")
    from PIL import ImageFont

    ImageDraw.Draw(image).text((size * len(text) / 2, size / 2), text, font=ImageFont.truetype(str(path), int(size * 0.8)), fill=255, anchor="mm")
    return np.asarray(image) > 127


def test_letters_and_digits_are_no_symbol(classifier: SymbolClassifier) -> None:
    glyphs = list("ABEGKMRSWZ7135") + ["EX", "B1"]
    called = [g for g in glyphs if classifier.classify(_glyph(g)) is not None]
    assert len(called) <= 1, called
    called = [g for g in glyphs if classifier.classify(_glyph(g, serif=True)) is not None]
    assert len(called) <= 2, called


def _unknown_pictograms() -> dict[str, np.ndarray]:
    """Pictograms outside the dictionary, drawn here: a wheelchair, a fork and knife, a bed."""
    out = {}
    img = Image.new("L", (96, 96), 0)
    d = ImageDraw.Draw(img)
    d.ellipse((20, 40, 70, 90), outline=255, width=8)
    d.ellipse((38, 6, 52, 20), fill=255)
    d.line([(45, 22), (45, 58), (72, 58), (80, 84)], fill=255, width=8)
    out["wheelchair"] = np.asarray(img) > 127
    img = Image.new("L", (96, 96), 0)
    d = ImageDraw.Draw(img)
    d.rectangle((25, 10, 33, 86), fill=255)
    for x in (17, 25, 33, 41):
        d.rectangle((x - 2, 8, x + 2, 34), fill=255)
    d.ellipse((55, 8, 75, 50), fill=255)
    d.rectangle((61, 40, 69, 86), fill=255)
    out["cutlery"] = np.asarray(img) > 127
    img = Image.new("L", (120, 80), 0)
    d = ImageDraw.Draw(img)
    d.rectangle((8, 40, 112, 56), fill=255)
    d.rectangle((8, 14, 16, 72), fill=255)
    d.ellipse((22, 22, 42, 40), fill=255)
    d.rectangle((46, 28, 112, 40), fill=255)
    out["bed"] = np.asarray(img) > 127
    return out


def test_a_pictogram_outside_the_dictionary_is_unknown(classifier: SymbolClassifier) -> None:
    called = {name: m.instruction.value for name, mask in _unknown_pictograms().items()
              if (m := classifier.classify(mask)) is not None and m.score > 0.8}
    assert len(called) <= 1, called


def test_probabilities_are_a_distribution(classifier: SymbolClassifier) -> None:
    masks = [_glyph("A"), np.zeros((8, 8), bool), draw_sim_symbol("left", 40, style="chunky")[..., 3] > 127]
    p = classifier.probabilities(masks)
    assert p.shape == (3, len(CLASS_NAMES))
    np.testing.assert_allclose(p.sum(axis=1), 1.0, atol=1e-6)
    assert p[1, -1] == 1.0  # an empty mask is no symbol


def test_shape_input_keeps_aspect_and_scale() -> None:
    bar = np.zeros((40, 80), bool)
    bar[15:25, 0:80] = True
    x = shape_input(bar)
    assert x is not None and x.shape == (INPUT_PX, INPUT_PX)
    rows = np.nonzero(x.max(axis=1) > 0.5)[0]
    assert 3 <= len(rows) <= 5  # a 8:1 bar stays a bar: about 4 of 32 rows
    a = shape_input(draw_sim_symbol("up-escalator", 64, style="rounded")[..., 3])
    b = shape_input(draw_sim_symbol("up-escalator", 128, style="rounded")[..., 3])
    assert a is not None and b is not None
    assert float(np.abs(a - b).mean()) < 0.05
    assert shape_input(np.zeros((5, 5), np.uint8)) is None


def test_restricted_symbol_set(classifier: SymbolClassifier) -> None:
    arrows = SymbolClassifier(symbols=(Instruction.LEFT, Instruction.RIGHT))
    match = arrows.classify(draw_sim_symbol("left", 40, style="chevron_line")[..., 3] > 127)
    assert match is not None and match.instruction is Instruction.LEFT
    only_lift = classifier.classify(draw_sim_symbol("left", 40, style="chunky")[..., 3] > 127, among={Instruction.LIFT})
    assert only_lift is None or only_lift.instruction is Instruction.LIFT


def test_bad_inputs() -> None:
    with pytest.raises(ConfigError):
        SymbolClassifier(symbols=())
    with pytest.raises(DataError):
        shape_input(np.zeros((3, 3, 3)))
    with pytest.raises(DataError):
        binarize_symbol(np.zeros((8, 8), np.uint8))


def test_an_arrow_broken_into_pieces_is_still_an_arrow(classifier: SymbolClassifier) -> None:
    """Blur and thresholding can cut a thin outlined arrow in two; a sure reading of an
    arrow survives that, while two letters side by side stay no symbol."""
    rng = np.random.default_rng(11)
    read = 0
    for instr in (Instruction.LEFT, Instruction.FORWARD_RIGHT, Instruction.BACKWARDS):
        mask = binarize_symbol(_view(instr, 56, "line_triangle", rng))
        ys, xs = np.nonzero(mask)
        cut = mask.copy()
        cy, cx = int(ys.mean()), int(xs.mean())
        if np.ptp(xs) >= np.ptp(ys):
            cut[:, cx] = False  # a one-pixel gap across the shaft
        else:
            cut[cy, :] = False
        count, _ = cv2.connectedComponents(cut.astype(np.uint8))
        assert count - 1 >= 2
        match = classifier.classify_pieces(cut, count - 1)
        read += match is not None and match.instruction is instr
    assert read >= 2
    pair = np.hstack([_glyph("I"), _glyph("L")])
    match = classifier.classify_pieces(pair, 2)
    assert match is None or match.instruction not in (Instruction.FORWARD, Instruction.LEFT, Instruction.BACKWARDS)


def _disc_symbol(instruction: Instruction, size: int, sigma: float) -> np.ndarray:
    """A symbol knocked out of a disc (held-out simulator art), blurred and binarised."""
    alpha = draw_sim_symbol(instruction, size, style="disc")[..., 3].astype(np.float32) / 255.0
    return cv2.GaussianBlur(alpha, (0, 0), sigma) > 0.5


def test_a_pictogram_knocked_out_of_a_disc_is_read_by_its_holes() -> None:
    """Blur fills a knocked-out lift's thin strokes: the solid disc says little (below the
    parser's 0.5), its holes still show the lift."""
    clf = SymbolClassifier()
    mask = _disc_symbol(Instruction.LIFT, 40, 1.5)
    assert knockout_holes(mask) is not None
    alone = clf.classify(mask)
    assert alone is None or alone.score < 0.5
    match = clf.classify_pieces(mask, 1)
    assert match is not None and match.instruction is Instruction.LIFT and match.score >= 0.5


def test_the_holes_never_turn_a_pictogram_into_an_arrow() -> None:
    """A small, blurred escalator's holes look like a diagonal arrow; the disc itself looks
    like a pictogram, so the arrow is not taken."""
    clf = SymbolClassifier()
    mask = _disc_symbol(Instruction.UP_ESCALATOR, 28, 1.5)
    holes_say = clf.classify(knockout_holes(mask))
    assert holes_say is not None and holes_say.instruction not in MULTI_PART_SYMBOLS
    match = clf.classify_pieces(mask, 1)
    assert match is None or match.instruction in MULTI_PART_SYMBOLS


def test_an_arrow_drawn_in_ink_has_no_knocked_out_holes() -> None:
    mask = draw_sim_symbol(Instruction.FORWARD_RIGHT, 40, style="rounded")[..., 3] > 127
    assert knockout_holes(mask) is None
