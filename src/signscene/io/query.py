"""The benchmark's multiple-choice query: ``VQA/query.json``.

Format: ``{"answers": [{"A": {"point": [u, v], "frame_id": n}}, {"B": ...}, ...]}``. Each
option is an image point in one frame of the scenario; one of them lies on the path that the
sign's instruction refers to.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from signscene.errors import DataError
from signscene.io.tasks import read_json

__all__ = ["QueryOption", "Query", "read_query", "write_query"]


@dataclass(frozen=True, slots=True, kw_only=True)
class QueryOption:
    """One lettered answer: pixel ``(u, v)`` in the RGB image of frame ``frame_id``."""

    letter: str
    point_uv: tuple[float, float]
    frame_id: int


@dataclass(frozen=True, slots=True, kw_only=True)
class Query:
    """The options of one scenario's query, in file order."""

    options: tuple[QueryOption, ...]

    @property
    def letters(self) -> tuple[str, ...]:
        return tuple(o.letter for o in self.options)

    def option(self, letter: str) -> QueryOption:
        for o in self.options:
            if o.letter == letter:
                return o
        raise KeyError(f"no option {letter!r}; options are {list(self.letters)}")

    def to_json_dict(self) -> dict[str, object]:
        return {
            "answers": [
                {o.letter: {"point": [o.point_uv[0], o.point_uv[1]], "frame_id": o.frame_id}}
                for o in self.options
            ]
        }


def read_query(path: str | Path, *, image_size: tuple[int, int] | None = None, frame_count: int | None = None) -> Query:
    """Read and validate ``VQA/query.json``.

    Args:
        path: the JSON file.
        image_size: ``(width, height)`` of the RGB images; points outside are rejected.
        frame_count: number of frames in the scenario; ``frame_id`` outside is rejected.

    Raises:
        DataError: naming the file and the field (``answers[i].LETTER.point``).
    """
    path = Path(path)
    data = read_json(path)
    if not isinstance(data, dict) or not isinstance(data.get("answers"), list):
        raise DataError('expected an object with an "answers" list', path=path, field="answers")
    options: list[QueryOption] = []
    seen: set[str] = set()
    for i, entry in enumerate(data["answers"]):
        where = f"answers[{i}]"
        if not isinstance(entry, dict) or len(entry) != 1:
            raise DataError('each answer must be an object with one letter key, e.g. {"A": {...}}', path=path, field=where)
        (letter, body), = entry.items()
        where = f"{where}.{letter}"
        if not isinstance(letter, str) or not letter.strip() or letter in seen:
            raise DataError(f"option letter {letter!r} is empty or repeated", path=path, field=where)
        seen.add(letter)
        if not isinstance(body, dict):
            raise DataError("option must be an object with point and frame_id", path=path, field=where)
        point = body.get("point")
        if (
            not isinstance(point, list)
            or len(point) != 2
            or not all(isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in point)
        ):
            raise DataError(f"point must be [u, v] finite numbers, got {point!r}", path=path, field=f"{where}.point")
        frame_id = body.get("frame_id")
        if not isinstance(frame_id, int) or isinstance(frame_id, bool) or frame_id < 0:
            raise DataError(f"frame_id must be a non-negative integer, got {frame_id!r}", path=path, field=f"{where}.frame_id")
        if frame_count is not None and frame_id >= frame_count:
            raise DataError(
                f"frame_id {frame_id} does not exist (scenario has {frame_count} frames)",
                path=path,
                field=f"{where}.frame_id",
            )
        u, v = float(point[0]), float(point[1])
        if image_size is not None:
            w, h = image_size
            if not (0 <= u <= w - 1 and 0 <= v <= h - 1):
                raise DataError(
                    f"point ({u}, {v}) lies outside the {w}x{h} image", path=path, field=f"{where}.point"
                )
        options.append(QueryOption(letter=letter, point_uv=(u, v), frame_id=frame_id))
    if not options:
        raise DataError("query has no answers", path=path, field="answers")
    return Query(options=tuple(options))


def write_query(path: str | Path, query: Query) -> None:
    """Write ``VQA/query.json`` (creating its folder)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(query.to_json_dict(), indent=2) + "\n", encoding="utf-8")
