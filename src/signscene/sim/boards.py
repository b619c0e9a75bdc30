"""Standalone sign boards in many design families and layouts, with their truth.

:func:`paint_board` draws a board head-on, as its reader sees it, in one
:class:`~signscene.sim.board_families.BoardFamily` and one :class:`BoardLayoutKind`, and
returns the image with every (location, instruction) it says. :func:`random_board` draws
random content (invented names, arrows, compound arrows, u-turns and structure pictograms,
a header band on about half the boards). Benchmarks and tests use these boards to measure
sign parsing on artwork and layouts the parser has never seen; ``symbol_art`` swaps in
other artwork (e.g. the parser's own, for a "seen" control).

Sizes are in units of the row height ``r = row_px``: a margin of ``0.3 r``, symbols of
``0.8 r`` (``1.25 r`` beside a group of names), glyphs with an em of ``0.58 r``; a name
wider than the layout allows wraps onto a second line (its truth is the whole name, joined
with one space).

Example:
    >>> from signscene.sim.board_families import get_family
    >>> board = paint_board(["Level 2"], [(Instruction.LEFT, ["Clinic 3A"])],
    ...                     family=get_family("hospital_blue"), layout=BoardLayoutKind.ROWS)
    >>> [(c.location, c.instruction.value) for c in board.cues]
    [('Level 2', 'locational'), ('Clinic 3A', 'left')]
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw

from signscene.errors import ConfigError
from signscene.instructions import Instruction, InstructionKind, meaning
from signscene.sim.artwork import draw_sim_symbol
from signscene.sim.board_blocks import (
    BoardEntry,
    PaintContext,
    SymbolArt,
    columns_size,
    paint_columns,
    paint_stack,
    points_right,
    stack_size,
    wrap_name,
)
from signscene.sim.board_families import FAMILIES, BoardFamily, apply_case, family_font
from signscene.sim.envs import Rgb
from signscene.sim.place_names import random_header_name, random_place_name
from signscene.types import Cue

__all__ = ["BoardLayoutKind", "PaintedBoard", "SymbolArt", "paint_board", "points_right",
           "random_board"]

_MARGIN, _EM, _HEADER_LINE, _HEADER_EM = 0.3, 0.58, 1.0, 0.62
_WRAP = {"rows": 9.0, "columns": 4.5, "panels": 6.5}


class BoardLayoutKind(enum.StrEnum):
    """How a board arranges its symbols and names."""

    ROWS = "rows"
    """One symbol per row."""
    GROUPED = "grouped"
    """Several names stacked beside one symbol, groups separated by horizontal rules."""
    HEADER = "header"
    """A header band naming the current place on top, then rows."""
    COLUMNS = "columns"
    """Symbols on top, a column of names under each."""
    PANELS = "panels"
    """Two panels side by side, each with its own rows and symbols."""
    LONG = "long"
    """10 to 20 rows."""


@dataclass(frozen=True, slots=True, kw_only=True)
class PaintedBoard:
    """A painted board and what it says.

    Attributes:
        image: (H, W, 3) uint8 RGB, frontal, as the reader sees it.
        cues: Every (location, instruction) on the board, header lines first (as
            ``Instruction.LOCATIONAL``), then names top to bottom (left panel or column
            first); locations as drawn (in the family's letter case, wrapped lines joined).
        family: The family's name.
        layout: The layout.
    """

    image: np.ndarray
    cues: tuple[Cue, ...]
    family: str
    layout: BoardLayoutKind


def _mix(a: Rgb, b: Rgb, t: float) -> Rgb:
    r, g, bl = (int(round(x * (1 - t) + y * t)) for x, y in zip(a, b, strict=True))
    return (r, g, bl)


def paint_board(
    header: Sequence[str],
    groups: Sequence[tuple[Instruction, Sequence[str]]],
    *,
    family: BoardFamily,
    layout: BoardLayoutKind,
    row_px: int = 48,
    symbol_art: SymbolArt | None = None,
) -> PaintedBoard:
    """Paint a board.

    Args:
        header: Lines naming the current place, drawn on a header band on top (may be empty,
            except for ``HEADER`` boards); each is a ``LOCATIONAL`` cue.
        groups: (instruction, names) to draw, top to bottom. ``GROUPED`` and ``COLUMNS``
            draw one symbol per group; the other layouts one row (and symbol) per name.
        family: The design.
        layout: The arrangement.
        row_px: Row height ``r`` in pixels (16..512); everything scales with it.
        symbol_art: Artwork to draw symbols with; ``None``: the family's held-out style
            (:func:`signscene.sim.artwork.draw_sim_symbol`).

    Returns:
        The board and its truth. Names are set in the family's letter case; the truth holds
        them as drawn.

    Raises:
        ConfigError: No groups, an empty name, a ``HEADER`` board without a header, or
            ``row_px`` out of range.
    """
    if isinstance(row_px, bool) or not isinstance(row_px, int) or not 16 <= row_px <= 512:
        raise ConfigError(f"row_px must be an integer in 16..512, got {row_px!r}")
    if not groups or any(not names for _, names in groups):
        raise ConfigError("a board needs at least one group, each with at least one name")
    layout = BoardLayoutKind(layout)
    if layout is BoardLayoutKind.HEADER and not header:
        raise ConfigError("a HEADER board needs at least one header line")

    def clean(text: str) -> str:
        out = apply_case(" ".join(str(text).split()), family.letter_case)
        if not out:
            raise ConfigError(f"place names must not be empty, got {text!r}")
        return out

    if symbol_art is None:
        def symbol_art(instr: Instruction, size: int, rgb: Rgb) -> np.ndarray:
            return draw_sim_symbol(instr, size, style=family.symbol_style, color=rgb,
                                   pictogram=family.pictogram_style)

    r = float(row_px)
    ctx = PaintContext(family=family, r=r, font=family_font(family, round(_EM * r)),
               header_font=family_font(family, round(_HEADER_EM * r)), art=symbol_art)
    limit = _WRAP.get(layout.value, _WRAP["rows"]) * r
    heads = [clean(h) for h in header]
    entries = [BoardEntry(instruction=Instruction(i),
                      names=tuple(wrap_name(clean(n), ctx.font, limit) for n in names))
               for i, names in groups]
    if layout not in (BoardLayoutKind.GROUPED, BoardLayoutKind.COLUMNS):
        entries = [BoardEntry(instruction=e.instruction, names=(n,)) for e in entries for n in e.names]
    cues = [Cue(location=h, instruction=Instruction.LOCATIONAL) for h in heads]
    cues += [Cue(location=" ".join(n), instruction=e.instruction) for e in entries for n in e.names]

    margin = _MARGIN * r
    if layout is BoardLayoutKind.COLUMNS:
        widths, body_h = columns_size(entries, ctx)
        body_w = sum(widths) + 0.8 * r * (len(widths) - 1)
    elif layout is BoardLayoutKind.PANELS:
        split = math.ceil(len(entries) / 2)
        halves = [entries[:split], entries[split:]] if len(entries) > 1 else [entries]
        sizes = [stack_size(h, ctx) for h in halves]
        body_w = sum(w for w, _ in sizes) + 1.2 * r * (len(sizes) - 1)
        body_h = max(h for _, h in sizes)
    else:
        body_w, body_h = stack_size(entries, ctx)
    head_w = max((float(ctx.header_font.getlength(h)) for h in heads), default=0.0)
    band_h = (_HEADER_LINE * len(heads) + 2 * _MARGIN) * r if heads else 0.0
    w_px = math.ceil(2 * margin + max(body_w, head_w))
    h_px = math.ceil(band_h + 2 * margin + body_h)
    image = Image.new("RGB", (w_px, h_px), family.board_rgb)
    draw = ImageDraw.Draw(image)
    if heads:
        draw.rectangle((0, 0, w_px, band_h), fill=family.header_rgb)
        for k, h in enumerate(heads):
            y = margin + (k + 0.5) * _HEADER_LINE * r
            draw.text((margin, y), h, font=ctx.header_font, fill=family.header_ink_rgb,
                      anchor="lm")
    top = band_h + margin
    if layout is BoardLayoutKind.COLUMNS:
        paint_columns(image, entries, margin, top, ctx)
    elif layout is BoardLayoutKind.PANELS:
        x = margin
        for k, (half, (w, _)) in enumerate(zip(halves, sizes, strict=True)):
            paint_stack(image, half, x, top, w, ctx, grouped=False)
            x += w
            if k < len(halves) - 1:
                draw.line((x + 0.6 * r, top, x + 0.6 * r, top + body_h),
                          fill=_mix(family.board_rgb, family.ink_rgb, 0.5),
                          width=max(2, round(0.06 * r)))
                x += 1.2 * r
    else:
        paint_stack(image, entries, margin, top, body_w, ctx,
                     grouped=layout is BoardLayoutKind.GROUPED)
    return PaintedBoard(image=np.asarray(image, dtype=np.uint8).copy(), cues=tuple(cues),
                        family=family.name, layout=layout)


_ARROWS = (Instruction.FORWARD, Instruction.BACKWARDS, Instruction.LEFT, Instruction.RIGHT,
           Instruction.FORWARD_LEFT, Instruction.FORWARD_RIGHT, Instruction.BACKWARDS_LEFT,
           Instruction.BACKWARDS_RIGHT)
_COMPOUNDS = (Instruction.FORWARD_THEN_LEFT, Instruction.FORWARD_THEN_RIGHT,
              Instruction.LEFT_THEN_FORWARD, Instruction.RIGHT_THEN_FORWARD)
_STRUCTURES = (Instruction.STAIRS, Instruction.UP_STAIRS, Instruction.DOWN_STAIRS,
               Instruction.ESCALATOR, Instruction.UP_ESCALATOR, Instruction.DOWN_ESCALATOR,
               Instruction.TRAVELATOR, Instruction.LIFT)
_POOL = _ARROWS * 3 + _COMPOUNDS + (Instruction.U_TURN,) + _STRUCTURES
_COUNTS = {  # (groups min, max), (names per group min, max)
    BoardLayoutKind.ROWS: ((2, 6), (1, 1)),
    BoardLayoutKind.GROUPED: ((2, 4), (1, 4)),
    BoardLayoutKind.HEADER: ((2, 5), (1, 1)),
    BoardLayoutKind.COLUMNS: ((2, 4), (1, 3)),
    BoardLayoutKind.PANELS: ((3, 8), (1, 1)),
    BoardLayoutKind.LONG: ((10, 20), (1, 1)),
}


def random_board(
    rng: np.random.Generator,
    *,
    family: BoardFamily | None = None,
    layout: BoardLayoutKind | None = None,
    symbol_art: SymbolArt | None = None,
    row_px: int = 48,
) -> PaintedBoard:
    """A board with random content; distinct names, a header on about half the boards.

    Args:
        rng: The only source of randomness; the same state gives the same board.
        family: The design; ``None`` draws one of :data:`FAMILIES`.
        layout: The arrangement; ``None`` draws one.
        symbol_art: As for :func:`paint_board`.
        row_px: As for :func:`paint_board`.
    """
    if family is None:
        family = FAMILIES[int(rng.integers(len(FAMILIES)))]
    if layout is None:
        layout = list(BoardLayoutKind)[int(rng.integers(len(BoardLayoutKind)))]
    (g_lo, g_hi), (n_lo, n_hi) = _COUNTS[BoardLayoutKind(layout)]
    n_groups = int(rng.integers(g_lo, g_hi + 1))
    distinct = layout in (BoardLayoutKind.GROUPED, BoardLayoutKind.COLUMNS)
    seen: set[str] = set()

    def fresh(make: Callable[[], str]) -> str:
        for _ in range(100):
            name = make()
            key = apply_case(name, family.letter_case)
            if key not in seen:
                seen.add(key)
                return name
        raise ConfigError("could not draw enough distinct place names")

    header: list[str] = []
    if layout is BoardLayoutKind.HEADER or rng.random() < 0.5:
        header = [fresh(lambda: random_header_name(rng))
                  for _ in range(1 + int(rng.random() < 0.3))]
    groups: list[tuple[Instruction, list[str]]] = []
    used: set[Instruction] = set()
    while len(groups) < n_groups:
        instr = _POOL[int(rng.integers(len(_POOL)))]
        if distinct and instr in used:
            continue
        used.add(instr)
        structure = meaning(instr).kind is InstructionKind.STRUCTURE
        count = int(rng.integers(n_lo, n_hi + 1))
        groups.append((instr, [fresh(lambda s=structure: random_place_name(rng, structure=s))
                               for _ in range(count)]))
    return paint_board(header, groups, family=family, layout=layout, row_px=row_px,
                       symbol_art=symbol_art)
