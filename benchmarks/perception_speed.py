"""Per-backend perception speed at 640x480 (depth 256x192, as under an iPhone's LiDAR).

Prints one JSON object: median milliseconds per frame of every registered backend that needs
no weights, on a synthetic frame (a floor with a path, grass and a wall with two sign boards).

    python benchmarks/perception_speed.py [--repeats 10]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import matplotlib
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from signscene.geometry import se3
from signscene.io.annotations import AnnotationWriter
from signscene.perception import create, list_backends
from signscene.types import Frame, Intrinsics

WIDTH, HEIGHT = 640, 480
DEPTH_W, DEPTH_H = 256, 192


def synthetic_frame(seed: int = 0) -> Frame:
    """A camera 1.5 m over a floor (grey path |y| < 1 m, grass beside it), a wall 6 m ahead with two boards."""
    k = Intrinsics(fx=500.0, fy=500.0, cx=(WIDTH - 1) / 2, cy=(HEIGHT - 1) / 2, width=WIDTH, height=HEIGHT)
    pitch = np.deg2rad(10.0)
    level = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    rot_x = np.array([[1, 0, 0], [0, np.cos(pitch), np.sin(pitch)], [0, -np.sin(pitch), np.cos(pitch)]])
    rotation = level @ rot_x
    pose = se3(rotation, [0.0, 0.0, 1.5])

    def cast(kk: Intrinsics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        v, u = np.mgrid[0 : kk.height, 0 : kk.width].astype(np.float64)
        dirs = np.stack([(u - kk.cx) / kk.fx, (v - kk.cy) / kk.fy, np.ones_like(u)], axis=-1) @ rotation.T
        with np.errstate(divide="ignore"):
            t_floor = np.where(dirs[..., 2] < -1e-9, -1.5 / np.minimum(dirs[..., 2], -1e-9), np.inf)
            t_wall = np.where(dirs[..., 0] > 1e-9, 6.0 / np.maximum(dirs[..., 0], 1e-9), np.inf)
        t = np.minimum(t_floor, t_wall)
        return t, t_floor <= t_wall, pose[:3, 3] + dirs * np.where(np.isfinite(t), t, 0.0)[..., None]

    t, floor, hit = cast(k)
    rng = np.random.default_rng(seed)
    rgb = np.empty((HEIGHT, WIDTH, 3), np.float64)
    rgb[:] = (200, 190, 170)
    rgb[floor] = (70, 140, 50)
    rgb[floor & (np.abs(hit[..., 1]) <= 1.0)] = (128, 128, 128)
    rgb = np.clip(rgb + rng.normal(0.0, 8.0, rgb.shape), 0, 255).astype(np.uint8)
    im = Image.fromarray(rgb)
    draw = ImageDraw.Draw(im)
    font = ImageFont.truetype(str(Path(matplotlib.get_data_path()) / "fonts/ttf/DejaVuSans.ttf"), 18)
    for (x0, y0, x1, y1), colour, text in (((90, 60, 260, 120), (20, 60, 160), "Pharmacy"),
                                           ((400, 80, 540, 140), (20, 120, 40), "Exit B")):
        draw.rectangle((x0, y0, x1, y1), fill=colour)
        draw.text(((x0 + x1) / 2 - draw.textlength(text, font=font) / 2, (y0 + y1) / 2 - 11), text, font=font,
                  fill=(255, 255, 255))
    td, _, _ = cast(k.scaled(DEPTH_W, DEPTH_H))
    depth = np.where(np.isfinite(td) & (td < 20.0), td, 0.0).astype(np.float32)
    depth *= rng.normal(1.0, 0.005, depth.shape).astype(np.float32)
    confidence = np.where(depth > 0, 2, 0).astype(np.uint8)
    confidence[rng.random(depth.shape) < 0.05] = 0
    return Frame(index=0, timestamp=0.0, rgb=np.asarray(im).copy(), intrinsics=k, world_from_camera=pose,
                 depth=depth, confidence=confidence)


def write_annotations(folder: Path, frame: Frame) -> None:
    ids = np.zeros((HEIGHT, WIDTH), np.int32)
    ids[60:121, 90:261] = 1001
    ids[80:141, 400:541] = 1002
    ids[300:, 200:440] = 3
    ids[200:300, 560:620] = 2001
    writer = AnnotationWriter(folder)
    writer.write_mask(frame.index, ids)
    writer.write_instances(
        env_type="bench",
        instances={1001: {"kind": "sign", "object_id": 0}, 1002: {"kind": "sign", "object_id": 1},
                   3: {"kind": "path", "object_id": 0}, 2001: {"kind": "lift", "object_id": 0}},
        world={"signs": [{"id": 0, "rows": [{"location": "Pharmacy"}]}, {"id": 1, "rows": [{"location": "Exit B"}]}]},
        queries=[],
    )


def time_ms(call: Callable[[], object], repeats: int) -> float:
    call()
    call()
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        samples.append(1000.0 * (time.perf_counter() - start))
    return round(statistics.median(samples), 2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10)
    args = parser.parse_args()
    frame = synthetic_frame()
    methods = {"signs": "detect_signs", "structures": "detect_structures", "paths": "segment_paths",
               "depth": "estimate_depth"}
    results: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        write_annotations(Path(tmp), frame)
        for info in list_backends():
            if not info.available:
                continue
            options = {"scenario_dir": tmp} if info.name == "annotations" else {}
            backend = create(info.role, info.name, **options)
            call = getattr(backend, methods[info.role.value])
            results[f"{info.role.value}/{info.name}"] = time_ms(lambda c=call: c(frame), args.repeats)
        results["signs/ocr(recognize=False)"] = time_ms(
            lambda d=create("signs", "ocr", recognize=False): d.detect_signs(frame), args.repeats
        )
    print(json.dumps({
        "benchmark": "perception_speed",
        "rgb": f"{WIDTH}x{HEIGHT}",
        "depth": f"{DEPTH_W}x{DEPTH_H}",
        "repeats": args.repeats,
        "statistic": "median ms per frame",
        "cpu_count": os.cpu_count(),
        "machine": platform.machine(),
        "ms_per_frame": results,
    }, indent=1))


if __name__ == "__main__":
    main()
