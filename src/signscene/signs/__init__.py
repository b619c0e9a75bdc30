"""Sign understanding: parse a sign image into cues, rectify views, merge views, score parses.

Parsers (each a :class:`SignParser`: ``parse(image) -> ParseResult``):

* :class:`OfflineSignParser` (default, no weights): rapidocr text lines, template matching
  against our symbol artwork, a row layout step.
* :class:`VLMSignParser`: the paper's two-step prompting (symbol dictionary in context,
  then the sign), strict reply validation with one repair; prompt sets
  :data:`SIGNSCENE_PROMPTS`, :data:`PAPER_PROMPTS` and the table 2 baselines
  :data:`AGRAWAL_PROMPTS`, :data:`REASONNAV_PROMPTS`.
* :class:`ReducedVocabularyParser`: any parser's output projected onto a baseline's
  vocabulary (:data:`AGRAWAL_VOCABULARY`, :data:`REASONNAV_VOCABULARY`), for offline ablations.

Geometry and views: :func:`rectify_view` / :func:`rectify_frame` (frontal view from the
fused pose and board size), :func:`select_views` (frontal, large, sharp), and
:func:`read_sign` (select, rectify, parse, :func:`merge_parses`).

:func:`parse_sign_image` parses a frontal crop or a photo with one board (the
``signscene parse IMAGE`` command). :func:`score_sign` and :func:`parse_success` measure
parses. Names are imported on first use, so ``import signscene.signs`` is cheap.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS = {
    "ParseResult": "base",
    "SignParser": "base",
    "SymbolClassifier": "classify",
    "SymbolMatch": "classify",
    "OfflineSignParser": "offline",
    "RapidOcrEngine": "ocr",
    "AGRAWAL_VOCABULARY": "baselines",
    "REASONNAV_VOCABULARY": "baselines",
    "ReducedVocabulary": "baselines",
    "ReducedVocabularyParser": "baselines",
    "project_cues": "baselines",
    "project_instruction": "baselines",
    "AGRAWAL_PROMPTS": "vlm_parser",
    "PAPER_PROMPTS": "vlm_parser",
    "REASONNAV_PROMPTS": "vlm_parser",
    "SIGNSCENE_PROMPTS": "vlm_parser",
    "SignPromptSet": "vlm_parser",
    "VLMSignParser": "vlm_parser",
    "prompt_set": "vlm_parser",
    "validate_parse_reply": "vlm_parser",
    "RectifiedView": "rectify",
    "rectify_frame": "rectify",
    "rectify_view": "rectify",
    "select_views": "rectify",
    "merge_parses": "merge",
    "read_sign": "pipeline",
    "find_board": "board",
    "parse_sign_image": "photo",
    "SignScore": "metrics",
    "match_locations": "metrics",
    "parse_success": "metrics",
    "score_sign": "metrics",
    "clean_location": "text",
}

__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:
    from signscene.signs.base import ParseResult, SignParser
    from signscene.signs.baselines import (
        AGRAWAL_VOCABULARY,
        REASONNAV_VOCABULARY,
        ReducedVocabulary,
        ReducedVocabularyParser,
        project_cues,
        project_instruction,
    )
    from signscene.signs.board import find_board
    from signscene.signs.classify import SymbolClassifier, SymbolMatch
    from signscene.signs.merge import merge_parses
    from signscene.signs.metrics import SignScore, match_locations, parse_success, score_sign
    from signscene.signs.ocr import RapidOcrEngine
    from signscene.signs.offline import OfflineSignParser
    from signscene.signs.photo import parse_sign_image
    from signscene.signs.pipeline import read_sign
    from signscene.signs.rectify import RectifiedView, rectify_frame, rectify_view, select_views
    from signscene.signs.text import clean_location
    from signscene.signs.vlm_parser import (
        AGRAWAL_PROMPTS,
        PAPER_PROMPTS,
        REASONNAV_PROMPTS,
        SIGNSCENE_PROMPTS,
        SignPromptSet,
        VLMSignParser,
        prompt_set,
        validate_parse_reply,
    )


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'signscene.signs' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"signscene.signs.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
