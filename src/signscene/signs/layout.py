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
   another colour, is a "you are here" line. Any other line without a symbol is reported,
   not guessed.

Sizes are relative to the height of the text boxes, so the analysis does not depend on
resolution.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from signscene.signs.classify import MULTI_PART_SYMBOLS, SymbolClassifier, SymbolMatch
from signscene.signs.rows import OTHER_BAND, Box, Row, analyse_row, line_boxes, rows_of, union

__all__ = ["LayoutEntry", "SignLayout", "analyse_layout"]

_TALL = 1.0
"""A symbol found on the whole board is at least this many text heights on its long side."""
_TALL_MAX = 9.0
"""... and at most this many (larger ink is a panel, a picture or the board's frame)."""
_TALL_ASPECT = 0.3
"""Its short side is at least this share of its long side."""
_PART = 0.25
"""Pieces of a multi-part symbol are at least this many text heights, and this close."""
_BESIDE = 3.0
"""Largest gap (text heights) between a tall symbol and the text it goes with."""
_ALIGN = 0.8
"""Lines of one column start (or end) within this many text heights of each other."""
_RULE_COVER = 0.5
"""A horizontal rule covers at least this share of the lines it separates."""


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


@dataclass(slots=True)
class _Draft:
    row: int
    text_box: Box | None
    symbol: SymbolMatch | None
    symbol_box: Box | None
    board: np.ndarray
    own: bool = True
    follows: int | None = None
    pitch: float = 0.0
    header: bool = False
    tall: int | None = field(default=None)


@dataclass(frozen=True, slots=True)
class _Tall:
    box: Box
    match: SymbolMatch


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


def _overlap(a: Box, b: Box) -> float:
    """Area of the intersection of two boxes."""
    return max(0.0, min(a[2], b[2]) - max(a[0], b[0])) * max(0.0, min(a[3], b[3]) - max(a[1], b[1]))


def _tall_symbols(mask: np.ndarray, lines: Sequence[Box], h: float, classifier: SymbolClassifier, min_score: float) -> list[_Tall]:
    """Symbols taller than a text line, outside the lines: ink components (or close groups
    of them, for a pictogram drawn in pieces) that the classifier names."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    height, width = mask.shape
    pieces: list[tuple[int, Box]] = []
    for k in range(1, count):
        x, y, w, hh, area = (int(v) for v in stats[k])
        box = (float(x), float(y), float(x + w), float(y + hh))
        if max(w, hh) < _PART * h or max(w, hh) > _TALL_MAX * h or x == 0 or y == 0 or x + w == width or y + hh == height:
            continue
        if sum(_overlap(box, line) for line in lines) > 0.3 * w * hh:
            continue  # text, or a symbol the row analysis sees beside its text
        pieces.append((k, box))
    groups: list[list[tuple[int, Box]]] = []
    for piece in sorted(pieces, key=lambda p: -((p[1][2] - p[1][0]) * (p[1][3] - p[1][1]))):
        grown = (piece[1][0] - _PART * h, piece[1][1] - _PART * h, piece[1][2] + _PART * h, piece[1][3] + _PART * h)
        home = next((g for g in groups if any(_overlap(grown, q[1]) > 0 for q in g)), None)
        if home is None:
            groups.append([piece])
        else:
            home.append(piece)
    out: list[_Tall] = []
    for group in groups:
        x0 = min(p[1][0] for p in group)
        y0 = min(p[1][1] for p in group)
        x1 = max(p[1][2] for p in group)
        y1 = max(p[1][3] for p in group)
        long_side, short_side = max(x1 - x0, y1 - y0), min(x1 - x0, y1 - y0)
        if long_side < _TALL * h or long_side > _TALL_MAX * h or short_side < _TALL_ASPECT * long_side:
            continue
        window = labels[int(y0) : int(y1), int(x0) : int(x1)]
        shape = np.isin(window, [p[0] for p in group])
        among = MULTI_PART_SYMBOLS if len(group) > 1 else None
        match = classifier.classify(shape, among=among)
        if match is not None and match.score >= min_score:
            out.append(_Tall(box=(x0, y0, x1, y1), match=match))
    return out


def _rule_between(mask: np.ndarray | None, upper: Box, lower: Box) -> bool:
    """A horizontal rule (or the edge of a panel) between two lines of one column.

    Args:
        mask: Pixels that differ from the board colour (rules are often fainter than the
            ink: a thin grey line on a white board).
    """
    if mask is None:
        return False
    y0, y1 = int(np.ceil(upper[3])), int(lower[1])
    x0, x1 = int(min(upper[0], lower[0])), int(np.ceil(max(upper[2], lower[2])))
    if y1 <= y0 or x1 <= x0:
        return False
    cover = mask[y0:y1, x0:x1].mean(axis=1)
    return bool(cover.size and cover.max() >= _RULE_COVER)


def _same_column(a: Box, b: Box, h: float) -> bool:
    """Lines aligned on their left edge, their right edge or their centre."""
    return (abs(a[0] - b[0]) <= _ALIGN * h or abs(a[2] - b[2]) <= _ALIGN * h
            or abs(a[0] + a[2] - b[0] - b[2]) <= 2 * _ALIGN * h)


def _beside(d: _Draft, tall: list[_Tall], same_row: list[_Draft], h: float) -> int | None:
    """The tall symbol beside a line (overlapping its height, a short gap away, no other
    text between them), nearest first."""
    assert d.text_box is not None
    tx0, ty0, tx1, ty1 = d.text_box
    best: tuple[float, int] | None = None
    for k, t in enumerate(tall):
        sx0, sy0, sx1, sy1 = t.box
        if min(ty1, sy1) - max(ty0, sy0) < 0.3 * (ty1 - ty0):
            continue
        right = sx0 >= tx1 - 0.2 * h
        gap = sx0 - tx1 if right else tx0 - sx1
        lo, hi = (tx1, sx0) if right else (sx1, tx0)
        if not -0.2 * h <= gap <= _BESIDE * h:
            continue
        if any(lo < (o.text_box[0] + o.text_box[2]) / 2 < hi for o in same_row if o.text_box is not None):
            continue
        if best is None or gap < best[0]:
            best = (gap, k)
    return None if best is None else best[1]


def _slot_free(mask: np.ndarray | None, symbol_box: Box, line: Box) -> bool:
    """Whether a line has no ink of its own where a shared symbol sits beside its group
    (ink there is a symbol of its own that was not recognised: sharing would guess)."""
    if mask is None:
        return True
    x0, x1 = int(symbol_box[0]), int(np.ceil(symbol_box[2]))
    y0, y1 = int(line[1]), int(np.ceil(line[3]))
    if min(y1, symbol_box[3]) - max(y0, symbol_box[1]) > 0:
        return True  # the symbol itself reaches this line
    window = mask[y0:y1, x0:x1]
    return window.size == 0 or float(window.mean()) < 0.06


def _same_symbol(a: _Draft, b: _Draft) -> bool:
    """Two lines show one symbol: the same box, or two halves of one cut by row bands."""
    if a.symbol_box is None or b.symbol_box is None or a.symbol is None or b.symbol is None:
        return False
    ax0, ay0, ax1, ay1 = a.symbol_box
    bx0, by0, bx1, by1 = b.symbol_box
    return min(ax1, bx1) - max(ax0, bx0) > 0 and min(ay1, by1) - max(ay0, by0) > -2.0


def _share(drafts: list[_Draft], tall: list[_Tall], mask: np.ndarray | None, differs: np.ndarray, h: float, pitch: float) -> None:
    """Give lines without a symbol of their own the tall symbol beside them, their group's
    symbol, or their column's, and link each line to the line above it that shows the same
    symbol (so the parser can join a wrapped name).

    A *group* is a run of lines of one column with no rule, colour band or wide gap between
    them; a group with one symbol gives it to all its lines, one with several passes each
    down to the lines below it.
    """
    order = sorted(range(len(drafts)), key=lambda i: (drafts[i].row, (drafts[i].text_box or drafts[i].symbol_box or (0, 0, 0, 0))[0]))
    texts = [i for i in order if drafts[i].text_box is not None]
    for i in texts:
        d = drafts[i]
        if d.symbol is None:
            k = _beside(d, tall, [o for o in drafts if o is not d and o.row == d.row], h)
            if k is not None:
                d.symbol, d.symbol_box, d.own, d.tall = tall[k].match, tall[k].box, False, k
    prev: dict[int, int] = {}
    for i in texts:
        d = drafts[i]
        above = [j for j in texts if drafts[j].row < d.row and _same_column(drafts[j].text_box, d.text_box, h)]
        if not above:
            continue
        j = max(above, key=lambda j: drafts[j].row)
        p = drafts[j]
        gap_lines = (d.text_box[1] - p.text_box[3]) / max(pitch, 1.0)
        band = float(np.linalg.norm(p.board - d.board)) > OTHER_BAND
        if gap_lines < 1.5 and not band and not _rule_between(differs, p.text_box, d.text_box):
            prev[i] = j
    group_of = {i: i for i in texts}
    for i in texts:
        if i in prev:
            group_of[i] = group_of[prev[i]]
    groups: dict[int, list[int]] = {}
    for i in texts:
        groups.setdefault(group_of[i], []).append(i)
    for members in groups.values():
        symbols: list[_Draft] = []
        for i in members:
            if drafts[i].symbol is not None and not any(_same_symbol(drafts[i], o) for o in symbols):
                symbols.append(drafts[i])
        if not symbols and len(members) > 1:
            # A symbol set beside the middle of its list may reach none of the lines alone.
            span = _Draft(row=drafts[members[0]].row, board=drafts[members[0]].board, symbol=None, symbol_box=None,
                          text_box=(min(drafts[i].text_box[0] for i in members), min(drafts[i].text_box[1] for i in members),
                                    max(drafts[i].text_box[2] for i in members), max(drafts[i].text_box[3] for i in members)))
            others = [o for o in drafts if o.text_box is not None and all(o is not drafts[i] for i in members)
                      and min(o.text_box[3], span.text_box[3]) - max(o.text_box[1], span.text_box[1]) > 0]
            k = _beside(span, tall, others, h)
            if k is not None:
                for i in members:
                    d = drafts[i]
                    d.symbol, d.symbol_box, d.own, d.tall = tall[k].match, tall[k].box, False, k
                continue
        if len(symbols) == 1:
            src = symbols[0]
            for i in members:
                d = drafts[i]
                if d.symbol is None and _slot_free(mask, src.symbol_box, d.text_box):
                    d.symbol, d.symbol_box, d.own, d.tall = src.symbol, src.symbol_box, False, src.tall
            continue
        for i in members:
            d = drafts[i]
            if d.symbol is None and i in prev and drafts[prev[i]].symbol is not None:
                p = drafts[prev[i]]
                if _slot_free(mask, p.symbol_box, d.text_box):
                    d.symbol, d.symbol_box, d.own, d.tall = p.symbol, p.symbol_box, False, p.tall
    lone = [o for o in drafts if o.symbol is not None and o.text_box is None and o.symbol_box is not None]
    lone += [_Draft(row=-1, text_box=None, symbol=t.match, symbol_box=t.box, board=np.zeros(3)) for t in tall]
    for i in texts:
        d = drafts[i]
        if d.symbol is not None:
            continue
        tx0, ty0, tx1, _ = d.text_box

        def between(o: _Draft) -> bool:
            """Another line, or a rule, lies between a symbol and the line under it."""
            sy1 = o.symbol_box[3]
            lines = any(m.text_box is not None and m is not d and sy1 <= m.text_box[1] and m.text_box[3] <= ty0
                        and min(m.text_box[2], tx1) - max(m.text_box[0], tx0) > 0 and m.symbol_box != o.symbol_box
                        for m in drafts)
            if lines:
                return True
            under = [m.text_box for m in drafts if m.text_box is not None and m.text_box[1] >= sy1
                     and min(m.text_box[2], tx1) - max(m.text_box[0], tx0) > 0]
            first = min(under, key=lambda b: b[1], default=d.text_box)
            return _rule_between(differs, o.symbol_box, first)

        candidates = [(ty0 - o.symbol_box[3], o) for o in lone
                      if o.symbol_box[3] <= ty0 + 0.3 * h and tx0 - h <= (o.symbol_box[0] + o.symbol_box[2]) / 2 <= tx1 + h
                      and ty0 - o.symbol_box[3] <= 3 * pitch and not between(o)]
        if not candidates:
            continue
        _, o = min(candidates, key=lambda c: c[0])
        # The column's symbol must sit between this line and the line above it, if any.
        j = prev.get(i)
        if j is None or o.symbol_box[1] >= drafts[j].text_box[3]:
            d.symbol, d.symbol_box, d.own = o.symbol, o.symbol_box, False
            for m in groups[group_of[i]]:
                if drafts[m].symbol is None and drafts[m].text_box[1] > ty0:
                    drafts[m].symbol, drafts[m].symbol_box, drafts[m].own = o.symbol, o.symbol_box, False
    column_pitch = _name_step([_pitch(drafts[j], drafts[i], 1.0) for i, j in prev.items()], pitch)
    for i, j in prev.items():
        if _same_symbol(drafts[i], drafts[j]):
            drafts[i].follows, drafts[i].pitch = j, _pitch(drafts[j], drafts[i], column_pitch)


def _distinct(drafts: list[_Draft]) -> list[_Draft]:
    """Drop a text that another entry's text already covers (two detector boxes for one
    line can make two rows of it)."""
    def area(b: Box) -> float:
        return max(1.0, (b[2] - b[0]) * (b[3] - b[1]))

    out: list[_Draft] = []
    for d in drafts:
        if d.text_box is not None:
            twin = next((o for o in out if o.text_box is not None
                         and _overlap(o.text_box, d.text_box) >= 0.6 * min(area(o.text_box), area(d.text_box))), None)
            if twin is not None:
                # Keep the fuller view of the line (a row band may have cut the other).
                if area(d.text_box) > area(twin.text_box):
                    twin.text_box, twin.row, twin.board = d.text_box, d.row, d.board
                if twin.symbol is None and d.symbol is not None:
                    twin.symbol, twin.symbol_box = d.symbol, d.symbol_box
                continue
        out.append(d)
    return out


def _pitch(upper: _Draft, lower: _Draft, pitch: float) -> float:
    assert upper.text_box is not None and lower.text_box is not None
    cu = (upper.text_box[1] + upper.text_box[3]) / 2
    cl = (lower.text_box[1] + lower.text_box[3]) / 2
    return float((cl - cu) / max(pitch, 1.0))


def _name_step(steps: Sequence[float], row_pitch: float) -> float:
    """The usual step between two names of one column, pixels.

    From the steps between linked lines (one column, no rule or band between): when they
    fall in two clusters (the lower at most 1/1.3 of the upper, which holds at least two
    steps), the upper one's median (the lower are the lines of wrapped names); else their
    median; the board's row pitch when no lines are linked. (Lines of one name with a rule
    above and below are not told from a list of two names by their spacing alone.)
    """
    if not steps:
        return row_pitch
    s = np.sort(np.asarray(steps, np.float64))
    if len(s) >= 3:
        ratios = s[1:] / np.maximum(s[:-1], 1e-6)
        k = int(np.argmax(ratios))
        if ratios[k] > 1.3 and len(s) - (k + 1) >= 2:
            return float(np.median(s[k + 1 :]))
    return float(np.median(s))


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
    differs = np.linalg.norm(lab - board, axis=2) > max(12.0, 0.2 * contrast)
    # Only wide boxes are text lines for sure; a narrow one may be a symbol the detector took for a word.
    wide = [b for b in boxes if b[2] - b[0] >= 1.5 * (b[3] - b[1])]
    tall = _tall_symbols(mask, wide, typical_h, classifier, min_symbol_score) if mask is not None else []
    rows: list[Row] = []
    for members in rows_of(boxes):
        row = analyse_row(lab, [boxes[i] for i in members], typical_h, classifier, min_symbol_score, exclude=[t.box for t in tall])
        if row is None:
            cy = float(np.median([(boxes[i][1] + boxes[i][3]) / 2 for i in members]))
            failures.append(f"row at y={cy:.0f}: no contrast between board and ink")
            continue
        rows.append(row)
    drafts: list[_Draft] = []
    for k, row in enumerate(rows):
        for seg in row.segments:
            text_box = symbol_box = None
            if seg.text:
                tx0, ty0, tx1, ty1 = union(seg.text)
                text_box = (float(tx0), float(row.y0 + ty0), float(tx1), float(row.y0 + ty1))
            if seg.symbol is not None:
                sx0, sy0, sx1, sy1 = union(seg.symbol_blobs)
                symbol_box = (float(sx0), float(row.y0 + sy0), float(sx1), float(row.y0 + sy1))
            drafts.append(_Draft(row=k, text_box=text_box, symbol=seg.symbol, symbol_box=symbol_box, board=row.board))
    drafts = _distinct(drafts)
    _share(drafts, tall, mask, differs, typical_h, _typical_pitch(rows) or 1.5 * typical_h)
    _mark_headers(drafts, rows)
    entries = tuple(
        LayoutEntry(row=d.row, text_box=d.text_box, symbol=d.symbol, symbol_box=d.symbol_box, header=d.header,
                    shared=not d.own, follows=d.follows, pitch=d.pitch)
        for d in drafts
    )
    return SignLayout(entries=entries, rows=len(rows), failures=tuple(failures))


def _mark_headers(drafts: list[_Draft], rows: Sequence[Row]) -> None:
    """Lines without a symbol above every line with one, or on a band of another colour."""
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
        d.header = other_band or (top is not None and d.row < top)
