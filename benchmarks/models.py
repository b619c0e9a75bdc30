"""Throughput of the learned perception backends (the ``[models]`` extra), from local weights.

Prints one JSON object. For each model backend whose folder is found under the models
directory (``--models-dir`` or ``$SIGNSCENE_MODELS``): frames per second of its batched
method on ``--frames`` synthetic RGB(-D) frames of ``--size`` (random texture; throughput
does not depend on content for these models, except the number of detections, which the
mask refiner's time grows with), after ``--warmup`` untimed batches, plus the backend's
per-stage timing record (preprocess / forward / postprocess) of the timed run, the
device and the dtype. A backend without weights is reported as
``{"status": "no weights found", "looked_in": ...}`` and nothing is measured for it; the
script then still exits 0. No number is ever made up: every figure is a measurement.

Usage:
    python benchmarks/models.py --models-dir ~/models [--frames 32] [--batch-size 8] [--size 640x480]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from signscene.errors import BackendError
from signscene.perception import create
from signscene.perception.models.common import MODELS_ENV
from signscene.types import Detection, Frame, Intrinsics

# (role, backend, the method timed: batched where the backend has one)
CASES: tuple[tuple[str, str, str], ...] = (
    ("signs", "grounding-dino", "detect_signs_batch"),
    ("structures", "grounding-dino", "detect_structures_batch"),
    ("signs", "owlv2", "detect_signs_batch"),
    ("structures", "owlv2", "detect_structures_batch"),
    ("paths", "sam2-path", "segment_paths_batch"),
    ("masks", "sam2", "refine_masks"),
    ("depth", "depth-anything", "estimate_depth_batch"),
)
BATCHED_OPTION = {"signs", "structures", "paths", "depth"}


def _frames(n: int, width: int, height: int, seed: int) -> list[Frame]:
    rng = np.random.default_rng(seed)
    k = Intrinsics(fx=0.8 * width, fy=0.8 * width, cx=(width - 1) / 2, cy=(height - 1) / 2, width=width, height=height)
    depth = rng.uniform(0.5, 8.0, size=(height // 4, width // 4)).astype(np.float32)
    return [
        Frame(index=i, timestamp=float(i), rgb=rng.integers(0, 256, (height, width, 3), dtype=np.uint8), intrinsics=k,
              world_from_camera=np.eye(4), depth=depth)
        for i in range(n)
    ]


def _boxes(width: int, height: int, n: int) -> list[Detection]:
    """``n`` fixed boxes for the mask refiner (what a detector would hand it)."""
    out = []
    for i in range(n):
        x0, y0 = (0.1 + 0.15 * (i % 5)) * width, (0.1 + 0.3 * (i // 5 % 3)) * height
        out.append(Detection(label="sign", box_xyxy=(x0, y0, x0 + 0.12 * width, y0 + 0.2 * height), score=0.5, backend="bench"))
    return out


def _measure(call: Callable[[list[Frame]], Any], frames: list[Frame], batch_size: int) -> float:
    t0 = time.perf_counter()
    for start in range(0, len(frames), batch_size):
        call(frames[start : start + batch_size])
    return time.perf_counter() - t0


def run(models_dir: str | None, *, frames: int, batch_size: int, size: tuple[int, int], warmup: int, device: str, dtype: str) -> dict[str, Any]:
    width, height = size
    data = _frames(frames, width, height, seed=0)
    boxes = _boxes(width, height, 5)
    results: dict[str, Any] = {}
    for role, name, method in CASES:
        key = f"{role}/{name}"
        options: dict[str, Any] = {"models_dir": models_dir, "device": device, "dtype": dtype}
        if role in BATCHED_OPTION:
            options["batch_size"] = batch_size
        try:
            backend = create(role, name, **options)
        except BackendError as exc:
            text = str(exc)
            looked = text.split("looked in ", 1)[1].split(" (", 1)[0] if "looked in " in text else None
            results[key] = {"status": "no weights found" if "not found" in text or "no models directory" in text else "unavailable",
                            "looked_in": looked, "message": text}
            continue
        fn = getattr(backend, method)
        if role == "masks":
            def call(batch: list[Frame], fn: Any = fn) -> None:
                for frame in batch:
                    fn(frame, boxes)
        else:
            def call(batch: list[Frame], fn: Any = fn) -> None:
                fn(batch)
        # Warm-up (CUDA kernels, allocator), then only the timed run in the stage record.
        for _ in range(warmup):
            call(data[:batch_size])
        backend.timer.reset()
        seconds = _measure(call, data, batch_size)
        stages = backend.timer.as_dict()
        results[key] = {
            "status": "measured", "model": str(backend.folder),
            "frames": frames, "batch_size": batch_size if role in BATCHED_OPTION else 1,
            "frames_per_s": round(frames / seconds, 3), "seconds": round(seconds, 4), "stages_s": stages,
        }
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--models-dir", default=None, help=f"folder of model folders (default: ${MODELS_ENV})")
    parser.add_argument("--frames", type=int, default=16)
    parser.add_argument("--batch-size", type=int, default=4)
    parser.add_argument("--size", default="640x480", help="WxH of the synthetic frames")
    parser.add_argument("--warmup", type=int, default=1, help="untimed batches before timing")
    parser.add_argument("--device", default="auto")
    parser.add_argument("--dtype", default="auto")
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.size.lower().split("x"))
    models_dir = args.models_dir or os.environ.get(MODELS_ENV)
    report: dict[str, Any] = {
        "benchmark": "models", "models_dir": models_dir, "size": [width, height], "python": platform.python_version(),
    }
    try:
        import torch

        report["torch"] = torch.__version__
        report["device"] = torch.cuda.get_device_name(0) if torch.cuda.is_available() and args.device != "cpu" else "cpu"
    except ImportError:
        report["status"] = "torch not installed: pip install 'signscene[models]'"
        print(json.dumps(report, indent=2))
        return 0
    report["dtype"] = args.dtype
    report["backends"] = run(models_dir, frames=args.frames, batch_size=args.batch_size, size=(width, height),
                             warmup=args.warmup, device=args.device, dtype=args.dtype)
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
