"""Symbols found on the whole board rather than in one row: those taller than a text line.

An arrow beside a group of names, a pictogram over a column or one set beside the middle
of a two-line name is taller than the row bands :mod:`signscene.signs.rows` looks in. It
is found here as ink outside the text lines, alone or in pieces (a pictogram drawn in
parts, an outline broken by blur), and named by the classifier. Ink of a symbol's size
and shape that the classifier cannot name is returned too: the line beside it has a
symbol, only not one we know (see :func:`signscene.signs.layout.analyse_layout`).
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from signscene.signs.classify import SymbolClassifier
from signscene.signs.rows import Box
from signscene.signs.sharing import Tall, overlap

__all__ = ["tall_symbols"]

_TALL = 1.0
"""A symbol found on the whole board is at least this many text heights on its long side."""
_SMALL, _SMALL_SCORE = 0.7, 0.9
"""... or at least 0.7 of one, named with a probability of at least 0.9 (see below)."""
_TALL_MAX = 9.0
"""... and at most this many (larger ink is a panel, a picture or the board's frame)."""
_TALL_ASPECT = 0.3
"""Its short side is at least this share of its long side."""
_SPAN, _STICK_OUT = 0.8, 0.3
"""Ink inside a line's box, at least 0.8 times as tall and reaching 0.3 of its height
beyond it, is a symbol beside two lines."""
_PART = 0.25
"""Pieces of a multi-part symbol are at least this many text heights, and this close."""
_PART_GAP = 0.6
"""Pieces that named nothing as they were grouped are tried together up to this far apart
(text heights): a travelator's two bars, an outlined pictogram's separate strokes."""
_UNNAMED_PIECES, _UNNAMED_ASPECT = 3, 0.6
"""Ink the classifier cannot name is a symbol all the same (a pictogram it does not know,
one too blurred to read) when it is in at most three pieces and about as wide as tall; a
line beside such ink is not a "you are here" line but one whose symbol is unknown."""

_Piece = tuple[int, Box]
"""A connected component of the ink mask: its label and its box."""


def tall_symbols(
    mask: np.ndarray, lines: Sequence[Box], h: float, classifier: SymbolClassifier, min_score: float
) -> tuple[list[Tall], list[Box]]:
    """Symbols taller than a text line, outside the lines: ink components (or close groups
    of them, for a pictogram drawn in pieces) that the classifier names; and the boxes of
    those of a symbol's size and shape, at least a line tall, that it cannot name.

    Pieces are grouped when within :data:`_PART` text heights of each other; groups too
    flat to be a symbol alone (bars, strokes) are then tried together up to
    :data:`_PART_GAP` apart, so the wider grouping never changes a symbol the close one
    found, nor joins the arrows of neighbouring rows.
    """
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    height, width = mask.shape
    pieces: list[_Piece] = []
    for k in range(1, count):
        x, y, w, hh, area = (int(v) for v in stats[k])
        box = (float(x), float(y), float(x + w), float(y + hh))
        if max(w, hh) < _PART * h or max(w, hh) > _TALL_MAX * h or x == 0 or y == 0 or x + w == width or y + hh == height:
            continue
        if sum(overlap(box, line) for line in lines) > 0.3 * w * hh and not _spans_lines(box, lines):
            continue  # text, or a symbol the row analysis sees beside its text
        pieces.append((k, box))
    out: list[Tall] = []
    unnamed: list[Box] = []
    left: list[list[_Piece]] = []
    for group in _grouped(pieces, _PART * h):
        found = _judge(group, labels, lines, h, classifier, min_score)
        if found is None:
            if _flat(group):
                left.append(group)
        elif isinstance(found, Tall):
            out.append(found)
        else:
            unnamed.append(found)
    for group in _grouped([p for g in left for p in g], _PART_GAP * h):
        if len(group) > 1 and not any(len(g) == len(group) for g in left if g[0] in group):
            found = _judge(group, labels, lines, h, classifier, min_score)
            if isinstance(found, Tall):
                out.append(found)
    return out, unnamed


def _flat(group: list[_Piece]) -> bool:
    """Whether a group is too flat or thin to be a symbol on its own (a bar, a stroke)."""
    x0, y0, x1, y1 = _bounds(group)
    return min(x1 - x0, y1 - y0) < _TALL_ASPECT * max(x1 - x0, y1 - y0)


def _bounds(group: list[_Piece]) -> Box:
    return (min(p[1][0] for p in group), min(p[1][1] for p in group), max(p[1][2] for p in group), max(p[1][3] for p in group))


def _grouped(pieces: Sequence[_Piece], gap: float) -> list[list[_Piece]]:
    """Pieces grouped with any piece whose box lies within ``gap`` pixels, largest first."""
    groups: list[list[_Piece]] = []
    for piece in sorted(pieces, key=lambda p: -((p[1][2] - p[1][0]) * (p[1][3] - p[1][1]))):
        x0, y0, x1, y1 = piece[1]
        grown = (x0 - gap, y0 - gap, x1 + gap, y1 + gap)
        home = next((g for g in groups if any(overlap(grown, q[1]) > 0 for q in g)), None)
        if home is None:
            groups.append([piece])
        else:
            home.append(piece)
    return groups


def _judge(
    group: list[_Piece], labels: np.ndarray, lines: Sequence[Box], h: float, classifier: SymbolClassifier, min_score: float
) -> Tall | Box | None:
    """A group's symbol, or its box when it is a symbol the classifier cannot name, or None."""
    x0, y0, x1, y1 = _bounds(group)
    long_side, short_side = max(x1 - x0, y1 - y0), min(x1 - x0, y1 - y0)
    if long_side < _SMALL * h or long_side > _TALL_MAX * h or short_side < _TALL_ASPECT * long_side:
        return None
    # A symbol no taller than a line counts here only when it is set beside the middle
    # of a two-line name (the rows see the others): it stands clear of every line, its
    # centre is not level with one, and it must be named with more confidence.
    small = long_side < _TALL * h
    if small and (any(overlap((x0, y0, x1, y1), line) > 0 for line in lines)
                  or any(_level_with((y0 + y1) / 2, line) for line in lines)):
        return None
    window = labels[int(y0) : int(y1), int(x0) : int(x1)]
    shape = np.isin(window, [p[0] for p in group])
    match = classifier.classify_pieces(shape, len(group))
    if match is not None and match.score >= (max(min_score, _SMALL_SCORE) if small else min_score):
        return Tall(box=(x0, y0, x1, y1), match=match)
    if not small and len(group) <= _UNNAMED_PIECES and short_side >= _UNNAMED_ASPECT * long_side:
        return (x0, y0, x1, y1)
    return None


def _level_with(y: float, line: Box) -> bool:
    """Whether height ``y`` falls in the middle half of a line."""
    quarter = 0.25 * (line[3] - line[1])
    return line[1] + quarter <= y <= line[3] - quarter


def _spans_lines(box: Box, lines: Sequence[Box]) -> bool:
    """Ink inside a line's box that reaches well above or below it: a symbol set beside
    the middle of a name of two lines, which the detector took into the box of one of them
    (a letter never leaves its line)."""
    for line in lines:
        if overlap(box, line) <= 0:
            continue
        lh = line[3] - line[1]
        sticks_out = max(line[1] - box[1], box[3] - line[3]) >= _STICK_OUT * lh
        if box[3] - box[1] < _SPAN * lh or not sticks_out:
            return False
    return True
