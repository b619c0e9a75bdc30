"""The SiGNgapore2D files: ground truth, exclusion list, predictions; label normalisation.

The layout, as the authors publish it (repository ``AdaCompNUS/Sign-Understanding``):

* ``images/<name>.jpg`` and one ground-truth JSON, a list of
  ``{"imagePath": "<name>.jpg", "annotation": [{"objectID": n, "boundingBox": [cx, cy, w, h],
  "text labels": {LOCATION: DIRECTION or [DIRECTION, ...]}, "symbol labels": {...},
  "mixed": {...}}]}`` (boxes in pixels, centre and size; ``mixed`` is optional and lists the
  locations shown both as text and as a symbol);
* an exclusion list, one crop name per line;
* predictions: a list of ``{"frame_path": ".../<crop name>", "voted response": "<literal>"}``,
  the literal a Python dict ``{'S': {LOC: DIR or [DIR, ...]}, 'T': {...}}`` (``S``: read from
  a symbol, ``T``: from text; either letter case).

A sign is named by its *crop name* ``<image stem>_<i><ext>``, ``i`` its index in the image's
``annotation`` list (not its ``objectID``).

Example:
    >>> normalise_labels({"Exit a": "Left", "Lift Lobby": ["right", "down left", "left"]})
    {'EXITA': 'LEFT', 'LIFTLOBBY': ('LEFT', 'RIGHT')}
"""

from __future__ import annotations

import ast
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import Any

from signscene.errors import DataError
from signscene.io.tasks import read_json

__all__ = [
    "DIRECTIONS",
    "Labels",
    "Prediction",
    "PredictionFile",
    "TruthSign",
    "crop_name",
    "load_exclusions",
    "load_ground_truth",
    "load_predictions",
    "normalise_labels",
    "parse_voted_response",
]

DIRECTIONS = (
    "straight", "left", "right", "straight-left", "straight-right", "locational", "down", "down-left", "down-right",
)
"""The directions the benchmark's labels use (values containing ``DOWN`` are not scored)."""

Labels = dict[str, str | tuple[str, ...]]
"""Normalised labels: key without spaces, upper case -> direction, or sorted tuple of directions."""

_FILTERED = ("DOWN", "AND")


def _norm(text: str) -> str:
    return text.upper().replace(" ", "")


def _check_labels(raw: Any, where: str, path: str | Path | None) -> dict[str, str | list[str] | tuple[str, ...]]:
    if not isinstance(raw, dict):
        raise DataError(f"expected an object of LOCATION: DIRECTION, got {type(raw).__name__}", path=path, field=where)
    for key, value in raw.items():
        if not isinstance(key, str):
            raise DataError(f"location {key!r} is not a string", path=path, field=where)
        entries = [value] if isinstance(value, str) else value
        if not isinstance(entries, list | tuple) or not all(isinstance(v, str) for v in entries):
            raise DataError(
                f"direction of {key!r} must be a string or a list of strings, got {value!r}", path=path, field=where
            )
    return raw


def normalise_labels(labels: Mapping[str, Any], mixed: Mapping[str, Any] | None = None) -> Labels:
    """Labels as the benchmark compares them.

    Keys: upper case, every space removed. A string value likewise, and the whole entry
    dropped if it then contains ``DOWN`` or ``AND``; a list value becomes the sorted tuple of
    its normalised entries, those containing ``DOWN`` or ``AND`` left out (the key stays, even
    with an empty tuple). ``mixed`` entries are merged in after ``labels`` (a key present in
    both keeps its first position and takes the mixed value). Keys equal after normalisation
    collapse the same way.

    Args:
        labels: ``{location: direction or [directions]}``, as read (checked by the loaders).
        mixed: The sign's ``mixed`` entries, or None.
    """
    out: Labels = {}
    for source in (labels, mixed or {}):
        for key, value in source.items():
            if isinstance(value, str):
                v = _norm(value)
                if not any(word in v for word in _FILTERED):
                    out[_norm(key)] = v
            else:
                out[_norm(key)] = tuple(sorted(v for v in map(_norm, value) if not any(w in v for w in _FILTERED)))
    return out


def crop_name(image_path: str, index: int) -> str:
    """The crop name of sign ``index`` of ``image_path``: ``<stem>_<index><ext>``.

    Example:
        >>> crop_name("photos/IMG_7.jpg", 2)
        'IMG_7_2.jpg'
    """
    name = _basename(image_path)
    stem, ext = os.path.splitext(name)
    return f"{stem}_{index}{ext}"


def _basename(path: str) -> str:
    # Result files were written on several systems; either separator may appear.
    return PureWindowsPath(PurePosixPath(path).name).name


@dataclass(frozen=True, slots=True, kw_only=True)
class TruthSign:
    """One annotated sign of the ground truth.

    Attributes:
        image_path: The ``imagePath`` of its photo, as in the file.
        index: Its index in that photo's ``annotation`` list.
        object_id: Its ``objectID`` (or None if absent).
        box_cxcywh: Its ``boundingBox``: centre x, centre y, width, height, pixels.
        text_labels: ``text labels`` as read.
        symbol_labels: ``symbol labels`` as read.
        mixed: ``mixed`` as read, or None when the key is absent (which matters: a sign
            without text and symbol labels is skipped only when it has no ``mixed`` key).
    """

    image_path: str
    index: int
    object_id: int | None
    box_cxcywh: tuple[float, float, float, float]
    text_labels: Mapping[str, Any]
    symbol_labels: Mapping[str, Any]
    mixed: Mapping[str, Any] | None

    @property
    def crop_name(self) -> str:
        """``<image stem>_<index><ext>``, the name predictions and exclusions use."""
        return crop_name(self.image_path, self.index)

    @property
    def readable(self) -> bool:
        """False for the signs the benchmark skips: no text, no symbol labels, no ``mixed`` key."""
        return bool(self.text_labels) or bool(self.symbol_labels) or self.mixed is not None

    def truth(self) -> tuple[Labels, Labels]:
        """The normalised (text, symbol) truth, each with the ``mixed`` entries merged in."""
        return normalise_labels(self.text_labels, self.mixed), normalise_labels(self.symbol_labels, self.mixed)


def load_ground_truth(path: str | Path) -> tuple[TruthSign, ...]:
    """Every annotated sign of a ground-truth file, in file order (unreadable ones included).

    Raises:
        DataError: The file is missing, not JSON, or an entry lacks a field or has the wrong
            type (the message names the entry and the field).
    """
    data = read_json(path, missing="ground truth not found", malformed="ground truth is not valid JSON")
    if not isinstance(data, list):
        raise DataError(f"expected a list of images, got {type(data).__name__}", path=path)
    signs: list[TruthSign] = []
    for k, entry in enumerate(data):
        if not isinstance(entry, dict) or not isinstance(entry.get("imagePath"), str):
            raise DataError("expected an object with a string imagePath", path=path, field=f"[{k}].imagePath")
        annotations = entry.get("annotation")
        if not isinstance(annotations, list):
            raise DataError("expected a list", path=path, field=f"[{k}].annotation")
        for i, ann in enumerate(annotations):
            where = f"[{k}].annotation[{i}]"
            if not isinstance(ann, dict):
                raise DataError("expected an object", path=path, field=where)
            box = ann.get("boundingBox")
            if not (isinstance(box, list) and len(box) == 4 and all(isinstance(v, int | float) and not isinstance(v, bool) for v in box)):
                raise DataError(f"expected [cx, cy, w, h] in pixels, got {box!r}", path=path, field=f"{where}.boundingBox")
            for key in ("text labels", "symbol labels"):
                if key not in ann:
                    raise DataError("missing", path=path, field=f"{where}.{key}")
            object_id = ann.get("objectID")
            signs.append(
                TruthSign(
                    image_path=entry["imagePath"],
                    index=i,
                    object_id=object_id if isinstance(object_id, int) else None,
                    box_cxcywh=(float(box[0]), float(box[1]), float(box[2]), float(box[3])),
                    text_labels=_check_labels(ann["text labels"], f"{where}.text labels", path),
                    symbol_labels=_check_labels(ann["symbol labels"], f"{where}.symbol labels", path),
                    mixed=_check_labels(ann["mixed"], f"{where}.mixed", path) if "mixed" in ann else None,
                )
            )
    return tuple(signs)


def load_exclusions(path: str | Path) -> frozenset[str]:
    """The crop names of an exclusion list: one per line, surrounding whitespace and blank lines ignored."""
    p = Path(path)
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise DataError(f"cannot read the exclusion list: {exc}", path=p) from exc
    return frozenset(_basename(line.strip()) for line in lines if line.strip())


@dataclass(frozen=True, slots=True, kw_only=True)
class Prediction:
    """One sign's parsed prediction, normalised.

    Attributes:
        text: ``T`` labels, normalised (:func:`normalise_labels`).
        symbol: ``S`` labels, normalised.
    """

    text: Labels
    symbol: Labels


def parse_voted_response(value: Any) -> Prediction:
    """A ``voted response`` (the literal string, or the dict itself) as a :class:`Prediction`.

    The top-level keys ``S`` and ``T`` may be in either case; a missing one is empty.

    Raises:
        DataError: Not a Python literal, not a dict, other top-level keys, or a label that
            is not ``LOCATION: DIRECTION or [DIRECTION, ...]``.

    Example:
        >>> parse_voted_response("{'t': {'Exit A': 'left'}, 'S': {}}")
        Prediction(text={'EXITA': 'LEFT'}, symbol={})
    """
    data = value
    if isinstance(value, str):
        try:
            data = ast.literal_eval(value)
        except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError) as exc:
            raise DataError(f"voted response is not a Python literal: {value[:80]!r}", field="voted response") from exc
    if not isinstance(data, dict):
        raise DataError(f"voted response must be a dict with keys 'S' and 'T', got {type(data).__name__}", field="voted response")
    parts: dict[str, Any] = {}
    for key, labels in data.items():
        name = key.upper() if isinstance(key, str) else key
        if name not in ("S", "T") or name in parts:
            raise DataError(f"voted response keys must be one 'S' and one 'T' (any case), got {key!r}", field="voted response")
        parts[name] = _check_labels(labels, f"voted response.{key}", None)
    return Prediction(text=normalise_labels(parts.get("T", {})), symbol=normalise_labels(parts.get("S", {})))


@dataclass(frozen=True, slots=True, kw_only=True)
class PredictionFile:
    """A predictions file indexed by crop name.

    Attributes:
        responses: Crop name (``frame_path``'s basename) -> its ``voted response`` as stored;
            the first entry of a name wins, as in the authors' script.
        duplicates: Crop names that appear more than once.
    """

    responses: Mapping[str, Any]
    duplicates: tuple[str, ...]


def load_predictions(path: str | Path) -> PredictionFile:
    """Read a predictions file (the authors' result format).

    Raises:
        DataError: The file is missing, not JSON, not a list, or an entry has no string
            ``frame_path`` or no ``voted response`` (literals are parsed per sign, later).
    """
    data = read_json(path, missing="predictions not found", malformed="predictions are not valid JSON")
    if not isinstance(data, list):
        raise DataError(f"expected a list of predictions, got {type(data).__name__}", path=path)
    responses: dict[str, Any] = {}
    duplicates: list[str] = []
    for k, entry in enumerate(data):
        if not isinstance(entry, dict) or not isinstance(entry.get("frame_path"), str):
            raise DataError("expected an object with a string frame_path", path=path, field=f"[{k}].frame_path")
        if "voted response" not in entry:
            raise DataError("missing", path=path, field=f"[{k}].voted response")
        name = _basename(entry["frame_path"])
        if name in responses:
            duplicates.append(name)
            continue
        responses[name] = entry["voted response"]
    return PredictionFile(responses=responses, duplicates=tuple(sorted(set(duplicates))))
