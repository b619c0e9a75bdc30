"""Sign parsing accuracy and speed of the offline parser on simulated signs.

Signs are the simulator's boards (``signscene.sim.signs.render_sign_texture``: every
environment style, random destinations from its vocabulary, random distinct symbols, a
"you are here" header on about half of them). Each is seen by a pinhole camera
(``--width`` x ``--height``, ``--hfov-deg``) and painted into the frame with the known
geometry (:func:`signscene.signs.synthetic.paint_board`), blurred and noised, then
rectified back with the board pose perturbed by ``--pose-noise-m`` / ``--pose-noise-deg``
(a fused pose is never exact) and parsed:

* ``head_on``: one view within 5 degrees of head-on;
* ``oblique45``: one view rotated 45 degrees about the board's vertical axis;
* ``merged``: ``--views`` views at random angles in [-50, 50] degrees and random distances,
  parsed one by one and merged (:func:`signscene.signs.merge.merge_parses`);
  ``single_view_accuracy`` is the mean over the same views parsed alone.

Accuracies are cue recall: the share of true (location, instruction) pairs read right
(location matched as in :func:`signscene.signs.metrics.score_sign`); ``*_precision`` is the
share of parsed cues that are right. ``parse_success_*`` is
the paper's table 2 criterion for one random destination per sign, for our parser and the
offline analogues of the Agrawal and ReasonNav baselines. ``seconds_per_sign`` is the mean
parse time of one rectified view on one core (onnxruntime and OpenMP limited to 1 thread).

Usage:
    python benchmarks/parse.py [--signs 40] [--seed 0]

Prints one JSON object.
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

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from signscene.geometry import se3  # noqa: E402
from signscene.instructions import Instruction  # noqa: E402
from signscene.signs import (  # noqa: E402
    AGRAWAL_VOCABULARY,
    REASONNAV_VOCABULARY,
    OfflineSignParser,
    ParseResult,
    merge_parses,
    parse_success,
    project_cues,
    rectify_view,
    score_sign,
)
from signscene.signs.synthetic import camera_viewing, degrade, paint_board  # noqa: E402
from signscene.types import Cue, Intrinsics  # noqa: E402

cv2.setNumThreads(1)

_ARROWS = [
    Instruction.FORWARD, Instruction.BACKWARDS, Instruction.LEFT, Instruction.RIGHT,
    Instruction.FORWARD_LEFT, Instruction.FORWARD_RIGHT, Instruction.BACKWARDS_LEFT,
    Instruction.BACKWARDS_RIGHT, Instruction.FORWARD_THEN_LEFT, Instruction.FORWARD_THEN_RIGHT,
    Instruction.LEFT_THEN_FORWARD, Instruction.RIGHT_THEN_FORWARD, Instruction.U_TURN,
]
_UP = [Instruction.UP_STAIRS, Instruction.UP_ESCALATOR]
_DOWN = [Instruction.DOWN_STAIRS, Instruction.DOWN_ESCALATOR]
_LEVEL = [Instruction.STAIRS, Instruction.ESCALATOR, Instruction.LIFT]


@dataclass
class SimSign:
    texture: np.ndarray
    size_m: tuple[float, float]
    truth: tuple[Cue, ...]


def make_sign(rng: np.random.Generator, px_per_m: float = 400.0) -> SimSign:
    """A random simulator board (content drawn as the simulator's vocabularies allow)."""
    from signscene.sim.envs import EnvType, Mount, env_spec
    from signscene.sim.signs import board_size, render_sign_texture
    from signscene.sim.world import SignBoard, SignRow

    env = env_spec(list(EnvType)[rng.integers(len(EnvType))])
    vocab = env.vocabulary
    style = env.look.sign
    names: set[str] = set()

    def pick(pool: tuple[str, ...], prefix: str = "") -> str:
        for _ in range(50):
            name = prefix + pool[rng.integers(len(pool))]
            if name not in names:
                names.add(name)
                return name
        raise RuntimeError("vocabulary exhausted")

    rows = []
    if rng.random() < 0.5:
        rows.append(SignRow(location=pick(vocab.locational), instruction=Instruction.LOCATIONAL, branch_id=None))
    count = int(rng.integers(2, 6))
    pool = _ARROWS * 3 + _UP + _DOWN + _LEVEL + [Instruction.TRAVELATOR]
    chosen: list[Instruction] = []
    while len(chosen) < count:
        instr = pool[rng.integers(len(pool))]
        if instr not in chosen:
            chosen.append(instr)
    for k, instr in enumerate(chosen):
        if instr in _UP:
            name = pick(vocab.upper, vocab.upper_prefix if rng.random() < 0.3 else "")
        elif instr in _DOWN:
            name = pick(vocab.lower, vocab.lower_prefix if rng.random() < 0.3 else "")
        elif instr is Instruction.TRAVELATOR:
            name = pick(vocab.far)
        else:
            name = pick(vocab.destinations)
        rows.append(SignRow(location=name, instruction=instr, branch_id=k))
    width, height = board_size(rows, row_height_m=style.row_height_m, bold=style.bold)
    board = SignBoard(
        id=0, mount=Mount.WALL, world_from_sign=np.eye(4), width_m=width, height_m=height, thickness_m=0.04,
        rows=tuple(rows), reader_branch_id=0, symbol_layout=style.symbol_layout,
    )
    texture = render_sign_texture(board, style, px_per_m=px_per_m)
    return SimSign(texture=texture, size_m=(width, height), truth=tuple(Cue(location=r.location, instruction=r.instruction) for r in rows))


def _background(rng: np.random.Generator, k: Intrinsics) -> np.ndarray:
    small = rng.integers(40, 220, (6, 8, 3)).astype(np.uint8)
    base = cv2.resize(small, (k.width, k.height), interpolation=cv2.INTER_CUBIC).astype(np.float32)
    base += rng.normal(0, 12, base.shape).astype(np.float32)
    return np.clip(base, 0, 255).astype(np.uint8)


def _perturbed(world_from_sign: np.ndarray, rng: np.random.Generator, noise_m: float, noise_deg: float) -> np.ndarray:
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    rotation, _ = cv2.Rodrigues(axis * math.radians(noise_deg) * rng.normal())
    return world_from_sign @ se3(rotation, rng.normal(0, noise_m, 3))


def view(sign: SimSign, rng: np.random.Generator, k: Intrinsics, *, angle_deg: float, distance_m: float, args: argparse.Namespace) -> tuple[np.ndarray, float]:
    """Rectified image of one synthetic view, and the view's rank score (larger is better)."""
    world_from_sign = np.eye(4)
    camera = camera_viewing(world_from_sign, angle_deg=angle_deg, distance_m=distance_m, height_offset_m=float(rng.uniform(-0.6, 0.2)))
    frame = paint_board(_background(rng, k), sign.texture, k, camera, world_from_sign, sign.size_m)
    frame = degrade(frame, rng, blur_px=float(rng.uniform(0.3, 0.9)), noise=float(rng.uniform(1.5, 4.0)))
    estimate = _perturbed(world_from_sign, rng, args.pose_noise_m, args.pose_noise_deg)
    rect = rectify_view(frame, k, camera, estimate, sign.size_m, px_per_m=200.0)
    return rect.image, math.cos(math.radians(angle_deg)) / distance_m


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--signs", type=int, default=40)
    ap.add_argument("--views", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--width", type=int, default=960)
    ap.add_argument("--height", type=int, default=720)
    ap.add_argument("--hfov-deg", type=float, default=63.0)
    ap.add_argument("--min-distance-m", type=float, default=3.0)
    ap.add_argument("--max-distance-m", type=float, default=5.0)
    ap.add_argument("--pose-noise-m", type=float, default=0.01)
    ap.add_argument("--pose-noise-deg", type=float, default=1.0)
    ap.add_argument("--dump", default="", help="folder to write the views parsed wrongly to (PNG + JSON)")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    fx = args.width / 2 / math.tan(math.radians(args.hfov_deg) / 2)
    k = Intrinsics(fx=fx, fy=fx, cx=(args.width - 1) / 2, cy=(args.height - 1) / 2, width=args.width, height=args.height)
    parser = OfflineSignParser()
    warm_up = np.random.default_rng(args.seed + 1)
    # Builds the OCR engine outside the timing (on its own generator: the signs stay the same).
    parser.parse(view(make_sign(warm_up), warm_up, k, angle_deg=0.0, distance_m=3.0, args=args)[0])

    def distance() -> float:
        return float(rng.uniform(args.min_distance_m, args.max_distance_m))

    totals = {"head_on": [0, 0, 0], "oblique45": [0, 0, 0], "single": [0, 0, 0], "merged": [0, 0, 0]}
    success = {"ours": 0, "ours_single": 0, "agrawal": 0, "reasonnav": 0, "queries": 0}
    times: list[float] = []

    def timed(image: np.ndarray) -> ParseResult:
        start = time.perf_counter()
        result = parser.parse(image)
        times.append(time.perf_counter() - start)
        return result

    dumped = 0

    def add(key: str, cues: tuple[Cue, ...], truth: tuple[Cue, ...], image: np.ndarray | None = None) -> None:
        nonlocal dumped
        s = score_sign(cues, truth)
        totals[key][0] += s.correct
        totals[key][1] += s.truth
        totals[key][2] += s.predicted
        if args.dump and image is not None and s.correct < s.truth:
            os.makedirs(args.dump, exist_ok=True)
            stem = os.path.join(args.dump, f"{dumped:03d}_{key}")
            cv2.imwrite(stem + ".png", image[..., ::-1])
            with open(stem + ".json", "w") as f:
                json.dump({"truth": [c.to_json_dict() for c in truth], "parsed": [c.to_json_dict() for c in cues]}, f, indent=1)
            dumped += 1

    for _ in range(args.signs):
        sign = make_sign(rng)
        head_on, _ = view(sign, rng, k, angle_deg=float(rng.uniform(-5, 5)), distance_m=distance(), args=args)
        add("head_on", timed(head_on).cues, sign.truth, head_on)
        oblique, _ = view(sign, rng, k, angle_deg=45.0 * (1 if rng.random() < 0.5 else -1), distance_m=distance(), args=args)
        add("oblique45", timed(oblique).cues, sign.truth, oblique)
        parses, ranks = [], []
        for _ in range(args.views):
            image, score = view(sign, rng, k, angle_deg=float(rng.uniform(-50, 50)), distance_m=distance(), args=args)
            result = timed(image)
            parses.append(result)
            ranks.append(-score)
            add("single", result.cues, sign.truth, image)
        merged = merge_parses(parses, ranks)
        add("merged", merged, sign.truth)
        destinations = [c for c in sign.truth if c.instruction is not Instruction.LOCATIONAL]
        goal = destinations[rng.integers(len(destinations))]
        best = parses[int(np.argmin(ranks))].cues
        success["queries"] += 1
        success["ours"] += parse_success(merged, goal.location, goal.instruction)
        success["ours_single"] += parse_success(best, goal.location, goal.instruction)
        success["agrawal"] += parse_success(project_cues(best, AGRAWAL_VOCABULARY), goal.location, goal.instruction)
        success["reasonnav"] += parse_success(project_cues(best, REASONNAV_VOCABULARY), goal.location, goal.instruction)

    def rate(key: str) -> float:
        correct, total, _ = totals[key]
        return round(correct / total, 4) if total else 0.0

    def precision(key: str) -> float:
        correct, _, predicted = totals[key]
        return round(correct / predicted, 4) if predicted else 1.0

    queries = max(1, success["queries"])
    print(
        json.dumps(
            {
                "signs": args.signs,
                "views_per_sign": args.views,
                "camera": f"{args.width}x{args.height}, hfov {args.hfov_deg} deg",
                "distance_m": [args.min_distance_m, args.max_distance_m],
                "head_on_accuracy": rate("head_on"),
                "oblique45_accuracy": rate("oblique45"),
                "single_view_accuracy": rate("single"),
                "merged_accuracy": rate("merged"),
                "head_on_precision": precision("head_on"),
                "oblique45_precision": precision("oblique45"),
                "merged_precision": precision("merged"),
                "parse_success_ours_merged": round(success["ours"] / queries, 4),
                "parse_success_ours_single": round(success["ours_single"] / queries, 4),
                "parse_success_agrawal_offline": round(success["agrawal"] / queries, 4),
                "parse_success_reasonnav_offline": round(success["reasonnav"] / queries, 4),
                "seconds_per_sign": round(float(np.mean(times)), 4),
                "seconds_per_sign_p90": round(float(np.quantile(times, 0.9)), 4),
            }
        )
    )


if __name__ == "__main__":
    main()
