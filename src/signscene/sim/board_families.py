"""Board design families: the colours, typeface and artwork of real-looking signage.

A :class:`BoardFamily` is one operator's sign design: board, ink and header colours, a
TrueType font shipped with matplotlib (so every machine draws the same pixels), upper or
title case, which held-out symbol style (:mod:`signscene.sim.artwork`) and pictogram family
it uses, where symbols sit, rules between groups and an optional square panel behind each
symbol. :data:`FAMILIES` holds the simulator's families; the 3D simulator's environment
types each name one (``SignStyle.family``), the standalone painter
(:mod:`signscene.sim.boards`) uses all of them.

Example:
    >>> get_family("hospital_blue").symbol_style
    'rounded'
    >>> apply_case("wards 12 to 30 @l2", LetterCase.TITLE)
    'Wards 12 to 30 @L2'
"""

from __future__ import annotations

import enum
import functools
from dataclasses import dataclass
from pathlib import Path

from PIL import ImageFont

from signscene.errors import ConfigError, DataError
from signscene.sim.artwork import PICTOGRAM_STYLES, SYMBOL_STYLES
from signscene.sim.envs import Rgb, SymbolLayout

__all__ = ["FAMILIES", "BoardFamily", "LetterCase", "apply_case", "family_font", "font_file",
           "get_family"]


class LetterCase(enum.StrEnum):
    """How a family sets place names."""

    UPPER = "upper"
    TITLE = "title"
    """Words capitalised; short joining words lower case; words with digits upper case."""


_FONT_FILES: dict[tuple[str, str], str] = {
    ("dejavu_sans", "regular"): "DejaVuSans.ttf",
    ("dejavu_sans", "bold"): "DejaVuSans-Bold.ttf",
    ("dejavu_serif", "regular"): "DejaVuSerif.ttf",
    ("dejavu_serif", "bold"): "DejaVuSerif-Bold.ttf",
    ("dejavu_mono", "regular"): "DejaVuSansMono.ttf",
    ("dejavu_mono", "bold"): "DejaVuSansMono-Bold.ttf",
    ("stix", "regular"): "STIXGeneral.ttf",
    ("stix", "bold"): "STIXGeneralBol.ttf",
    ("cm_sans", "regular"): "cmss10.ttf",
}


@dataclass(frozen=True, slots=True, kw_only=True)
class BoardFamily:
    """One sign design.

    Attributes:
        name: Unique name (stored in saved worlds).
        board_rgb: Board background.
        ink_rgb: Text and symbol colour on the board.
        header_rgb: Background of the header band (the current place).
        header_ink_rgb: Text colour on the header band.
        rule_rgb: Colour of the rules between groups or rows.
        typeface: One of ``dejavu_sans``, ``dejavu_serif``, ``dejavu_mono``, ``stix``,
            ``cm_sans`` (matplotlib's bundled fonts).
        weight: ``regular`` or ``bold`` (``cm_sans`` has only ``regular``).
        letter_case: How names are set.
        symbol_style: Arrow style, one of :data:`signscene.sim.artwork.SYMBOL_STYLES`.
        pictogram_style: Pictogram family, one of :data:`signscene.sim.artwork.PICTOGRAM_STYLES`.
        symbol_side: Symbols left or right of the text, or by direction.
        rules: Thin rules between rows (grouped boards always rule between groups).
        symbol_panel: Each symbol sits on a rounded square of ink, drawn in board colour.
    """

    name: str
    board_rgb: Rgb
    ink_rgb: Rgb
    header_rgb: Rgb
    header_ink_rgb: Rgb
    rule_rgb: Rgb
    typeface: str
    weight: str
    letter_case: LetterCase
    symbol_style: str
    pictogram_style: str
    symbol_side: SymbolLayout
    rules: bool
    symbol_panel: bool

    def __post_init__(self) -> None:
        if (self.typeface, self.weight) not in _FONT_FILES:
            known = ", ".join(f"{t}/{w}" for t, w in _FONT_FILES)
            raise ConfigError(f"family {self.name!r}: no font {self.typeface}/{self.weight}; "
                              f"expected one of: {known}")
        if self.symbol_style not in SYMBOL_STYLES:
            raise ConfigError(f"family {self.name!r}: unknown symbol style {self.symbol_style!r}")
        if self.pictogram_style not in PICTOGRAM_STYLES:
            raise ConfigError(
                f"family {self.name!r}: unknown pictogram style {self.pictogram_style!r}")


_L, _R, _BY = SymbolLayout.LEFT, SymbolLayout.RIGHT, SymbolLayout.BY_DIRECTION
_UP, _TI = LetterCase.UPPER, LetterCase.TITLE
_WHITE: Rgb = (250, 250, 250)

FAMILIES: tuple[BoardFamily, ...] = (
    BoardFamily(name="hospital_blue", board_rgb=(0, 84, 150), ink_rgb=_WHITE,
                header_rgb=(0, 52, 100), header_ink_rgb=_WHITE, rule_rgb=(120, 170, 210),
                typeface="dejavu_sans", weight="bold", letter_case=_TI, symbol_style="rounded",
                pictogram_style="iso", symbol_side=_L, rules=True, symbol_panel=False),
    BoardFamily(name="clinic_teal", board_rgb=(236, 244, 242), ink_rgb=(0, 96, 100),
                header_rgb=(0, 120, 120), header_ink_rgb=_WHITE, rule_rgb=(150, 190, 190),
                typeface="dejavu_sans", weight="regular", letter_case=_TI, symbol_style="disc",
                pictogram_style="outline", symbol_side=_BY, rules=True, symbol_panel=False),
    BoardFamily(name="mrt_grey", board_rgb=(52, 56, 60), ink_rgb=_WHITE,
                header_rgb=(252, 200, 0), header_ink_rgb=(30, 30, 30), rule_rgb=(110, 114, 118),
                typeface="dejavu_sans", weight="bold", letter_case=_TI, symbol_style="panel",
                pictogram_style="iso", symbol_side=_L, rules=True, symbol_panel=False),
    BoardFamily(name="airport_yellow", board_rgb=(28, 28, 32), ink_rgb=(255, 206, 0),
                header_rgb=(255, 206, 0), header_ink_rgb=(28, 28, 32), rule_rgb=(90, 90, 96),
                typeface="dejavu_sans", weight="bold", letter_case=_TI,
                symbol_style="line_triangle", pictogram_style="silhouette", symbol_side=_BY,
                rules=True, symbol_panel=True),
    BoardFamily(name="mall_white", board_rgb=(242, 242, 240), ink_rgb=(70, 72, 78),
                header_rgb=(200, 30, 40), header_ink_rgb=_WHITE, rule_rgb=(196, 196, 200),
                typeface="cm_sans", weight="regular", letter_case=_TI,
                symbol_style="chevron_line", pictogram_style="outline", symbol_side=_R,
                rules=True, symbol_panel=False),
    BoardFamily(name="mall_gold", board_rgb=(20, 20, 22), ink_rgb=(236, 200, 120),
                header_rgb=(90, 70, 40), header_ink_rgb=(250, 236, 200), rule_rgb=(90, 78, 56),
                typeface="stix", weight="bold", letter_case=_UP, symbol_style="outline",
                pictogram_style="outline", symbol_side=_BY, rules=False, symbol_panel=False),
    BoardFamily(name="campus_green", board_rgb=(16, 92, 62), ink_rgb=_WHITE,
                header_rgb=(236, 236, 226), header_ink_rgb=(16, 92, 62), rule_rgb=(90, 150, 120),
                typeface="dejavu_sans", weight="bold", letter_case=_UP,
                symbol_style="swallowtail", pictogram_style="silhouette", symbol_side=_L,
                rules=False, symbol_panel=False),
    BoardFamily(name="outdoor_brown", board_rgb=(96, 62, 38), ink_rgb=(250, 244, 226),
                header_rgb=(60, 38, 22), header_ink_rgb=(250, 244, 226), rule_rgb=(150, 118, 90),
                typeface="dejavu_serif", weight="bold", letter_case=_TI, symbol_style="chunky",
                pictogram_style="iso", symbol_side=_R, rules=False, symbol_panel=False),
    BoardFamily(name="metro_white", board_rgb=(250, 250, 250), ink_rgb=(20, 20, 24),
                header_rgb=(20, 20, 24), header_ink_rgb=_WHITE, rule_rgb=(180, 180, 184),
                typeface="dejavu_sans", weight="bold", letter_case=_UP, symbol_style="disc",
                pictogram_style="iso", symbol_side=_BY, rules=True, symbol_panel=False),
    BoardFamily(name="civic_serif", board_rgb=(244, 238, 222), ink_rgb=(44, 40, 36),
                header_rgb=(118, 24, 34), header_ink_rgb=(250, 240, 230), rule_rgb=(170, 150, 130),
                typeface="stix", weight="regular", letter_case=_TI, symbol_style="chevron_line",
                pictogram_style="outline", symbol_side=_L, rules=True, symbol_panel=False),
    BoardFamily(name="station_mono", board_rgb=(250, 204, 0), ink_rgb=(20, 20, 20),
                header_rgb=(20, 20, 20), header_ink_rgb=(250, 204, 0), rule_rgb=(120, 100, 20),
                typeface="dejavu_mono", weight="bold", letter_case=_UP, symbol_style="chunky",
                pictogram_style="silhouette", symbol_side=_L, rules=False, symbol_panel=False),
    BoardFamily(name="transit_navy", board_rgb=(18, 36, 74), ink_rgb=_WHITE,
                header_rgb=(0, 140, 200), header_ink_rgb=_WHITE, rule_rgb=(70, 90, 130),
                typeface="dejavu_sans", weight="regular", letter_case=_UP, symbol_style="rounded",
                pictogram_style="silhouette", symbol_side=_L, rules=True, symbol_panel=True),
)
"""The simulator's board families."""

_BY_NAME = {f.name: f for f in FAMILIES}
assert len(_BY_NAME) == len(FAMILIES)


def get_family(name: str) -> BoardFamily:
    """The family called ``name``.

    Raises:
        ConfigError: No family has that name (the message lists them).
    """
    try:
        return _BY_NAME[name]
    except KeyError as exc:
        raise ConfigError(f"unknown board family {name!r}; expected one of: "
                          f"{', '.join(_BY_NAME)}") from exc


def font_file(family: BoardFamily) -> Path:
    """Path of the family's TrueType font (shipped with matplotlib).

    Raises:
        DataError: The font file is missing (reinstall matplotlib).
    """
    import matplotlib

    path = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / _FONT_FILES[
        (family.typeface, family.weight)]
    if not path.is_file():
        raise DataError("matplotlib's bundled font is missing; reinstall matplotlib", path=path)
    return path


@functools.lru_cache(maxsize=256)
def _font(path: str, size_px: int) -> ImageFont.FreeTypeFont:
    return ImageFont.truetype(path, size=size_px)


def family_font(family: BoardFamily, size_px: int) -> ImageFont.FreeTypeFont:
    """The family's font at an em of ``size_px`` pixels (cached)."""
    return _font(str(font_file(family)), max(4, int(size_px)))


_SMALL_WORDS = frozenset({"to", "and", "of", "the", "for", "via", "at"})
_ACRONYMS = frozenset({"ATM", "ATM,", "MRT", "ICU", "A&E", "UK", "VIP"})


def apply_case(text: str, case: LetterCase) -> str:
    """Set ``text`` in ``case``; words are runs separated by single spaces."""
    if case is LetterCase.UPPER:
        return text.upper()
    words = []
    for k, word in enumerate(text.split(" ")):
        if any(c.isdigit() for c in word) or word.startswith("@") or word.upper() in _ACRONYMS:
            words.append(word.upper())
        elif k > 0 and word.lower() in _SMALL_WORDS:
            words.append(word.lower())
        else:
            lead = next((i for i, c in enumerate(word) if c.isalpha()), len(word))
            words.append(word[:lead] + word[lead:lead + 1].upper() + word[lead + 1:].lower())
    return " ".join(words)
