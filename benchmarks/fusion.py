"""Fusion quality and speed of the SignScene builder (issue "Build the SignScene").

Prints one JSON object. Quality is measured on simulated scenarios against the simulator's
ground truth (``annotations/instances.json`` -> ``world``); every error includes the
simulated odometry drift of the recording (the fused scene lives in the odometry frame, the
truth in the true world frame, which coincide at the first frame).

* **signs**, for the ``annotations`` and the ``ocr`` sign detector: a true sign counts when
  its *face* was seen (camera in front of it, within ``sign_max_view_angle_deg``, with at
  least ``sign_min_points`` valid depth pixels within ``max_depth_m``, as fusion needs) in
  at least one frame. Its fused match is the
  nearest fused sign whose normal points the same way (within 90 degrees; the two faces of
  a board are two signs); found when within 1 m. ``sign_position_error_m`` and
  ``sign_normal_error_deg`` are medians over the found signs. ``duplicate_signs`` counts
  fused signs that match no true face within 1 m (``back_face_signs``: on a board, facing
  the other way, i.e. a board seen from behind; ``false_positive_signs``: no board within
  1 m) plus every second, third, ... fused sign matching one true face (``split_signs``).
  A fused sign on one of the world's labelled props (posters, notices: "Free Wi-Fi",
  "Keep left") is a text board, not a navigational sign; it is counted apart in
  ``text_board_signs`` (a sign detector is right to find it; it carries no cues) and not as a
  duplicate.
  The true position is the centre of the board's face (the simulator's sign pose is the
  middle of the board, half its thickness behind the face).
* **structures** (``annotations`` detector): a true structure counts when it covered at
  least ``structure_min_points`` valid depth pixels (within ``max_depth_m``) in a frame; it is found by the fused
  structure whose footprint overlaps its true footprint most, with the right class or not.
* **structures_geometric** (the offline ``geometric`` detector, the default ``--structures``;
  also alone with ``--structures-only``, any detector by ``--structures``): per class
  (escalator, stairs, lift, travelator) precision (fused structures of the class whose
  footprint overlaps a true one of that class, over all fused of the class) and recall
  (visible true structures, as above, overlapped by a fused one of their class); the mean and
  median top-down OBB IoU of each recalled structure with its best-overlapping fused box; and
  up/down accuracy over recalled escalators and stairs (see ``detector_structure_metrics``).
  Simulate with a seed of its own (``--seed``; the query benchmark uses 0) and report the
  tuning seeds and held-out seeds apart.
* **paths**, for the ``seeded`` and ``geometric`` segmenters (and ``annotations``, the true
  path masks, which leaves only what fusion loses): top-down IoU of the fused path
  voxels' xy footprint (rasterised at the voxel size, closed with the 0.35 m ellipse of
  ``render_sign_map``) against the true walkable polygon, both restricted to the *observed
  ground*: the cells where a valid depth pixel (within ``max_depth_m``) hit the ground
  (|z| < 0.2 m) in some frame, closed the same way. This is the union of the camera frusta
  footprints with occlusion (floor behind walls is not "observed"). ``iou_disc`` (under
  ``paths``) restricts to a 12 m disc around the hub instead (it also penalises walkable
  area the recording never saw). Means over scenarios: overall, indoor / outdoor (the
  world's ``outdoor`` flag) and per environment type, with precision and recall.
* **speed** (``frames_per_s``): SceneBuilder.add for every frame plus build, with the
  perception outputs (annotation signs and structures, seeded path masks) precomputed, one
  thread (OMP/OpenBLAS/OpenCV) pinned to one core, best of ``--repeats``; 640x480 RGB with
  the recording's own depth (256x192 LiDAR model unless the dataset is dense).
* **memory** (``peak_mb``): a 2-minute, 30 fps recording (3600 frames) made by walking
  through the timing scenarios one after another (each scenario's world placed 100 m
  further along x, so the map keeps growing), again and again, with small pose
  perturbations per frame (yaw 0.2 deg, 3 cm in x/y, 5 mm in z, normal-distributed).
  ``peak_mb`` is the largest tracemalloc-traced memory retained by the builder after any
  frame (and by the built scene); ``peak_transient_mb`` adds per-frame working arrays.
* **TSDF** (needs open3d): Open3D's VoxelBlockGrid (CPU, tsdf and weight as float32, 8^3
  blocks, truncation 3 voxels) integrates the same depth frames with the same
  poses and voxel size, one thread, in a fresh subprocess: ``tsdf_time_ratio`` is its
  integration time per frame over our add + build on the timing scenarios;
  ``tsdf_memory_ratio`` is its resident-memory growth over ours, both measured the same way
  (RSS growth in a fresh subprocess) over the 3600-frame recording. Its active-block memory
  is reported beside it. (The legacy ScalableTSDFVolume of open3d 0.20 integrated nothing
  here, not even a plane 2 m in front of the camera; ``tsdf.scalable_tsdf`` says so.)

    python benchmarks/fusion.py [--quick] [--dataset DIR] [--jobs 2] [--no-ocr] [--no-tsdf]
    python benchmarks/fusion.py --structures-only [--structures geometric] [--dataset DIR | --seed N]

Without ``--dataset`` a small dataset is simulated into a temporary folder (one scenario of
each of the 9 environment types; ``--quick``: mall_a, mrt and outdoors). With ``--dataset``,
every scenario is used (``--quick``: one scenario from each of three environments spread
over the dataset). The OCR detector takes about 0.5 s per frame.
"""

from __future__ import annotations

import os

if __name__ == "__main__":
    # One thread for numpy's BLAS and OpenMP: must be set before numpy is imported.
    for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

import argparse
import dataclasses
import gc
import json
import platform
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections import Counter, defaultdict
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import shapely
from shapely.geometry import Point, Polygon, shape

from signscene.fuse import FusionConfig, SceneBuilder
from signscene.geometry import backproject_depth, se3, transform_points, yaw_rotation
from signscene.io import Scenario, open_dataset, open_scenario
from signscene.io.annotations import read_annotations
from signscene.perception import create
from signscene.map.scene import PathVoxels, SignScene
from signscene.types import Detection, Frame

SIGN_ID_BASE = 2000
STRUCTURE_ID_BASE = 1000
MATCH_M = 1.0
CLOSE_M = 0.35
DISC_M = 12.0
GROUND_BAND_M = 0.2
LONG_FRAMES = 3600
LONG_SPACING_M = 100.0
TSDF_TRUNC_VOXELS = 3.0
QUICK_ENVS = ("mall_a", "mrt", "outdoors")
TARGETS = {
    "sign_position_error_m": 0.15,
    "sign_normal_error_deg": 8.0,
    "path_iou": 0.8,
    "frames_per_s": 30.0,
    "peak_mb": 50.0,
}


# --- ground truth ---------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class TrueSign:
    id: int
    centre: np.ndarray  # centre of the face (the simulator's pose is the board's middle)
    normal: np.ndarray  # outward face normal, toward the reader


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class TrueStructure:
    id: int
    cls: str
    footprint: Polygon
    level_change: int = 0


def true_signs(world: dict[str, Any]) -> list[TrueSign]:
    out = []
    for s in world["signs"]:
        t = np.asarray(s["world_from_sign"], dtype=np.float64).reshape(4, 4)
        normal = -t[:3, 0]
        face = t[:3, 3] + normal * float(s.get("thickness_m", 0.0)) / 2
        out.append(TrueSign(id=int(s["id"]), centre=face, normal=normal.copy()))
    return out


def box_footprint(centre: Sequence[float], size: Sequence[float], yaw: float) -> Polygon:
    c, s = np.cos(yaw), np.sin(yaw)
    hx, hy = size[0] / 2, size[1] / 2
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return Polygon(local @ np.array([[c, s], [-s, c]]) + np.asarray(centre[:2]))


def text_boards(world: dict[str, Any], margin_m: float = 0.3) -> list[tuple[Polygon, float, float]]:
    """Footprints (grown by ``margin_m``) and z ranges of the world's props that carry text."""
    out = []
    for prop in world.get("props", []):
        if not prop.get("label"):
            continue
        box = prop["box"]
        foot = box_footprint(box["centre"], box["size"], float(box["yaw_rad"])).buffer(margin_m)
        z, dz = float(box["centre"][2]), float(box["size"][2]) / 2 + margin_m
        out.append((foot, z - dz, z + dz))
    return out


def on_text_board(position: np.ndarray, boards: list[tuple[Polygon, float, float]]) -> bool:
    point = Point(float(position[0]), float(position[1]))
    return any(lo <= position[2] <= hi and foot.contains(point) for foot, lo, hi in boards)


def true_structures(world: dict[str, Any]) -> list[TrueStructure]:
    return [
        TrueStructure(
            id=int(s["id"]),
            cls=str(s["structure_class"]),
            footprint=box_footprint(s["box"]["centre"], s["box"]["size"], float(s["box"]["yaw_rad"])),
            level_change=int(s.get("level_change", 0)),
        )
        for s in world["structures"]
    ]


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0))))


# --- metrics --------------------------------------------------------------------------------


def sign_metrics(
    scene: SignScene, truths: list[TrueSign], visible: set[int], boards: list[tuple[Polygon, float, float]] = ()  # type: ignore[assignment]
) -> dict[str, Any]:
    """Per-scenario sign errors, found and duplicate counts (see the module docstring)."""
    fused = [(s.position, s.normal) for s in scene.signs]
    position_errors, normal_errors, found = [], [], 0
    for t in truths:
        if t.id not in visible:
            continue
        same_face = [(float(np.linalg.norm(p - t.centre)), n) for p, n in fused if angle_deg(n, t.normal) < 90.0]
        if not same_face:
            continue
        dist, normal = min(same_face, key=lambda dn: dn[0])
        if dist <= MATCH_M:
            found += 1
            position_errors.append(dist)
            normal_errors.append(angle_deg(normal, t.normal))
    matched: Counter[int] = Counter()
    back_face = false_positive = text_board = 0
    for p, n in fused:
        candidates = [(float(np.linalg.norm(p - t.centre)), t) for t in truths if angle_deg(n, t.normal) < 90.0]
        dist, best = min(candidates, key=lambda dt: dt[0], default=(np.inf, None))
        if best is not None and dist <= MATCH_M:
            matched[best.id] += 1
        elif any(np.linalg.norm(p - t.centre) <= MATCH_M for t in truths):
            back_face += 1
        elif on_text_board(p, boards):
            text_board += 1
        else:
            false_positive += 1
    split = sum(c - 1 for c in matched.values() if c > 1)
    return {
        "signs_true": sum(t.id in visible for t in truths),
        "signs_in_world": len(truths),
        "signs_found": found,
        "signs_fused": len(fused),
        "duplicate_signs": back_face + false_positive + split,
        "back_face_signs": back_face,
        "false_positive_signs": false_positive,
        "split_signs": split,
        "text_board_signs": text_board,
        "position_errors_m": position_errors,
        "normal_errors_deg": normal_errors,
    }


def structure_metrics(scene: SignScene, truths: list[TrueStructure], visible: set[int]) -> dict[str, Any]:
    fused = [(st.cls.value, Polygon(st.corners_xy())) for st in scene.structures]
    found = right = 0
    hits: Counter[int] = Counter()
    for j, (_, poly) in enumerate(fused):
        for t in truths:
            if poly.intersects(t.footprint) and poly.intersection(t.footprint).area > 0:
                hits[j] += 1
    for t in truths:
        if t.id not in visible:
            continue
        overlaps = [(poly.intersection(t.footprint).area, cls) for cls, poly in fused if poly.intersects(t.footprint)]
        overlaps = [o for o in overlaps if o[0] > 0]
        if overlaps:
            found += 1
            right += max(overlaps)[1] == t.cls
    same_class_per_truth = Counter(
        t.id for t in truths for cls, poly in fused if cls == t.cls and poly.intersection(t.footprint).area > 0
    )
    return {
        "structures_true": sum(t.id in visible for t in truths),
        "structures_found": found,
        "structures_right_class": right,
        "structures_fused": len(fused),
        "structures_unmatched": sum(1 for j in range(len(fused)) if hits[j] == 0),
        "structures_split": sum(c - 1 for c in same_class_per_truth.values() if c > 1),
    }


STRUCTURE_CLASSES = ("escalator", "stairs", "lift", "travelator")


def detector_structure_metrics(scene: SignScene, truths: list[TrueStructure], visible: set[int]) -> dict[str, Any]:
    """Per-class counts for a structure detector's fused scene (see ``aggregate_detector``).

    A fused structure is a true positive of its class when its footprint overlaps a true
    structure of that class (any visible or not: a structure seen in a frame it was not
    counted visible in is still there); a visible true structure is recalled when some
    fused structure of its class overlaps it. The OBB IoU of a recalled structure is the
    top-down footprint IoU with the best-overlapping fused box of its class; its direction is
    right when that box's ``level_change`` equals the truth's (escalators and stairs).
    """
    fused = [(st, Polygon(st.corners_xy())) for st in scene.structures]
    out: dict[str, Any] = {c: {"true": 0, "recalled": 0, "fused": 0, "fused_right": 0} for c in STRUCTURE_CLASSES}
    ious: list[float] = []
    direction = {"known": 0, "right": 0, "unknown": 0}
    for st, poly in fused:
        row = out[st.cls.value]
        row["fused"] += 1
        row["fused_right"] += any(t.cls == st.cls.value and poly.intersection(t.footprint).area > 0 for t in truths)
    for t in truths:
        if t.id not in visible:
            continue
        out[t.cls]["true"] += 1
        overlaps = [(poly.intersection(t.footprint).area / poly.union(t.footprint).area, st)
                    for st, poly in fused if st.cls.value == t.cls and poly.intersection(t.footprint).area > 0]
        if not overlaps:
            continue
        iou, st = max(overlaps, key=lambda o: o[0])
        out[t.cls]["recalled"] += 1
        ious.append(iou)
        if t.level_change:
            if st.level_change == 0:
                direction["unknown"] += 1
            else:
                direction["known"] += 1
                direction["right"] += st.level_change == t.level_change
    return {"per_class": out, "obb_iou": ious, "direction": direction}


def aggregate_detector(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Precision and recall per class, mean OBB IoU and up/down accuracy over scenarios."""
    rows = [r["structure_detector"] for r in results]
    per_class = {}
    for c in STRUCTURE_CLASSES:
        n = {k: sum(r["per_class"][c][k] for r in rows) for k in ("true", "recalled", "fused", "fused_right")}
        per_class[c] = {**n, "precision": round(n["fused_right"] / n["fused"], 3) if n["fused"] else None,
                        "recall": round(n["recalled"] / n["true"], 3) if n["true"] else None}
    ious = [v for r in rows for v in r["obb_iou"]]
    d = {k: sum(r["direction"][k] for r in rows) for k in ("known", "right", "unknown")}
    return {"per_class": per_class, "obb_iou_mean": _mean(ious), "obb_iou_median": _median(ious),
            "up_down": {**d, "accuracy": round(d["right"] / d["known"], 3) if d["known"] else None}}


def _closed(grid: np.ndarray, cell_m: float) -> np.ndarray:
    k = max(1, int(round(CLOSE_M / cell_m))) | 1
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    return cv2.morphologyEx(grid.astype(np.uint8), cv2.MORPH_CLOSE, kernel) > 0


def path_metrics(paths: PathVoxels, walkable: Any, observed_cells: np.ndarray) -> dict[str, float]:
    """Top-down IoU of the fused path footprint with the walkable polygon.

    Args:
        paths: fused path voxels.
        walkable: shapely (Multi)Polygon, world xy.
        observed_cells: (N, 2) int64 xy cells (``floor(xy / voxel_m)``) of observed ground.
    """
    cell = paths.voxel_m
    fused = np.unique(paths.keys[:, :2].astype(np.int64), axis=0) if len(paths) else np.zeros((0, 2), np.int64)
    disc = int(np.ceil(DISC_M / cell))
    every = np.concatenate([fused, observed_cells, np.array([[-disc, -disc], [disc, disc]])])
    lo = every.min(axis=0) - 8
    hi = every.max(axis=0) + 8
    shape_rc = (int(hi[1] - lo[1]) + 1, int(hi[0] - lo[0]) + 1)

    def raster(cells: np.ndarray) -> np.ndarray:
        g = np.zeros(shape_rc, dtype=bool)
        g[cells[:, 1] - lo[1], cells[:, 0] - lo[0]] = True
        return g

    pred = _closed(raster(fused), cell)
    observed = _closed(raster(observed_cells), cell)
    ys, xs = np.mgrid[lo[1] : hi[1] + 1, lo[0] : hi[0] + 1]
    cx, cy = (xs + 0.5) * cell, (ys + 0.5) * cell
    truth = shapely.contains_xy(walkable, cx, cy)
    in_disc = cx**2 + cy**2 <= DISC_M**2

    def iou(region: np.ndarray) -> tuple[float, float, float]:
        p, t = pred & region, truth & region
        inter = float((p & t).sum())
        union = float((p | t).sum())
        return (inter / union if union else 1.0, inter / p.sum() if p.any() else 1.0, inter / t.sum() if t.any() else 1.0)

    iou_obs, precision, recall = iou(observed)
    iou_disc, _, _ = iou(in_disc)
    return {"iou": iou_obs, "precision": precision, "recall": recall, "iou_disc": iou_disc,
            "observed_m2": float(observed.sum()) * cell * cell}


def ground_cells(frame: Frame, cell_m: float, max_depth_m: float) -> np.ndarray:
    """(N, 2) xy cells where this frame's valid depth hit the ground (world |z| < band)."""
    depth = np.where(frame.depth <= max_depth_m, frame.depth, 0.0)
    points, _ = backproject_depth(depth, frame.depth_intrinsics)
    world = transform_points(frame.world_from_camera, points)
    world = world[np.abs(world[:, 2]) < GROUND_BAND_M]
    return np.unique(np.floor(world[:, :2] / cell_m).astype(np.int64), axis=0)


# --- per-scenario quality -------------------------------------------------------------------


def evaluate_structures(path: str, name: str, config: FusionConfig) -> dict[str, Any]:
    """Fuse one scenario's structures from detector ``name`` and score them (``--structures-only``)."""
    t_start = time.perf_counter()
    scenario = open_scenario(path)
    ann = read_annotations(path)
    truths = true_structures(ann.world)
    detector = create("structures", name, **({"scenario_dir": path} if name == "annotations" else {}))
    builder = SceneBuilder(config, backends={"structures": name})
    visible: set[int] = set()
    seconds = 0.0
    for position in range(len(scenario)):
        frame = scenario[position]
        ids = cv2.resize(ann.mask(frame.index), frame.depth.shape[::-1], interpolation=cv2.INTER_NEAREST)
        ids = np.where((frame.depth > 0) & (frame.depth <= config.max_depth_m), ids, 0)
        for t in truths:
            if int((ids == STRUCTURE_ID_BASE + t.id).sum()) >= config.structure_min_points:
                visible.add(t.id)
        t0 = time.perf_counter()
        detections = detector.detect_structures(frame)
        seconds += time.perf_counter() - t0
        builder.add(frame, structures=detections)
    return {"path": path, "env": ann.env_type, "frames": len(scenario),
            "structure_detector": detector_structure_metrics(builder.build(), truths, visible),
            "detector_ms_per_frame": round(1000 * seconds / len(scenario), 2),
            "seconds": round(time.perf_counter() - t_start, 1)}


def _evaluate_structures_star(args: tuple[str, str, FusionConfig]) -> dict[str, Any]:
    return evaluate_structures(*args)


def evaluate_scenario(path: str, use_ocr: bool, config: FusionConfig) -> dict[str, Any]:
    """Fuse one scenario with each backend variant and score it against the truth."""
    t_start = time.perf_counter()
    scenario = open_scenario(path)
    ann = read_annotations(path)
    world = ann.world
    signs_truth = true_signs(world)
    structures_truth = true_structures(world)
    detectors = {"annotations": create("signs", "annotations", scenario_dir=path)}
    if use_ocr:
        detectors["ocr"] = create("signs", "ocr")
    structure_detector = create("structures", "annotations", scenario_dir=path)
    geometric = create("structures", "geometric")
    segmenters = {"seeded": create("paths", "seeded"), "geometric": create("paths", "geometric"),
                  "annotations": create("paths", "annotations", scenario_dir=path)}
    sign_builders = {name: SceneBuilder(config, backends={"signs": name}) for name in detectors}
    path_builders = {name: SceneBuilder(config, backends={"paths": name}) for name in segmenters}
    structure_builder = SceneBuilder(config, backends={"structures": "annotations"})
    geometric_builder = SceneBuilder(config, backends={"structures": "geometric"})
    observed = np.zeros((0, 2), np.int64)
    sign_visible: set[int] = set()
    structure_visible: set[int] = set()
    perception_s: Counter[str] = Counter()
    for position in range(len(scenario)):
        frame = scenario[position]
        # Instance ids where the fusion sees them: at the depth resolution, on valid depth.
        ids = cv2.resize(ann.mask(frame.index), frame.depth.shape[::-1], interpolation=cv2.INTER_NEAREST)
        ids = np.where((frame.depth > 0) & (frame.depth <= config.max_depth_m), ids, 0)
        camera = frame.world_from_camera[:3, 3]
        for t in signs_truth:
            count = int((ids == SIGN_ID_BASE + t.id).sum())
            if count >= config.sign_min_points and angle_deg(camera - t.centre, t.normal) <= config.sign_max_view_angle_deg:
                sign_visible.add(t.id)
        for t in structures_truth:
            if int((ids == STRUCTURE_ID_BASE + t.id).sum()) >= config.structure_min_points:
                structure_visible.add(t.id)
        observed = np.unique(np.concatenate([observed, ground_cells(frame, config.path_voxel_m, config.max_depth_m)]), axis=0)
        for name, det in detectors.items():
            t0 = time.perf_counter()
            signs = det.detect_signs(frame)
            perception_s[f"signs_{name}"] += time.perf_counter() - t0
            sign_builders[name].add(frame, signs=signs)
        structure_builder.add(frame, structures=structure_detector.detect_structures(frame))
        t0 = time.perf_counter()
        detections = geometric.detect_structures(frame)
        perception_s["structures_geometric"] += time.perf_counter() - t0
        geometric_builder.add(frame, structures=detections)
        for name, seg in segmenters.items():
            t0 = time.perf_counter()
            mask = seg.segment_paths(frame)
            perception_s[f"paths_{name}"] += time.perf_counter() - t0
            path_builders[name].add(frame, path_mask=mask)
    walkable = shape(world["walkable"])
    return {
        "path": path,
        "env": ann.env_type,
        "outdoor": bool(world.get("outdoor", False)),
        "frames": len(scenario),
        "signs": {name: sign_metrics(b.build(), signs_truth, sign_visible, text_boards(world)) for name, b in sign_builders.items()},
        "structures": structure_metrics(structure_builder.build(), structures_truth, structure_visible),
        "structure_detector": detector_structure_metrics(geometric_builder.build(), structures_truth, structure_visible),
        "paths": {name: path_metrics(b.build().paths, walkable, observed) for name, b in path_builders.items()},
        "perception_ms_per_frame": {k: round(1000 * v / len(scenario), 1) for k, v in perception_s.items()},
        "seconds": round(time.perf_counter() - t_start, 1),
    }


def _evaluate_star(args: tuple[str, bool, FusionConfig]) -> dict[str, Any]:
    return evaluate_scenario(*args)


# --- speed and memory -----------------------------------------------------------------------


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class FrameInputs:
    frame: Frame
    signs: list[Detection]
    structures: list[Detection]
    path_mask: np.ndarray


def precompute(path: str) -> list[FrameInputs]:
    """Every frame of a scenario with its annotation signs/structures and seeded path mask."""
    scenario = open_scenario(path)
    signs = create("signs", "annotations", scenario_dir=path)
    structures = create("structures", "annotations", scenario_dir=path)
    seeded = create("paths", "seeded")
    out = []
    for position in range(len(scenario)):
        frame = scenario[position]
        out.append(FrameInputs(frame=frame, signs=signs.detect_signs(frame),
                               structures=structures.detect_structures(frame), path_mask=seeded.segment_paths(frame)))
    return out


def fuse(inputs: Sequence[FrameInputs], config: FusionConfig) -> SignScene:
    builder = SceneBuilder(config)
    for x in inputs:
        builder.add(x.frame, signs=x.signs, structures=x.structures, path_mask=x.path_mask)
    return builder.build()


def time_fusion(inputs: Sequence[FrameInputs], config: FusionConfig, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        gc.collect()
        t0 = time.perf_counter()
        fuse(inputs, config)
        best = min(best, time.perf_counter() - t0)
    return float(best)


def long_sequence(lengths: Sequence[int], frames: int, seed: int) -> Iterator[tuple[int, int, np.ndarray]]:
    """(scenario, frame position, world_from_world_of_scenario) of the long recording.

    Scenario ``i``'s world is placed ``i * LONG_SPACING_M`` along x; the walk visits every
    frame of scenario 0, then of scenario 1, ..., and starts over, until ``frames`` frames,
    each with its own small rigid perturbation.
    """
    rng = np.random.default_rng(seed)
    order = [(i, p) for i, n in enumerate(lengths) for p in range(n)]
    for k in range(frames):
        i, p = order[k % len(order)]
        dyaw = np.deg2rad(0.2) * rng.standard_normal()
        dt = rng.standard_normal(3) * np.array([0.03, 0.03, 0.005])
        offset = se3(yaw_rotation(dyaw), dt + np.array([i * LONG_SPACING_M, 0.0, 0.0]))
        yield i, p, offset


def _moved(frame: Frame, offset: np.ndarray, k: int) -> Frame:
    return dataclasses.replace(frame, index=k, timestamp=k / 30.0, world_from_camera=offset @ frame.world_from_camera)


def fuse_long(scenarios: list[list[FrameInputs]], config: FusionConfig, seed: int, *, trace: bool) -> dict[str, Any]:
    """Feed the builder the 3600-frame recording; with ``trace``, track its memory."""
    gc.collect()
    if trace:
        tracemalloc.start()
        base = tracemalloc.get_traced_memory()[0]
    peak_retained = 0
    t0 = time.perf_counter()
    builder = SceneBuilder(config)
    for k, (i, p, offset) in enumerate(long_sequence([len(s) for s in scenarios], LONG_FRAMES, seed)):
        x = scenarios[i][p]
        builder.add(_moved(x.frame, offset, k), signs=x.signs, structures=x.structures, path_mask=x.path_mask)
        if trace and k % 10 == 0:
            peak_retained = max(peak_retained, tracemalloc.get_traced_memory()[0] - base)
    scene = builder.build()
    seconds = time.perf_counter() - t0
    out: dict[str, Any] = {"frames": LONG_FRAMES, "seconds": round(seconds, 2), "frames_per_s": round(LONG_FRAMES / seconds, 1),
                           "signs": len(scene.signs), "structures": len(scene.structures), "path_voxels": len(scene.paths)}
    if trace:
        with_scene, peak = tracemalloc.get_traced_memory()
        del scene
        gc.collect()
        builder_only = tracemalloc.get_traced_memory()[0]
        tracemalloc.stop()
        peak_retained = max(peak_retained, with_scene - base)
        out.update(peak_mb=round(peak_retained / 2**20, 2), builder_mb=round((builder_only - base) / 2**20, 2),
                   builder_and_scene_mb=round((with_scene - base) / 2**20, 2),
                   peak_transient_mb=round((peak - base) / 2**20, 2))
    return out


# --- TSDF comparison (subprocess) ---------------------------------------------------------------


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _pin_one_core() -> None:
    cv2.setNumThreads(1)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


def tsdf_worker(spec: dict[str, Any]) -> dict[str, Any]:
    """Runs in a fresh process: Open3D TSDF timings/memory, or ours by RSS (``spec["engine"]``)."""
    _pin_one_core()
    voxel, max_depth = float(spec["voxel_m"]), float(spec["max_depth_m"])
    if spec["engine"] == "signscene":
        config = FusionConfig(**spec["fusion"])
        scenarios = [precompute(p) for p in spec["scenarios"]]
        gc.collect()
        before = rss_mb()
        builder = SceneBuilder(config)
        for k, (i, p, offset) in enumerate(long_sequence([len(s) for s in scenarios], LONG_FRAMES, spec["seed"])):
            x = scenarios[i][p]
            builder.add(_moved(x.frame, offset, k), signs=x.signs, structures=x.structures, path_mask=x.path_mask)
        scene = builder.build()
        gc.collect()
        return {"rss_growth_mb": round(rss_mb() - before, 2), "path_voxels": len(scene.paths)}

    import open3d as o3d
    import open3d.core as o3c

    device = o3c.Device("CPU:0")
    block_res = 8
    bytes_per_voxel = 8  # tsdf and weight, float32

    def load(path: str) -> list[tuple[Any, Any, Any]]:
        scenario = open_scenario(path)
        frames = []
        for position in range(len(scenario)):
            f = scenario[position]
            k = f.depth_intrinsics
            depth = o3d.t.geometry.Image(o3c.Tensor(np.ascontiguousarray(f.depth.astype(np.float32))))
            intrinsic = o3c.Tensor(np.array([[k.fx, 0.0, k.cx], [0.0, k.fy, k.cy], [0.0, 0.0, 1.0]]), o3c.float64)
            frames.append((depth, intrinsic, f.world_from_camera))
        return frames

    def grid() -> Any:
        # A small initial block count: the hash map grows as needed, so memory is what is used.
        return o3d.t.geometry.VoxelBlockGrid(attr_names=("tsdf", "weight"), attr_dtypes=(o3c.float32, o3c.float32),
                                             attr_channels=((1), (1)), voxel_size=voxel, block_resolution=block_res,
                                             block_count=1000, device=device)

    def integrate(vbg: Any, depth: Any, intrinsic: Any, world_from_camera: np.ndarray) -> None:
        extrinsic = o3c.Tensor(np.linalg.inv(world_from_camera), o3c.float64)
        blocks = vbg.compute_unique_block_coordinates(depth, intrinsic, extrinsic, 1.0, max_depth, TSDF_TRUNC_VOXELS)
        vbg.integrate(blocks, depth, intrinsic, extrinsic, 1.0, max_depth, TSDF_TRUNC_VOXELS)

    out: dict[str, Any] = {"open3d": o3d.__version__, "engine": "VoxelBlockGrid (CPU, tsdf + weight float32, 8^3 blocks, truncation 3 voxels)",
                           "scalable_tsdf": _scalable_tsdf_check(o3d)}
    # Time: one grid per timing scenario, integration only (no mesh extraction).
    total_s, total_frames = 0.0, 0
    for path in spec["timing_scenarios"]:
        frames = load(path)
        best = np.inf
        for _ in range(int(spec["repeats"])):
            vbg = grid()
            t0 = time.perf_counter()
            for depth, intrinsic, world_from_camera in frames:
                integrate(vbg, depth, intrinsic, world_from_camera)
            best = min(best, time.perf_counter() - t0)
        total_s += best
        total_frames += len(frames)
    out["ms_per_frame"] = round(1000 * total_s / total_frames, 3)
    # Memory: the 3600-frame recording.
    scenarios = [load(p) for p in spec["scenarios"]]
    gc.collect()
    before = rss_mb()
    vbg = grid()
    t0 = time.perf_counter()
    for i, p, offset in long_sequence([len(s) for s in scenarios], LONG_FRAMES, spec["seed"]):
        depth, intrinsic, world_from_camera = scenarios[i][p]
        integrate(vbg, depth, intrinsic, offset @ world_from_camera)
    out["long_s"] = round(time.perf_counter() - t0, 2)
    out["rss_growth_mb"] = round(rss_mb() - before, 2)
    hashmap = vbg.hashmap()
    out["active_blocks"] = int(hashmap.size())
    out["capacity_blocks"] = int(hashmap.capacity())
    out["active_mb"] = round(hashmap.size() * block_res**3 * bytes_per_voxel / 2**20, 2)
    out["allocated_mb"] = round(hashmap.capacity() * block_res**3 * bytes_per_voxel / 2**20, 2)
    return out


def _scalable_tsdf_check(o3d: Any) -> str:
    """Whether the legacy ScalableTSDFVolume integrates a plane 2 m ahead (it did not, in 0.20)."""
    integration = o3d.pipelines.integration
    depth = np.full((192, 256), 2.0, np.float32)
    rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
        o3d.geometry.Image(np.zeros((192, 256, 3), np.uint8)), o3d.geometry.Image(depth), depth_scale=1.0,
        depth_trunc=10.0, convert_rgb_to_intensity=False)
    volume = integration.ScalableTSDFVolume(voxel_length=0.1, sdf_trunc=0.3,
                                            color_type=integration.TSDFVolumeColorType.NoColor)
    volume.integrate(rgbd, o3d.camera.PinholeCameraIntrinsic(256, 192, 200.0, 200.0, 127.5, 95.5), np.eye(4))
    voxels = len(volume.extract_voxel_point_cloud().points)
    if voxels:
        return f"works ({voxels} voxels for a plane test), not used"
    return "integrated nothing for a plane 2 m ahead (0 voxels), so not used; VoxelBlockGrid is"


def run_worker(spec: dict[str, Any]) -> dict[str, Any]:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, __file__, "--tsdf-worker", json.dumps(spec)], capture_output=True, text=True,
                          env=env, check=False)
    if proc.returncode != 0:
        return {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else f"exit {proc.returncode}"}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def open3d_status() -> str:
    proc = subprocess.run([sys.executable, "-c", "import open3d"], capture_output=True, text=True, check=False)
    if proc.returncode == 0:
        return ""
    lines = proc.stderr.strip().splitlines()
    return lines[-1] if lines else f"import open3d exited {proc.returncode}"


# --- dataset --------------------------------------------------------------------------------


def scenario_paths(args: argparse.Namespace, tmp: Path) -> tuple[list[str], dict[str, Any]]:
    if args.dataset:
        dataset = open_dataset(args.dataset)
        envs = [e for e in dataset.environments if e.scenarios]
        if args.quick:
            picks = sorted({0, len(envs) // 2, len(envs) - 1})
            paths = [str(next(iter(envs[i].scenarios.values()))) for i in picks]
        else:
            paths = [str(p) for p in dataset.scenario_paths]
        return paths, {"root": str(dataset.root), "simulated_here": False}
    from signscene.sim.dataset import ENV_ORDER, DatasetConfig, simulate_dataset

    env_types = QUICK_ENVS if args.quick else tuple(e.value for e in ENV_ORDER)
    config = DatasetConfig(seed=args.seed, env_types=env_types, scenarios_per_env=1, tasks_per_env=0)
    t0 = time.perf_counter()
    simulate_dataset(tmp, config, jobs=args.jobs)
    paths = [str(p) for p in open_dataset(tmp).scenario_paths]
    return paths, {"root": "(temporary)", "simulated_here": True, "seed": args.seed,
                   "simulate_seconds": round(time.perf_counter() - t0, 1)}


def pick_timing(results: list[dict[str, Any]], count: int) -> list[str]:
    """One scenario per environment type, outdoors and indoors alike, up to ``count``."""
    seen: dict[str, str] = {}
    for r in results:
        seen.setdefault(r["env"], r["path"])
    picks = list(seen.values())
    outdoor = [r["path"] for r in results if r["outdoor"]]
    if outdoor and not any(p in outdoor for p in picks[:count]):
        picks.insert(count - 1, outdoor[0])
    return picks[:count]


# --- aggregation ----------------------------------------------------------------------------


def _median(values: list[float]) -> float | None:
    return round(float(np.median(values)), 4) if values else None


def _mean(values: list[float]) -> float | None:
    return round(float(np.mean(values)), 4) if values else None


def aggregate_signs(results: list[dict[str, Any]], name: str) -> dict[str, Any]:
    rows = [r["signs"][name] for r in results if name in r["signs"]]
    pos = [e for r in rows for e in r["position_errors_m"]]
    nrm = [e for r in rows for e in r["normal_errors_deg"]]
    out = {
        "scenarios": len(rows),
        "sign_position_error_m": _median(pos),
        "sign_normal_error_deg": _median(nrm),
        "sign_position_error_m_p90": round(float(np.percentile(pos, 90)), 4) if pos else None,
        "sign_normal_error_deg_p90": round(float(np.percentile(nrm, 90)), 4) if nrm else None,
    }
    for key in ("signs_found", "signs_true", "signs_in_world", "signs_fused", "duplicate_signs", "back_face_signs",
                "false_positive_signs", "split_signs", "text_board_signs"):
        out[key] = sum(r[key] for r in rows)
    out["missed"] = [Path(r["path"]).name for r in results if name in r["signs"]
                     and r["signs"][name]["signs_found"] < r["signs"][name]["signs_true"]]
    return out


def aggregate_paths(results: list[dict[str, Any]], name: str) -> dict[str, Any]:
    def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
        m = [r["paths"][name] for r in rows]
        return {"iou": _mean([x["iou"] for x in m]), "precision": _mean([x["precision"] for x in m]),
                "recall": _mean([x["recall"] for x in m]), "iou_disc": _mean([x["iou_disc"] for x in m]),
                "scenarios": len(m)}

    by_env: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in results:
        by_env[r["env"]].append(r)
    return {
        "overall": summary(results),
        "indoor": summary([r for r in results if not r["outdoor"]]),
        "outdoor": summary([r for r in results if r["outdoor"]]),
        "by_env": {env: summary(rows) for env, rows in by_env.items()},
    }


def per_scenario(r: dict[str, Any]) -> dict[str, Any]:
    p = Path(r["path"])
    return {
        "scenario": f"{p.parent.name}/{p.name}",
        "env": r["env"],
        "signs": {n: f"{m['signs_found']}/{m['signs_true']} found, {m['duplicate_signs']} dup "
                     f"({m['back_face_signs']} back, {m['false_positive_signs']} fp, {m['split_signs']} split), "
                     f"{m['text_board_signs']} text boards"
                  for n, m in r["signs"].items()},
        "structures": f"{r['structures']['structures_right_class']}/{r['structures']['structures_true']} right class, "
                      f"{r['structures']['structures_fused']} fused",
        "path_iou": {n: round(m["iou"], 3) for n, m in r["paths"].items()},
    }


def targets(report: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, s in report["signs"].items():
        pos, nrm = s["sign_position_error_m"], s["sign_normal_error_deg"]
        out[f"sign_position_error_m<{TARGETS['sign_position_error_m']} ({name})"] = pos is not None and pos < TARGETS["sign_position_error_m"]
        out[f"sign_normal_error_deg<{TARGETS['sign_normal_error_deg']} ({name})"] = nrm is not None and nrm < TARGETS["sign_normal_error_deg"]
        out[f"every_sign_found ({name})"] = s["signs_found"] == s["signs_true"]
        out[f"no_duplicate_signs ({name})"] = s["duplicate_signs"] == 0
    st = report["structures"]
    out["structures_right_class"] = st["structures_right_class"] == st["structures_true"]
    for name, p in report["path_iou"].items():
        if name == "annotations":
            continue  # true masks: a reference for what fusion alone loses, not a pipeline
        for group in ("overall", "indoor", "outdoor"):
            v = p[group]["iou"]
            if v is not None:
                out[f"path_iou>={TARGETS['path_iou']} ({name}, {group})"] = v >= TARGETS["path_iou"]
    out[f"frames_per_s>={TARGETS['frames_per_s']}"] = report["frames_per_s"] >= TARGETS["frames_per_s"]
    out[f"peak_mb<{TARGETS['peak_mb']}"] = report["peak_mb"] < TARGETS["peak_mb"]
    return out


# --- main -----------------------------------------------------------------------------------


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", help="an existing dataset (SiGNgapore layout with annotations/)")
    ap.add_argument("--quick", action="store_true", help="three scenarios")
    ap.add_argument("--jobs", type=int, default=2, help="processes for simulation and the quality pass")
    ap.add_argument("--no-ocr", action="store_true", help="skip the ocr sign detector variant (slow)")
    ap.add_argument("--no-tsdf", action="store_true", help="skip the Open3D TSDF comparison")
    ap.add_argument("--timing-scenarios", type=int, default=None, help="scenarios for speed and memory (default 4, quick 2)")
    ap.add_argument("--repeats", type=int, default=None, help="timing repeats, best kept (default 3)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--structures", default="geometric",
                    help="structure detector scored with --structures-only (default: geometric)")
    ap.add_argument("--structures-only", action="store_true",
                    help="only score --structures: per-class precision and recall, OBB IoU, up/down accuracy")
    ap.add_argument("--tsdf-worker", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.tsdf_worker:
        print(json.dumps(tsdf_worker(json.loads(args.tsdf_worker))))
        return
    if args.structures_only:
        start = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="signscene-fusion-") as tmp:
            paths, dataset_info = scenario_paths(args, Path(tmp))
            work = [(p, args.structures, FusionConfig()) for p in paths]
            if args.jobs > 1:
                with ProcessPoolExecutor(max_workers=args.jobs) as pool:
                    results = list(pool.map(_evaluate_structures_star, work))
            else:
                results = [_evaluate_structures_star(w) for w in work]
        print(json.dumps({"benchmark": "fusion --structures-only", "structures": args.structures,
                          "dataset": dict(dataset_info, scenarios=len(results)),
                          **aggregate_detector(results),
                          "detector_ms_per_frame": _mean([r["detector_ms_per_frame"] for r in results]),
                          "seconds": round(time.perf_counter() - start, 1)}, indent=1))
        return
    start = time.perf_counter()
    config = FusionConfig()
    n_timing = args.timing_scenarios or (2 if args.quick else 4)
    repeats = args.repeats or 3
    with tempfile.TemporaryDirectory(prefix="signscene-fusion-") as tmp:
        paths, dataset_info = scenario_paths(args, Path(tmp))
        work = [(p, not args.no_ocr, config) for p in paths]
        if args.jobs > 1:
            with ProcessPoolExecutor(max_workers=args.jobs) as pool:
                results = list(pool.map(_evaluate_star, work))
        else:
            results = [_evaluate_star(w) for w in work]
        quality_s = time.perf_counter() - start

        # Speed and memory: this process alone, one thread on one core.
        _pin_one_core()
        timing_paths = pick_timing(results, n_timing)
        inputs = [precompute(p) for p in timing_paths]
        first = inputs[0][0].frame
        fuse_s = [time_fusion(x, config, repeats) for x in inputs]
        frames = sum(len(x) for x in inputs)
        fps = frames / sum(fuse_s)
        long_speed = fuse_long(inputs, config, args.seed, trace=False)
        long_memory = fuse_long(inputs, config, args.seed, trace=True)
        del inputs
        gc.collect()

        tsdf: dict[str, Any]
        problem = "skipped (--no-tsdf)" if args.no_tsdf else open3d_status()
        if problem:
            tsdf = {"unavailable": problem}
        else:
            spec = {"voxel_m": config.path_voxel_m, "max_depth_m": config.max_depth_m, "seed": args.seed,
                    "repeats": repeats, "scenarios": timing_paths, "timing_scenarios": timing_paths,
                    "fusion": dataclasses.asdict(config)}
            tsdf = run_worker(dict(spec, engine="open3d"))
            ours = run_worker(dict(spec, engine="signscene"))
            tsdf["signscene_rss_growth_mb"] = ours.get("rss_growth_mb", ours.get("error"))

    ms_per_frame = 1000 * sum(fuse_s) / frames
    tsdf_time_ratio = tsdf_memory_ratio = None
    if "ms_per_frame" in tsdf:
        tsdf_time_ratio = round(tsdf["ms_per_frame"] / ms_per_frame, 3)
    if "rss_growth_mb" in tsdf and isinstance(tsdf.get("signscene_rss_growth_mb"), float):
        tsdf_memory_ratio = round(tsdf["rss_growth_mb"] / max(tsdf["signscene_rss_growth_mb"], 1e-3), 3)
        tsdf["active_mb_over_our_peak_mb"] = round(tsdf["active_mb"] / long_memory["peak_mb"], 3)

    signs = {name: aggregate_signs(results, name) for name in results[0]["signs"]}
    structures = {k: sum(r["structures"][k] for r in results) for k in results[0]["structures"]}
    right_fraction = structures["structures_right_class"] / structures["structures_true"] if structures["structures_true"] else None
    paths_report = {name: aggregate_paths(results, name) for name in results[0]["paths"]}
    report: dict[str, Any] = {
        "benchmark": "fusion",
        "dataset": dict(dataset_info, scenarios=len(results), rgb=f"{first.intrinsics.width}x{first.intrinsics.height}",
                        depth=f"{first.depth.shape[1]}x{first.depth.shape[0]}",
                        envs=sorted({r["env"] for r in results})),
        "frames_per_s": round(fps, 1),
        "fusion_ms_per_frame": round(ms_per_frame, 3),
        "timing": {"scenarios": [str(Path(p).relative_to(Path(p).parent.parent)) for p in timing_paths],
                   "frames": frames, "repeats": repeats, "threads": 1,
                   "inputs": "annotation signs and structures, seeded path masks (precomputed)"},
        "peak_mb": long_memory["peak_mb"],
        "long_recording": {**long_memory, "frames_per_s": long_speed["frames_per_s"], "seconds": long_speed["seconds"]},
        "tsdf_time_ratio": tsdf_time_ratio,
        "tsdf_memory_ratio": tsdf_memory_ratio,
        "tsdf": tsdf,
        "sign_position_error_m": {n: s["sign_position_error_m"] for n, s in signs.items()},
        "sign_normal_error_deg": {n: s["sign_normal_error_deg"] for n, s in signs.items()},
        "signs_found": {n: s["signs_found"] for n, s in signs.items()},
        "signs_true": {n: s["signs_true"] for n, s in signs.items()},
        "duplicate_signs": {n: s["duplicate_signs"] for n, s in signs.items()},
        "signs": signs,
        "structures_found_right_class": None if right_fraction is None else round(right_fraction, 4),
        "structures": structures,
        "structures_geometric": aggregate_detector(results),
        "path_iou": {name: {g: p[g]["iou"] for g in ("overall", "indoor", "outdoor")} for name, p in paths_report.items()},
        "paths": paths_report,
        "per_scenario": [per_scenario(r) for r in results],
        "perception_ms_per_frame": {k: _mean([r["perception_ms_per_frame"][k] for r in results])
                                    for k in results[0]["perception_ms_per_frame"]},
        "machine": {"python": platform.python_version(), "cpu_count": os.cpu_count(), "machine": platform.machine(),
                    "load_average_1m": round(os.getloadavg()[0], 2)},
        "seconds": {"quality": round(quality_s, 1), "total": round(time.perf_counter() - start, 1)},
    }
    report["targets"] = targets({**report, "signs": signs, "structures": structures, "path_iou": paths_report})
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
