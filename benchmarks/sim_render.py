"""Speed of the SignScene-Sim renderer: prints one JSON object.

Renders 20 VGA frames (with image noise) in each of four worlds of different environment
types from hand-held-like poses around the first sign (head-on, oblique, looking along the
arrival corridor), after one warm-up frame per world, and reports the mean wall time per frame
(``render_ms_per_frame``), the mean CPU time of this process per frame (the same on a quiet
machine; lower than wall time when other processes compete for the cores), plus world
generation and renderer construction times.

Usage: python benchmarks/sim_render.py [--frames N] [--envs campus,mall_a,...]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from signscene.sim.generate import generate_world
from signscene.sim.render import Renderer, look_at
from signscene.types import Intrinsics

_VGA = Intrinsics(fx=525.0, fy=525.0, cx=319.5, cy=239.5, width=640, height=480)


def _poses(world, count: int) -> list[np.ndarray]:
    sign = world.signs[0]
    centre, normal = sign.centre, sign.face_normal
    poses = []
    for i in range(count):
        angle = math.radians(-40 + 80 * i / max(count - 1, 1))
        c, s = math.cos(angle), math.sin(angle)
        direction = np.array([c * normal[0] - s * normal[1], s * normal[0] + c * normal[1], 0.0])
        eye = centre + direction * (2.0 + 3.0 * (i % 3) / 2)
        eye[2] = 1.5
        poses.append(look_at(eye, centre if i % 4 else np.array([0.0, 0.0, 1.4])))
    return poses


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=20, help="frames per world")
    parser.add_argument("--envs", default="campus,hospital_a,mall_a,airport",
                        help="comma-separated environment types")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    frame_s: list[float] = []
    cpu_s: list[float] = []
    build_s: list[float] = []
    generate_s: list[float] = []
    for env in args.envs.split(","):
        t0 = time.perf_counter()
        world = generate_world(env, 0)
        t1 = time.perf_counter()
        renderer = Renderer(world)
        t2 = time.perf_counter()
        generate_s.append(t1 - t0)
        build_s.append(t2 - t1)
        poses = _poses(world, args.frames)
        renderer.render(_VGA, poses[0], rng=rng)
        for pose in poses:
            start, cpu = time.perf_counter(), time.process_time()
            renderer.render(_VGA, pose, rng=rng)
            frame_s.append(time.perf_counter() - start)
            cpu_s.append(time.process_time() - cpu)
    print(json.dumps({
        "render_ms_per_frame": round(1000 * float(np.mean(frame_s)), 1),
        "render_ms_p90": round(1000 * float(np.percentile(frame_s, 90)), 1),
        "render_cpu_ms_per_frame": round(1000 * float(np.mean(cpu_s)), 1),
        "width": _VGA.width,
        "height": _VGA.height,
        "frames": len(frame_s),
        "envs": args.envs.split(","),
        "generate_world_ms": round(1000 * float(np.mean(generate_s)), 1),
        "build_renderer_ms": round(1000 * float(np.mean(build_s)), 1),
    }))


if __name__ == "__main__":
    main()
