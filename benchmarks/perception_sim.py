"""Accuracy of the weight-free perception backends on simulator renders.

Prints one JSON object with, per environment type and overall:

* ``signs``: the ``ocr`` sign detector's hit rate on rendered views of every sign (head-on at
  3 m and 6 m, 35 degrees oblique at 3 m): a hit is a detection whose box has IoU >= 0.5
  with the sign's visible mask; false positives are detections that overlap no sign; text
  recall is the fraction of the sign's rows read exactly (case and spacing aside).
* ``paths``: IoU of the ``geometric`` and ``seeded`` path masks with the true walkable area,
  and the fraction of other ground (grass, floor under structures) each marks as path.
* ``depth``: mean absolute error of ``sensor`` (nearest) and ``densify`` depth against the
  rendered depth on the pixels where both have depth, overall and within 3 pixels of depth
  edges (a 10 % jump), and the fraction of rendered pixels each fills.

Views are rendered at 640x480 (fx = 500 px) with iPhone-like LiDAR depth (256x192).

    python benchmarks/perception_sim.py [--seeds 2] [--envs mall_a,outdoors]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict

import cv2
import numpy as np

from signscene.geometry import yaw_rotation
from signscene.perception import create
from signscene.sim.envs import EnvType
from signscene.sim.generate import generate_world
from signscene.sim.instances import InstanceKind
from signscene.sim.render import Renderer, RenderResult, look_at
from signscene.sim.sensor_noise import LidarModel, lidar_depth
from signscene.sim.world import BranchKind, World
from signscene.types import Frame, Intrinsics

K = Intrinsics(fx=500.0, fy=500.0, cx=319.5, cy=239.5, width=640, height=480)
MIN_SIGN_PX = 300


def box_of(mask: np.ndarray) -> tuple[float, float, float, float] | None:
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return None
    return (float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1))


def box_iou(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def iou(a: np.ndarray, b: np.ndarray) -> float:
    union = int((a | b).sum())
    return float((a & b).sum() / union) if union else 1.0


def normalise(text: str) -> str:
    return " ".join(text.lower().split())


def frame_of(render: RenderResult, rng: np.random.Generator, index: int) -> Frame:
    depth, confidence = lidar_depth(render.depth, LidarModel(), rng)
    return Frame(index=index, timestamp=0.0, rgb=render.rgb, intrinsics=K, world_from_camera=render.world_from_camera,
                 depth=depth.astype(np.float32), confidence=confidence.astype(np.uint8))


def sign_views(world: World) -> list[tuple[int, np.ndarray]]:
    views = []
    for sign in world.signs:
        centre = sign.centre
        forward = sign.world_from_sign[:3, 0]
        for distance, yaw_deg in ((3.0, 0.0), (6.0, 0.0), (3.0, 35.0)):
            back = yaw_rotation(np.deg2rad(yaw_deg)) @ (-forward)
            eye = centre + distance * back
            eye[2] = 1.6
            views.append((sign.id, look_at(eye, centre)))
    return views


def path_views(world: World) -> list[np.ndarray]:
    views = []
    for branch in world.branches:
        if branch.kind is not BranchKind.PATH or len(branch.centreline_xy) < 2:
            continue
        line = np.asarray(branch.centreline_xy, dtype=np.float64)
        direction = line[1] - line[0]
        direction /= max(np.linalg.norm(direction), 1e-9)
        eye = np.array([line[0][0] - 1.0 * direction[0], line[0][1] - 1.0 * direction[1], 1.5])
        target = np.array([eye[0] + 5.0 * direction[0], eye[1] + 5.0 * direction[1], 0.0])
        views.append(look_at(eye, target))
    return views


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--envs", default=",".join(e.value for e in EnvType))
    args = parser.parse_args()
    ocr = create("signs", "ocr")
    geometric = create("paths", "geometric")
    seeded = create("paths", "seeded")
    sensor = create("depth", "sensor")
    densify = create("depth", "densify")
    stats: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    start = time.perf_counter()
    for env in args.envs.split(","):
        for seed in range(1, args.seeds + 1):
            world = generate_world(env, seed)
            renderer = Renderer(world)
            rng = np.random.default_rng(seed)
            s = stats[env]
            for n, (sign_id, pose) in enumerate(sign_views(world)):
                render = renderer.render(K, pose, rng=rng)
                sign_ids = render.instance_ids - 2000
                truth = render.mask(InstanceKind.SIGN, sign_id)
                if truth.sum() < MIN_SIGN_PX:
                    continue
                truth_box = box_of(truth)
                assert truth_box is not None
                found = ocr.detect_signs(frame_of(render, rng, n))
                best = max(found, key=lambda d: box_iou(d.box_xyxy, truth_box), default=None)
                hit = best is not None and box_iou(best.box_xyxy, truth_box) >= 0.5
                s["sign_hit"].append(float(hit))
                s["sign_box_iou"].append(box_iou(best.box_xyxy, truth_box) if best else 0.0)
                any_sign = (sign_ids >= 0) & (sign_ids < 1000)
                s["sign_false_positives"].append(float(sum(
                    1 for d in found if d.mask is not None and (d.mask & any_sign).sum() < 0.2 * d.mask.sum()
                )))
                rows = [normalise(r.location) for r in world.signs[sign_id].rows]
                read = {normalise(t) for t in best.text.split("\n")} if hit and best else set()
                s["sign_text_recall"].append(sum(r in read for r in rows) / max(1, len(rows)))
            for n, pose in enumerate(path_views(world)):
                render = renderer.render(K, pose, rng=rng)
                frame = frame_of(render, rng, 1000 + n)
                walkable = render.path_mask
                other_ground = render.mask(InstanceKind.GROUND)
                for name, segmenter in (("geometric", geometric), ("seeded", seeded)):
                    mask = segmenter.segment_paths(frame)
                    s[f"path_iou_{name}"].append(iou(mask, walkable))
                    if other_ground.sum() > 1000:
                        s[f"path_on_other_ground_{name}"].append(float((mask & other_ground).sum() / other_ground.sum()))
                truth_depth = render.depth
                estimates = {name: est.estimate_depth(frame).depth for name, est in (("sensor", sensor), ("densify", densify))}
                common = (truth_depth > 0) & np.all([e > 0 for e in estimates.values()], axis=0)
                kernel = np.ones((3, 3), np.uint8)
                jump = cv2.dilate(truth_depth, kernel) - cv2.erode(truth_depth, kernel)
                edges = cv2.dilate((jump > 0.1 * np.maximum(truth_depth, 0.1)).astype(np.uint8), np.ones((7, 7), np.uint8)) > 0
                for name, est in estimates.items():
                    err = np.abs(est - truth_depth)
                    s[f"depth_mae_m_{name}"].append(float(err[common].mean()))
                    s[f"depth_filled_{name}"].append(float((est > 0)[truth_depth > 0].mean()))
                    if (common & edges).sum() > 100:
                        s[f"depth_edge_mae_m_{name}"].append(float(err[common & edges].mean()))
    summary: dict[str, dict[str, float]] = {}
    overall: dict[str, list[float]] = defaultdict(list)
    for env, values in stats.items():
        summary[env] = {k: round(float(np.mean(v)), 4) for k, v in values.items() if v}
        summary[env]["sign_views"] = len(values["sign_hit"])
        summary[env]["path_views"] = len(values["path_iou_geometric"])
        for k, v in values.items():
            overall[k].extend(v)
    summary["overall"] = {k: round(float(np.mean(v)), 4) for k, v in overall.items() if v}
    summary["overall"]["sign_views"] = len(overall["sign_hit"])
    summary["overall"]["path_views"] = len(overall["path_iou_geometric"])
    print(json.dumps({"benchmark": "perception_sim", "rgb": "640x480", "depth": "256x192 lidar model",
                      "seeds": args.seeds, "seconds": round(time.perf_counter() - start, 1), "results": summary},
                     indent=1))


if __name__ == "__main__":
    main()
