"""The simulator's ground-truth extension of a scenario: ``annotations/``.

Layout::

    annotations/instances.json    {"version", "env_type", "instances": {id: {"kind", "object_id"}},
                                   "world": {...}, "queries": [{"destination", "answer", ...}]}
    annotations/masks/000000.png  uint16 instance ids at the RGB resolution (0 = nothing)

``world`` is the simulator's world description (signs with cues and true poses, structures
with class and oriented box, branches, the walkable polygon). Readers of real data never
need this folder; the ``annotations`` perception backend and the benchmark use it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from signscene.errors import DataError
from signscene.io.images import open_image_strict
from signscene.io.tasks import read_json

__all__ = ["ANNOTATIONS_VERSION", "QueryTruth", "Annotations", "read_annotations", "AnnotationWriter"]

ANNOTATIONS_VERSION = 1


@dataclass(frozen=True, slots=True, kw_only=True)
class QueryTruth:
    """The destination a query asks for and the correct option letter."""

    destination: str
    answer: str
    sign_id: int | None = None
    instruction: str | None = None
    branch_id: int | None = None


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Annotations:
    """Ground truth of one simulated scenario.

    Attributes:
        root: the ``annotations/`` folder.
        env_type: environment type name (e.g. ``"hospital_a"``).
        instances: instance id -> ``{"kind": ..., "object_id": ...}``.
        world: the simulator's world description (JSON dict).
        queries: destination and correct letter of each query on this scenario.
    """

    root: Path
    env_type: str
    instances: dict[int, dict[str, Any]]
    world: dict[str, Any]
    queries: tuple[QueryTruth, ...]

    def mask(self, frame_id: int) -> np.ndarray:
        """(H, W) int32 instance ids of frame ``frame_id``."""
        path = self.root / "masks" / f"{frame_id:06d}.png"
        im = open_image_strict(path)
        if im.mode not in ("I;16", "I;16B", "I", "L"):
            raise DataError(f"instance mask must be 16-bit greyscale, got {im.mode}", path=path)
        return np.asarray(im).astype(np.int32)

    def ids_of_kind(self, kind: str) -> list[int]:
        return sorted(i for i, v in self.instances.items() if v.get("kind") == kind)


def read_annotations(scenario_dir: str | Path) -> Annotations:
    """Read ``<scenario>/annotations/instances.json`` with validation."""
    root = Path(scenario_dir) / "annotations"
    path = root / "instances.json"
    data = read_json(path, missing="no simulator annotations (annotations/instances.json) for this scenario")
    if not isinstance(data, dict) or data.get("version") != ANNOTATIONS_VERSION:
        raise DataError(f"expected annotations version {ANNOTATIONS_VERSION}", path=path, field="version")
    try:
        instances = {int(k): dict(v) for k, v in data["instances"].items()}
        queries = tuple(QueryTruth(**q) for q in data.get("queries", []))
        return Annotations(
            root=root, env_type=str(data["env_type"]), instances=instances, world=dict(data["world"]), queries=queries
        )
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise DataError(f"malformed annotations ({exc!r})", path=path) from exc


class AnnotationWriter:
    """Write ``annotations/`` for a simulated scenario."""

    def __init__(self, scenario_dir: str | Path) -> None:
        self.root = Path(scenario_dir) / "annotations"
        (self.root / "masks").mkdir(parents=True, exist_ok=True)

    def write_mask(self, frame_id: int, instance_ids: np.ndarray) -> None:
        if instance_ids.ndim != 2 or instance_ids.min(initial=0) < 0 or instance_ids.max(initial=0) > 65535:
            raise DataError("instance ids must be a 2D array of values in 0..65535", field="instance_ids")
        path = self.root / "masks" / f"{frame_id:06d}.png"
        if not cv2.imwrite(str(path), instance_ids.astype(np.uint16)):
            raise DataError("could not write instance mask", path=path)

    def write_instances(
        self,
        *,
        env_type: str,
        instances: dict[int, dict[str, Any]],
        world: dict[str, Any],
        queries: list[QueryTruth],
    ) -> None:
        data = {
            "version": ANNOTATIONS_VERSION,
            "env_type": env_type,
            "instances": {str(k): v for k, v in sorted(instances.items())},
            "world": world,
            "queries": [
                {k: v for k, v in (("destination", q.destination), ("answer", q.answer), ("sign_id", q.sign_id),
                                   ("instruction", q.instruction), ("branch_id", q.branch_id))}
                for q in queries
            ],
        }
        (self.root / "instances.json").write_text(json.dumps(data, indent=1, sort_keys=False) + "\n", encoding="utf-8")
