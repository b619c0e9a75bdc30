"""Which symbol a line without one of its own belongs to, on a board's layout.

The board-level half of :func:`signscene.signs.layout.analyse_layout`: a tall symbol beside
a line or beside the middle of a list of names; the one symbol of a group of lines (one
column, no rule, colour band or wide gap between them); the symbol over a column of names.
Each line is linked to the line above it that shows the same symbol, with their spacing, so
the parser can join a wrapped name.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from signscene.signs.classify import SymbolMatch
from signscene.signs.rows import OTHER_BAND, Box

__all__ = ["Draft", "RuleFinder", "Tall", "distinct", "line_pitch", "longest_run", "name_step", "overlap", "rule_between", "share_symbols"]

_BESIDE = 3.0
"""Largest gap (text heights) between a tall symbol and the text it goes with."""
_ALIGN = 0.8
"""Lines of one column start (or end) within this many text heights of each other."""
_RULE_COVER = 0.5
"""A horizontal rule covers at least this share of the lines it separates."""
_CLUSTERS = 1.2
"""Two clusters of line steps: wrapped lines and names (measured steps jitter by 5 %)."""
_TOUCH = 1.1
"""Lines whose step is at most this many text heights touch: set as one paragraph."""


@dataclass(slots=True)
class Draft:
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
class Tall:
    """A symbol found on the whole board: its box, and the classifier's name for it (None
    only for ink of a symbol's size and shape that it could not name)."""

    box: Box
    match: SymbolMatch | None


def overlap(a: Box, b: Box) -> float:
    """Area of the intersection of two boxes."""
    return max(0.0, min(a[2], b[2]) - max(a[0], b[0])) * max(0.0, min(a[3], b[3]) - max(a[1], b[1]))


@dataclass(frozen=True, slots=True)
class RuleFinder:
    """Finds horizontal rules (or a panel's edge) between two lines of one column.

    A rule is one unbroken run of pixels across at least half the lines' width whose colour
    differs from the gap's own board colour (its median) by ``threshold`` (Lab): the gap's
    own colour, not the board's, so uneven light across a photo is no rule; unbroken, so
    neither noise nor the feet of bold capitals (half of a row inked, with gaps between the
    letters) is one. Rules are often faint (a thin grey line, blurred): the threshold is low,
    and the distance is averaged over three pixels along the row.

    Attributes:
        lab: (H, W, 3) float32 the image in Lab.
        threshold: Lowest colour difference of a rule's pixels, Lab units.
    """

    lab: np.ndarray
    threshold: float

    def between(self, upper: Box, lower: Box) -> bool:
        """Whether a rule separates the line (or symbol) box ``upper`` from ``lower``."""
        y0, y1 = int(np.ceil(upper[3])), int(lower[1])
        x0, x1 = int(max(0, min(upper[0], lower[0]))), int(np.ceil(max(upper[2], lower[2])))
        window = self.lab[y0:y1, x0:x1]
        if window.shape[0] < 1 or window.shape[1] < 3:
            return False
        ref = np.median(window.reshape(-1, 3), axis=0)
        distance = cv2.blur(np.linalg.norm(window - ref, axis=2), (3, 1))
        return longest_run(distance > self.threshold) >= _RULE_COVER * window.shape[1]


def rule_between(rules: RuleFinder | None, upper: Box, lower: Box) -> bool:
    """A horizontal rule (or the edge of a panel) between two lines of one column; False
    without a finder (a board with no contrast)."""
    return rules is not None and rules.between(upper, lower)


def longest_run(rows: np.ndarray) -> int:
    """The longest run of True along any row of a 2D bool array."""
    padded = np.zeros((rows.shape[0], rows.shape[1] + 2), np.int8)
    padded[:, 1:-1] = rows
    edges = np.diff(padded, axis=1)
    starts, ends = np.nonzero(edges == 1), np.nonzero(edges == -1)
    if not len(starts[0]):
        return 0
    # Runs come in order along each row: the k-th start pairs with the k-th end.
    return int((ends[1] - starts[1]).max())


def same_column(a: Box, b: Box, h: float) -> bool:
    """Lines aligned on their left edge, their right edge or their centre."""
    return (abs(a[0] - b[0]) <= _ALIGN * h or abs(a[2] - b[2]) <= _ALIGN * h
            or abs(a[0] + a[2] - b[0] - b[2]) <= 2 * _ALIGN * h)


def beside(
    d: Draft, tall: list[Tall], same_row: list[Draft], h: float, *, max_gap: float = _BESIDE, centred: bool = False
) -> int | None:
    """The tall symbol beside a line (overlapping its height, at most ``max_gap`` text
    heights away, no other text between them), nearest first.

    ``centred``: ``d`` is a list of lines, and the symbol's centre must lie within its
    height (a symbol beside a list of four names covers only a part of it).
    """
    assert d.text_box is not None
    tx0, ty0, tx1, ty1 = d.text_box
    best: tuple[float, int] | None = None
    for k, t in enumerate(tall):
        sx0, sy0, sx1, sy1 = t.box
        if centred:
            if not ty0 <= (sy0 + sy1) / 2 <= ty1:
                continue
        elif min(ty1, sy1) - max(ty0, sy0) < 0.3 * (ty1 - ty0):
            continue
        right = sx0 >= tx1 - 0.2 * h
        gap = sx0 - tx1 if right else tx0 - sx1
        lo, hi = (tx1, sx0) if right else (sx1, tx0)
        if not -0.2 * h <= gap <= max_gap * h:
            continue
        if any(lo < (o.text_box[0] + o.text_box[2]) / 2 < hi for o in same_row if o.text_box is not None):
            continue
        if best is None or gap < best[0]:
            best = (gap, k)
    return None if best is None else best[1]


def _runs_without_symbol(members: Sequence[int], drafts: Sequence[Draft]) -> list[list[int]]:
    """Runs of two or more consecutive lines of a group (top to bottom) without a symbol."""
    runs: list[list[int]] = [[]]
    for i in members:
        if drafts[i].symbol is None:
            runs[-1].append(i)
        elif runs[-1]:
            runs.append([])
    return [r for r in runs if len(r) > 1]


def _share_beside_list(run: Sequence[int], drafts: Sequence[Draft], tall: list[Tall], h: float) -> None:
    """Give a list of lines without symbols the tall symbol set beside its middle.

    Such a symbol may reach none of the lines alone (an arrow centred between the second and
    third of four names), and the list may be only a part of its group (a second arrow lower
    down, beside the group's other names, with no rule between the two lists).
    """
    span = Draft(row=drafts[run[0]].row, board=drafts[run[0]].board, symbol=None, symbol_box=None,
                 text_box=(min(drafts[i].text_box[0] for i in run), min(drafts[i].text_box[1] for i in run),
                           max(drafts[i].text_box[2] for i in run), max(drafts[i].text_box[3] for i in run)))
    others = [o for o in drafts if o.text_box is not None and all(o is not drafts[i] for i in run)
              and min(o.text_box[3], span.text_box[3]) - max(o.text_box[1], span.text_box[1]) > 0]
    # A list's symbol may stand at the far edge of its panel (a column of symbols at the
    # right): any distance, with no other text between them, as long as it sits level with
    # the middle of the list.
    k = beside(span, tall, others, h, max_gap=np.inf, centred=True)
    if k is not None and not _level_with_middle(tall[k].box, span.text_box):
        k = beside(span, tall, others, h, centred=True)
    if k is None:
        return
    for i in run:
        d = drafts[i]
        d.symbol, d.symbol_box, d.own, d.tall = tall[k].match, tall[k].box, False, k


def _level_with_middle(symbol: Box, span: Box) -> bool:
    """A symbol whose centre lies in the middle half of a list's height."""
    cy, quarter = (symbol[1] + symbol[3]) / 2, (span[3] - span[1]) / 4
    return span[1] + quarter <= cy <= span[3] - quarter


def slot_free(mask: np.ndarray | None, symbol_box: Box, line: Box) -> bool:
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


def same_symbol(a: Draft, b: Draft) -> bool:
    """Two lines show one symbol: the same box, or two halves of one cut by row bands."""
    if a.symbol_box is None or b.symbol_box is None or a.symbol is None or b.symbol is None:
        return False
    ax0, ay0, ax1, ay1 = a.symbol_box
    bx0, by0, bx1, by1 = b.symbol_box
    return min(ax1, bx1) - max(ax0, bx0) > 0 and min(ay1, by1) - max(ay0, by0) > -2.0


def share_symbols(drafts: list[Draft], tall: list[Tall], mask: np.ndarray | None, rules: RuleFinder | None, h: float, pitch: float) -> None:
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
            k = beside(d, tall, [o for o in drafts if o is not d and o.row == d.row], h)
            if k is not None:
                d.symbol, d.symbol_box, d.own, d.tall = tall[k].match, tall[k].box, False, k
    prev: dict[int, int] = {}
    ruled: list[float] = []
    """Steps between lines of one column with a rule between them (two names for sure)."""
    for i in texts:
        d = drafts[i]
        above = [j for j in texts if drafts[j].row < d.row and same_column(drafts[j].text_box, d.text_box, h)]
        if not above:
            continue
        j = max(above, key=lambda j: drafts[j].row)
        p = drafts[j]
        gap_lines = (d.text_box[1] - p.text_box[3]) / max(pitch, 1.0)
        band = float(np.linalg.norm(p.board - d.board)) > OTHER_BAND
        if gap_lines < 1.5 and not band:
            if rule_between(rules, p.text_box, d.text_box):
                ruled.append(line_pitch(p, d, 1.0))
            else:
                prev[i] = j
    group_of = {i: i for i in texts}
    for i in texts:
        if i in prev:
            group_of[i] = group_of[prev[i]]
    groups: dict[int, list[int]] = {}
    for i in texts:
        groups.setdefault(group_of[i], []).append(i)
    for members in groups.values():
        for run in _runs_without_symbol(members, drafts):
            _share_beside_list(run, drafts, tall, h)
        symbols: list[Draft] = []
        for i in members:
            if drafts[i].symbol is not None and not any(same_symbol(drafts[i], o) for o in symbols):
                symbols.append(drafts[i])
        if len(symbols) == 1:
            src = symbols[0]
            for i in members:
                d = drafts[i]
                if d.symbol is None and slot_free(mask, src.symbol_box, d.text_box):
                    d.symbol, d.symbol_box, d.own, d.tall = src.symbol, src.symbol_box, False, src.tall
            continue
        for i in members:
            d = drafts[i]
            if d.symbol is None and i in prev and drafts[prev[i]].symbol is not None:
                p = drafts[prev[i]]
                if slot_free(mask, p.symbol_box, d.text_box):
                    d.symbol, d.symbol_box, d.own, d.tall = p.symbol, p.symbol_box, False, p.tall
    lone = [o for o in drafts if o.symbol is not None and o.text_box is None and o.symbol_box is not None]
    lone += [Draft(row=-1, text_box=None, symbol=t.match, symbol_box=t.box, board=np.zeros(3)) for t in tall]
    for i in texts:
        d = drafts[i]
        if d.symbol is not None:
            continue
        tx0, ty0, tx1, _ = d.text_box

        def between(o: Draft) -> bool:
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
            return rule_between(rules, o.symbol_box, first)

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
    column_pitch = name_step([line_pitch(drafts[j], drafts[i], 1.0) for i, j in prev.items()], pitch, ruled=ruled, text_h=h)
    for i, j in prev.items():
        if same_symbol(drafts[i], drafts[j]):
            drafts[i].follows, drafts[i].pitch = j, line_pitch(drafts[j], drafts[i], column_pitch)


def distinct(drafts: list[Draft]) -> list[Draft]:
    """Drop a text that another entry's text already covers (two detector boxes for one
    line can make two rows of it)."""
    def area(b: Box) -> float:
        return max(1.0, (b[2] - b[0]) * (b[3] - b[1]))

    out: list[Draft] = []
    for d in drafts:
        if d.text_box is not None:
            twin = next((o for o in out if o.text_box is not None
                         and overlap(o.text_box, d.text_box) >= 0.6 * min(area(o.text_box), area(d.text_box))), None)
            if twin is not None:
                # Keep the fuller view of the line (a row band may have cut the other).
                if area(d.text_box) > area(twin.text_box):
                    twin.text_box, twin.row, twin.board = d.text_box, d.row, d.board
                if twin.symbol is None and d.symbol is not None:
                    twin.symbol, twin.symbol_box = d.symbol, d.symbol_box
                continue
        out.append(d)
    return out


def line_pitch(upper: Draft, lower: Draft, pitch: float) -> float:
    assert upper.text_box is not None and lower.text_box is not None
    cu = (upper.text_box[1] + upper.text_box[3]) / 2
    cl = (lower.text_box[1] + lower.text_box[3]) / 2
    return float((cl - cu) / max(pitch, 1.0))


def name_step(steps: Sequence[float], row_pitch: float, *, ruled: Sequence[float] = (), text_h: float = 0.0) -> float:
    """The usual step between two names of one column, pixels.

    From the steps between linked lines (one column, no rule or band between): when they
    fall in two clusters (the upper's mean at least 1.2 times the lower's, a gap of 10 %
    between them, and at least two steps in the upper or a gap of 30 %), the upper one's
    median (the lower are the lines of wrapped names). Otherwise the
    linked lines alone cannot tell a list of names from the lines of wrapped names (a board
    of ruled rows has only the wrapped ones), and the steps across rules (``ruled``: lines
    of two rows for sure) say what a step between names looks like: their median, when the
    linked lines are set tighter than a line of text is tall (``text_h``: their boxes touch
    or overlap, as lines of one paragraph do and lines of a list rarely do). The board's row
    pitch when no lines are linked.

    Example:
        >>> name_step([30.0], 48.0, ruled=[48.0, 49.0, 47.0], text_h=34.0)  # one wrapped name
        48.0
        >>> name_step([48.0], 70.0, ruled=[70.0, 71.0], text_h=34.0)  # two names in a group
        48.0
    """
    if not steps:
        return row_pitch
    s = np.sort(np.asarray(steps, np.float64))
    if len(s) >= 2:
        # Splits into a lower and an upper cluster, the one that best separates them first
        # (Otsu); the first whose clusters stand apart.
        for k in sorted(range(1, len(s)), key=lambda k: -k * (len(s) - k) * (s[k:].mean() - s[:k].mean()) ** 2):
            lo, hi = s[:k], s[k:]
            apart = hi.mean() >= _CLUSTERS * lo.mean() and hi[0] >= 1.1 * lo[-1]
            if apart and (len(hi) >= 2 or hi[0] >= 1.3 * lo[-1]):
                return float(np.median(hi))
    median = float(np.median(s))
    if ruled and text_h > 0.0 and median <= _TOUCH * text_h:
        return max(median, float(np.median(np.asarray(ruled, np.float64))))
    return median
