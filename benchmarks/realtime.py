"""Real recordings at real rates: the keyframed build against every frame. Prints one JSON object.

A phone films a junction at 30 frames/s and 1920x1440 RGB with 256x192 LiDAR depth (the
Stray Scanner / SiGNgapore capture). This script records such a walk in SignScene-Sim
(``signscene.sim``: the hand-held walk, its people and camera effects at ``--difficulty``,
JPEG frames as the phone apps write them), ``--seconds`` long (20 by default, 60 with
``--long``, at most the whole walk), once per size, and caches it under ``--cache`` (a rerun
costs only the builds). The same walk is also recorded at ``--reference-size`` (640x480).

Each recording is then built twice, each build in a fresh process (``peak_mb`` is that
process's peak resident memory): with the default configuration (keyframes and tracking on,
:mod:`signscene.fuse.keyframes`) and with every frame through every backend
(``KeyframeConfig(enabled=False)``). Both builds parse their signs with the offline parser.

Printed, per recording of the keyframed build: ``seconds`` (recording length), ``size``,
``frames``, ``keyframes``, ``wall_s`` (build and parse, reading the frames included),
``realtime_factor`` (wall time / recording length: at most 1 is real time), ``stages_s``,
``peak_mb``, and against the every-frame build of the same recording
``sign_position_delta_m`` (the largest distance from an every-frame sign to its keyframed
match, null when either has no sign; ``readable_position_delta_m`` the same over the readable
signs only), ``cue_agreement`` (fraction of the readable
every-frame signs whose match has the same set of cues), ``cue_agreement_all_signs`` (the same
over every every-frame sign, readable or not: what ``cue_agreement`` counted before),
``cue_agreement_similar_names`` (as ``cue_agreement``, but two cue sets agree when their
instructions are the same and their place names pair up as the temporal merge
(:mod:`signscene.signs.merge`) unifies two readings of one place: one letter more or less, as
where a pillar hides the end of a name by a different amount in different frames; a
diagnostic beside ``cue_agreement``, which stays exact), ``signs`` (each build's count),
``unreadable_signs`` (each build's signs with no view within
the parser's distance and angle limits, with their positions and observations),
``cue_differences`` (for each readable every-frame sign whose match has other cues, the cues
only the every-frame build read and those only the keyframed build read), ``unmatched_signs``
(readable every-frame signs with no keyframed sign within 1 m) and
``every_frame`` (its wall time, real-time factor, stages and peak memory). Rendering is not
timed.

A sign is *readable* when it has at least one view for the parser (``SceneSign.views``): one
seen only from beyond ``tau_dist_m`` or more obliquely than ``tau_angle_deg`` has a position
but no cues in any build, and its fitted normal from a handful of far depth pixels is too
unsteady for one board to stay one track (the every-frame build of the 10 s walk keeps a
far advertisement board as three such tracks, the keyframed build sees it once and leaves it
out). Such signs cannot disagree on cues, so ``cue_agreement`` leaves them out and
``unreadable_signs`` lists them instead of hiding them; ``cue_agreement_all_signs`` keeps the
old count beside it.

Usage: python benchmarks/realtime.py [--long] [--seconds S] [--size 1920x1440] [--fps 30]
       [--reference-size 640x480] [--env campus] [--seed 0] [--difficulty realistic] [--cache DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

_MATCH_M = 1.0
_NAME_SIMILARITY = 0.85
"""The temporal merge's default ``min_similarity``."""


def _size(text: str) -> tuple[int, int]:
    w, _, h = text.lower().partition("x")
    return int(w), int(h)


def _record(out: Path, *, env: str, seed: int, difficulty: str, size: tuple[int, int], fps: float, seconds: float) -> Path:
    """The cached recording (rendered on first use)."""
    from signscene.sim.generate import generate_world
    from signscene.sim.record import RecordConfig, record_scenario

    name = f"{env}-seed{seed}-{difficulty}-{size[0]}x{size[1]}-{fps:g}fps-{seconds:g}s"
    folder = out / name
    if (folder / ".complete").is_file():
        return folder
    print(f"rendering {name} (once; cached in {folder})", file=sys.stderr, flush=True)
    world = generate_world(env, seed, difficulty=difficulty)
    config = RecordConfig(width=size[0], height=size[1], fps=fps, seconds=seconds, image_format="jpg")
    record_scenario(world, folder, seed=seed, config=config, difficulty=difficulty)
    (folder / ".complete").write_text("", encoding="utf-8")
    return folder


def _build(folder: str, keyframes: bool) -> dict:
    """One build in this process: timings, peak memory, and the signs with their cues."""
    from signscene.build import BuildConfig, build_scene
    from signscene.fuse import KeyframeConfig
    from signscene.io.signgapore import open_scenario
    from signscene.signs.understand import make_scene_parser

    start = time.perf_counter()
    scenario = open_scenario(folder)
    config = BuildConfig(keyframes=KeyframeConfig(enabled=keyframes))
    scene = build_scene(scenario, config, parse_signs=make_scene_parser("offline"))
    wall = time.perf_counter() - start
    return {
        "wall_s": round(wall, 2),
        "frames": len(scenario),
        "seconds": round(scenario.duration_s + float(np.median(np.diff(scenario.timestamps))), 3),
        "keyframes": scene.provenance["keyframes"]["keyframes"],
        "stages_s": {k: round(v, 2) for k, v in scene.provenance["timings_s"].items() if v},
        "peak_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1),
        "signs": [
            {"position": [float(v) for v in s.position], "cues": sorted([c.location, c.instruction.value] for c in s.cues),
             "views": len(s.views), "observations": s.observations}
            for s in scene.signs
        ],
    }


def _build_in_child(folder: Path, keyframes: bool) -> dict:
    cmd = [sys.executable, __file__, "--_build", str(folder), "--_keyframes", "on" if keyframes else "off"]
    done = subprocess.run(cmd, check=True, capture_output=True, text=True, env=dict(os.environ))
    return json.loads(done.stdout.strip().splitlines()[-1])


def _same_places(a: list[list[str]], b: list[list[str]]) -> bool:
    """Cue sets with the same instructions whose names pair up one to one as the temporal merge
    would join them (:func:`signscene.signs.merge.merge_parses`' name similarity)."""
    from signscene.signs.merge import _similarity
    from signscene.signs.text import location_key

    if len(a) != len(b):
        return False
    left = list(b)
    for location, instruction in a:
        key = location_key(location)
        match = next((c for c in left if c[1] == instruction and _similarity(key, location_key(c[0])) >= _NAME_SIMILARITY), None)
        if match is None:
            return False
        left.remove(match)
    return True


def _compare(every: list[dict], keyed: list[dict]) -> dict:
    """Positions and cues of the readable every-frame signs against their keyframed matches
    (see the module docstring), with the old all-signs agreement beside it."""
    readable = [s for s in every if s["views"]]
    unreadable = {
        name: [{"position": [round(v, 3) for v in s["position"]], "observations": s["observations"]} for s in signs if not s["views"]]
        for name, signs in (("keyframes", keyed), ("every_frame", every))
    }
    out: dict = {"sign_position_delta_m": None, "readable_position_delta_m": None, "cue_agreement": None, "cue_agreement_all_signs": None,
                 "cue_agreement_similar_names": None, "cue_differences": [], "unmatched_signs": len(readable),
                 "unreadable_signs": unreadable}
    if not every or not keyed:
        return out
    positions = np.array([s["position"] for s in keyed])
    deltas, agree, agree_all, agree_similar, unmatched = [], 0, 0, 0, 0
    differences: list[dict] = []
    readable_deltas: list[float] = []
    for sign in every:
        dist = np.linalg.norm(positions - np.array(sign["position"]), axis=1)
        j = int(np.argmin(dist))
        same = bool(dist[j] <= _MATCH_M and keyed[j]["cues"] == sign["cues"])
        agree_all += same
        if dist[j] <= _MATCH_M:
            deltas.append(float(dist[j]))
            if sign["views"]:
                readable_deltas.append(float(dist[j]))
        elif sign["views"]:
            unmatched += 1
        agree += same and bool(sign["views"])
        if sign["views"] and dist[j] <= _MATCH_M and not same:
            differences.append({
                "every_frame_only": [c for c in sign["cues"] if c not in keyed[j]["cues"]],
                "keyframes_only": [c for c in keyed[j]["cues"] if c not in sign["cues"]],
            })
        agree_similar += bool(sign["views"]) and dist[j] <= _MATCH_M and _same_places(keyed[j]["cues"], sign["cues"])
    out.update(
        sign_position_delta_m=round(max(deltas), 4) if deltas else None,
        readable_position_delta_m=round(max(readable_deltas), 4) if readable_deltas else None,
        cue_agreement=round(agree / len(readable), 3) if readable else None,
        cue_agreement_all_signs=round(agree_all / len(every), 3),
        cue_agreement_similar_names=round(agree_similar / len(readable), 3) if readable else None,
        cue_differences=differences,
        unmatched_signs=unmatched,
    )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--long", action="store_true", help="60 s recordings instead of 20 s")
    parser.add_argument("--seconds", type=float, default=None, help="recording length (default 20, or 60 with --long)")
    parser.add_argument("--size", type=_size, default=(1920, 1440), help="RGB size WxH (default 1920x1440)")
    parser.add_argument("--reference-size", type=_size, default=(640, 480), help="the same walk at this size too (default 640x480)")
    parser.add_argument("--no-reference", action="store_true", help="skip the reference size")
    parser.add_argument("--fps", type=float, default=30.0, help="frame rate (default 30)")
    parser.add_argument("--env", default="campus", help="environment type (default campus)")
    parser.add_argument("--seed", type=int, default=0, help="world and walk seed (default 0)")
    parser.add_argument("--difficulty", default="realistic", help="simulator preset (default realistic)")
    parser.add_argument("--cache", type=Path, default=Path(".cache/realtime"), help="where recordings are kept")
    parser.add_argument("--_build", help=argparse.SUPPRESS)
    parser.add_argument("--_keyframes", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args._build:
        print(json.dumps(_build(args._build, args._keyframes == "on")))
        return
    seconds = args.seconds if args.seconds is not None else (60.0 if args.long else 20.0)
    sizes = [args.size] + ([] if args.no_reference or args.reference_size == args.size else [args.reference_size])
    recordings = []
    for size in sizes:
        folder = _record(args.cache, env=args.env, seed=args.seed, difficulty=args.difficulty, size=size, fps=args.fps,
                         seconds=seconds)
        print(f"building {folder.name}: keyframes", file=sys.stderr, flush=True)
        keyed = _build_in_child(folder, True)
        print(f"building {folder.name}: every frame", file=sys.stderr, flush=True)
        every = _build_in_child(folder, False)
        rec = {
            "seconds": keyed["seconds"], "size": f"{size[0]}x{size[1]}", "frames": keyed["frames"],
            "keyframes": keyed["keyframes"], "wall_s": keyed["wall_s"],
            "realtime_factor": round(keyed["wall_s"] / keyed["seconds"], 3),
            "stages_s": keyed["stages_s"], "peak_mb": keyed["peak_mb"],
        }
        rec.update(_compare(every["signs"], keyed["signs"]))
        rec["signs"] = {"keyframes": len(keyed["signs"]), "every_frame": len(every["signs"])}
        rec["every_frame"] = {
            "wall_s": every["wall_s"], "realtime_factor": round(every["wall_s"] / every["seconds"], 3),
            "stages_s": every["stages_s"], "peak_mb": every["peak_mb"],
        }
        recordings.append(rec)
    out = {
        "env": args.env, "seed": args.seed, "difficulty": args.difficulty, "fps": args.fps, "cpu_count": os.cpu_count(),
        "recordings": recordings,
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
