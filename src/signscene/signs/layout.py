"""Layout of a frontal sign image: which symbol each text line belongs to.

Input is a frontal (or rectified) sign image and the text lines a detector found on it.
Real boards pair names and symbols in several ways, and each is handled:

1. *Tall symbols*: an arrow or pictogram taller than a line (beside a group of names, or
   above a column of them) is found first, on the whole board: ink components that are
   large next to the text, outside the text lines, and that the classifier names.
2. *Rows* (:mod:`signscene.signs.rows`): each text row is binarised on its own band, and a
   symbol at either end of a segment of it belongs to that segment's text; symbol-only
   and text-only segments of a row are paired, closest first.
3. *Sharing*: a line without a symbol of its own takes, in this order, the tall symbol
   beside it; the symbol of the line directly above it in the same column (aligned on the
   same edge, no horizontal rule or colour band between): several names listed under one
   arrow; or the symbol above its column (an arrow over a column of names). Such a line
   records which line it follows, so the parser can join a name that wraps onto a second
   line.
4. *Headers*: a line with no symbol above every line that has one, or on a band of
   another colour, is a "you are here" line, unless ink of a symbol's size and shape that
   the classifier cannot name stands beside it (its symbol is unknown). Any other line
   without a symbol is reported, not guessed.

Sizes are relative to the height of the text boxes, so the analysis does not depend on
resolution.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from signscene.signs.classify import SymbolClassifier, SymbolMatch
from signscene.signs.faint import rescue_faint_symbols
from signscene.signs.rows import (
    BAND_HALF,
    MIN_CONTRAST,
    OTHER_BAND,
    ROW_HEIGHT_CAP,
    Blob,
    Box,
    Segment,
    best_symbol,
    find_blobs,
    is_speck,
    is_text,
    line_boxes,
    pair_segments,
    row_mask,
    rows_of,
    split_segments,
    union,
)
from signscene.signs.sharing import Draft, RuleFinder, Tall, beside, distinct, share_symbols
from signscene.signs.tall import tall_symbols

__all__ = ["LayoutEntry", "SignLayout", "analyse_layout"]

_RULE_DIFF, _RULE_SHARE = 6.0, 0.08
"""A pixel may be part of a rule when its colour differs from the board's by this much (Lab)
or this share of the ink's contrast, whichever is more: a thin rule blurred by a handheld
camera keeps only a fraction of its contrast (a 1 px rule of 30 units under a blur of
sigma 1.5 px peaks at 8), and the rule test's unbroken run across the lines keeps noise and
letters' feet out at this level."""


def rule_threshold(contrast: float) -> float:
    """Lowest colour difference (Lab) of a rule's pixels on a board whose ink differs from
    it by ``contrast``."""
    return max(_RULE_DIFF, _RULE_SHARE * contrast)


@dataclass(frozen=True, slots=True, kw_only=True)
class LayoutEntry:
    """One place on the sign: a text region and the symbol that goes with it.

    Attributes:
        row: Row index, top to bottom.
        text_box: (x0, y0, x1, y1) pixels of the text, or None for a symbol without text.
        symbol: The symbol's best match, or None for a text without a symbol.
        symbol_box: (x0, y0, x1, y1) pixels of the symbol, or None.
        header: The line has no symbol and lies above every line that has one, or on a
            band of another colour than the board's.
        shared: The symbol is not beside this text in its row: it is a tall symbol's, the
            group's above it, or its column's.
        follows: Index (in :attr:`SignLayout.entries`) of the line directly above it in the
            same group, whose name this line may continue; None if there is none.
        pitch: Distance from ``follows``'s line, in the board's typical line pitches.
    """

    row: int
    text_box: Box | None
    symbol: SymbolMatch | None
    symbol_box: Box | None
    header: bool
    shared: bool = False
    follows: int | None = None
    pitch: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class SignLayout:
    """The entries of a sign in reading order (rows top to bottom, left to right)."""

    entries: tuple[LayoutEntry, ...]
    rows: int
    failures: tuple[str, ...] = ()


def _board_colours(lab: np.ndarray, boxes: Sequence[Box]) -> tuple[np.ndarray, np.ndarray]:
    """The board's main colour (median of the image) and its ink (far end inside the text)."""
    board = np.median(lab.reshape(-1, 3), axis=0)
    inner = [lab[int(b[1]) : int(np.ceil(b[3])), int(b[0]) : int(np.ceil(b[2]))].reshape(-1, 3) for b in boxes]
    pixels = np.concatenate(inner) if inner else lab.reshape(-1, 3)
    distance = np.linalg.norm(pixels - board, axis=1)
    far = float(np.quantile(distance, 0.995))
    ink = np.median(pixels[distance >= 0.6 * far], axis=0)
    return board, ink


def _ink_mask(lab: np.ndarray, board: np.ndarray, ink: np.ndarray) -> np.ndarray | None:
    axis = ink - board
    contrast = float(np.linalg.norm(axis))
    if contrast < 18.0:
        return None
    return ((lab - board) @ (axis / contrast)) > 0.5 * contrast


@dataclass(frozen=True, slots=True, kw_only=True)
class Row:
    """One analysed row band.

    Attributes:
        y0: Top of the band, image rows.
        y1: Bottom of the band (exclusive).
        height: The row's text height used for its size rules, pixels.
        segments: Its segments after pairing, left to right; blob coordinates are
            relative to the band (``y0``), x to the image.
        board: Board colour of the band, Lab (OpenCV 8-bit).
        ink: Ink colour of the band, Lab.
    """

    y0: int
    y1: int
    height: float
    segments: tuple[Segment, ...]
    board: np.ndarray
    ink: np.ndarray


def analyse_row(
    lab: np.ndarray,
    boxes: Sequence[Box],
    typical_h: float,
    classifier: SymbolClassifier,
    min_score: float,
    *,
    exclude: Sequence[Box] = (),
) -> Row | None:
    """Binarise one row band, find its blobs, segments and end symbols.

    Args:
        lab: (H, W, 3) the whole image, Lab float32.
        boxes: The row's text boxes.
        typical_h: The sign's median text height.
        classifier: The symbol classifier.
        min_score: Lowest probability accepted as a symbol.
        exclude: Boxes already taken by symbols taller than a row; blobs inside them are
            not the row's.

    Returns:
        The row, or None when board and ink do not contrast.
    """
    height = lab.shape[0]
    # A line without ascenders or descenders ("EXIT 7") has a low box; its symbol is
    # as tall as anyone's, so the band is never lower than the sign's typical line.
    h = float(np.median([b[3] - b[1] for b in boxes]))
    h = min(max(h, typical_h), ROW_HEIGHT_CAP * typical_h)
    cy = float(np.median([(b[1] + b[3]) / 2 for b in boxes]))
    y0 = max(0, int(round(cy - BAND_HALF * h)))
    y1 = min(height, int(round(cy + BAND_HALF * h)) + 1)
    if y1 - y0 < 4:
        return None
    core_y = slice(max(0, int(cy - 0.25 * h) - y0), max(1, int(cy + 0.25 * h) - y0 + 1))
    core_x = slice(max(0, int(min(b[0] for b in boxes))), int(max(b[2] for b in boxes)) + 1)
    mask, board, contrast = row_mask(lab[y0:y1], (core_y, core_x))
    if contrast < MIN_CONTRAST:
        return None
    ink = board + _ink_axis(lab[y0:y1][core_y, core_x], board)
    blobs, labels, dividers = find_blobs(mask, h)
    blobs = [b for b in blobs if not any(_inside(b, y0, e) for e in exclude)]
    segments = []
    for seg in split_segments(blobs, h):
        match, group, specks = best_symbol(seg, labels, h, classifier, min_score)
        chosen = {b.label for b in (*group, *specks)}
        text = [b for b in seg if b.label not in chosen]
        if not is_text(text, h) or all(is_speck(b, h) for b in text):
            if match is None:
                continue  # specks: noise, or what is left of a frame
            text = []
        segments.append(Segment(text=text, symbol=match, symbol_blobs=group))
    segments = rescue_faint_symbols(lab[y0:y1], board, ink, segments, h, classifier,
                                    keep=lambda b: not any(_inside(b, y0, e) for e in exclude))
    return Row(y0=y0, y1=y1, height=h, segments=tuple(pair_segments(segments, dividers)), board=board, ink=ink)


def _ink_axis(inner: np.ndarray, board: np.ndarray) -> np.ndarray:
    if inner.size == 0:
        return np.zeros(3, np.float32)
    distance = np.linalg.norm(inner - board, axis=2)
    far = float(np.quantile(distance, 0.995))
    return np.median(inner[distance >= 0.6 * far], axis=0) - board


def _inside(blob: Blob, y0: int, box: Box) -> bool:
    """Whether most of a band blob lies inside an image box."""
    bx0, by0, bx1, by1 = blob.x0, blob.y0 + y0, blob.x1, blob.y1 + y0
    iw = max(0.0, min(bx1, box[2]) - max(bx0, box[0]))
    ih = max(0.0, min(by1, box[3]) - max(by0, box[1]))
    return iw * ih >= 0.6 * max(1, (bx1 - bx0) * (by1 - by0))


def _typical_pitch(rows: Sequence[Row]) -> float:
    """The usual distance between the lines of two names: the upper quartile of the steps
    between row centres (lines of one wrapped name sit closer)."""
    centres = sorted((r.y0 + r.y1) / 2 for r in rows)
    steps = np.diff(centres)
    return float(np.quantile(steps, 0.75)) if len(steps) else 0.0


def analyse_layout(
    rgb: np.ndarray,
    text_boxes: Sequence[Box],
    classifier: SymbolClassifier,
    *,
    min_symbol_score: float = 0.5,
) -> SignLayout:
    """Rows, symbols and texts of a frontal sign image.

    Args:
        rgb: (H, W, 3) uint8 frontal sign image.
        text_boxes: (x0, y0, x1, y1) pixel boxes of the detected text lines; a box may
            include the line's symbol (detectors often take an arrow for a glyph).
        classifier: The symbol classifier.
        min_symbol_score: Lowest classifier probability accepted as a symbol.

    Returns:
        The layout; entries without text (a lone symbol) are kept so callers can report them.
    """
    boxes = line_boxes([b for b in text_boxes if b[2] - b[0] >= 2 and b[3] - b[1] >= 4])
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2Lab).astype(np.float32)
    failures: list[str] = []
    if not boxes:
        return SignLayout(entries=(), rows=0)
    typical_h = float(np.median([b[3] - b[1] for b in boxes]))
    board, ink = _board_colours(lab, boxes)
    mask = _ink_mask(lab, board, ink)
    contrast = float(np.linalg.norm(ink - board))
    rules = RuleFinder(lab=lab, threshold=rule_threshold(contrast))
    # Only wide boxes are text lines for sure; a narrow one may be a symbol the detector took for a word.
    wide = [b for b in boxes if b[2] - b[0] >= 1.5 * (b[3] - b[1])]
    tall, unnamed = tall_symbols(mask, wide, typical_h, classifier, min_symbol_score) if mask is not None else ([], [])
    rows: list[Row] = []
    for members in rows_of(boxes):
        row = analyse_row(lab, [boxes[i] for i in members], typical_h, classifier, min_symbol_score, exclude=[t.box for t in tall])
        if row is None:
            cy = float(np.median([(boxes[i][1] + boxes[i][3]) / 2 for i in members]))
            failures.append(f"row at y={cy:.0f}: no contrast between board and ink")
            continue
        rows.append(row)
    drafts: list[Draft] = []
    for k, row in enumerate(rows):
        for seg in row.segments:
            text_box = symbol_box = None
            if seg.text:
                tx0, ty0, tx1, ty1 = union(seg.text)
                text_box = (float(tx0), float(row.y0 + ty0), float(tx1), float(row.y0 + ty1))
            if seg.symbol is not None:
                sx0, sy0, sx1, sy1 = union(seg.symbol_blobs)
                symbol_box = (float(sx0), float(row.y0 + sy0), float(sx1), float(row.y0 + sy1))
            drafts.append(Draft(row=k, text_box=text_box, symbol=seg.symbol, symbol_box=symbol_box, board=row.board))
    drafts = distinct(drafts)
    share_symbols(drafts, tall, mask, rules, typical_h, _typical_pitch(rows) or 1.5 * typical_h)
    _mark_headers(drafts, rows, [Tall(box=b, match=None) for b in unnamed], typical_h)
    entries = tuple(
        LayoutEntry(row=d.row, text_box=d.text_box, symbol=d.symbol, symbol_box=d.symbol_box, header=d.header,
                    shared=not d.own, follows=d.follows, pitch=d.pitch)
        for d in drafts
    )
    return SignLayout(entries=entries, rows=len(rows), failures=tuple(failures))


def _mark_headers(drafts: list[Draft], rows: Sequence[Row], unnamed: list[Tall], h: float) -> None:
    """Lines without a symbol above every line with one, or on a band of another colour;
    never a line with a symbol beside it that the classifier could not name (``unnamed``):
    that line's symbol is unknown, and it is reported, not read as "you are here"."""
    with_symbol = [d for d in drafts if d.symbol is not None]
    boards = [d.board for d in with_symbol] or [r.board for r in rows]
    main = np.median(np.stack(boards), axis=0) if boards else None
    top = min((d.row for d in with_symbol), default=None)
    for d in drafts:
        if d.symbol is not None or d.text_box is None:
            continue
        other_band = main is not None and float(np.linalg.norm(d.board - main)) > OTHER_BAND
        # With no symbol found at all, only a band of its own makes a line a header: the
        # board's symbols may all have been missed, and reporting beats guessing.
        if unnamed and beside(d, unnamed, [o for o in drafts if o is not d and o.row == d.row], h, max_gap=1.5) is not None:
            continue
        d.header = other_band or (top is not None and d.row < top)
