"""Active SignScene (paper section 3.4): acquire a SignScene on one's own and ground a goal.

One :class:`ActiveSignScene` leg runs a small state machine, one method per state::

    SEARCH   look ahead, then turn in place, detecting signs (a new one: facing us, not
             behind us, not read yet); none: advance along the open floor that leads away
             from where the leg began, and search again (budgeted); at a dead end (or
             after three advances that got nowhere) turn back, or end the leg when
             ``fail_at_dead_end`` (the loop can backtrack)
    APPROACH servo to a viewpoint facing the sign head-on at a reading distance, tilting the
             camera for high boards, re-estimating the sign pose from depth on the way
    PARSE    read the sign from the aligned views; a "you are here" line naming the goal:
             ARRIVE; goal not on it: back to SEARCH
    EXPLORE  turn in place, then again at the junction's hub (the widest open point near
             the sign); visit frontier candidates (convex protrusions of the ground region),
             the one nearest the matched arrow first, until the goal grounds (geometric
             probe) without a tie, within ``arrow_tolerance_deg`` of the arrow and clear
             of the runner-up
    GROUND   match, render the sign-centric map, reason (one VLM call), lift to a 3D subgoal
    GO       drive to the subgoal
    ARRIVE   walk up to the board that names the goal and stop: the robot's own decision
             that it has arrived (``arrive_by_reading``; the leg result says ``arrived``)
    DONE / FAILED

Every transition is logged with its reason in the episode record. Perception runs on the
frames the states ask for (one per scan stop, ``search_width`` wide), not on every
control tick; sign reading uses frames taken at the aligned viewpoint. A sign lost from
its viewpoint is approached again once (the way may have been blocked), then given up. APPROACH lives in :mod:`.servo`,
EXPLORE in :mod:`.explore`, the shared data in :mod:`.states`.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from signscene.fuse import SceneBuilder
from signscene.reason.geometric import GeometricReasoner
from signscene.reason.ground import Grounding, ground
from signscene.instructions import Instruction
from signscene.reason.match import best_match, match_locations
from signscene.robot.base import AimableCamera, Motion, Robot, drive_to, turn_to, wrap_angle
from signscene.robot.explore import ExploreMixin
from signscene.robot.frontier import ground_polygon
from signscene.robot.motion import open_heading, travel
from signscene.robot.servo import ServoMixin
from signscene.robot.states import LIVE_FUSION, ActiveConfig, LegResult, LegState, Perception, State
from signscene.scene import SceneSign, SignScene
from signscene.signs.base import SignParser
from signscene.signs.pipeline import read_sign
from signscene.types import Frame

__all__ = ["State", "ActiveConfig", "Perception", "LegResult", "ActiveSignScene"]

log = logging.getLogger(__name__)

class ActiveSignScene(ServoMixin, ExploreMixin):
    """The active SignScene state machine (see the module docstring).

    Args:
        robot: The robot.
        perception: Sign detector, path segmenter, structure detector.
        parser: Sign parser.
        reasoner: Grounding reasoner.
        config: Parameters.
        record: Episode record dict; transitions and decisions are appended to its lists.
        done: Called between motions: True stops the leg (the destination is reached).
        on_decision: Called with each grounding (e.g. to save its map render).
    """

    def __init__(self, robot: Robot, perception: Perception, parser: SignParser, reasoner: Any,
                 config: ActiveConfig | None = None, *, record: dict[str, Any] | None = None,
                 done: Callable[[], bool] | None = None,
                 on_decision: Callable[[Grounding, SceneSign], None] | None = None) -> None:
        self.robot = robot
        self.perception = perception
        self.parser = parser
        self.reasoner = reasoner
        self.probe = reasoner if isinstance(reasoner, GeometricReasoner) else GeometricReasoner()
        """Judges during EXPLORE whether the map is complete enough; the reasoner then decides once."""
        self.config = config or ActiveConfig()
        self.record = record if record is not None else {}
        self.record.setdefault("transitions", [])
        self.record.setdefault("decisions", [])
        self.record.setdefault("timing", {"decision_ms": [], "perception_frames": 0})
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
        self._leg: LegState | None = None
        self.legs = 0

    # --- driver ---------------------------------------------------------------------------

    def run_leg(self, goal: str, *, heading_hint: float | None = None, origin_xy: np.ndarray | None = None) -> LegResult:
        """Run SEARCH ... GO once; returns how it ended (``DONE`` also when the destination was reached)."""
        self.begin_leg(goal, heading_hint=heading_hint, origin_xy=origin_xy)
        state, reason = State.SEARCH, "start of leg"
        self.log_transition(None, state, reason)
        handlers = {State.SEARCH: self.search, State.APPROACH: self.approach, State.PARSE: self.parse,
                    State.EXPLORE: self.explore, State.GROUND: self.ground, State.GO: self.go,
                    State.ARRIVE: self.arrive}
        last = None
        while state not in (State.DONE, State.FAILED):
            if self.done():
                new, reason = State.DONE, "destination reached"
            else:
                new, reason = handlers[state]()
            self.log_transition(state, new, reason)
            last, state = state, new
        leg = self._leg
        g = leg.grounding
        return LegResult(state=state, reason=reason, last_state=last, grounding=g, scene=leg.scene,
                         heading_rad=None if g is None else g.heading_rad, origin_xy=leg.hub,
                         arrived=state is State.DONE and last is State.ARRIVE)

    def begin_leg(self, goal: str, *, heading_hint: float | None = None, origin_xy: np.ndarray | None = None) -> None:
        """Start a leg (a fresh local map) without running it: the state methods can then be stepped.

        ``heading_hint`` is the way to search first; ``origin_xy`` the place to move away
        from (the last junction's hub), default the robot's position.
        """
        self.goal = goal
        self.heading_hint = heading_hint if heading_hint is not None else self.robot.pose().yaw
        self._leg = LegState(builder=SceneBuilder(LIVE_FUSION, backends={"signs": "live", "paths": "live"}),
                         origin=self.robot.pose().xy if origin_xy is None else np.asarray(origin_xy, dtype=np.float64))
        self.legs += 1
        self.blocked = []  # odometry drifts: obstacles are remembered for one leg only

    def survey(self) -> np.ndarray:
        """Scan in place into a throwaway local map (outside any leg); returns its floor outline.

        Returns:
            (N, 2) outline, odometry frame (:func:`~signscene.robot.frontier.ground_polygon`).
        """
        saved = self._leg
        self._leg = LegState(builder=SceneBuilder(LIVE_FUSION, backends={"signs": "live", "paths": "live"}),
                             origin=self.robot.pose().xy)
        try:
            self._aim(0.0, 0.0)
            self._scan(self.config.scan_steps, signs=False)
            return ground_polygon(self._leg.builder.build().paths)
        finally:
            self._leg = saved

    def log_transition(self, old: State | None, new: State, reason: str) -> None:
        """Append a transition (with the robot clock and this leg's number) to the episode record."""
        entry = {"leg": self.legs, "t": round(self.robot.time_s, 3), "from": None if old is None else old.value,
                 "to": new.value, "reason": reason}
        self.record["transitions"].append(entry)
        log.info("leg %d %s -> %s: %s", self.legs, entry["from"], new.value, reason)

    # --- perception helpers ---------------------------------------------------------------

    def _perceive(self, frame: Frame, *, signs: bool = True) -> list:
        t0 = time.perf_counter()
        det = self.perception.signs.detect_signs(frame) if signs else []
        structures = self.perception.structures.detect_structures(frame) if self.perception.structures else []
        mask = self.perception.paths.segment_paths(frame)
        assert self._leg is not None
        self._leg.builder.add(frame, signs=det, structures=structures, path_mask=mask)
        self.record["timing"]["perception_frames"] += 1
        self.record["timing"].setdefault("perception_ms", []).append(round(1000 * (time.perf_counter() - t0), 2))
        return det

    def _observe(self) -> Frame:
        """A search frame (``search_width`` wide)."""
        w = self.config.search_width
        return self.robot.observe(width=w, height=w * 3 // 4)

    def _new_sign(self, scene: SignScene) -> SceneSign | None:
        """The nearest fused sign facing the robot, not behind it, not read yet and not given up."""
        here = self.robot.pose().xy
        best, best_d = None, math.inf
        for s in scene.signs:
            p = s.position[:2]
            if any(np.linalg.norm(p - q) < self.config.seen_radius_m for q in self.read_positions):
                continue
            losses = sum(1 for q in self.lost_positions if np.linalg.norm(p - q) < self.config.seen_radius_m)
            if losses >= self.config.max_sign_losses:
                continue
            to_robot = here - p
            if float(to_robot @ s.normal[:2]) <= 0.0:
                continue
            if self.heading_hint is not None:
                # A sign behind us, on the way we came, is for those coming the other way.
                ahead = np.array([math.cos(self.heading_hint), math.sin(self.heading_hint)])
                if float((p - here) @ ahead) < -1.0:
                    continue
            d = float(np.linalg.norm(to_robot))
            if d < best_d:
                best, best_d = s, d
        return best

    def _scan(self, steps: int, *, signs: bool = True) -> bool:
        """Turn once around in ``steps`` stops, perceiving at each; True if a sign was detected."""
        found = False
        yaw0 = self.robot.pose().yaw
        for k in range(steps):
            turn_to(self.robot, yaw0 + 2 * math.pi * k / steps)
            found |= bool(self._perceive(self._observe(), signs=signs))
        turn_to(self.robot, yaw0)
        return found

    def _open_heading(self, prefer: float, *, step_m: float = 3.0) -> tuple[float, float, np.ndarray | None]:
        """:func:`~signscene.robot.motion.open_heading` on this leg's fused floor."""
        assert self._leg is not None and self._leg.origin is not None
        paths = self._leg.builder.build().paths
        floor = paths.centers[:, :2] if len(paths) else np.zeros((0, 2))
        return open_heading(floor, self.robot.pose().xy, self._leg.origin, prefer, step_m=step_m)

    def _heading_to(self, xy: np.ndarray) -> float:
        d = np.asarray(xy)[:2] - self.robot.pose().xy
        return float(math.atan2(d[1], d[0]))

    def _aim(self, pan: float, tilt: float) -> None:
        if isinstance(self.robot, AimableCamera):
            self.robot.aim_camera(pan, tilt)

    def _travel(self, goal_xy: np.ndarray, yaw: float | None = None, *, tolerance_m: float = 0.15,
                max_distance_m: float = math.inf) -> Motion:
        """:func:`~signscene.robot.motion.travel` in this leg's fused floor polygon."""
        assert self._leg is not None
        poly = ground_polygon(self._leg.builder.build().paths)
        return travel(self.robot, goal_xy, poly, self.blocked, done=self.done, yaw=yaw, tolerance_m=tolerance_m,
                      max_replans=self.config.max_replans, max_distance_m=max_distance_m)

    # --- states ---------------------------------------------------------------------------

    def search(self) -> tuple[State, str]:
        """Look ahead, scan in place, else advance; a new sign facing the robot leads to APPROACH."""
        leg = self._leg
        assert leg is not None
        self._aim(0.0, 0.0)
        self._perceive(self._observe())
        target = self._new_sign(leg.builder.build())
        if target is None:
            self._scan(self.config.scan_steps)
            target = self._new_sign(leg.builder.build())
        if target is not None:
            leg.target = target
            return State.APPROACH, f"sign at {np.round(target.position, 2).tolist()} ({target.observations} detections)"
        if leg.advances >= self.config.max_advances:
            return State.FAILED, f"no unread sign found after {leg.advances} search advances"
        leg.advances += 1
        assert self.heading_hint is not None
        turn_to(self.robot, self.heading_hint)
        self._perceive(self._observe())
        yaw, reach, target = self._open_heading(self.heading_hint, step_m=self.config.advance_m)
        if reach < 1.0 or target is None:
            if self.fail_at_dead_end:
                return State.FAILED, f"dead end: no floor ahead after {leg.advances} search advance(s)"
            # Dead end ahead: turn back, and let the way back count as progress.
            self.heading_hint = wrap_angle(self.heading_hint + math.pi)
            leg.origin = self.robot.pose().xy
            return State.SEARCH, "no floor ahead; turning back"
        self.heading_hint = yaw
        m = self._travel(target, max_distance_m=2.0 * self.config.advance_m)
        if m.distance_m < 0.3:
            # The fused floor is too thin to plan in (a narrow path), or the robot is pinned:
            # drive straight on, else sideways, else back, whichever frees it.
            for turn in (0.0, math.pi / 2, -math.pi / 2, math.pi):
                p = self.robot.pose()
                way = yaw + turn
                m = drive_to(self.robot, p.xy + (self.config.advance_m if turn == 0.0 else 1.5) * np.array([math.cos(way), math.sin(way)]))
                if m.distance_m >= 0.5:
                    break
        if m.bumped:
            self.heading_hint = wrap_angle(yaw + math.radians(30))
        leg.advance_xy.append(self.robot.pose().xy)
        if len(leg.advance_xy) > 3 and float(np.linalg.norm(leg.advance_xy[-1] - leg.advance_xy[-4])) < 2.0:
            # The last three advances (the ends of advances k-3 and k) got nowhere: pinned
            # among obstacles. Treat it as a dead end.
            if self.fail_at_dead_end:
                return State.FAILED, f"stuck: three search advances moved less than 2 m (after {leg.advances})"
            self.heading_hint = wrap_angle(yaw + math.pi)
            leg.origin = self.robot.pose().xy
            leg.advance_xy = []
            return State.SEARCH, "stuck; turning back"
        return State.SEARCH, f"no new sign; advanced {m.distance_m:.1f} m" + (" (bumped)" if m.bumped else "")

    def parse(self) -> tuple[State, str]:
        """Read the sign; the goal on it leads to EXPLORE, else back to SEARCH."""
        leg = self._leg
        assert leg is not None and leg.target is not None
        self._aim(0.0, 0.0)
        t0 = time.perf_counter()
        parsed = read_sign(leg.target, leg.read_frames, self.parser, max_views=3)
        self.record["timing"]["decision_ms"].append(round(1000 * (time.perf_counter() - t0), 2))
        self.read_positions.append(parsed.position[:2])
        leg.read_frames = []
        cues = [{"location": c.location, "instruction": c.instruction.value} for c in parsed.cues]
        self.record.setdefault("signs_read", []).append({"leg": self.legs, "position": np.round(parsed.position, 3).tolist(), "cues": cues})
        one = SignScene(signs=(parsed,), structures=(), paths=leg.builder.build().paths)
        if self.config.arrive_by_reading:
            here = [m for m in match_locations(one, self.goal, include_locational=True)
                    if m.instruction is Instruction.LOCATIONAL and m.score >= self.config.threshold]
            if here:
                leg.arrival = parsed
                return State.ARRIVE, f"{self.goal!r} matched the you-are-here line {here[0].location!r} (score {here[0].score:.0f})"
        match = best_match(one, self.goal, threshold=self.config.threshold)
        if match is None:
            return State.SEARCH, f"{self.goal!r} is not on this sign ({len(cues)} cues read)"
        leg.parsed = parsed
        return State.EXPLORE, f"{self.goal!r} matched {match.location!r} ({match.instruction.value}, score {match.score:.0f})"

    def _scene(self) -> SignScene:
        leg = self._leg
        assert leg is not None and leg.parsed is not None
        built = leg.builder.build()
        others = tuple(s for s in built.signs if np.linalg.norm(s.position - leg.parsed.position) >= self.config.seen_radius_m)
        # The parsed sign keeps its cues; ids must stay unique.
        parsed = SceneSign(id=0, world_from_sign=leg.parsed.world_from_sign, size_m=leg.parsed.size_m,
                           observations=leg.parsed.observations, views=leg.parsed.views, cues=leg.parsed.cues,
                           parses=leg.parsed.parses, crops=leg.parsed.crops, text=leg.parsed.text)
        return SignScene(signs=(parsed, *others), structures=built.structures, paths=built.paths, provenance=built.provenance)

    def _try_ground(self, reasoner: Any = None) -> Grounding:
        """Ground the goal in the current scene with ``reasoner`` (default: the agent's)."""
        t0 = time.perf_counter()
        g = ground(self._scene(), self.goal, self.reasoner if reasoner is None else reasoner, threshold=self.config.threshold)
        self.record["timing"]["decision_ms"].append(round(1000 * (time.perf_counter() - t0), 2))
        return g
    def ground(self) -> tuple[State, str]:
        """Ground the goal in the acquired SignScene."""
        leg = self._leg
        assert leg is not None and leg.parsed is not None
        g = leg.grounding if leg.grounding is not None else self._try_ground()
        leg.grounding, leg.scene = g, self._scene()
        self.record["decisions"].append({"leg": self.legs, "t": round(self.robot.time_s, 3),
                                         "robot": self.robot.pose().to_json_dict(), **g.to_json_dict()})
        if self.on_decision is not None:
            self.on_decision(g, leg.parsed)
        if g.subgoal is None:
            why = g.failures[0]["message"] if g.failures else "no subgoal"
            return State.FAILED, f"grounding failed: {why}"
        return State.GO, f"answer {g.answer!r}: {g.decision.reason if g.decision else ''}"

    def go(self) -> tuple[State, str]:
        """Drive to the subgoal (in chunks, checking for the destination)."""
        leg = self._leg
        assert leg is not None and leg.grounding is not None and leg.grounding.subgoal is not None
        goal = leg.grounding.subgoal[:2]
        m = self._travel(goal, tolerance_m=0.3)
        if self.done():
            return State.DONE, "destination reached on the way to the subgoal"
        if m.bumped:
            return State.DONE, f"stopped {np.linalg.norm(goal - self.robot.pose().xy):.1f} m short of the subgoal (bumped)"
        return State.DONE, "subgoal reached"

    def arrive(self) -> tuple[State, str]:
        """Walk up to ``arrive_distance_m`` in front of the board that names the goal, and stop there."""
        leg = self._leg
        assert leg is not None and leg.arrival is not None
        sign = leg.arrival
        normal = np.asarray(sign.normal[:2], dtype=np.float64)
        spot = sign.position[:2] + self.config.arrive_distance_m * normal / max(float(np.linalg.norm(normal)), 1e-9)
        m = self._travel(spot, tolerance_m=0.3)
        left = float(np.linalg.norm(spot - self.robot.pose().xy))
        return State.DONE, (f"arrived: stopped {left:.1f} m from the spot {self.config.arrive_distance_m:.1f} m in front "
                            f"of the board naming {self.goal!r}" + (" (bumped)" if m.bumped else ""))
