"""Cleaning untrusted sign text into location strings.

Whatever a sign says reaches SignScene only as a *location string*: the instruction always
comes from a symbol (offline parser) or a schema key (VLM parser), never from the text. A
location is cleaned before it is stored:

* NFC normalisation; control characters (C0, DEL, C1) become spaces; format characters
  (bidi embeddings and overrides U+202A-U+202E, isolates U+2066-U+2069, marks, zero-width
  joiners), surrogates, private-use and unassigned code points are removed;
* characters that only structure data or markup (``{ } [ ] < > " ` \\ |``) become spaces, so
  a JSON fragment on a sign stays inert text; so do arrow characters (U+2190-U+21FF,
  U+27F0-U+27FF, U+2900-U+297F, U+2B00-U+2BFF), which OCR reads off a sign's symbols;
* whitespace runs collapse to one space; the result is cut to :data:`MAX_LOCATION_CHARS`
  at a word boundary where there is one;
* a location with no letter or digit left is dropped; at most :data:`MAX_CUES` cues are
  kept per sign.

Example:
    >>> clean_location("  Exit\\u202e B\\n")
    'Exit B'
    >>> clean_location('{"left": ["Gate 3"]}')
    'left: Gate 3'
    >>> clean_location("\\x00\\x01 ") is None
    True
"""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Iterable

from signscene.types import Cue

__all__ = [
    "MAX_CUES",
    "MAX_LOCATION_CHARS",
    "clean_cues",
    "clean_location",
    "is_locational_text",
    "location_key",
    "strip_symbol_tokens",
]

MAX_LOCATION_CHARS = 80
"""Longest location string kept (longer text is cut)."""
MAX_CUES = 32
"""Most cues kept from one sign."""

_STRUCTURAL = frozenset('{}[]<>"`\\|')
_WHITESPACE = re.compile(r"\s+")
_SPACE_BEFORE_PUNCT = re.compile(r"\s+([,:;.!?])")
_DANGLING = " ,;:-/&+'"
_LOCATIONAL = re.compile(
    r"^(?:you\s+are\s+here\b.*|(?:level|lvl|floor|storey|zone|block|terminal|concourse|basement)\s*[\w-]{1,6}"
    r"|[lb]\d{1,2}|level\s+b\d{1,2})$",
    re.IGNORECASE,
)


def _is_arrow(ch: str) -> bool:
    code = ord(ch)
    return 0x2190 <= code <= 0x21FF or 0x27F0 <= code <= 0x27FF or 0x2900 <= code <= 0x297F or 0x2B00 <= code <= 0x2BFF


def clean_location(text: str, *, max_chars: int = MAX_LOCATION_CHARS) -> str | None:
    """One cleaned location string, or None if nothing readable is left.

    Args:
        text: Untrusted text read from a sign (OCR output or a VLM's reply).
        max_chars: Cap on the result's length.

    Returns:
        The cleaned string (at most ``max_chars`` characters), or None.
    """
    if not isinstance(text, str):
        return None
    # A cap before the per-character work bounds its cost on hostile input.
    head = text[: 8 * max_chars + 64]
    out = []
    for ch in unicodedata.normalize("NFC", head):
        category = unicodedata.category(ch)
        if category in ("Cf", "Cs", "Co", "Cn"):
            continue
        if category in ("Cc", "Zl", "Zp") or ch in _STRUCTURAL or _is_arrow(ch):
            out.append(" ")
        else:
            out.append(ch)
    joined = _WHITESPACE.sub(" ", "".join(out)).strip()
    joined = _SPACE_BEFORE_PUNCT.sub(r"\1", joined)
    if len(joined) > max_chars:
        cut = joined[:max_chars]
        space = cut.rfind(" ")
        joined = cut[:space] if space >= max_chars // 2 else cut
    joined = joined.strip(_DANGLING + ".")
    if not any(ch.isalnum() for ch in joined):
        return None
    return joined


_OCR_AT = re.compile(r"[\u00a9\u00ae](?=[A-Za-z0-9])")
_SYMBOL_TOKEN = re.compile(r"^(?:[<>^=~\-\u2190-\u21ff\u27f0-\u27ff\u2900-\u297f\u2b00-\u2bff\u203a\u2039\u00bb\u00ab]+|v)$")


def _zero_or_o(word: str) -> str:
    letters = sum(ch.isalpha() and ch not in "Oo" for ch in word)
    digits = sum(ch.isdigit() and ch != "0" for ch in word)
    if "0" in word and digits == 0 and letters >= 2:
        return word.replace("0", "O" if word.isupper() or not any(ch.islower() for ch in word) else "o")
    if ("O" in word or "o" in word) and digits + word.count("0") >= 1 and letters == 0:
        return word.replace("O", "0").replace("o", "0")
    return word


def strip_symbol_tokens(text: str) -> str:
    """Drop the words at either end of an OCR line that are an arrow read as text.

    A recogniser reads arrows as ``>``, ``<``, ``^``, ``->``, ``v``, ``»`` or an arrow
    character; such a token at the start or end of a line is never part of a place name.
    It also reads the "@" of a level ("@L2") as "©" or "®", which a place name never has
    before a letter or digit, and confuses "O" and "0": a "0" in a word of two or more
    letters and no other digit is an "O" ("R00M"), an "O" among digits only is a "0" ("2O").

    Example:
        >>> strip_symbol_tokens("-> TOWER C ^")
        'TOWER C'
        >>> strip_symbol_tokens("LIBRARY ©L2")
        'LIBRARY @L2'
        >>> strip_symbol_tokens("R00MS 2O TO 3O, B0")
        'ROOMS 20 TO 30, B0'
        >>> strip_symbol_tokens("EXIT 7")
        'EXIT 7'
    """
    words = [_zero_or_o(w) for w in _OCR_AT.sub("@", text).split()]
    while words and _SYMBOL_TOKEN.match(words[0]):
        words.pop(0)
    while words and _SYMBOL_TOKEN.match(words[-1]):
        words.pop()
    return " ".join(words)


def location_key(text: str) -> str:
    """The comparison key of a location: upper case with every space removed.

    Example:
        >>> location_key("Exit  b ")
        'EXITB'
    """
    return "".join(text.upper().split())


def clean_cues(cues: Iterable[Cue], *, max_cues: int = MAX_CUES, max_chars: int = MAX_LOCATION_CHARS) -> tuple[Cue, ...]:
    """Clean every cue's location, drop empty ones and exact repeats, keep at most ``max_cues``.

    A location listed twice under different instructions keeps its first instruction.
    """
    out: list[Cue] = []
    seen: set[str] = set()
    for cue in cues:
        location = clean_location(cue.location, max_chars=max_chars)
        if location is None:
            continue
        key = location_key(location)
        if key in seen:
            continue
        seen.add(key)
        out.append(Cue(location=location, instruction=cue.instruction))
        if len(out) >= max_cues:
            break
    return tuple(out)


def is_locational_text(text: str) -> bool:
    """Whether a line reads like a "you are here" line: a level, zone, block or terminal.

    Example:
        >>> is_locational_text("Level 1"), is_locational_text("Zone B"), is_locational_text("Pharmacy")
        (True, True, False)
    """
    return bool(_LOCATIONAL.match(text.strip()))
