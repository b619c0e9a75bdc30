"""One simulated sign-following episode, and a benchmark of many (``signscene navigate[-bench]``).

:func:`run_episode` builds a :class:`~signscene.sim.nav.world.NavWorld`, puts a
:class:`~signscene.sim.nav.robot.SimRobot` at its start and runs
:func:`signscene.robot.navigate.navigate` with the offline pipeline (or a VLM).

By default everything the robot knows comes from its own perception: sign boards from the
OCR detector, the floor from the ``seeded`` path segmenter, structures from the ``geometric``
detector (registry backends, :mod:`signscene.perception.registry`), and it decides itself
that it has arrived (it reads a "you are here" line naming the goal and stops at that board).
The simulator only judges the stop afterwards: within
:data:`~signscene.sim.nav.world.STOP_RADIUS_M` of the destination is success, anywhere else
the failure "stopped at the wrong place". Simulator truth enters only through ``oracle``
stages named explicitly (:data:`ORACLE_STAGES`): ``signs``, ``paths``, ``structures`` (the
rendered instance masks, :mod:`signscene.sim.nav.truth`) and ``arrival`` (the episode ends when
the simulator says the robot is in the destination region, and reading does not stop it).
Every record names the resolved backends (``perception``, ``oracle``, ``arrival``).

It returns a JSON-ready record and can write the top-down trajectory plot, the
sign-centric maps of each decision and each decision as a scenario in the SiGNgapore layout
(:mod:`signscene.sim.nav.record`), which ``signscene bench`` grades.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from signscene.errors import ConfigError
from signscene.robot.active import Perception
from signscene.robot.navigate import EpisodeResult, navigate
from signscene.sim.nav.record import DecisionRecorder
from signscene.sim.nav.config import ORACLE_STAGES, EpisodeConfig, parse_oracle
from signscene.sim.nav.robot import SimRobot
from signscene.sim.nav.truth import SimTruthPathSegmenter, SimTruthSignDetector, SimTruthStructureDetector
from signscene.sim.nav.world import STOP_RADIUS_M, build_nav_world

__all__ = ["EpisodeConfig", "run_episode", "episode_hops", "ORACLE_STAGES", "parse_oracle", "resolved_perception",
           "make_perception", "judge", "Verdict", "WRONG_PLACE"]

TRUTH = "sim-truth"
"""The name outputs give a stage taken from the simulator (:mod:`signscene.sim.nav.truth`)."""

WRONG_PLACE = "stopped at the wrong place"
"""The failure reason of a robot that decided it had arrived, farther than the stop radius from the destination."""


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
        from signscene.signs.understand import make_parser

        return make_parser("offline"), GeometricReasoner(), None
    from signscene.reason.vlm import VLMReasoner
    from signscene.signs import vlm_parser
    from signscene.vlm import create_vlm

    vlm = _Counting(create_vlm(cfg.vlm, **(cfg.vlm_options or {})))
    return vlm_parser.VLMSignParser(vlm, prompts=vlm_parser.prompt_set("signscene")), VLMReasoner(vlm), vlm  # type: ignore[arg-type]


@dataclass(frozen=True, slots=True, kw_only=True)
class Verdict:
    """The simulator's judgement of an episode.

    Attributes:
        succeeded: The robot is at the destination.
        reason: ``"destination reached"``, :data:`WRONG_PLACE`, or the robot's own reason for
            ending without deciding it had arrived (gave up, a budget spent).
        stop_error_m: Distance from the robot's stop to the destination point (None: it did
            not stop deciding it had arrived, or stopped in another junction).
    """

    succeeded: bool
    reason: str
    stop_error_m: float | None


def judge(result: EpisodeResult, robot: SimRobot, *, oracle_arrival: bool) -> Verdict:
    """Judge where ``robot`` ended ``result``: a stop within :data:`~signscene.sim.nav.world.STOP_RADIUS_M`
    of the destination succeeds, elsewhere it is :data:`WRONG_PLACE`. With the arrival oracle
    the episode succeeded when the oracle ended it (as the simulator's word is the arrival)."""
    error = robot.stop_error_m() if result.arrived else math.inf
    shown = round(error, 3) if math.isfinite(error) else None
    if oracle_arrival or not result.arrived:
        return Verdict(succeeded=result.arrived, reason=result.reason, stop_error_m=shown)
    ok = error <= STOP_RADIUS_M
    return Verdict(succeeded=ok, reason="destination reached" if ok else WRONG_PLACE, stop_error_m=shown)


def resolved_perception(cfg: EpisodeConfig) -> dict[str, Any]:
    """What the episode's outputs say it used: ``perception`` (backend per stage, ``sim-truth``
    for an oracle stage), ``oracle`` (the stages taken from the simulator) and ``arrival``
    (``reading``: the robot's own decision; ``oracle``: the simulator's word)."""
    oracle = parse_oracle(",".join(cfg.oracle))
    stages = {"signs": cfg.signs, "paths": cfg.paths, "structures": cfg.structures}
    return {"perception": {k: TRUTH if k in oracle else v for k, v in stages.items()}, "oracle": list(oracle),
            "arrival": "oracle" if "arrival" in oracle else "reading"}


def _backend(role: str, name: str) -> Any:
    from signscene.perception import create

    if name in ("annotations", TRUTH):
        raise ConfigError(f"--{role} {name!r} reads simulator truth; a live robot takes it only as an oracle: "
                          f"use --oracle {role}")
    # One core, as the loop's timings claim; the text is read later, by the parser.
    return create(role, name, num_threads=1) if (role, name) == ("signs", "ocr") else create(role, name)


def make_perception(cfg: EpisodeConfig, robot: SimRobot) -> Perception:
    """The episode's per-frame backends: registry backends, or simulator truth for ``cfg.oracle`` stages."""
    oracle = parse_oracle(",".join(cfg.oracle))
    return Perception(
        signs=SimTruthSignDetector(robot) if "signs" in oracle else _backend("signs", cfg.signs),
        paths=SimTruthPathSegmenter(robot) if "paths" in oracle else _backend("paths", cfg.paths),
        structures=SimTruthStructureDetector(robot) if "structures" in oracle else _backend("structures", cfg.structures),
    )


def run_episode(cfg: EpisodeConfig, *, out_dir: str | Path | None = None, record_dir: str | Path | None = None,
                name: str = "episode", viz: Any = None) -> dict[str, Any]:
    """Run one episode; returns its JSON-ready record (deterministic in ``cfg`` apart from timings).

    Args:
        cfg: The episode.
        out_dir: If given, writes ``<name>.png`` (trajectory plot), ``<name>_maps/`` (the
            sign-centric map of each decision) and ``<name>_track.csv`` (the robot's track,
            :func:`signscene.viz.outputs.write_track`) there.
        record_dir: If given, each junction decision as a scenario in the SiGNgapore layout,
            ``record_dir/E1/S<k>/``, with a query and ground truth (see :mod:`signscene.sim.nav.record`);
            the record's ``recorded`` lists them.
        name: File name stem of the outputs.
        viz: A :class:`~signscene.viz.RerunLogger` that gets each decision as it is made, then
            the signs read and the robot's track (``navigate --rerun``); None: no recording.
    """
    nav = build_nav_world(cfg.env, cfg.seed, hops=cfg.hops)
    robot = SimRobot(nav, np.random.default_rng([cfg.seed, 5]), cfg.robot)
    goal = cfg.goal if cfg.goal is not None else nav.destination
    used = resolved_perception(cfg)
    perception = make_perception(cfg, robot)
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
        if viz is not None:
            decision = {"t": round(robot.time_s, 3), "robot": robot.pose().to_json_dict(), **g.to_json_dict()}
            viz.log_decision(decision, step=len(decision_poses), robot_time_s=robot.time_s,
                             map_image=None if g.topdown is None else g.topdown.image)

    t0 = time.perf_counter()
    try:
        oracle_arrival = robot.at_destination if used["arrival"] == "oracle" else None
        result = navigate(robot, goal, perception, parser, reasoner, at_destination=oracle_arrival,
                          config=cfg.navigate, on_decision=on_decision)
    finally:
        if recorder is not None:
            recorder.close()
    wall = time.perf_counter() - t0
    if viz is not None:
        viz.log_signs_read(result.record.get("signs_read", []))
        viz.log_robot_path(np.array([p.t for p in robot.track]), np.array([[p.odom.x, p.odom.y] for p in robot.track]))
    # The robot's own computing: everything but simulating the world and waiting for the VLM.
    loop_s = wall - robot.simulator_s - (vlm.seconds if vlm else 0.0)
    # The oracle ends an episode where its region begins; the robot's own stop is judged at the destination.
    shortest = nav.shortest_path_m(clearance_m=cfg.robot.radius_m, region=used["arrival"] == "oracle")
    timing = result.record.get("timing", {})
    verdict = judge(result, robot, oracle_arrival=used["arrival"] == "oracle")
    rec: dict[str, Any] = {
        "env": nav.env, "seed": cfg.seed, "hops": cfg.hops, "destination": nav.destination, "goal": goal,
        "signs_detector": used["perception"]["signs"], "pipeline": "vlm" if cfg.vlm else "offline", **used,
        "succeeded": verdict.succeeded, "reason": verdict.reason, "robot_reason": result.reason,
        "stop_error_m": verdict.stop_error_m,
        "legs": result.legs, "signs_read": result.signs_read,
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
        from signscene.sim.nav.plot import plot_episode

        plot_episode(nav, robot, decision_poses, out / f"{name}.png", title=f"{nav.env} seed {cfg.seed}: {verdict.reason}")
        from signscene.viz.outputs import write_track

        write_track(out / f"{name}_track.csv", robot.track)
        (out / f"{name}.json").write_text(json.dumps(rec, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    return rec


def _mean(values: list[float]) -> float | None:
    return round(float(np.mean(values)), 3) if values else None
