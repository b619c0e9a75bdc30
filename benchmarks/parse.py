"""Sign parsing accuracy and speed of the offline parser on boards it was not built from.

Boards come from the simulator's standalone painter (:func:`signscene.sim.boards.random_board`:
12 design families, 6 layouts, invented names). The parser's classifier was built from
``signscene.assets.symbols.draw_symbol`` art and ``signscene.signs.symbol_art``; the simulator's
families draw held-out art (:mod:`signscene.sim.artwork`), split by symbol style:

* **dev** families (styles chevron_line, disc, outline): failures there may be looked at;
* **test** families (every other style): nobody tunes on them;
* **seen**: the same painter, every family, with the symbols drawn by ``draw_symbol`` (the
  training pool's reference art): the control.

Measures (one JSON object):

* ``seen_family_accuracy``, ``held_out_family_accuracy`` (test), ``held_out_dev_family_accuracy``:
  frontal crops (row height 48 px), parsed with ``OfflineSignParser().parse``;
* ``held_out_photo_accuracy``: whole 960x720 photos of test-family boards
  (:func:`signscene.sim.photos.random_photo`: clutter, up to 30 degrees off-axis, uneven
  light, blur, noise, JPEG) parsed as ``signscene parse PHOTO`` does
  (:func:`signscene.signs.photo.read_photo`); ``held_out_photo_found`` is the share of photos
  where the board found overlaps the true one by IoU >= 0.8, ``held_out_photo_rectified``
  where every corner is within 2% of the board's diagonal;
* ``head_on`` / ``oblique45`` / ``merged`` (and the table 2 ``parse_success_*`` for ours
  and the offline Agrawal / ReasonNav baselines): test-family boards seen by a pinhole camera
  in 3D, rectified with a perturbed pose and parsed (one view head-on, one at 45 degrees,
  ``--views`` random views merged);
* ``seconds_per_sign``: mean wall time to find and parse one 960x720 photo on one core
  (``cpu_seconds_per_sign``: its process CPU time, the same on an idle core and steadier on
  a shared machine).

Accuracy is cue recall: the share of true (location, instruction) pairs read right,
locations matched as in :func:`signscene.signs.metrics.score_sign`; precision is the share of
parsed cues that are right. ``per_layout`` (test families) and ``per_family`` (test and dev)
are frontal-crop accuracies.

Usage:
    python benchmarks/parse.py [--signs 30] [--seed 0] [--quick] [--jobs 1]
    python benchmarks/parse.py --seed 9 --signs 80 --sets dev,photo --photo-families dev

The second form measures development data only: dev-family crops and photos of
dev-family boards (the ``held_out_photo_*`` keys then describe dev photos; the JSON's
``photo_families`` says which). Decide on that, with a seed other than 0, and report the
first form once.

The default (30 signs per set, 15 boards in 3D) used 4 minutes of CPU (9.6 minutes wall on
a shared, loaded 2-core machine).
Every sign is drawn from its own generator (seed, set, index), so results do not depend on
``--jobs``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from typing import Any  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from signscene.geometry import se3  # noqa: E402
from signscene.instructions import Instruction  # noqa: E402
from signscene.parallel import ordered_map  # noqa: E402
from signscene.signs import (  # noqa: E402
    AGRAWAL_VOCABULARY,
    REASONNAV_VOCABULARY,
    OfflineSignParser,
    merge_parses,
    parse_success,
    project_cues,
    rectify_view,
    score_sign,
)
from signscene.signs.photo import read_photo  # noqa: E402
from signscene.signs.synthetic import camera_viewing, degrade, paint_board  # noqa: E402
from signscene.sim.board_families import FAMILIES, BoardFamily  # noqa: E402
from signscene.sim.boards import PaintedBoard, random_board  # noqa: E402
from signscene.sim.photos import random_photo  # noqa: E402
from signscene.types import Cue, Intrinsics  # noqa: E402

cv2.setNumThreads(1)

DEV_STYLES = frozenset({"chevron_line", "disc", "outline"})
DEV_FAMILIES = tuple(f for f in FAMILIES if f.symbol_style in DEV_STYLES)
TEST_FAMILIES = tuple(f for f in FAMILIES if f.symbol_style not in DEV_STYLES)
_SETS = ("seen", "test", "dev", "photo", "views")
_SET_KEYS = {
    "seen": ("seen_family_",),
    "test": ("held_out_family_", "per_layout"),
    "dev": ("held_out_dev_family_",),
    "photo": ("held_out_photo_", "seconds_per_sign", "cpu_seconds_per_sign"),
    "views": ("view", "camera", "head_on_", "oblique45_", "single_view_", "merged_", "parse_success_"),
}
"""The output keys of each set (prefixes), left out when the set is not run."""
_PX_PER_M = 400.0
"""Board texture pixels per metre in 3D (row height 48 px = 0.12 m)."""
_CAMERA = dict(width=960, height=720, hfov_deg=63.0, distance_m=(2.0, 4.0), pose_noise_m=0.01, pose_noise_deg=1.0)


def seen_art(instr: Instruction, size: int, rgb: tuple[int, int, int]) -> np.ndarray:
    """The training pool's reference art (``signscene.assets.symbols.draw_symbol``), RGBA."""
    from signscene.assets.symbols import draw_symbol

    return draw_symbol(instr, size, color=rgb)


@dataclass(frozen=True, slots=True)
class _Item:
    kind: str
    seed: int
    index: int
    views: int
    photo_families: str = "test"


_PARSER: OfflineSignParser | None = None


def _parser() -> OfflineSignParser:
    global _PARSER
    if _PARSER is None:
        _PARSER = OfflineSignParser()
        # Builds the OCR engine and classifier outside the timing.
        warm = random_board(np.random.default_rng(12345), family=TEST_FAMILIES[0])
        read_photo(random_photo(np.random.default_rng(12345), warm).image, _PARSER)
    return _PARSER


def _board(rng: np.random.Generator, families: tuple[BoardFamily, ...], **kwargs: Any) -> PaintedBoard:
    return random_board(rng, family=families[int(rng.integers(len(families)))], **kwargs)


def _score(cues: tuple[Cue, ...], truth: tuple[Cue, ...]) -> list[int]:
    s = score_sign(cues, truth)
    return [s.correct, s.truth, s.predicted]


def _iou(a: np.ndarray, b: np.ndarray, shape: tuple[int, int]) -> float:
    ma, mb = np.zeros(shape, np.uint8), np.zeros(shape, np.uint8)
    cv2.fillPoly(ma, [np.round(a * 4).astype(np.int32)], 1, shift=2)
    cv2.fillPoly(mb, [np.round(b * 4).astype(np.int32)], 1, shift=2)
    return float(np.count_nonzero(ma & mb)) / max(1, np.count_nonzero(ma | mb))


def _views(rng: np.random.Generator, board: PaintedBoard, views: int) -> dict[str, Any]:
    """Head-on, 45 degrees and merged random views of one board in 3D."""
    width, height, hfov = _CAMERA["width"], _CAMERA["height"], _CAMERA["hfov_deg"]
    fx = width / 2 / math.tan(math.radians(hfov) / 2)
    k = Intrinsics(fx=fx, fy=fx, cx=(width - 1) / 2, cy=(height - 1) / 2, width=width, height=height)
    size_m = (board.image.shape[1] / _PX_PER_M, board.image.shape[0] / _PX_PER_M)
    parser = _parser()

    def view(angle_deg: float) -> tuple[np.ndarray, float]:
        distance = float(rng.uniform(*_CAMERA["distance_m"])) * max(1.0, size_m[1] / 1.2)
        camera = camera_viewing(np.eye(4), angle_deg=angle_deg, distance_m=distance, height_offset_m=float(rng.uniform(-0.6, 0.2)))
        small = rng.integers(40, 220, (6, 8, 3)).astype(np.uint8)
        background = cv2.resize(small, (width, height), interpolation=cv2.INTER_CUBIC)
        frame = paint_board(background, board.image, k, camera, np.eye(4), size_m)
        frame = degrade(frame, rng, blur_px=float(rng.uniform(0.3, 0.9)), noise=float(rng.uniform(1.5, 4.0)))
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        rotation, _ = cv2.Rodrigues(axis * math.radians(_CAMERA["pose_noise_deg"]) * rng.normal())
        estimate = se3(rotation, rng.normal(0, _CAMERA["pose_noise_m"], 3))
        rect = rectify_view(frame, k, camera, estimate, size_m, px_per_m=200.0)
        return rect.image, math.cos(math.radians(angle_deg)) / distance

    truth = board.cues
    head_on = parser.parse(view(float(rng.uniform(-5, 5)))[0]).cues
    oblique = parser.parse(view(45.0 * (1 if rng.random() < 0.5 else -1))[0]).cues
    parses, ranks, single = [], [], [0, 0, 0]
    for _ in range(views):
        image, rank = view(float(rng.uniform(-50, 50)))
        result = parser.parse(image)
        parses.append(result)
        ranks.append(-rank)
        single = [a + b for a, b in zip(single, _score(result.cues, truth), strict=True)]
    merged = merge_parses(parses, ranks)
    destinations = [c for c in truth if c.instruction is not Instruction.LOCATIONAL]
    goal = destinations[int(rng.integers(len(destinations)))]
    best = parses[int(np.argmin(ranks))].cues
    return {
        "head_on": _score(head_on, truth), "oblique45": _score(oblique, truth), "single": single,
        "merged": _score(merged, truth),
        "success": {
            "ours": parse_success(merged, goal.location, goal.instruction),
            "ours_single": parse_success(best, goal.location, goal.instruction),
            "agrawal": parse_success(project_cues(best, AGRAWAL_VOCABULARY), goal.location, goal.instruction),
            "reasonnav": parse_success(project_cues(best, REASONNAV_VOCABULARY), goal.location, goal.instruction),
        },
    }


def run_item(item: _Item) -> dict[str, Any]:
    """One sign of one set: its scores (and, for photos, where the board was found and the time)."""
    rng = np.random.default_rng([item.seed, _SETS.index(item.kind), item.index])
    parser = _parser()
    if item.kind == "views":
        return _views(rng, _board(rng, TEST_FAMILIES), item.views)
    if item.kind == "photo":
        board = _board(rng, DEV_FAMILIES if item.photo_families == "dev" else TEST_FAMILIES)
        photo = random_photo(rng, board)
        start, cpu = time.perf_counter(), time.process_time()
        out = read_photo(photo.image, parser)
        seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
        found = out.board.quad is not None and photo.face_quad is not None
        iou = _iou(out.board.quad, photo.face_quad, photo.image.shape[:2]) if found else 0.0
        diag = float(np.linalg.norm(photo.face_quad[2] - photo.face_quad[0]))
        err = float(np.linalg.norm(out.board.quad - photo.face_quad, axis=1).max()) / diag if found else math.inf
        return {"score": _score(out.result.cues, board.cues), "found": iou >= 0.8, "rectified": err <= 0.02,
                "seconds": seconds, "cpu_seconds": cpu, "family": board.family, "layout": board.layout.value}
    families = {"seen": FAMILIES, "test": TEST_FAMILIES, "dev": DEV_FAMILIES}[item.kind]
    board = _board(rng, families, symbol_art=seen_art if item.kind == "seen" else None)
    start = time.perf_counter()
    result = parser.parse(board.image)
    return {"score": _score(result.cues, board.cues), "seconds": time.perf_counter() - start,
            "family": board.family, "layout": board.layout.value}


def _rate(scores: list[list[int]]) -> tuple[float, float]:
    correct, truth, predicted = (sum(s[i] for s in scores) for i in range(3))
    return (round(correct / truth, 4) if truth else 0.0, round(correct / predicted, 4) if predicted else 1.0)


def _grouped(results: list[dict[str, Any]], key: str) -> dict[str, float]:
    groups: dict[str, list[list[int]]] = {}
    for r in results:
        groups.setdefault(r[key], []).append(r["score"])
    return {name: _rate(groups[name])[0] for name in sorted(groups)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--signs", type=int, default=30, help="signs per set (seen, test, dev, photos)")
    ap.add_argument("--view-signs", type=int, default=None, help="boards seen in 3D (default: signs / 2)")
    ap.add_argument("--views", type=int, default=3, help="random views merged per board in 3D")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="6 signs per set, 3 in 3D")
    ap.add_argument("--jobs", type=int, default=1, help="processes (results do not depend on it)")
    ap.add_argument("--sets", default=",".join(_SETS), help=f"comma-separated sets to run, of {','.join(_SETS)} (default: all)")
    ap.add_argument("--photo-families", choices=("test", "dev"), default="test",
                    help="families of the photographed boards (dev: for development, with a seed other than 0)")
    args = ap.parse_args()
    sets = [s.strip() for s in args.sets.split(",") if s.strip()]
    unknown = sorted(set(sets) - set(_SETS))
    if unknown:
        ap.error(f"unknown set(s) {', '.join(unknown)}; choose from {', '.join(_SETS)}")
    signs = 6 if args.quick else args.signs
    view_signs = 3 if args.quick else (args.view_signs if args.view_signs is not None else max(1, signs // 2))
    items = [_Item(kind, args.seed, i, args.views, args.photo_families)
             for kind in ("seen", "test", "dev", "photo") if kind in sets for i in range(signs)]
    if "views" in sets:
        items += [_Item("views", args.seed, i, args.views) for i in range(view_signs)]
    start = time.perf_counter()
    results = list(ordered_map(run_item, items, jobs=args.jobs))
    wall = time.perf_counter() - start
    by_kind: dict[str, list[dict[str, Any]]] = {k: [] for k in _SETS}
    for item, result in zip(items, results, strict=True):
        by_kind[item.kind].append(result)
    rates = {k: _rate([r["score"] for r in by_kind[k]]) for k in ("seen", "test", "dev", "photo")}
    views = by_kind["views"]

    def view_rate(key: str) -> tuple[float, float]:
        return _rate([v[key] for v in views])

    def success(key: str) -> float:
        return round(float(np.mean([v["success"][key] for v in views])), 4) if views else 0.0

    photos = by_kind["photo"]
    times = [r["seconds"] for r in photos]
    crop_times = [r["seconds"] for k in ("seen", "test", "dev") for r in by_kind[k]]
    out = {
        "signs_per_set": signs,
        "cues": {k: sum(r["score"][1] for r in by_kind[k]) for k in ("seen", "test", "dev", "photo")},
        "sets": sets,
        "photo_families": args.photo_families,
        "dev_families": [f.name for f in DEV_FAMILIES],
        "test_families": [f.name for f in TEST_FAMILIES],
        "seen_family_accuracy": rates["seen"][0],
        "seen_family_precision": rates["seen"][1],
        "held_out_family_accuracy": rates["test"][0],
        "held_out_family_precision": rates["test"][1],
        "held_out_dev_family_accuracy": rates["dev"][0],
        "held_out_dev_family_precision": rates["dev"][1],
        "held_out_photo_accuracy": rates["photo"][0],
        "held_out_photo_precision": rates["photo"][1],
        "held_out_photo_found": round(float(np.mean([r["found"] for r in photos])), 4) if photos else 0.0,
        "held_out_photo_rectified": round(float(np.mean([r["rectified"] for r in photos])), 4) if photos else 0.0,
        "per_layout": _grouped(by_kind["test"], "layout"),
        "per_family": _grouped(by_kind["test"] + by_kind["dev"], "family"),
        "view_signs": len(views),
        "views_per_sign": args.views,
        "camera": f"{_CAMERA['width']}x{_CAMERA['height']}, hfov {_CAMERA['hfov_deg']} deg",
        "head_on_accuracy": view_rate("head_on")[0],
        "oblique45_accuracy": view_rate("oblique45")[0],
        "single_view_accuracy": view_rate("single")[0],
        "merged_accuracy": view_rate("merged")[0],
        "head_on_precision": view_rate("head_on")[1],
        "oblique45_precision": view_rate("oblique45")[1],
        "merged_precision": view_rate("merged")[1],
        "parse_success_ours_merged": success("ours"),
        "parse_success_ours_single": success("ours_single"),
        "parse_success_agrawal_offline": success("agrawal"),
        "parse_success_reasonnav_offline": success("reasonnav"),
        "seconds_per_sign": round(float(np.mean(times)), 4) if times else 0.0,
        "seconds_per_sign_p90": round(float(np.quantile(times, 0.9)), 4) if times else 0.0,
        "cpu_seconds_per_sign": round(float(np.mean([r["cpu_seconds"] for r in photos])), 4) if photos else 0.0,
        "seconds_per_frontal_crop": round(float(np.mean(crop_times)), 4) if crop_times else 0.0,
        "jobs": args.jobs,
        "wall_s": round(wall, 1),
    }
    # A set that was not run reports nothing rather than a zero that reads like a result.
    for kind, keys in _SET_KEYS.items():
        if kind not in sets:
            for key in [k for k in out if k.startswith(keys)]:
                del out[key]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
