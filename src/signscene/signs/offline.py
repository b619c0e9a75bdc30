"""The offline sign parser: OCR text lines, a symbol classifier and a layout step; no weights.

Steps, on a frontal (or rectified) image of one board:

1. rapidocr's detector finds the text lines (:class:`~signscene.signs.ocr.RapidOcrEngine`);
2. :func:`~signscene.signs.layout.analyse_layout` groups them into rows, binarises each
   row against its own board colour, finds each row's symbol by template matching against
   our symbol artwork (:class:`~signscene.signs.classify.SymbolClassifier`) and cuts the
   symbol off the text;
3. the recogniser reads each text crop (symbol removed);
4. each text becomes a cue with its symbol's instruction; header rows (above every symbol
   row) and lines that read like a level or zone without a symbol are ``locational``.
   Anything else (a text without a symbol, an unreadable line) is recorded as a failure.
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
from signscene.signs.text import MAX_CUES, clean_cues, clean_location, is_locational_text
from signscene.types import Cue

__all__ = ["OfflineSignParser"]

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
        classifier: The symbol classifier (default: every symbol of our artwork).
        min_symbol_score: Lowest template correlation accepted as a symbol.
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
        min_symbol_score: float = 0.7,
        min_text_score: float = 0.5,
        max_side_px: int = 640,
    ) -> None:
        if not -1.0 <= min_symbol_score <= 1.0 or not 0.0 <= min_text_score <= 1.0:
            raise ConfigError("min_symbol_score must be in [-1, 1] and min_text_score in [0, 1]")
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


def _assemble(places: list[_Place], min_text_score: float) -> tuple[tuple[Cue, ...], list[str]]:
    failures: list[str] = []
    cues: list[Cue] = []
    for place in places:
        entry = place.entry
        if entry.text_box is None:
            if entry.symbol is not None:
                failures.append(f"row {entry.row}: a {entry.symbol.instruction.value} symbol without text")
            continue
        location = clean_location(place.text)
        if location is None or place.score < min_text_score:
            failures.append(f"row {entry.row}: unreadable text (score {place.score:.2f})")
            continue
        if entry.symbol is not None:
            cues.append(Cue(location=location, instruction=entry.symbol.instruction))
            continue
        if entry.header or is_locational_text(location):
            cues.append(Cue(location=location, instruction=Instruction.LOCATIONAL))
            continue
        failures.append(f"row {entry.row}: no symbol for {location!r}")
    if len(cues) > MAX_CUES:
        failures.append(f"kept the first {MAX_CUES} of {len(cues)} cues")
    return clean_cues(cues), failures
