"""The blocks a sign board is painted from: entries (a symbol beside its names), stacks and columns.

:func:`~signscene.sim.boards.paint_board` lays these out. Sizes are in units of the row height
``r`` (see :mod:`signscene.sim.boards`): symbols of ``0.8 r`` (``1.25 r`` beside a group of
names), a gap of ``0.25 r`` between a symbol and its text, wrapped name lines ``0.7 r`` apart.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from signscene.instructions import Instruction, InstructionKind, meaning
from signscene.sim.board_families import BoardFamily
from signscene.sim.envs import Rgb, SymbolLayout

__all__ = [
    "BoardEntry", "PaintContext", "SymbolArt", "columns_size", "draw_lines", "entry_size", "name_height", "paint_columns",
    "paint_stack", "paste_symbol", "points_right", "stack_size", "symbol_px", "text_width", "wrap_name",
]

SymbolArt = Callable[[Instruction, int, Rgb], np.ndarray]
"""``(instruction, size_px, rgb) -> (size_px, size_px, 4) uint8 RGBA`` symbol artwork."""

_SYMBOL, _GROUP_SYMBOL, _GAP, _PITCH = 0.8, 1.25, 0.25, 0.7


@dataclass(frozen=True, slots=True, kw_only=True)
class BoardEntry:
    """One symbol and the names drawn beside (or under) it."""

    instruction: Instruction
    names: tuple[tuple[str, ...], ...]
    """Each name as its drawn lines."""


@dataclass(frozen=True, slots=True, kw_only=True)
class PaintContext:
    """What every block of one board is painted with: its family, row height ``r`` (pixels), fonts and artwork."""

    family: BoardFamily
    r: float
    font: ImageFont.FreeTypeFont
    header_font: ImageFont.FreeTypeFont
    art: SymbolArt


def points_right(instr: Instruction) -> bool:
    """Whether a symbol sends the reader rightwards (it goes right of the text "by direction")."""
    m = meaning(instr)
    if m.kind is InstructionKind.ARROW and m.bearing_rad is not None:
        return -2.9 < m.bearing_rad < -0.3
    if m.kind is InstructionKind.COMPOUND and m.first_leg_rad is not None:
        return m.first_leg_rad < -0.3 or (m.second_leg_rad or 0.0) < -0.3
    return False


def wrap_name(text: str, font: ImageFont.FreeTypeFont, limit_px: float) -> tuple[str, ...]:
    """One line, or two split at the space that makes the longer line shortest."""
    words = text.split(" ")
    if font.getlength(text) <= limit_px or len(words) < 2:
        return (text,)
    splits = [(" ".join(words[:k]), " ".join(words[k:])) for k in range(1, len(words))]
    return min(splits, key=lambda s: max(font.getlength(s[0]), font.getlength(s[1])))


def text_width(lines: Sequence[str], font: ImageFont.FreeTypeFont) -> float:
    return max(float(font.getlength(line)) for line in lines)


def name_height(lines: Sequence[str], r: float) -> float:
    return r * (1.0 + _PITCH * (len(lines) - 1))


def symbol_px(entry: BoardEntry, r: float) -> int:
    return max(8, round((_GROUP_SYMBOL if len(entry.names) > 1 else _SYMBOL) * r))


def entry_size(entry: BoardEntry, ctx: PaintContext) -> tuple[float, float]:
    text = max(text_width(n, ctx.font) for n in entry.names)
    height = max(sum(name_height(n, ctx.r) for n in entry.names), symbol_px(entry, ctx.r) + 0.2 * ctx.r)
    return symbol_px(entry, ctx.r) + _GAP * ctx.r + text, height


def paste_symbol(image: Image.Image, instr: Instruction, x: float, y: float, size: int,
                  ctx: PaintContext) -> None:
    """Draw a symbol with its top-left corner at (x, y)."""
    fam = ctx.family
    if fam.symbol_panel:
        ImageDraw.Draw(image).rounded_rectangle((x, y, x + size - 1, y + size - 1),
                                                radius=0.16 * size, fill=fam.ink_rgb)
        inner = max(8, round(0.8 * size))
        art = ctx.art(instr, inner, fam.board_rgb)
        x, y = x + (size - inner) / 2, y + (size - inner) / 2
    else:
        art = ctx.art(instr, size, fam.ink_rgb)
    sym = Image.fromarray(np.ascontiguousarray(art, dtype=np.uint8), "RGBA")
    image.paste(sym, (round(x), round(y)), sym)


def draw_lines(draw: ImageDraw.ImageDraw, lines: Sequence[str], x: float, y_centre: float,
                anchor: str, ctx: PaintContext) -> None:
    for k, line in enumerate(lines):
        y = y_centre + (k - (len(lines) - 1) / 2) * _PITCH * ctx.r
        draw.text((x, y), line, font=ctx.font, fill=ctx.family.ink_rgb, anchor=anchor)


def paint_stack(image: Image.Image, entries: Sequence[BoardEntry], x0: float, y0: float,
                 width: float, ctx: PaintContext, *, grouped: bool) -> None:
    """Entries top to bottom in the strip [x0, x0 + width], from y0."""
    draw = ImageDraw.Draw(image)
    r, fam = ctx.r, ctx.family
    y = y0
    for k, entry in enumerate(entries):
        _, height = entry_size(entry, ctx)
        size = symbol_px(entry, r)
        right = fam.symbol_side is SymbolLayout.RIGHT or (
            fam.symbol_side is SymbolLayout.BY_DIRECTION and points_right(entry.instruction))
        sym_x = x0 + width - size if right else x0
        paste_symbol(image, entry.instruction, sym_x, y + (height - size) / 2, size, ctx)
        if right and fam.symbol_side is SymbolLayout.BY_DIRECTION:
            anchor, text_x = "rm", sym_x - _GAP * r
        else:
            anchor, text_x = "lm", x0 if right else x0 + size + _GAP * r
        names_h = sum(name_height(n, r) for n in entry.names)
        ny = y + (height - names_h) / 2
        for lines in entry.names:
            h = name_height(lines, r)
            draw_lines(draw, lines, text_x, ny + h / 2, anchor, ctx)
            ny += h
        y += height
        if k < len(entries) - 1 and (grouped or fam.rules):
            draw.line((x0, y, x0 + width, y), fill=fam.rule_rgb, width=max(1, round(0.04 * r)))


def stack_size(entries: Sequence[BoardEntry], ctx: PaintContext) -> tuple[float, float]:
    sizes = [entry_size(e, ctx) for e in entries]
    return max(w for w, _ in sizes), sum(h for _, h in sizes)


def columns_size(entries: Sequence[BoardEntry], ctx: PaintContext) -> tuple[list[float], float]:
    r = ctx.r
    widths = [max(_GROUP_SYMBOL * r, max(text_width(n, ctx.font) for n in e.names)) for e in entries]
    height = _GROUP_SYMBOL * r + 0.25 * r + max(
        sum(name_height(n, r) for n in e.names) for e in entries)
    return widths, height


def paint_columns(image: Image.Image, entries: Sequence[BoardEntry], x0: float, y0: float,
                   ctx: PaintContext) -> None:
    draw = ImageDraw.Draw(image)
    r, fam = ctx.r, ctx.family
    widths, height = columns_size(entries, ctx)
    size = round(_GROUP_SYMBOL * r)
    x = x0
    for k, (entry, w) in enumerate(zip(entries, widths, strict=True)):
        paste_symbol(image, entry.instruction, x + (w - size) / 2, y0, size, ctx)
        ny = y0 + size + 0.25 * r
        for lines in entry.names:
            h = name_height(lines, r)
            draw_lines(draw, lines, x + w / 2, ny + h / 2, "mm", ctx)
            ny += h
        x += w
        if k < len(entries) - 1:
            if fam.rules:
                draw.line((x + 0.4 * r, y0, x + 0.4 * r, y0 + height), fill=fam.rule_rgb,
                          width=max(1, round(0.04 * r)))
            x += 0.8 * r
