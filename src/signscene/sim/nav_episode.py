"""One simulated sign-following episode, and a benchmark of many (``signscene navigate[-bench]``).

:func:`run_episode` builds a :class:`~signscene.sim.nav_world.NavWorld`, puts a
:class:`~signscene.sim.robot.SimRobot` at its start and runs
:func:`signscene.robot.navigate.navigate` with the offline pipeline (or a VLM), sign boards
from the OCR detector or the simulator's truth, structures and floor from the simulator's
truth. It returns a JSON-ready record and can write the top-down trajectory plot, the
sign-centric maps of each decision and each decision as a scenario in the SiGNgapore layout
(:mod:`signscene.sim.nav_record`), which ``signscene bench`` grades.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from signscene.errors import ConfigError
from signscene.robot.active import Perception
from signscene.robot.navigate import NavigateConfig, navigate
from signscene.sim.nav_record import DecisionRecorder
from signscene.sim.nav_world import build_nav_world
from signscene.sim.robot import SimRobot, SimRobotConfig
from signscene.sim.truth import SimTruthPathSegmenter, SimTruthSignDetector, SimTruthStructureDetector

__all__ = ["EpisodeConfig", "run_episode", "episode_hops", "SIGN_DETECTORS"]

SIGN_DETECTORS = ("sim-truth", "ocr")


@dataclass(frozen=True, slots=True, kw_only=True)
class EpisodeConfig:
    """One episode.

    Attributes:
        env: Environment type.
        seed: World and noise seed.
        hops: Signs between the start and the destination.
        goal: Destination text given to the robot (None: the world's destination name).
        signs: Sign detector: ``sim-truth`` (board masks only) or ``ocr``.
        vlm: VLM spec for parsing and reasoning; None: offline parser, geometric reasoner.
        vlm_options: ``create_vlm`` options (cache, replay).
        robot: Robot parameters.
        navigate: Budgets.
    """

    env: str = "mall_a"
    seed: int = 0
    hops: int = 3
    goal: str | None = None
    signs: str = "sim-truth"
    vlm: str | None = None
    vlm_options: dict[str, Any] | None = None
    robot: SimRobotConfig = SimRobotConfig()
    navigate: NavigateConfig = NavigateConfig()


def episode_hops(seed: int, episode: int) -> int:
    """Signs to the destination for bench episode ``episode``: 2, 3 or 4, drawn from the seed."""
    return int(np.random.default_rng([int(seed), int(episode), 17]).integers(2, 5))


class _Counting:
    """Wraps a VLM, counting its ``generate`` calls."""

    def __init__(self, vlm: Any) -> None:
        self._vlm = vlm
        self.calls = 0
        self.seconds = 0.0

    def generate(self, request: Any) -> Any:
        self.calls += 1
        t0 = time.perf_counter()
        try:
            return self._vlm.generate(request)
        finally:
            self.seconds += time.perf_counter() - t0

    def __getattr__(self, name: str) -> Any:
        return getattr(self._vlm, name)


def _pipeline(cfg: EpisodeConfig) -> tuple[Any, Any, _Counting | None]:
    if cfg.vlm is None:
        from signscene.reason.geometric import GeometricReasoner
        from signscene.understand import make_parser

        return make_parser("offline"), GeometricReasoner(), None
    from signscene.reason.vlm import VLMReasoner
    from signscene.signs import vlm_parser
    from signscene.vlm import create_vlm

    vlm = _Counting(create_vlm(cfg.vlm, **(cfg.vlm_options or {})))
    return vlm_parser.VLMSignParser(vlm, prompts=vlm_parser.prompt_set("signscene")), VLMReasoner(vlm), vlm  # type: ignore[arg-type]


def _sign_detector(name: str, robot: SimRobot) -> Any:
    if name == "sim-truth":
        return SimTruthSignDetector(robot)
    if name == "ocr":
        from signscene.perception import create

        # One core, as the loop's timings claim; the text is read later, by the parser.
        return create("signs", "ocr", num_threads=1)
    raise ConfigError(f"unknown sign detector {name!r}; choose one of {', '.join(SIGN_DETECTORS)}")


def run_episode(cfg: EpisodeConfig, *, out_dir: str | Path | None = None, record_dir: str | Path | None = None,
                name: str = "episode") -> dict[str, Any]:
    """Run one episode; returns its JSON-ready record (deterministic in ``cfg`` apart from timings).

    Args:
        cfg: The episode.
        out_dir: If given, writes ``<name>.png`` (trajectory plot) and ``<name>_maps/`` (the
            sign-centric map of each decision) there.
        record_dir: If given, each junction decision as a scenario in the SiGNgapore layout,
            ``record_dir/E1/S<k>/``, with a query and ground truth (see :mod:`signscene.sim.nav_record`);
            the record's ``recorded`` lists them.
        name: File name stem of the outputs.
    """
    nav = build_nav_world(cfg.env, cfg.seed, hops=cfg.hops)
    robot = SimRobot(nav, np.random.default_rng([cfg.seed, 5]), cfg.robot)
    goal = cfg.goal if cfg.goal is not None else nav.destination
    perception = Perception(signs=_sign_detector(cfg.signs, robot), paths=SimTruthPathSegmenter(robot),
                            structures=SimTruthStructureDetector(robot))
    parser, reasoner, vlm = _pipeline(cfg)
    maps: list[tuple[int, np.ndarray]] = []
    recorder = DecisionRecorder(Path(record_dir), robot) if record_dir is not None else None
    if recorder is not None:
        robot.on_frame = recorder.on_frame
    decision_poses: list[tuple[float, float]] = []

    def on_decision(g: Any, sign: Any) -> None:
        decision_poses.append((robot.pose().x, robot.pose().y))
        if recorder is not None:
            recorder.on_decision(decision=len(decision_poses), goal=goal)
        if g.topdown is not None:
            maps.append((len(maps) + 1, g.topdown.image))

    t0 = time.perf_counter()
    try:
        result = navigate(robot, goal, perception, parser, reasoner, at_destination=robot.at_destination,
                          config=cfg.navigate, on_decision=on_decision)
    finally:
        if recorder is not None:
            recorder.close()
    wall = time.perf_counter() - t0
    # The robot's own computing: everything but simulating the world and waiting for the VLM.
    loop_s = wall - robot.simulator_s - (vlm.seconds if vlm else 0.0)
    shortest = nav.shortest_path_m(clearance_m=cfg.robot.radius_m)
    timing = result.record.get("timing", {})
    rec: dict[str, Any] = {
        "env": nav.env, "seed": cfg.seed, "hops": cfg.hops, "destination": nav.destination, "goal": goal,
        "signs_detector": cfg.signs, "pipeline": "vlm" if cfg.vlm else "offline",
        "succeeded": result.succeeded, "reason": result.reason, "legs": result.legs, "signs_read": result.signs_read,
        "backtracks": result.backtracks,
        "time_s": result.time_s, "path_m": round(robot.path_length_m, 3), "shortest_m": round(shortest, 3),
        "path_ratio": round(robot.path_length_m / shortest, 4) if shortest > 0 else None,
        "bumps": robot.bumps, "final_junction": robot.junction, "vlm_calls": vlm.calls if vlm else 0,
        "decision_ms": _mean(timing.get("decision_ms", [])), "perception_ms": _mean(timing.get("perception_ms", [])),
        "perception_ms_p90": round(float(np.percentile(timing["perception_ms"], 90)), 3) if timing.get("perception_ms") else None,
        "decisions": len(result.record.get("decisions", [])),
        "control_tick_ms": round(robot.control_tick_ms, 4), "wall_s": round(wall, 3),
        "loop_s": round(loop_s, 3), "simulator_s": round(robot.simulator_s, 3),
        "realtime_factor": round(loop_s / result.time_s, 4) if result.time_s > 0 else None,
        "perception_frames": timing.get("perception_frames", 0),
        "record": {k: v for k, v in result.record.items() if k != "timing"},
    }
    if recorder is not None:
        rec["recorded"] = recorder.scenarios
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        from PIL import Image

        for k, img in maps:
            (out / f"{name}_maps").mkdir(exist_ok=True)
            Image.fromarray(img).save(out / f"{name}_maps" / f"decision_{k:02d}.png")
        from signscene.sim.nav_plot import plot_episode

        plot_episode(nav, robot, decision_poses, out / f"{name}.png", title=f"{nav.env} seed {cfg.seed}: {result.reason}")
        (out / f"{name}.json").write_text(json.dumps(rec, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    return rec


def _mean(values: list[float]) -> float | None:
    return round(float(np.mean(values)), 3) if values else None
