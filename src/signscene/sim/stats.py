"""How hard a simulated dataset is, measured from what the simulator wrote.

:func:`difficulty_statistics` reads each scenario's ``annotations/`` (the world, the queries,
the instance masks, and ``effects.json`` where the recording has one), its ``odometry.csv`` and
``camera_matrix.csv``, and the dataset's ``sim.json``; it never reads a preset's parameters.

* ``branch_separation_deg``: for each sign board, the smallest bearing gap (seen from the board,
  as a reader matches arrows to branches) between two path branches of its junction (an L-shaped
  branch counts with its exit and its corner); ``min``, ``p10`` and ``median`` over boards.
* ``arrow_error_deg``: for each (board, branch) shown with a single arrow, the gap between the
  arrow's bearing and the branch exit's; ``median``, ``p90``, ``max``.
* ``branches_entered_fraction``: of the branches other than the arrival, the share the camera
  entered (a path: at least 1 m past its entry point, within its width; a structure: within
  1.5 m of its foot). Camera positions are the true ones of ``effects.json``, else odometry.
* ``occluded_sign_view_fraction``: of the (frame, board) views that face the camera and whose
  front face projects onto at least 0.4 % of the image, the share where the board's mask covers
  less than 90 % of the projected face (hidden by a person, pillar, wall or prop).
* ``distractor_boards_per_scenario`` / ``people_per_scenario``: distractor boards (ads, screens)
  and people seen in at least one frame's mask, per scenario.
* ``motion_blur_fraction``: frames blurred by at least :data:`BLUR_MIN_PX` pixels.
* ``options_per_query``: the lettered options of each query's ``VQA/query.json``; ``min`` and
  ``mean`` over queries; ``queries_with_4_options``: the share of queries with four (the
  paper's number; ``realistic`` and ``hard`` aim at every query).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.path import Path as PixelPath
from shapely.geometry import LineString, Point

from signscene.errors import DataError
from signscene.instructions import InstructionKind, meaning
from signscene.io import open_scenario
from signscene.io.annotations import Annotations, read_annotations
from signscene.sim.distractors import DISTRACTOR_KINDS
from signscene.sim.instances import InstanceKind, encode_instance
from signscene.sim.sign_rules import angle_diff, branch_bearings
from signscene.sim.world import BranchKind, SignBoard, World
from signscene.types import Intrinsics

__all__ = ["difficulty_statistics", "scenario_statistics", "BLUR_MIN_PX", "OCCLUDED_BELOW",
           "MIN_VIEW_AREA"]

BLUR_MIN_PX = 1.5
"""A frame counts as motion-blurred from this smear length on."""
OCCLUDED_BELOW = 0.9
"""A board view is occluded when its mask covers less than this share of its projected face."""
MIN_VIEW_AREA = 0.004
"""A board view counts from this share of the image on (as a readable sign, ``record.py``)."""


def _separation(world: World, sign: SignBoard) -> float | None:
    bearings = []
    for br in world.branches:
        if br.kind is not BranchKind.PATH:
            continue
        b = branch_bearings(br, sign.world_from_sign)
        bearings.append([b.exit_rad] if b.first_leg_rad is None else [b.exit_rad, b.first_leg_rad])
    gaps = [min(angle_diff(a, c) for a in bearings[i] for c in bearings[j])
            for i in range(len(bearings)) for j in range(i + 1, len(bearings))]
    return math.degrees(min(gaps)) if gaps else None


def _arrow_errors(world: World, sign: SignBoard) -> list[float]:
    out = []
    for bid, instr in sorted({(r.branch_id, r.instruction) for r in sign.rows if r.branch_id is not None},
                             key=lambda x: (x[0], x[1].value)):
        m = meaning(instr)
        br = world.branches[bid]
        if m.kind is not InstructionKind.ARROW or m.bearing_rad is None or br.kind is not BranchKind.PATH:
            continue
        out.append(math.degrees(angle_diff(branch_bearings(br, sign.world_from_sign).exit_rad, m.bearing_rad)))
    return out


def _entered(world: World, positions: np.ndarray) -> tuple[int, int]:
    entered = total = 0
    for br in world.branches:
        if br.id == world.arrival_branch_id:
            continue
        total += 1
        if br.kind is BranchKind.STRUCTURE:
            d = np.linalg.norm(positions[:, :2] - np.asarray(br.entry_point[:2]), axis=1)
            entered += bool((d <= 1.5).any())
            continue
        line = LineString(br.centreline_xy)
        start = line.project(Point(br.entry_point[:2]))
        for xy in positions[:, :2]:
            p = Point(xy)
            if line.project(p) >= start + 1.0 and line.distance(p) <= br.width_m / 2:
                entered += 1
                break
    return entered, total


def _face_polygon(sign: SignBoard, camera_from_world: np.ndarray, k: Intrinsics) -> np.ndarray | None:
    t = sign.world_from_sign
    local = np.array([[-sign.thickness_m / 2, sy * sign.width_m / 2, sz * sign.height_m / 2, 1.0]
                      for sy, sz in ((1, 1), (-1, 1), (-1, -1), (1, -1))])
    cam = (camera_from_world @ t @ local.T).T[:, :3]
    if (cam[:, 2] <= 0.1).any():
        return None
    return np.stack([k.fx * cam[:, 0] / cam[:, 2] + k.cx, k.fy * cam[:, 1] / cam[:, 2] + k.cy], axis=1)


def _pixels_inside(quad: np.ndarray, width: int, height: int) -> int:
    """How many pixel centres of a width x height image lie inside the polygon ``quad`` (N, 2)."""
    lo = np.clip(np.floor(quad.min(axis=0)), 0, [width - 1, height - 1]).astype(int)
    hi = np.clip(np.ceil(quad.max(axis=0)), 0, [width - 1, height - 1]).astype(int)
    if (hi < lo).any():
        return 0
    uu, vv = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1))
    return int(PixelPath(quad).contains_points(np.stack([uu.ravel(), vv.ravel()], axis=1)).sum())


def _views(world: World, masks: Annotations, poses: np.ndarray, k: Intrinsics, frame_ids: list[int]) -> tuple[int, int]:
    views = occluded = 0
    min_px = MIN_VIEW_AREA * k.width * k.height
    for fid, pose in zip(frame_ids, poses, strict=True):
        camera_from_world = np.linalg.inv(pose)
        ids = None
        for sign in world.signs:
            if sign.face_normal @ (pose[:3, 3] - sign.centre) <= 0:
                continue
            quad = _face_polygon(sign, camera_from_world, k)
            if quad is None:
                continue
            area = _pixels_inside(quad, k.width, k.height)
            if area < min_px:
                continue
            if ids is None:
                ids = masks.mask(fid)
            views += 1
            seen = int((ids == encode_instance(InstanceKind.SIGN, sign.id)).sum())
            occluded += seen < OCCLUDED_BELOW * area
    return views, occluded


def scenario_statistics(scenario_dir: str | Path) -> dict[str, Any]:
    """The raw per-scenario numbers behind :func:`difficulty_statistics`.

    Raises:
        DataError: the scenario has no ``annotations/`` (it was not simulated).
    """
    root = Path(scenario_dir)
    ann = read_annotations(root)
    if ann.world is None:
        raise DataError("no simulator world in annotations/instances.json", path=root)
    world = World.from_json_dict(ann.world)
    sc = open_scenario(root)
    k = sc.intrinsics
    frame_ids = [int(f) for f in sc.frame_ids]
    poses = np.asarray(sc.world_from_camera)
    blurred = 0
    effects_path = root / "annotations" / "effects.json"
    if effects_path.exists():
        effects = json.loads(effects_path.read_text(encoding="utf-8"))
        by_index = {int(f["index"]): f for f in effects["frames"]}
        poses = np.stack([np.asarray(by_index[f]["world_from_camera"], dtype=np.float64) for f in frame_ids])
        blurred = sum(float(by_index[f]["motion_blur_px"]) >= BLUR_MIN_PX for f in frame_ids)
    seen = list(ann.instances.values())
    distractor_ids = {p.id for p in world.props if p.kind in DISTRACTOR_KINDS}
    entered, branches = _entered(world, poses[:, :3, 3])
    views, occluded = _views(world, ann, poses, k, frame_ids)
    options = 0 if sc.query is None else len(sc.query.options)
    return {
        "separations_deg": [s for sign in world.signs if (s := _separation(world, sign)) is not None],
        "arrow_errors_deg": [e for sign in world.signs for e in _arrow_errors(world, sign)],
        "branches_entered": entered, "branches": branches,
        "sign_views": views, "occluded_sign_views": occluded,
        "distractor_boards": sum(v.get("kind") == InstanceKind.PROP.value and v.get("object_id") in distractor_ids
                                 for v in seen),
        "people": sum(v.get("kind") == InstanceKind.PERSON.value for v in seen),
        "frames": len(frame_ids), "blurred_frames": blurred,
        "queries": len(ann.queries),
        "options_per_query": [options] * len(ann.queries),
    }


def _summary(values: list[float], keys: dict[str, float]) -> dict[str, float | None]:
    if not values:
        return {name: None for name in keys}
    return {name: round(float(np.percentile(values, q)), 3) for name, q in keys.items()}


def difficulty_statistics(root: str | Path) -> dict[str, Any]:
    """The ``difficulty`` block of ``signscene info --json`` for a simulated dataset (module docstring).

    Raises:
        DataError: ``root`` holds no simulated scenario.
    """
    root = Path(root)
    scenarios = sorted(p.parent for p in root.glob("E*/S*/annotations") if p.is_dir())
    if not scenarios:
        raise DataError("no simulated scenario (E*/S*/annotations/) under this folder", path=root)
    per = [scenario_statistics(s) for s in scenarios]
    meta_path = root / "sim.json"
    preset = None
    if meta_path.exists():
        preset = json.loads(meta_path.read_text(encoding="utf-8")).get("config", {}).get("difficulty", "easy")
    n = len(per)
    options = [o for p in per for o in p["options_per_query"]]

    def total(key: str) -> int:
        return sum(int(p[key]) for p in per)

    def share(a: str, b: str) -> float | None:
        return round(total(a) / total(b), 4) if total(b) else None

    return {
        "preset": preset,
        "scenarios": n,
        "queries": total("queries"),
        "branch_separation_deg": _summary([v for p in per for v in p["separations_deg"]],
                                          {"min": 0, "p10": 10, "median": 50}),
        "arrow_error_deg": _summary([v for p in per for v in p["arrow_errors_deg"]],
                                    {"median": 50, "p90": 90, "max": 100}),
        "branches_entered_fraction": share("branches_entered", "branches"),
        "occluded_sign_view_fraction": share("occluded_sign_views", "sign_views"),
        "distractor_boards_per_scenario": round(total("distractor_boards") / n, 3),
        "people_per_scenario": round(total("people") / n, 3),
        "motion_blur_fraction": share("blurred_frames", "frames"),
        "options_per_query": {"min": min(options), "mean": round(float(np.mean(options)), 3)} if options
        else {"min": None, "mean": None},
        "queries_with_4_options": round(sum(o >= 4 for o in options) / len(options), 4) if options else None,
    }
