"""The context of the active SignScene: what its state handlers share, and their common moves.

One :class:`ActiveSignScene` holds the robot, its perception backends, the sign parser and
reasoner, the parameters, the episode record and the current leg (its local map and what
the states found so far). The state handlers (:mod:`.search`, :mod:`.servo`, :mod:`.read`,
:mod:`.explore`) are plain functions of it; :func:`signscene.robot.active.run_leg` runs them.
The moves they share live here: perceiving a frame into the leg's map, scanning in place,
planned travel on the fused floor, grounding the goal in the leg's scene.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from signscene.fuse.keyframes import KeyframeConfig
from signscene.map.scene import SceneSign, SignScene
from signscene.pipeline import Pipeline, PipelineConfig
from signscene.reason.geometric import GeometricReasoner
from signscene.reason.ground import Grounding, ground
from signscene.robot.base import AimableCamera, Motion, Robot, turn_to
from signscene.robot.frontier import ground_polygon
from signscene.robot.motion import open_heading, travel
from signscene.robot.record import EpisodeRecord, Transition
from signscene.robot.states import LIVE_FUSION, ActiveConfig, LegState, Perception, State
from signscene.signs.base import SignParser
from signscene.types import Detection, Frame

__all__ = ["ActiveSignScene"]

log = logging.getLogger(__name__)


class ActiveSignScene:
    """The active SignScene's context (see the module docstring).

    Args:
        robot: The robot.
        perception: Sign detector, path segmenter, structure detector.
        parser: Sign parser.
        reasoner: Grounding reasoner.
        config: Parameters.
        record: Episode record; transitions, decisions, signs read and timings are appended to it.
        done: Called between motions: True stops the leg (the destination is reached).
        on_decision: Called with each grounding (e.g. to save its map render).
    """

    def __init__(self, robot: Robot, perception: Perception, parser: SignParser, reasoner: Any,
                 config: ActiveConfig | None = None, *, record: EpisodeRecord | None = None,
                 done: Callable[[], bool] | None = None,
                 on_decision: Callable[[Grounding, SceneSign], None] | None = None) -> None:
        self.robot = robot
        self.perception = perception
        self.parser = parser
        self.reasoner = reasoner
        self.probe = reasoner if isinstance(reasoner, GeometricReasoner) else GeometricReasoner()
        """Judges during EXPLORE whether the map is complete enough; the reasoner then decides once."""
        self.config = config or ActiveConfig()
        self.record = record if record is not None else EpisodeRecord()
        self.done = done or (lambda: False)
        self.on_decision = on_decision
        self.read_positions: list[np.ndarray] = []
        self.lost_positions: list[np.ndarray] = []
        """Where approached signs were lost from the viewpoint; one lost ``max_sign_losses`` times is given up."""
        self.blocked: list[tuple[np.ndarray, float]] = []
        """Obstacles met by bumping in this leg (centre, radius), odometry frame."""
        self.fail_at_dead_end = False
        """End the leg (FAILED) at a dead end instead of turning back: set while a backtrack is possible."""
        self.goal = ""
        self.heading_hint: float | None = None
        self.leg: LegState | None = None
        """The current leg's working state (None before the first)."""
        self.legs = 0

    # --- legs -----------------------------------------------------------------------------

    def begin_leg(self, goal: str, *, heading_hint: float | None = None, origin_xy: np.ndarray | None = None) -> LegState:
        """Start a leg (a fresh local map) without running it: the state handlers can then be stepped.

        ``heading_hint`` is the way to search first; ``origin_xy`` the place to move away
        from (the last junction's hub), default the robot's position.
        """
        self.goal = goal
        self.heading_hint = heading_hint if heading_hint is not None else self.robot.pose().yaw
        self.leg = LegState(pipeline=self.local_map(),
                            origin=self.robot.pose().xy if origin_xy is None else np.asarray(origin_xy, dtype=np.float64))
        self.legs += 1
        self.blocked = []  # odometry drifts: obstacles are remembered for one leg only
        return self.leg

    def local_map(self) -> Pipeline:
        """A fresh local map: the robot's own detectors through :class:`~signscene.pipeline.Pipeline`
        (live fusion parameters; failures raise; signs are read by the PARSE state, not here).
        Every frame is a keyframe: the state machine itself chooses the frames it fuses, and
        servoing needs the detector's boards in each."""
        p = self.perception
        given = {"signs": p.signs, "paths": p.paths} | ({"structures": p.structures} if p.structures else {})
        config = PipelineConfig(structures=None, fusion=LIVE_FUSION, parser=None, keyframes=KeyframeConfig(enabled=False))
        return Pipeline(config, strict=True, keep_views=False, backends=given)

    def current(self) -> LegState:
        """The current leg (a state handler runs inside one)."""
        assert self.leg is not None, "no leg begun (begin_leg)"
        return self.leg

    def survey(self) -> np.ndarray:
        """Scan in place into a throwaway local map (outside any leg); returns its floor outline.

        Returns:
            (N, 2) outline, odometry frame (:func:`~signscene.robot.frontier.ground_polygon`).
        """
        saved = self.leg
        self.leg = LegState(pipeline=self.local_map(), origin=self.robot.pose().xy)
        try:
            self.aim(0.0, 0.0)
            self.scan(self.config.scan_steps, signs=False)
            return ground_polygon(self.fused().paths)
        finally:
            self.leg = saved

    def log_transition(self, old: State | None, new: State, reason: str) -> None:
        """Append a transition (with the robot clock and this leg's number) to the episode record."""
        self.record.transitions.append(Transition(leg=self.legs, t=self.robot.time_s, old=old, new=new, reason=reason))
        log.info("leg %d %s -> %s: %s", self.legs, None if old is None else old.value, new.value, reason)

    # --- perception -----------------------------------------------------------------------

    def perceive(self, frame: Frame, *, signs: bool = True) -> list[Detection]:
        """Run the backends on ``frame`` and fuse it into the leg's map; returns its sign detections.

        ``signs=False`` skips the sign detector (a scan for the floor and structures only).
        """
        t0 = time.perf_counter()
        det = self.current().pipeline.add(frame, detect_signs=signs)
        self.record.timing.perception_frames += 1
        self.record.timing.perception_ms.append(1000 * (time.perf_counter() - t0))
        return det

    def fused(self) -> SignScene:
        """The leg's fused map so far (signs unread)."""
        return self.current().pipeline.fused()

    def observe(self) -> Frame:
        """A search frame (``search_width`` wide)."""
        w = self.config.search_width
        return self.robot.observe(width=w, height=w * 3 // 4)

    def scan(self, steps: int, *, signs: bool = True) -> bool:
        """Turn once around in ``steps`` stops, perceiving at each; True if a sign was detected."""
        found = False
        yaw0 = self.robot.pose().yaw
        for k in range(steps):
            turn_to(self.robot, yaw0 + 2 * math.pi * k / steps)
            found |= bool(self.perceive(self.observe(), signs=signs))
        turn_to(self.robot, yaw0)
        return found

    def new_sign(self, scene: SignScene) -> SceneSign | None:
        """The nearest fused sign facing the robot, not behind it, not read yet and not given up."""
        cfg = self.config
        here = self.robot.pose().xy
        best, best_d = None, math.inf
        for s in scene.signs:
            p = s.position[:2]
            if any(np.linalg.norm(p - q) < cfg.seen_radius_m for q in self.read_positions):
                continue
            losses = sum(1 for q in self.lost_positions if np.linalg.norm(p - q) < cfg.seen_radius_m)
            if losses >= cfg.max_sign_losses:
                continue
            to_robot = here - p
            if float(to_robot @ s.normal[:2]) <= 0.0:
                continue
            if self.heading_hint is not None:
                # A sign behind us, on the way we came, is for those coming the other way.
                ahead = np.array([math.cos(self.heading_hint), math.sin(self.heading_hint)])
                if float((p - here) @ ahead) < -cfg.behind_m:
                    continue
            d = float(np.linalg.norm(to_robot))
            if d < best_d:
                best, best_d = s, d
        return best

    # --- motion ---------------------------------------------------------------------------

    def open_heading(self, prefer: float, *, step_m: float = 3.0) -> tuple[float, float, np.ndarray | None]:
        """:func:`~signscene.robot.motion.open_heading` on this leg's fused floor."""
        leg = self.current()
        assert leg.origin is not None
        paths = self.fused().paths
        floor = paths.centers[:, :2] if len(paths) else np.zeros((0, 2))
        return open_heading(floor, self.robot.pose().xy, leg.origin, prefer, step_m=step_m)

    def heading_to(self, xy: np.ndarray) -> float:
        """Odometry heading from the robot to ``xy``, radians."""
        d = np.asarray(xy)[:2] - self.robot.pose().xy
        return float(math.atan2(d[1], d[0]))

    def aim(self, pan: float, tilt: float) -> None:
        """Point the camera, if the robot can (:class:`~signscene.robot.base.AimableCamera`)."""
        if isinstance(self.robot, AimableCamera):
            self.robot.aim_camera(pan, tilt)

    def camera_height(self) -> float:
        """The camera's height above the floor: the robot's ``config.camera_height_m``, else the configured one."""
        return float(getattr(getattr(self.robot, "config", None), "camera_height_m", self.config.camera_height_m))

    def travel(self, goal_xy: np.ndarray, yaw: float | None = None, *, tolerance_m: float = 0.15,
               max_distance_m: float = math.inf) -> Motion:
        """:func:`~signscene.robot.motion.travel` in this leg's fused floor polygon."""
        poly = ground_polygon(self.fused().paths)
        return travel(self.robot, goal_xy, poly, self.blocked, done=self.done, yaw=yaw, tolerance_m=tolerance_m,
                      max_replans=self.config.max_replans, max_distance_m=max_distance_m)

    # --- grounding ------------------------------------------------------------------------

    def scene(self) -> SignScene:
        """The leg's scene for grounding: the parsed sign (first, with its cues) and the other fused signs."""
        leg = self.current()
        assert leg.parsed is not None
        built = self.fused()
        others = tuple(s for s in built.signs if np.linalg.norm(s.position - leg.parsed.position) >= self.config.seen_radius_m)
        # The parsed sign keeps its cues; ids must stay unique.
        parsed = SceneSign(id=0, world_from_sign=leg.parsed.world_from_sign, size_m=leg.parsed.size_m,
                           observations=leg.parsed.observations, views=leg.parsed.views, cues=leg.parsed.cues,
                           parses=leg.parsed.parses, crops=leg.parsed.crops, text=leg.parsed.text)
        return SignScene(signs=(parsed, *others), structures=built.structures, paths=built.paths, provenance=built.provenance)

    def try_ground(self, reasoner: Any = None) -> Grounding:
        """Ground the goal in :meth:`scene` with ``reasoner`` (default: the agent's); timed as a decision."""
        t0 = time.perf_counter()
        g = ground(self.scene(), self.goal, self.reasoner if reasoner is None else reasoner, threshold=self.config.threshold,
                   render=self.config.render)
        self.record.timing.decision_ms.append(1000 * (time.perf_counter() - t0))
        return g
