"""The SignScene container: the paper's (S, R_obj, R_dir) in 3D, saved to one file.

A ``.signscene`` file is a zip holding ``scene.json`` (everything small, human readable) and
``arrays.npz`` (poses, path voxels, structure points, best-view crops). Save then load
round-trips exactly.
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from signscene.errors import DataError
from signscene.instructions import StructureClass
from signscene.types import Cue

__all__ = ["SignView", "SignParse", "SceneSign", "SceneStructure", "PathVoxels", "SignScene", "FORMAT_VERSION"]

FORMAT_VERSION = 1


@dataclass(frozen=True, slots=True, kw_only=True)
class SignView:
    """One observation of a sign that is suitable for parsing (within tau_dist and tau_angle).

    Attributes:
        frame_index: the frame's recording number.
        box_xyxy: the detection box in that frame's RGB pixels.
        distance_m: camera-to-sign distance.
        view_angle_deg: angle between the viewing ray and the sign's outward normal (0 = head-on).
        area_px: detected board area in pixels.
        rank_score: how good the view is for reading (higher is better).
    """

    frame_index: int
    box_xyxy: tuple[float, float, float, float]
    distance_m: float
    view_angle_deg: float
    area_px: float
    rank_score: float


@dataclass(frozen=True, slots=True, kw_only=True)
class SignParse:
    """The cues one parser read from one view (provenance of the merged cues)."""

    frame_index: int
    parser: str
    cues: tuple[Cue, ...]
    failure: str = ""


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SceneSign:
    """A fused sign instance: the paper's S = (b, p, C).

    Attributes:
        id: stable instance id within the scene.
        world_from_sign: (4, 4) pose p in the sign frame convention (+x the reader's forward).
        size_m: (width, height) of the board (its box b is ``size_m`` x a thin depth about p).
        observations: detections fused into it.
        views: the best views for parsing, best first.
        cues: merged cues (majority over ``parses``).
        parses: per-view parses.
        crops: best-view RGB crops, parallel to the first ``len(crops)`` views.
    """

    id: int
    world_from_sign: np.ndarray
    size_m: tuple[float, float]
    observations: int
    views: tuple[SignView, ...] = ()
    cues: tuple[Cue, ...] = ()
    parses: tuple[SignParse, ...] = ()
    crops: tuple[np.ndarray, ...] = ()
    text: str = ""

    @property
    def position(self) -> np.ndarray:
        return self.world_from_sign[:3, 3].copy()

    @property
    def normal(self) -> np.ndarray:
        """Outward face normal (toward the reader), world frame: minus the sign's +x."""
        return -self.world_from_sign[:3, 0].copy()

    def with_cues(self, cues: tuple[Cue, ...], parses: tuple[SignParse, ...]) -> SceneSign:
        return SceneSign(
            id=self.id, world_from_sign=self.world_from_sign, size_m=self.size_m, observations=self.observations,
            views=self.views, cues=cues, parses=parses, crops=self.crops, text=self.text,
        )


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SceneStructure:
    """A fused navigational structure with its gravity-aligned oriented box.

    Attributes:
        id: instance id within its class (``"escalator 1"``).
        cls: structure class.
        center: (3,) box centre, world.
        size: (3,) box extent along its own x, y (yaw-rotated) and world z.
        yaw: rotation of the box's x axis about world z, radians.
        score: mean detection score.
        observations: detections fused into it.
        points: (N, 3) a voxel-downsampled sample of its fused points.
        level_change: where it leads from the floor it was seen from: +1 up, -1 down, 0
            unknown or none (majority over the detections that said).
    """

    id: int
    cls: StructureClass
    center: np.ndarray
    size: np.ndarray
    yaw: float
    score: float
    observations: int
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    level_change: int = 0

    @property
    def label(self) -> str:
        return f"{self.cls.value} {self.id}"

    def corners_xy(self) -> np.ndarray:
        """(4, 2) footprint corners in world xy, counter-clockwise."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        hx, hy = self.size[0] / 2, self.size[1] / 2
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        return local @ np.array([[c, s], [-s, c]]) + self.center[:2]


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class PathVoxels:
    """Traversable area as occupied voxels with hit counts.

    Attributes:
        voxel_m: voxel edge length.
        keys: (N, 3) int32 voxel indices (``floor(p / voxel_m)``).
        hits: (N,) int32 number of path points that fell in each voxel.
    """

    voxel_m: float
    keys: np.ndarray
    hits: np.ndarray

    @property
    def centers(self) -> np.ndarray:
        """(N, 3) voxel centres, world frame."""
        return (self.keys.astype(np.float64) + 0.5) * self.voxel_m

    def __len__(self) -> int:
        return len(self.keys)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SignScene:
    """Signs, structures and paths of one local scene, with provenance."""

    signs: tuple[SceneSign, ...]
    structures: tuple[SceneStructure, ...]
    paths: PathVoxels
    provenance: dict[str, Any] = field(default_factory=dict)

    def sign(self, sign_id: int) -> SceneSign:
        for s in self.signs:
            if s.id == sign_id:
                return s
        raise KeyError(f"no sign {sign_id}; signs are {[s.id for s in self.signs]}")

    def with_signs(self, signs: tuple[SceneSign, ...]) -> SignScene:
        return SignScene(signs=signs, structures=self.structures, paths=self.paths, provenance=self.provenance)

    def summary(self) -> dict[str, Any]:
        """The ``signscene build --json`` summary, world coordinates.

        ``backends`` names the resolved backend of each role; ``oracle`` the roles whose
        backend read simulator truth (empty: perception only); ``keyframes`` how many frames
        ran every backend (:meth:`signscene.pipeline.Pipeline.keyframe_summary`), when known.
        """
        return {
            "frames": self.provenance.get("frames", 0),
            "keyframes": dict(self.provenance.get("keyframes", {})),
            "signs": [
                {
                    "id": s.id,
                    "position": [round(float(v), 4) for v in s.position],
                    "normal": [round(float(v), 4) for v in s.normal],
                    "size": [round(float(v), 3) for v in s.size_m],
                    "observations": s.observations,
                    "views": len(s.views),
                    "cues": [c.to_json_dict() for c in s.cues],
                }
                for s in self.signs
            ],
            "structures": [
                {
                    "id": st.id,
                    "class": st.cls.value,
                    "center": [round(float(v), 4) for v in st.center],
                    "size": [round(float(v), 4) for v in st.size],
                    "yaw": round(float(st.yaw), 5),
                    "score": round(float(st.score), 4),
                    "level_change": st.level_change,
                }
                for st in self.structures
            ],
            "path_voxels": len(self.paths),
            "skipped": dict(self.provenance.get("skipped", {})),
            "backends": dict(self.provenance.get("backends", {})),
            "oracle": list(self.provenance.get("oracle", [])),
        }

    # --- persistence ----------------------------------------------------------------------

    def save(self, path: str | Path) -> None:
        """Write the scene to one ``.signscene`` file (zip of JSON + npz)."""
        arrays: dict[str, np.ndarray] = {"path_keys": self.paths.keys, "path_hits": self.paths.hits}
        signs = []
        for s in self.signs:
            arrays[f"sign{s.id}_pose"] = s.world_from_sign
            for j, crop in enumerate(s.crops):
                arrays[f"sign{s.id}_crop{j}"] = crop
            signs.append(
                {
                    "id": s.id,
                    "size_m": list(s.size_m),
                    "observations": s.observations,
                    "text": s.text,
                    "crops": len(s.crops),
                    "views": [
                        {
                            "frame_index": v.frame_index,
                            "box_xyxy": list(v.box_xyxy),
                            "distance_m": v.distance_m,
                            "view_angle_deg": v.view_angle_deg,
                            "area_px": v.area_px,
                            "rank_score": v.rank_score,
                        }
                        for v in s.views
                    ],
                    "cues": [c.to_json_dict() for c in s.cues],
                    "parses": [
                        {
                            "frame_index": p.frame_index,
                            "parser": p.parser,
                            "failure": p.failure,
                            "cues": [c.to_json_dict() for c in p.cues],
                        }
                        for p in s.parses
                    ],
                }
            )
        structures = []
        for st in self.structures:
            key = f"structure_{st.cls.value}{st.id}"
            arrays[f"{key}_center"] = st.center
            arrays[f"{key}_size"] = st.size
            arrays[f"{key}_points"] = st.points
            structures.append(
                {"id": st.id, "class": st.cls.value, "yaw": st.yaw, "score": st.score, "observations": st.observations,
                 "level_change": st.level_change}
            )
        doc = {
            "format": "signscene",
            "version": FORMAT_VERSION,
            "path_voxel_m": self.paths.voxel_m,
            "signs": signs,
            "structures": structures,
            "provenance": self.provenance,
        }
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **arrays)
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            # Fixed timestamps so the same scene gives the same bytes.
            zf.writestr(zipfile.ZipInfo("scene.json", date_time=(1980, 1, 1, 0, 0, 0)), json.dumps(doc, indent=1))
            zf.writestr(zipfile.ZipInfo("arrays.npz", date_time=(1980, 1, 1, 0, 0, 0)), buffer.getvalue())

    @classmethod
    def load(cls, path: str | Path) -> SignScene:
        """Read a ``.signscene`` file written by :meth:`save`."""
        path = Path(path)
        try:
            with zipfile.ZipFile(path) as zf:
                doc = json.loads(zf.read("scene.json"))
                with np.load(io.BytesIO(zf.read("arrays.npz")), allow_pickle=False) as npz:
                    arrays = {k: npz[k] for k in npz.files}
        except FileNotFoundError as exc:
            raise DataError("file not found", path=path) from exc
        except (zipfile.BadZipFile, KeyError, json.JSONDecodeError, ValueError, OSError) as exc:
            raise DataError(f"not a .signscene file ({exc})", path=path) from exc
        if doc.get("format") != "signscene" or doc.get("version") != FORMAT_VERSION:
            raise DataError(f"unsupported format/version {doc.get('format')}/{doc.get('version')}", path=path, field="version")
        try:
            signs = tuple(
                SceneSign(
                    id=int(s["id"]),
                    world_from_sign=arrays[f"sign{s['id']}_pose"],
                    size_m=(float(s["size_m"][0]), float(s["size_m"][1])),
                    observations=int(s["observations"]),
                    text=str(s.get("text", "")),
                    views=tuple(
                        SignView(
                            frame_index=int(v["frame_index"]),
                            box_xyxy=tuple(float(b) for b in v["box_xyxy"]),  # type: ignore[arg-type]
                            distance_m=float(v["distance_m"]),
                            view_angle_deg=float(v["view_angle_deg"]),
                            area_px=float(v["area_px"]),
                            rank_score=float(v["rank_score"]),
                        )
                        for v in s["views"]
                    ),
                    cues=tuple(Cue(**c) for c in s["cues"]),
                    parses=tuple(
                        SignParse(
                            frame_index=int(p["frame_index"]),
                            parser=str(p["parser"]),
                            failure=str(p["failure"]),
                            cues=tuple(Cue(**c) for c in p["cues"]),
                        )
                        for p in s["parses"]
                    ),
                    crops=tuple(arrays[f"sign{s['id']}_crop{j}"] for j in range(int(s["crops"]))),
                )
                for s in doc["signs"]
            )
            structures = tuple(
                SceneStructure(
                    id=int(st["id"]),
                    cls=StructureClass(st["class"]),
                    center=arrays[f"structure_{st['class']}{st['id']}_center"],
                    size=arrays[f"structure_{st['class']}{st['id']}_size"],
                    points=arrays[f"structure_{st['class']}{st['id']}_points"],
                    yaw=float(st["yaw"]),
                    score=float(st["score"]),
                    observations=int(st["observations"]),
                    # Files written before level changes were perceived have none: unknown.
                    level_change=int(st.get("level_change", 0)),
                )
                for st in doc["structures"]
            )
            paths = PathVoxels(voxel_m=float(doc["path_voxel_m"]), keys=arrays["path_keys"], hits=arrays["path_hits"])
        except (KeyError, TypeError, ValueError) as exc:
            raise DataError(f"malformed .signscene content ({exc!r})", path=path) from exc
        return cls(signs=signs, structures=structures, paths=paths, provenance=doc.get("provenance", {}))
