"""Symbols too faint for the row's ink threshold: thin outlines and strokes softened by blur.

A row band is binarised halfway between its board and ink colours
(:func:`~signscene.signs.rows.row_mask`). Letters survive that, but a thin stroke (an
outlined arrow, a line arrow's open chevron) loses contrast under motion blur and defocus
first, and comes apart into fragments the classifier cannot name: the row's text is then
read without its symbol, and the fragments are read as letters.

:func:`rescue_faint_symbols` looks again, only where a row has text without a symbol,
with the band binarised nearer the board colour (:data:`FAINT_LEVEL` of the contrast).
A symbol found there is taken only when the classifier is sure of it
(:data:`FAINT_SCORE`), it lies at the end of a text segment or on its own, and it does
not reach into the letters: the high-threshold blobs it covers are its own fragments and
leave the text.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from signscene.instructions import Instruction
from signscene.signs.classify import SymbolClassifier, SymbolMatch
from signscene.signs.rows import Blob, Segment, best_symbol, find_blobs, is_speck, is_text, split_segments, union
from signscene.signs.sharing import overlap

__all__ = ["FAINT_LEVEL", "FAINT_SCORE", "rescue_faint_symbols"]

FAINT_LEVEL = 0.3
"""The faint mask's threshold, as a share of the board-to-ink contrast (the row's own is
0.5). A second look at 0.2 (where a blurred outline fills in) read no more cues on 120 dev
photos and cost time."""
FAINT_SCORE = 0.7
"""Lowest classifier probability for a symbol found only in the faint mask."""
_COVERED = 0.6
"""A high-threshold blob with this share of its area inside a faint symbol's box is one of its fragments."""


def _covered(blob: Blob, box: tuple[int, int, int, int]) -> bool:
    inside = overlap((blob.x0, blob.y0, blob.x1, blob.y1), box)
    return inside >= _COVERED * max(1, (blob.x1 - blob.x0) * (blob.y1 - blob.y0))


def rescue_faint_symbols(
    band: np.ndarray,
    board: np.ndarray,
    ink: np.ndarray,
    segments: Sequence[Segment],
    h: float,
    classifier: SymbolClassifier,
    *,
    keep: Callable[[Blob], bool] | None = None,
) -> list[Segment]:
    """The row's segments with the symbols only a fainter threshold shows added.

    Args:
        band: (h, W, 3) the row band, Lab float32.
        board: The band's board colour, Lab.
        ink: The band's ink colour, Lab.
        segments: The row's segments from the normal threshold, left to right.
        h: The row's text height, pixels.
        classifier: The symbol classifier.
        keep: A predicate on band blobs (False: the blob belongs to something else, such as a
            symbol taller than the row); None keeps every blob.

    Returns:
        The segments; one whose text had no symbol gets the faint symbol at its end (the
        fragments leave its text), and a faint symbol apart from any text becomes a
        symbol-only segment (paired with its text later). Unchanged when every text
        segment has a symbol or nothing faint is found.
    """
    if not any(seg.text and seg.symbol is None for seg in segments):
        return list(segments)
    axis = ink - board
    contrast = float(np.linalg.norm(axis))
    if contrast <= 0.0:
        return list(segments)
    out = list(segments)
    taken = [union(seg.symbol_blobs) for seg in segments if seg.symbol is not None and seg.symbol_blobs]
    faint = ((band - board) @ (axis / contrast)) > FAINT_LEVEL * contrast
    blobs, labels, _ = find_blobs(faint, h)
    if keep is not None:
        blobs = [b for b in blobs if keep(b)]
    for seg in split_segments(blobs, h):
        match, group, _ = best_symbol(seg, labels, h, classifier, FAINT_SCORE)
        if match is None or match.instruction is Instruction.LOCATIONAL or not group:
            continue
        placed = _place(out, match, group, taken, h)
        if placed is not None:
            out = placed
            taken.append(union(group))
    out.sort(key=lambda s: union([*s.text, *s.symbol_blobs])[0])
    return out


def _place(
    segments: list[Segment], match: SymbolMatch, group: list[Blob], taken: list[tuple[int, int, int, int]], h: float
) -> list[Segment] | None:
    """The segments with a faint symbol given to the text it ends (or on its own), or None
    when the row already has a symbol there or the symbol reaches into letters."""
    box = union(group)
    if any(min(box[2], t[2]) > max(box[0], t[0]) for t in taken):
        return None  # a symbol the row already has
    home = None
    for k, s in enumerate(segments):
        if not s.text:
            continue
        fragments = [b for b in s.text if _covered(b, box)] if s.symbol is None else []
        rest = [b for b in s.text if not _covered(b, box)] if s.symbol is None else s.text
        if any(min(box[2], b.x1) > max(box[0], b.x0) for b in rest):
            return None  # it reaches into the letters: a glyph, not a symbol
        if fragments:
            home = (k, rest)
    out = list(segments)
    if home is None:
        out.append(Segment(text=[], symbol=match, symbol_blobs=list(group)))
        return out
    k, rest = home
    # A row's symbol stands at one end of its text: ink beyond it (the edge of something
    # behind the board, a neighbour's remnant) is not the name's.
    before = [b for b in rest if b.x1 <= box[0]]
    after = [b for b in rest if b.x0 >= box[2]]
    if before and after:
        rest = max((before, after), key=lambda side: sum(b.x1 - b.x0 for b in side))
    if not is_text(rest, h) or all(is_speck(b, h) for b in rest):
        return None
    out[k] = Segment(text=rest, symbol=match, symbol_blobs=list(group))
    return out
