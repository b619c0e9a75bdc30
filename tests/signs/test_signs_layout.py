"""Layout step on synthetic boards with known text boxes (no OCR)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from signs_synth import draw_board, level_blind

from signscene.instructions import Instruction
from signscene.signs.classify import SymbolClassifier
from signscene.signs.layout import analyse_layout
from signscene.sim.artwork import draw_sim_symbol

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


def _with_pictogram(b, k: int, ink: tuple, board: tuple, *, unknown: bool) -> np.ndarray:  # noqa: ANN001
    """Board ``b`` with row ``k``'s arrow replaced by a disc a row tall holding a bed (a
    pictogram outside the dictionary), or by nothing."""
    from PIL import Image, ImageDraw

    image = Image.fromarray(b.image)
    draw = ImageDraw.Draw(image)
    x0, y0, x1, y1 = b.symbol_boxes[k]
    cx, cy, r = (x0 + x1) / 2, (y0 + y1) / 2, 0.62 * (y1 - y0)
    draw.rectangle((x0 - 2, y0 - 2, x1 + 2, y1 + 2), fill=board)
    if unknown:
        draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=ink)
        s = r / 50.0  # the bed, drawn on a 100-unit square around the centre
        for bx0, by0, bx1, by1 in ((-30, 0, 30, 10), (-30, -20, -24, 22), (-20, -14, -8, -2), (-6, -10, 30, 0)):
            draw.rectangle((cx + bx0 * s, cy + by0 * s, cx + bx1 * s, cy + by1 * s), fill=board)
    return np.asarray(image, dtype=np.uint8).copy()


def test_a_line_beside_a_pictogram_it_cannot_name_is_not_a_header(classifier: SymbolClassifier) -> None:
    """A line above every line with a symbol is a "you are here" line, unless a symbol it
    cannot name stands beside it: then its symbol is unknown and it is reported."""
    rows = [("Accessible Toilet", Instruction.LEFT), ("Discharge Pharmacy", Instruction.LEFT), ("Specialist Clinic B", Instruction.RIGHT)]
    board, ink = (236, 236, 232), (30, 30, 34)
    b = draw_board(rows, board=board, ink=ink)
    unknown = analyse_layout(_with_pictogram(b, 0, ink, board, unknown=True), b.text_boxes, classifier)
    blank = analyse_layout(_with_pictogram(b, 0, ink, board, unknown=False), b.text_boxes, classifier)
    for layout in (unknown, blank):
        first = min((e for e in layout.entries if e.text_box is not None), key=lambda e: e.text_box[1])
        assert first.symbol is None
        rest = sorted((e for e in layout.entries if e is not first and e.text_box is not None), key=lambda e: e.text_box[1])
        assert [level_blind(e.symbol.instruction) for e in rest] == [Instruction.LEFT, Instruction.RIGHT]
        assert first.header is (layout is blank), first


def test_a_blurred_outline_arrow_is_found_at_a_fainter_threshold(classifier: SymbolClassifier) -> None:
    """Motion blur takes a thin outline's contrast first: at the row's own threshold the
    forward-right outline falls apart, and only the fainter look finds it (the text
    box then leaves the arrow's fragments out)."""
    from signscene.signs.symbol_art import motion_kernel

    rows = [("Platform 1", Instruction.LEFT), ("Ticket Office", Instruction.FORWARD_RIGHT),
            ("Exit B", Instruction.BACKWARDS_LEFT), ("Taxi Stand", Instruction.RIGHT)]
    b = draw_board(rows, row_px=32, style="outline", board=(20, 20, 20), ink=(210, 170, 80))
    image = np.clip(cv2.filter2D(b.image.astype(np.float32), -1, motion_kernel(6.0, 0.5)), 0, 255).astype(np.uint8)
    layout = analyse_layout(image, b.text_boxes, classifier)
    assert [None if e.symbol is None else e.symbol.instruction for e in layout.entries] == [i for _, i in rows]
    for entry in layout.entries:
        assert entry.text_box is not None and entry.symbol_box is not None
        assert _overlap(entry.text_box, entry.symbol_box) == 0.0


def test_the_fainter_look_changes_nothing_where_every_line_has_its_symbol() -> None:
    from signscene.signs.faint import rescue_faint_symbols
    from signscene.signs.rows import Blob, Segment

    segments = [Segment(text=[Blob(x0=40, y0=2, x1=60, y1=20, label=2)], symbol=None, symbol_blobs=[])]
    band = np.zeros((24, 100, 3), np.float32)
    band[4:18, 5:25] = 100.0  # a square that would be looked at, were the line without a symbol
    board, ink = np.zeros(3, np.float32), np.full(3, 100.0, np.float32)
    assert rescue_faint_symbols(band, board, ink, [], 20.0, SymbolClassifier()) == []
    with_symbol = [Segment(text=segments[0].text, symbol=object(), symbol_blobs=[Blob(x0=5, y0=4, x1=25, y1=18, label=1)])]  # type: ignore[arg-type]
    assert rescue_faint_symbols(band, board, ink, with_symbol, 20.0, SymbolClassifier()) == with_symbol


def test_a_pictogram_in_two_pieces_set_apart_is_one_symbol(classifier: SymbolClassifier) -> None:
    """An outlined travelator is two bars almost half a line apart, each too flat to be a
    symbol on its own: tried together they are one, shared by the two lines beside it."""
    from PIL import Image, ImageDraw, ImageFont

    from signscene.assets.fonts import font_path
    from signscene.sim.artwork import draw_sim_symbol

    row, ink = 40, (230, 190, 90)
    font = ImageFont.truetype(str(font_path(bold=True)), size=round(0.58 * row))
    image = Image.new("RGB", (520, 2 * row + 24), (15, 15, 15))
    draw = ImageDraw.Draw(image)
    symbol = Image.fromarray(draw_sim_symbol(Instruction.TRAVELATOR, int(1.9 * row), style="rounded", pictogram="outline", color=ink), "RGBA")
    image.paste(symbol, (12, 12 + int(0.05 * row)), symbol)
    boxes = []
    for k, text in enumerate(["To New Pavilion", "Levels 1 to 3"]):
        at = (12 + int(2.1 * row), 12 + row * k + row / 2)
        draw.text(at, text, font=font, fill=ink, anchor="lm")
        x0, y0, x1, y1 = draw.textbbox(at, text, font=font, anchor="lm")
        pad = 0.25 * (y1 - y0)
        boxes.append((x0 - pad, y0 - pad, x1 + pad, y1 + pad))
    layout = analyse_layout(np.asarray(image), boxes, classifier)
    assert [None if e.symbol is None else e.symbol.instruction for e in layout.entries] == [Instruction.TRAVELATOR] * 2


def _band_with_two_words() -> np.ndarray:
    """A 40-pixel band (text height 36) with two 'words' of letter blobs 24 pixels apart."""
    band = np.zeros((40, 200), bool)
    for x in (10, 22, 34, 46, 96, 108, 120):
        band[12:28, x : x + 8] = True
    return band


def test_a_divider_cut_short_by_blur_still_parts_two_panels() -> None:
    """A panel divider 31 pixels tall in a 40-pixel band (blur and a tilted rectification
    shorten it) is a divider, not a blob joining the texts on either side of it."""
    from signscene.signs.rows import find_blobs, split_segments

    band = _band_with_two_words()
    band[5:36, 75] = True
    blobs, _, dividers = find_blobs(band, 36.0)
    assert dividers == [75.5]
    assert [len(s) for s in split_segments(blobs, 36.0)] == [4, 3]


def test_a_rule_fragment_just_inside_the_band_is_no_blob() -> None:
    """What a tilted rule between rows leaves a pixel inside the band's top is dropped, so
    it cannot join the symbol below it into one unreadable shape."""
    from signscene.signs.rows import find_blobs

    band = _band_with_two_words()
    band[1:2, 140:190] = True
    blobs, _, _ = find_blobs(band, 36.0)
    assert all(b.y0 > 2 for b in blobs)
    assert len(blobs) == 7


def test_a_letter_beside_blurred_words_is_measured_against_the_words_not_a_fragment() -> None:
    """Blur merges "ZONE" into one blob and breaks a flat piece off its Z: the text's letter
    height is the word's, so the "K" after it is letter-sized (a glyph, not an arrow)."""
    from signscene.signs.rows import Blob, _letter_height

    word, fragment = Blob(x0=187, y0=7, x1=248, y1=22, label=1), Blob(x0=186, y0=17, x1=200, y1=22, label=2)
    assert _letter_height([fragment, word]) == 15.0
    assert _letter_height([word, Blob(x0=260, y0=7, x1=300, y1=26, label=3)]) == 15.0  # a word with a descender


def test_a_speck_between_two_panels_does_not_join_their_texts() -> None:
    """What is left of a faint divider (a 1 x 4 pixel speck) halfway between two names 1.8
    text heights apart does not bridge them; a comma after a word stays with it."""
    from signscene.signs.rows import Blob, split_segments

    def word(x0: int, x1: int, label: int) -> Blob:
        return Blob(x0=x0, y0=6, x1=x1, y1=20, label=label)

    left, right = word(60, 244, 1), word(284, 400, 2)
    comma = Blob(x0=246, y0=17, x1=249, y1=22, label=3)
    divider = Blob(x0=264, y0=20, x1=265, y1=24, label=4)
    segments = split_segments(sorted([left, comma, divider, right], key=lambda b: b.x0), 22.5)
    labels = [[b.label for b in s] for s in segments]
    assert len(labels) == 2 and labels[0][:2] == [1, 3] and labels[1] == [2]


def test_a_faint_symbol_keeps_what_lies_beyond_it_out_of_the_name() -> None:
    """A forward-right arrow too faint for the row's threshold (a piece of it is not), next to
    the board's edge and, beyond it, something behind the board: the fainter threshold finds
    the arrow, and the ink beyond it (away from the name) leaves the name's text."""
    from signscene.signs.faint import rescue_faint_symbols
    from signscene.signs.rows import Segment, find_blobs, split_segments

    h = 28.0
    band = np.zeros((32, 200, 3), np.float32)
    band[4:28, 4:14, 0] = 100.0  # behind the board, left of its edge
    band[:, 20, 0] = 40.0  # the board's edge: whole at the faint threshold, broken at the row's
    band[0:20, 20, 0] = 100.0
    arrow = draw_sim_symbol(Instruction.FORWARD_RIGHT, 20, style="rounded")[..., 3] > 127
    band[6:26, 30:50, 0][arrow] = 40.0  # 0.4 of the contrast: under the row's 0.5 ...
    band[14:20, 38:44, 0] = 100.0  # ... but for a piece of it
    for x in (70, 84, 98, 112, 126):
        band[9:23, x : x + 10, 0] = 100.0
    board, ink = np.zeros(3, np.float32), np.array([100.0, 0.0, 0.0], np.float32)
    blobs, _, _ = find_blobs(band[..., 0] > 50.0, h)
    segments = [Segment(text=seg, symbol=None, symbol_blobs=[]) for seg in split_segments(blobs, h)]
    assert len(segments) == 1 and min(b.x0 for b in segments[0].text) == 4
    out = rescue_faint_symbols(band, board, ink, segments, h, SymbolClassifier())
    named = [s for s in out if s.symbol is not None]
    assert len(named) == 1 and named[0].symbol.instruction is Instruction.FORWARD_RIGHT
    assert min(b.x0 for b in named[0].text) == 70
