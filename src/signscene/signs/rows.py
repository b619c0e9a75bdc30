"""Rows of a frontal sign image: text lines, each row's blobs, and the symbol at a row's ends.

The row-level half of :func:`signscene.signs.layout.analyse_layout`:

1. *Rows*: wide detector boxes are text lines (one spanning several lines is cut into
   strips); lines at the same height form a row; narrow boxes (a symbol taken for a word)
   only count where there is no line.
2. *Binarisation*: each row band is binarised against its own board colour (the band's
   median) and ink colour (the colour farthest from it in the middle of its text boxes),
   so light-on-dark and dark-on-light boards and header bands of another colour all work.
3. *Blobs*: connected components, minus lines, frames, the board's edge and what lies
   beyond it.
4. *Segments and symbols*: blobs split into segments at wide gaps; blobs whose horizontal
   extents overlap form clusters (a symbol's separate parts overlap, letters do not). A
   segment's symbol is the cluster at its left or right end that is large next to the
   letters, stands apart from them, and the classifier
   (:class:`~signscene.signs.classify.SymbolClassifier`) names; the rest is its text.
   Symbol-only and text-only segments of one row are paired, closest first.

Sizes are relative to the height of the text boxes, so the analysis does not depend on
resolution.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from signscene.instructions import Instruction
from signscene.signs.classify import SymbolClassifier, SymbolMatch

__all__ = [
    "BAND_HALF", "MIN_CONTRAST", "OTHER_BAND", "ROW_HEIGHT_CAP", "Blob", "Box", "Segment", "best_symbol", "find_blobs",
    "is_speck", "is_text", "line_boxes", "pair_segments", "row_mask", "rows_of", "split_segments", "union",
    "group_mask", "symbol_match",
]

Box = tuple[float, float, float, float]

BAND_HALF = 0.55
"""Half-height of a row band, in text-box heights (symbols are ~0.9 box heights tall)."""
_SEGMENT_GAP = 1.0
"""A horizontal gap wider than this (box heights) starts a new segment."""
_SYMBOL_MAX_WIDTH = 1.3
"""A symbol is at most this many box heights wide."""
_SYMBOL_MIN_EXTENT = 0.35
"""A symbol's longer side is at least this many box heights."""
_SYMBOL_MIN_ASPECT = 0.5
"""Every symbol's bounding box is at least half as wide as it is high, and vice versa."""
_GLYPH_RATIO = 1.1
"""A symbol's longer side is usually at least this many times the height of most letters
beside it; a smaller one (down to :data:`_GLYPH_FLOOR`) must be named with a probability of
at least :data:`_SMALL_SYMBOL_SCORE`."""
_GLYPH_FLOOR = 0.8
_SMALL_SYMBOL_SCORE = 0.9
_PIN_SCORE = 0.85
"""Lowest score for the "you are here" pin (rare beside a destination, easily confused)."""
_SYMBOL_GAP = 0.15
"""A symbol stands apart from its text by at least this (box heights); letters do not."""
_SPECK = 0.3
_TINY = 0.2
"""Blobs smaller than this (text heights) are dots, commas or specks; a lower-case letter is
larger (its x-height is about a third of the text box)."""
_SKIPPED_WIDTH = 1.0
"""Blobs smaller than ``_SPECK`` (box heights), or slivers, spread over at most
``_SKIPPED_WIDTH`` at a segment's end may be skipped as noise before its symbol."""
ROW_HEIGHT_CAP = 1.25
"""A row's text height is at most this many times the sign's median (a detector box that
swallowed a tall symbol would otherwise inflate it)."""
OTHER_BAND = 20.0
"""Smallest Lab distance between a row's board colour and the sign's for a band of its own."""
MIN_CONTRAST = 18.0
"""Smallest Lab distance (OpenCV 8-bit units) between a row's board and ink colours."""
_FRAME = 0.7
"""A thin upright blob this share of the band tall is a frame or a divider between panels
(blur and a tilted rectification cut a divider short of the band; a letter is never so tall)."""
_EDGE = 0.1
"""A flat blob within this share of the band's top or bottom is what a rule between rows
left in the band (a tilted rule ends a pixel inside it), never a glyph's part."""


@dataclass(slots=True)
class Blob:
    x0: int
    y0: int
    x1: int
    y1: int
    label: int


@dataclass(slots=True)
class Segment:
    text: list[Blob]
    symbol: SymbolMatch | None
    symbol_blobs: list[Blob]


def line_boxes(boxes: list[Box]) -> list[Box]:
    """The boxes that define text rows.

    Wide boxes are text lines; one spanning several lines (a detector may join close rows)
    is cut into strips. Narrow boxes (a symbol the detector took for a word, or a column of
    symbols) only count where no line is at their height.
    """
    lines = [b for b in boxes if b[2] - b[0] >= 1.5 * (b[3] - b[1])]
    small = [b for b in boxes if b[2] - b[0] < 1.5 * (b[3] - b[1])]
    if not lines:
        return small
    typical = float(np.median([b[3] - b[1] for b in lines]))
    out: list[Box] = []
    for x0, y0, x1, y1 in lines:
        n = int(round((y1 - y0) / typical))
        if (y1 - y0) < 1.6 * typical or n < 2:
            out.append((x0, y0, x1, y1))
            continue
        step = (y1 - y0) / n
        out.extend((x0, y0 + k * step, x1, y0 + (k + 1) * step) for k in range(n))
    for box in small:
        if box[3] - box[1] > 1.6 * typical:
            continue
        if not any(min(box[3], b[3]) - max(box[1], b[1]) > 0.3 * (box[3] - box[1]) for b in out):
            out.append(box)
    return out


def rows_of(boxes: Sequence[Box]) -> list[list[int]]:
    """Indices of boxes grouped into rows: a box joins the row above it when their vertical
    extents overlap by more than half of the lower one's height."""
    order = sorted(range(len(boxes)), key=lambda i: (boxes[i][1] + boxes[i][3]) / 2)
    rows: list[list[int]] = []
    for i in order:
        _, y0, _, y1 = boxes[i]
        if rows:
            last = rows[-1]
            ry0 = float(np.median([boxes[j][1] for j in last]))
            ry1 = float(np.median([boxes[j][3] for j in last]))
            if min(y1, ry1) - max(y0, ry0) > 0.5 * min(y1 - y0, ry1 - ry0):
                last.append(i)
                continue
        rows.append([i])
    return rows


def row_mask(lab: np.ndarray, core: tuple[slice, slice]) -> tuple[np.ndarray, np.ndarray, float]:
    """Foreground of a row band, its board colour and the board-ink contrast.

    Args:
        lab: (h, W, 3) the band, Lab.
        core: The middle of the band's text boxes, where the ink is sure to be text (the
            band's edges may hold another colour band, the board's edge or the background).
    """
    board = np.median(lab.reshape(-1, 3), axis=0)
    inner = lab[core]
    if inner.size == 0:
        inner = lab
    distance = np.linalg.norm(inner - board, axis=2)
    # The ink may cover only a few percent of a band (a short header line): take the
    # pixels near the far end of the distance range, not a fixed share of the band.
    far = float(np.quantile(distance, 0.995))
    ink = np.median(inner[distance >= 0.6 * far], axis=0)
    axis = ink - board
    contrast = float(np.linalg.norm(axis))
    if contrast < MIN_CONTRAST:
        return np.zeros(lab.shape[:2], bool), board, contrast
    mask = ((lab - board) @ (axis / contrast)) > 0.5 * contrast
    return mask, board, contrast


def find_blobs(mask: np.ndarray, h: float) -> tuple[list[Blob], np.ndarray, list[float]]:
    """Blobs that may be glyphs or symbol parts, left to right, their label image, and the
    x of the upright lines through the band (frames, dividers between panels).

    Dropped: specks; frame lines (tall and thin) and everything beyond the outermost ones
    near the band's ends (the board's border and what lies outside it); anything running
    from the band's top to its bottom (glyphs and symbols are shorter than the band), or
    large and hollow (a frame's corner);
    separators and colour-band edges (wider than the band is high and thin, or thin and
    at the band's top or bottom); blobs cut by the image edge. (A long blob of
    normal height is kept: blur can merge the letters of a word into one.)
    """
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    band_h, band_w = mask.shape
    min_area = max(3.0, 0.004 * h * h)
    blobs, frames = [], []
    for k in range(1, count):
        x, y, w, hh, area = (int(v) for v in stats[k])
        if area < min_area:
            continue
        if hh >= _FRAME * band_h and w < 0.2 * h:
            frames.append((x, x + w))
            continue
        if y == 0 and y + hh == band_h:
            continue  # runs through the whole band: lines of a frame, never a glyph or symbol
        if (w > 1.5 * band_h or hh > 0.9 * band_h) and area < 0.18 * w * hh:
            continue  # large and hollow: the corner of a frame or border
        if w > 1.5 * band_h and hh < 0.2 * band_h:
            continue  # a line: a separator, the board's edge, the edge of a colour band
        if x == 0 or x + w == band_w:
            continue
        if (y <= _EDGE * band_h or y + hh >= (1 - _EDGE) * band_h) and hh < 0.12 * h:
            continue
        blobs.append(Blob(x0=x, y0=y, x1=x + w, y1=y + hh, label=k))
    left_edge = max((x1 for x0, x1 in frames if x1 < 0.15 * band_w), default=0)
    right_edge = min((x0 for x0, x1 in frames if x0 > 0.85 * band_w), default=band_w)
    blobs = [b for b in blobs if b.x0 >= left_edge and b.x1 <= right_edge]
    blobs.sort(key=lambda b: b.x0)
    return blobs, labels, [(x0 + x1) / 2 for x0, x1 in frames]


def is_sliver(blob: Blob, h: float) -> bool:
    """Tiny, a line one or two pixels thick, or a thin upright stroke (what is left of the
    board's border): never part of a symbol's shape (a travelator's flat bar is kept)."""
    w, hh = blob.x1 - blob.x0, blob.y1 - blob.y0
    upright = w <= max(2.0, 0.12 * h) and hh >= 4 * w
    fragment = min(w, hh) <= 2 and max(w, hh) < 0.4 * h
    return max(w, hh) < 0.12 * h or upright or fragment


def is_speck(blob: Blob, h: float) -> bool:
    """Small, or a sliver (a remnant of a border line): noise, when at the end of a row."""
    w, hh = blob.x1 - blob.x0, blob.y1 - blob.y0
    return max(w, hh) < _SPECK * h or is_sliver(blob, h)


def is_text(blobs: Sequence[Blob], h: float) -> bool:
    """Whether what is left of a segment beside its symbol can be a word (not a few specks)."""
    if not blobs:
        return False
    x0, _, x1, _ = union(blobs)
    return x1 - x0 >= 0.4 * h or sum(b.y1 - b.y0 >= 0.3 * h for b in blobs) >= 2


def split_segments(blobs: list[Blob], h: float) -> list[list[Blob]]:
    """Blobs (left to right) split into segments at gaps wider than ``_SEGMENT_GAP`` text
    heights. Tiny blobs (under ``_TINY``: dots, commas, what is left of a faint divider)
    do not bridge a gap: they join the segment they lie within a gap of, or none."""
    segments: list[list[Blob]] = []
    right = -1e9
    tiny: list[Blob] = []
    for blob in blobs:
        if max(blob.x1 - blob.x0, blob.y1 - blob.y0) < _TINY * h:
            tiny.append(blob)
            continue
        if not segments or blob.x0 - right > _SEGMENT_GAP * h:
            segments.append([blob])
        else:
            segments[-1].append(blob)
        right = max(right, blob.x1)
    for blob in tiny:
        near = [(max(s[0].x0 - blob.x1, blob.x0 - max(b.x1 for b in s), 0), k) for k, s in enumerate(segments)]
        gap, k = min(near, default=(math.inf, -1))
        if gap <= _SEGMENT_GAP * h:
            segments[k].append(blob)
        else:
            segments.append([blob])
    for seg in segments:
        seg.sort(key=lambda b: b.x0)
    segments.sort(key=lambda s: s[0].x0)
    return segments


def union(blobs: Sequence[Blob]) -> tuple[int, int, int, int]:
    return min(b.x0 for b in blobs), min(b.y0 for b in blobs), max(b.x1 for b in blobs), max(b.y1 for b in blobs)


def group_mask(labels: np.ndarray, blobs: Sequence[Blob]) -> np.ndarray:
    x0, y0, x1, y1 = union(blobs)
    window = labels[y0:y1, x0:x1]
    return np.isin(window, [b.label for b in blobs])


def _clusters(segment: list[Blob], h: float) -> list[list[Blob]]:
    """Blobs grouped by overlapping horizontal extent: a symbol's parts (an escalator's rail
    and band, the small arrow over a staircase) overlap, neighbouring letters mostly do not
    (a kerned pair that does makes a two-part cluster, which only a multi-part symbol can
    match)."""
    out: list[list[Blob]] = []
    right = -1e9
    for blob in segment:
        if out and blob.x0 < right:
            out[-1].append(blob)
            right = max(right, blob.x1)
        else:
            out.append([blob])
            right = blob.x1
    return out


def _letter_height(blobs: Sequence[Blob]) -> float | None:
    """The height of most capitals and ascenders among some text's blobs, or None.

    From separate letters: their 75th percentile height. From words whose letters blur
    into one blob: the lowest such blob (a word without descenders spans cap height),
    among those at least half as tall as the tallest (a flat piece broken off a blurred
    letter, or an underline, is no word).
    """
    letters = [b.y1 - b.y0 for b in blobs if b.x1 - b.x0 <= 1.2 * (b.y1 - b.y0)]
    if len(letters) >= 3:
        return float(np.quantile(letters, 0.75))
    words = [b.y1 - b.y0 for b in blobs if b.x1 - b.x0 > 1.2 * (b.y1 - b.y0)]
    if not words:
        return None
    return float(min(w for w in words if w >= 0.5 * max(words)))


def best_symbol(
    segment: list[Blob], labels: np.ndarray, h: float, classifier: SymbolClassifier, min_score: float
) -> tuple[SymbolMatch | None, list[Blob], list[Blob]]:
    """The symbol at either end of a segment: the end's first cluster of blobs, if it looks like one.

    Specks at the very end (a remnant of the board's border, noise beyond the board) are
    skipped, but only when the end's first cluster is not a symbol.

    Returns:
        The match (or None), the symbol's blobs, and the skipped specks.
    """
    best: tuple[SymbolMatch | None, list[Blob], list[Blob]] = (None, [], [])
    clusters = _clusters(segment, h)
    ends = (clusters, clusters[::-1]) if len(clusters) > 1 else (clusters,)
    for ordered in ends:
        for skip in range(len(ordered)):
            skipped = [b for c in ordered[:skip] for b in c]
            if skipped:
                x0, _, x1, _ = union(skipped)
                if x1 - x0 > _SKIPPED_WIDTH * h or not all(is_speck(b, h) for b in skipped):
                    break
            group = ordered[skip]
            rest = [b for c in ordered[skip + 1 :] for b in c]
            match = symbol_match(group, rest, labels, h, classifier)
            if match is not None and match.instruction is Instruction.LOCATIONAL and match.score < _PIN_SCORE:
                match = None  # a blurred upright arrow looks like the pin; the pin must be clear
            if match is not None and match.score >= min_score:
                if best[0] is None or match.score > best[0].score:
                    best = (match, list(group), skipped)
                break
    return best


def symbol_match(
    group: list[Blob], rest: list[Blob], labels: np.ndarray, h: float, classifier: SymbolClassifier
) -> SymbolMatch | None:
    """The classifier's answer for a cluster, or None when its size or shape rules out a symbol."""
    group = [b for b in group if not is_sliver(b, h)] or group
    x0, y0, x1, y1 = union(group)
    w, hh = x1 - x0, y1 - y0
    extent = max(w, hh)
    if w > _SYMBOL_MAX_WIDTH * h or extent < _SYMBOL_MIN_EXTENT * h or min(w, hh) < _SYMBOL_MIN_ASPECT * extent:
        return None
    letters = _letter_height(rest)
    small = letters is not None and extent < _GLYPH_RATIO * letters
    if small and extent < _GLYPH_FLOOR * letters:
        return None  # smaller than the letters beside it: a glyph ("1", "A"), not a symbol
    if rest and min(max(b.x0 - x1, x0 - b.x1) for b in rest) < _SYMBOL_GAP * h:
        return None  # touching its neighbour like letters of a word do
    parts = sum(1 for b in group if not is_speck(b, h))
    # Pieces enclosed by another (a lift's triangles in its frame) do not make a shape multi-part.
    parts -= sum(1 for b in group if any(o is not b and o.x0 <= b.x0 and b.x1 <= o.x1 and o.y0 <= b.y0 and b.y1 <= o.y1 for o in group))
    match = classifier.classify_pieces(group_mask(labels, group), parts)
    if small and match is not None and match.score < _SMALL_SYMBOL_SCORE:
        # As tall as the letters (a thin arrow set at cap height, which recognisers read
        # as "7"): a symbol only when the classifier is sure.
        return None
    return match


def pair_segments(segments: list[Segment], dividers: Sequence[float] = ()) -> list[Segment]:
    """Give text-only segments of a row the symbol-only segments nearest to them (closest
    pairs first), so a symbol set apart from its text (symbols on the right) finds it; never
    across a divider (an upright line between two panels: at ``dividers``, x)."""
    lone = [j for j, s in enumerate(segments) if s.symbol is not None and not s.text]
    texts = [i for i, s in enumerate(segments) if s.text and s.symbol is None]
    if not lone or not texts:
        return segments
    pairs = []
    for i in texts:
        tx0, _, tx1, _ = union(segments[i].text)
        for j in lone:
            sx0, _, sx1, _ = union(segments[j].symbol_blobs)
            lo, hi = min(tx1, sx1), max(tx0, sx0)
            if any(lo < x < hi for x in dividers):
                continue
            pairs.append((max(sx0 - tx1, tx0 - sx1, 0), i, j))
    pairs.sort()
    taken_text: set[int] = set()
    taken_symbol: set[int] = set()
    out = list(segments)
    for _, i, j in pairs:
        if i in taken_text or j in taken_symbol:
            continue
        taken_text.add(i)
        taken_symbol.add(j)
        out[i] = Segment(text=segments[i].text, symbol=segments[j].symbol, symbol_blobs=segments[j].symbol_blobs)
    return [seg for k, seg in enumerate(out) if k not in taken_symbol]
