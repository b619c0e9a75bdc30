"""The offline sign parser: OCR text lines, a symbol classifier and a layout step; no weights.

Steps, on a frontal (or rectified) image of one board:

1. rapidocr's detector finds the text lines (:class:`~signscene.signs.ocr.RapidOcrEngine`);
2. :func:`~signscene.signs.layout.analyse_layout` finds the symbols (a small CNN,
   :class:`~signscene.signs.classify.SymbolClassifier`, trained on artwork the benchmark
   never shows) and decides which symbol each line belongs to: the one beside it, its
   group's (several names under one arrow), or its column's (an arrow over a column);
3. the recogniser reads each text crop (symbol removed); words at a line's ends that are
   an arrow read as text (``>``, ``^``, ``->``) are dropped;
4. each text becomes a cue with its symbol's instruction; a line that continues the name
   above it (:func:`continues_name`) is joined to it; header lines (above every symbol,
   or on a band of their own) and lines that read like a level or zone without a symbol
   are ``locational``. Anything else (a text without a symbol, an unreadable line) is
   recorded as a failure, never guessed.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass

import cv2
import numpy as np

from signscene.errors import ConfigError
from signscene.instructions import Instruction
from signscene.signs.base import ParseResult, check_sign_image
from signscene.signs.classify import SymbolClassifier
from signscene.signs.layout import LayoutEntry, SignLayout, analyse_layout
from signscene.signs.ocr import RapidOcrEngine
from signscene.signs.text import MAX_CUES, clean_cues, clean_location, is_locational_text, strip_symbol_tokens
from signscene.types import Cue

__all__ = ["OfflineSignParser", "continues_name"]

log = logging.getLogger(__name__)


@dataclass(slots=True)
class _Place:
    entry: LayoutEntry
    text: str
    score: float


class OfflineSignParser:
    """Parse signs with OCR and our symbol classifier (the default parser; no model weights).

    Args:
        ocr: The OCR engine (default: rapidocr, one thread).
        classifier: The symbol classifier (default: every instruction's symbol).
        min_symbol_score: Lowest classifier probability accepted as a symbol.
        min_text_score: Lines the recogniser is less sure of are left out (the paper's
            "if the text is illegible, do not consider it").
        max_side_px: The image is shrunk to at most this long side for detection and
            layout; text crops are taken from the full-resolution image.

    Example:
        >>> parser = OfflineSignParser()
        >>> parser.name
        'offline'
    """

    name = "offline"

    def __init__(
        self,
        *,
        ocr: RapidOcrEngine | None = None,
        classifier: SymbolClassifier | None = None,
        min_symbol_score: float = 0.5,
        min_text_score: float = 0.5,
        max_side_px: int = 640,
    ) -> None:
        if not 0.0 <= min_symbol_score <= 1.0 or not 0.0 <= min_text_score <= 1.0:
            raise ConfigError(f"min_symbol_score and min_text_score must be in [0, 1], got {min_symbol_score} and {min_text_score}")
        if max_side_px < 64:
            raise ConfigError(f"max_side_px must be at least 64, got {max_side_px}")
        self.ocr = ocr if ocr is not None else RapidOcrEngine(det_max_side=max_side_px)
        self.classifier = classifier if classifier is not None else SymbolClassifier()
        self.min_symbol_score = float(min_symbol_score)
        self.min_text_score = float(min_text_score)
        self.max_side_px = int(max_side_px)

    def parse(self, image: np.ndarray) -> ParseResult:
        """Read the cues of one sign from an (H, W, 3) uint8 RGB frontal image."""
        image = check_sign_image(image)
        scale = min(1.0, self.max_side_px / max(image.shape[:2]))
        work = image
        if scale < 1.0:
            size = (max(8, round(image.shape[1] * scale)), max(8, round(image.shape[0] * scale)))
            work = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
        lines = self.ocr.detect(work)
        layout = analyse_layout(work, [line.box_xyxy for line in lines], self.classifier, min_symbol_score=self.min_symbol_score)
        places = self._read(image, layout, scale)
        cues, failures = _assemble(places, self.min_text_score)
        raw = json.dumps(
            {
                "lines": [[round(v / scale, 1) for v in line.box_xyxy] for line in lines],
                "entries": [
                    {
                        "row": p.entry.row,
                        "text": p.text,
                        "text_score": round(p.score, 3),
                        "symbol": None if p.entry.symbol is None else p.entry.symbol.instruction.value,
                        "symbol_score": None if p.entry.symbol is None else round(p.entry.symbol.score, 3),
                        "header": p.entry.header,
                        "shared": p.entry.shared,
                        "follows": p.entry.follows,
                    }
                    for p in places
                ],
            },
            ensure_ascii=True,
        )
        log.debug("offline parse: %d text lines, %d cues, %d failures", len(lines), len(cues), len(failures))
        return ParseResult(cues=cues, failures=(*layout.failures, *failures), parser=self.name, raw=raw)

    def _read(self, image: np.ndarray, layout: SignLayout, scale: float) -> list[_Place]:
        height, width = image.shape[:2]
        crops, owners = [], []
        for k, entry in enumerate(layout.entries):
            if entry.text_box is None:
                continue
            x0, y0, x1, y1 = (v / scale for v in entry.text_box)
            pad_x, pad_y = 0.25 * (y1 - y0), 0.2 * (y1 - y0)
            cx0, cy0 = max(0, int(x0 - pad_x)), max(0, int(y0 - pad_y))
            cx1, cy1 = min(width, int(np.ceil(x1 + pad_x))), min(height, int(np.ceil(y1 + pad_y)))
            if cx1 - cx0 < 4 or cy1 - cy0 < 4:
                continue
            crops.append(image[cy0:cy1, cx0:cx1])
            owners.append(k)
        texts = self.ocr.recognize(crops)
        read = {k: t for k, t in zip(owners, texts, strict=True)}
        return [
            _Place(entry=e, text=read[k].text if k in read else "", score=read[k].score if k in read else 0.0)
            for k, e in enumerate(layout.entries)
        ]


_JOIN_END_WORDS = frozenset({"OF", "FOR", "AND", "TO", "THE", "AT", "ON", "IN", "DE", "&"})
_JOIN_END_CHARS = ",&-/+@("
_JOIN_START_CHARS = "(&@/-+"
_TIGHT_PITCH = 0.82
"""A line closer than this (in the board's typical line pitch) to the one above continues it."""


def continues_name(above: str, line: str, pitch: float) -> bool:
    """Whether ``line`` is the second line of the name ``above`` rather than a name of its own.

    A name wraps where the first line ends in a joining word or mark ("... CENTRE FOR",
    "WARDS 20 TO", "ORCHARD MRT,"), where the next line starts as a continuation does
    ("(EXIT C)", "@B1/B2", "& DENTAL", a lower-case word), or where the lines sit closer
    together than the board's lines usually do.

    Example:
        >>> continues_name("NATIONAL CENTRE FOR", "ORAL HEALTH", 1.0)
        True
        >>> continues_name("PHARMACY", "TOILETS", 1.0)
        False
    """
    a, b = above.strip(), line.strip()
    if not a or not b:
        return False
    if a[-1] in _JOIN_END_CHARS or a.split()[-1].upper() in _JOIN_END_WORDS:
        return True
    if b[0] in _JOIN_START_CHARS or b[0].islower():
        return True
    return 0.0 < pitch < _TIGHT_PITCH


def _assemble(places: list[_Place], min_text_score: float) -> tuple[tuple[Cue, ...], list[str]]:
    failures: list[str] = []
    cues: list[Cue] = []
    cue_of: dict[int, int] = {}
    raw: dict[int, tuple[str, str]] = {}
    """Each cue's name and its last line as read (cleaning drops a trailing comma)."""
    for k, place in enumerate(places):
        entry = place.entry
        if entry.text_box is None:
            if entry.symbol is not None and not any(p.entry.symbol_box == entry.symbol_box and p.entry.text_box is not None for p in places):
                failures.append(f"row {entry.row}: a {entry.symbol.instruction.value} symbol without text")
            continue
        line = strip_symbol_tokens(place.text)
        location = clean_location(line)
        if location is None or place.score < min_text_score:
            failures.append(f"row {entry.row}: unreadable text (score {place.score:.2f})")
            continue
        if entry.follows is not None and entry.follows in cue_of:
            j = cue_of[entry.follows]
            name, last = raw[j]
            if continues_name(last, line, entry.pitch):
                joined = clean_location(f"{name} {line}")
                if joined is not None:
                    cues[j] = Cue(location=joined, instruction=cues[j].instruction)
                    cue_of[k], raw[j] = j, (f"{name} {line}", line)
                    continue
        raw[len(cues)] = (line, line)
        if entry.symbol is not None:
            cue_of[k] = len(cues)
            cues.append(Cue(location=location, instruction=entry.symbol.instruction))
            continue
        if entry.header or is_locational_text(location):
            cue_of[k] = len(cues)
            cues.append(Cue(location=location, instruction=Instruction.LOCATIONAL))
            continue
        failures.append(f"row {entry.row}: no symbol for {location!r}")
    if len(cues) > MAX_CUES:
        failures.append(f"kept the first {MAX_CUES} of {len(cues)} cues")
    return clean_cues(cues), failures
