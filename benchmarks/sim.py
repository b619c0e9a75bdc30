"""Simulator speed at benchmark size: prints one JSON object.

    python benchmarks/sim.py [--out DIR] [--jobs 2] [--envs 9] [--scenarios-per-env 4] [--frames 60]

Reports render_ms_per_frame (single process, mean over a few worlds) and dataset_seconds (the
whole dataset with --jobs processes, including PNG writing), plus the dataset's size.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from signscene.io import open_dataset  # noqa: E402
from signscene.io.summary import summarize  # noqa: E402
from signscene.sim.dataset import DatasetConfig, simulate_dataset  # noqa: E402
from signscene.sim.generate import generate_world  # noqa: E402
from signscene.sim.record import RecordConfig, default_intrinsics  # noqa: E402
from signscene.sim.render import Renderer  # noqa: E402
from signscene.sim.trajectory import handheld_trajectory  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=None, help="dataset folder (default: a temporary one, removed after)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--envs", type=int, default=9)
    ap.add_argument("--scenarios-per-env", type=int, default=4)
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    k = default_intrinsics(640, 480, 66.0)
    times = []
    for env in ("hospital_a", "mall_b", "outdoors"):
        world = generate_world(env, 1)
        renderer = Renderer(world)
        poses = handheld_trajectory(world, rng=np.random.default_rng(0)).poses_at(np.linspace(0, 60, 11))
        renderer.render(k, poses[0])
        t0 = time.perf_counter()
        for pose in poses[1:]:
            renderer.render(k, pose, rng=np.random.default_rng(0))
        times.append((time.perf_counter() - t0) / (len(poses) - 1))

    out = args.out or tempfile.mkdtemp(prefix="signscene-sim-")
    config = DatasetConfig(seed=args.seed, envs=args.envs, scenarios_per_env=args.scenarios_per_env,
                           record=RecordConfig(frames=args.frames))
    t0 = time.perf_counter()
    simulate_dataset(out, config, jobs=args.jobs)
    seconds = time.perf_counter() - t0
    totals = summarize(out).to_json_dict()["totals"]
    from signscene.bench.queries import collect_queries

    queries = len(collect_queries(open_dataset(out)))
    print(json.dumps({
        "render_ms_per_frame": round(1000 * float(np.mean(times)), 2),
        "image_size": [640, 480],
        "dataset_seconds": round(seconds, 1),
        "jobs": args.jobs,
        "environments": totals["environments"],  # type: ignore[index]
        "scenarios": totals["scenarios"],  # type: ignore[index]
        "tasks": totals["tasks"],  # type: ignore[index]
        "frames": totals["frames"],  # type: ignore[index]
        "queries": queries,
        "cpu_count": os.cpu_count(),
    }))
    if args.out is None:
        shutil.rmtree(out)
    sys.stdout.flush()


if __name__ == "__main__":
    main()
