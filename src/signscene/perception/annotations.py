"""Ground-truth "perception" from a simulated scenario's ``annotations/`` folder.

For ablations that separate perception errors from reasoning errors: the simulator writes a
uint16 instance mask per frame and ``instances.json`` (see :mod:`signscene.io.annotations`),
and these backends turn them into the same outputs as the real detectors. Every detection's
``backend`` is ``"annotations"``, so results made with them are always labelled as such.

Instances are matched by their ``kind``: ``"sign"``; ``"path"`` or ``"walkable"``; a structure is either
``"structure"`` (its class then comes from the instance's ``"class"``/``"structure_class"``
or from ``world["structures"]`` by ``object_id``) or a structure class itself (``"lift"``).
A sign's text is its rows' locations from ``world["signs"]`` (matched by ``object_id``).
Frames are looked up by ``frame.index`` (the recording's frame number, as mask files are
named).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from signscene.errors import DataError
from signscene.io.annotations import Annotations, read_annotations
from signscene.perception.base import SIGN_LABEL, STRUCTURE_LABELS, box_from_mask
from signscene.types import Detection, Frame

__all__ = ["AnnotationSignDetector", "AnnotationStructureDetector", "AnnotationPathSegmenter"]

BACKEND = "annotations"
PATH_KINDS = ("path", "walkable")
"""Instance kinds that are traversable area (``walkable`` is the simulator's name)."""


class _AnnotationBackend:
    """Shared: the scenario's annotations, read once, and per-frame instance masks."""

    def __init__(self, *, scenario_dir: str | Path) -> None:
        self.scenario_dir = Path(scenario_dir)
        self.annotations: Annotations = read_annotations(self.scenario_dir)

    def _ids(self, frame: Frame) -> np.ndarray:
        ids = self.annotations.mask(frame.index)
        expected = (frame.intrinsics.height, frame.intrinsics.width)
        if ids.shape != expected:
            raise DataError(
                f"instance mask of frame {frame.index} is {ids.shape[1]}x{ids.shape[0]} but the frame's RGB is "
                f"{expected[1]}x{expected[0]}; masks must be at the RGB resolution",
                path=self.annotations.root / "masks" / f"{frame.index:06d}.png",
            )
        return ids

    def _world_entry(self, key: str, object_id: Any) -> dict[str, Any] | None:
        for entry in self.annotations.world.get(key, ()):
            if isinstance(entry, dict) and entry.get("id") == object_id:
                return entry
        return None

    def _instances(self, ids: np.ndarray, kinds: set[str]) -> list[tuple[int, dict[str, Any], np.ndarray]]:
        present = np.unique(ids)
        out = []
        for instance_id in present[present > 0].tolist():
            info = self.annotations.instances.get(int(instance_id))
            if info is not None and info.get("kind") in kinds:
                out.append((int(instance_id), info, ids == instance_id))
        return out


class AnnotationSignDetector(_AnnotationBackend):
    """True sign masks and text of a simulated scenario.

    The simulator's sign instance covers the board's face, edges and back. A board seen from
    behind or edge-on shows no face to read, so it is no sign detection (a real detector
    would not fire on it either).

    Args:
        scenario_dir: The scenario folder (the one holding ``annotations/``).
        max_view_angle_deg: boards whose face is seen more obliquely than this (angle between
            the face's outward normal and the direction to the camera) are not detected.
    """

    def __init__(self, *, scenario_dir: str | Path, max_view_angle_deg: float = 80.0) -> None:
        super().__init__(scenario_dir=scenario_dir)
        self.min_cos_view = float(np.cos(np.deg2rad(max_view_angle_deg)))

    def detect_signs(self, frame: Frame) -> list[Detection]:
        """One detection per sign instance whose face is visible, score 1, text from the world's rows."""
        out = []
        camera = frame.world_from_camera[:3, 3]
        for _, info, mask in self._instances(self._ids(frame), {"sign"}):
            box = box_from_mask(mask)
            assert box is not None
            entry = self._world_entry("signs", info.get("object_id"))
            if entry is not None and "world_from_sign" in entry:
                world_from_sign = np.asarray(entry["world_from_sign"], dtype=np.float64).reshape(4, 4)
                to_camera = camera - world_from_sign[:3, 3]
                outward = -world_from_sign[:3, 0]
                if to_camera @ outward < self.min_cos_view * np.linalg.norm(to_camera):
                    continue
            rows = entry.get("rows", ()) if entry else ()
            text = "\n".join(str(r["location"]) for r in rows if isinstance(r, dict) and "location" in r)
            out.append(Detection(label=SIGN_LABEL, box_xyxy=box, score=1.0, backend=BACKEND, mask=mask, text=text))
        return out


class AnnotationStructureDetector(_AnnotationBackend):
    """True structure masks and classes of a simulated scenario.

    Args:
        scenario_dir: The scenario folder (the one holding ``annotations/``).
    """

    def detect_structures(self, frame: Frame) -> list[Detection]:
        """One detection per visible structure instance, score 1."""
        out = []
        for instance_id, info, mask in self._instances(self._ids(frame), {"structure", *STRUCTURE_LABELS}):
            label = self._label(instance_id, info)
            box = box_from_mask(mask)
            assert box is not None
            out.append(Detection(label=label, box_xyxy=box, score=1.0, backend=BACKEND, mask=mask))
        return out

    def _label(self, instance_id: int, info: dict[str, Any]) -> str:
        label = info.get("kind")
        if label == "structure":
            label = info.get("structure_class", info.get("class"))
            if label is None:
                entry = self._world_entry("structures", info.get("object_id"))
                label = entry.get("structure_class") if entry else None
        if label not in STRUCTURE_LABELS:
            raise DataError(
                f"structure instance {instance_id} has class {label!r}; expected one of {', '.join(STRUCTURE_LABELS)}",
                path=self.annotations.root / "instances.json",
                field=f"instances.{instance_id}",
            )
        return str(label)


class AnnotationPathSegmenter(_AnnotationBackend):
    """True traversable area of a simulated scenario: the union of its path/walkable instances.

    Args:
        scenario_dir: The scenario folder (the one holding ``annotations/``).
    """

    def segment_paths(self, frame: Frame) -> np.ndarray:
        """(H, W) bool, True on pixels of any instance whose kind is in :data:`PATH_KINDS`."""
        ids = self._ids(frame)
        path_ids = [i for kind in PATH_KINDS for i in self.annotations.ids_of_kind(kind)]
        return np.isin(ids, path_ids) if path_ids else np.zeros(ids.shape, bool)
