"""Active SignScene (paper section 3.4): acquire a SignScene on one's own and ground a goal.

One :class:`ActiveSignScene` leg runs a small state machine, one method per state::

    SEARCH   look ahead, then turn in place, detecting signs (a new one: facing us, not
             behind us, not read yet); none: advance along the open floor that leads away
             from where the leg began, and search again (budgeted)
    APPROACH servo to a viewpoint facing the sign head-on at a reading distance, tilting the
             camera for high boards, re-estimating the sign pose from depth on the way
    PARSE    read the sign from the aligned views; goal not on it: back to SEARCH
    EXPLORE  turn in place, then again at the junction's hub (the widest open point near
             the sign); visit frontier candidates (convex protrusions of the ground region),
             the one nearest the matched arrow first, until the goal grounds without a tie
             and within ``arrow_tolerance_deg`` of the arrow
    GROUND   match, render the sign-centric map, reason, lift to a 3D subgoal
    GO       drive to the subgoal
    DONE / FAILED

Every transition is logged with its reason in the episode record. Perception runs at low
resolution while searching (a few frames per scan, not every control tick); sign reading
uses full-resolution frames taken at the aligned viewpoint.
"""

from __future__ import annotations

import enum
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from signscene.fuse import FusionConfig, SceneBuilder
from signscene.instructions import bearing, is_directional
from signscene.reason.ground import Grounding, ground
from signscene.reason.match import best_match
from signscene.robot.base import AimableCamera, Motion, Robot, drive_to, turn_to, wrap_angle
from signscene.robot.frontier import frontier_candidates, ground_polygon, widest_point
from signscene.robot.motion import open_heading, travel
from signscene.scene import SceneSign, SignScene
from signscene.signs.base import SignParser
from signscene.signs.pipeline import read_sign
from signscene.types import Frame

__all__ = ["State", "ActiveConfig", "Perception", "LegResult", "ActiveSignScene"]

log = logging.getLogger(__name__)

_FUSION = FusionConfig(sign_min_observations=1)
"""A live robot verifies a sign by approaching it, so one detection is enough to act on."""


class State(enum.StrEnum):
    """States of the active SignScene state machine."""

    SEARCH = "search"
    APPROACH = "approach"
    PARSE = "parse"
    EXPLORE = "explore"
    GROUND = "ground"
    GO = "go"
    DONE = "done"
    FAILED = "failed"


@dataclass(frozen=True, slots=True, kw_only=True)
class ActiveConfig:
    """Parameters of the state machine.

    Attributes:
        scan_steps: Headings per turn-in-place scan.
        advance_m: How far one search advance drives.
        max_advances: Search advances per leg before giving up.
        read_distance_m: Preferred horizontal distance to a board when reading it.
        max_read_tilt_deg: Steepest camera tilt wanted for reading (farther back for high boards).
        read_width: Width of reading frames (height is 3/4 of it).
        servo_iterations: Approach-and-re-estimate rounds.
        max_explore_visits: Frontier candidates visited at most.
        threshold: Goal-to-location match threshold (0..100).
        seen_radius_m: A detected sign this close to one already read is the same sign.
        arrow_tolerance_deg: Exploration goes on while the chosen candidate is farther than
            this from the matched arrow's direction.
        max_replans: Routes planned around bumped obstacles per motion before it gives up.
    """

    scan_steps: int = 8
    advance_m: float = 3.0
    max_advances: int = 15
    read_distance_m: float = 2.8
    max_read_tilt_deg: float = 30.0
    read_width: int = 640
    servo_iterations: int = 3
    max_explore_visits: int = 3
    threshold: float = 90.0
    seen_radius_m: float = 1.5
    arrow_tolerance_deg: float = 25.0
    max_replans: int = 4


@dataclass(slots=True, kw_only=True)
class Perception:
    """The per-frame backends (any objects with the perception protocols' methods)."""

    signs: Any
    paths: Any
    structures: Any | None = None


@dataclass(slots=True, kw_only=True)
class LegResult:
    """How one leg ended."""

    state: State
    reason: str
    grounding: Grounding | None = None
    scene: SignScene | None = None
    heading_rad: float | None = None
    origin_xy: np.ndarray | None = None


@dataclass(slots=True)
class _Leg:
    builder: SceneBuilder
    target: SceneSign | None = None
    read_frames: list[Frame] = field(default_factory=list)
    parsed: SceneSign | None = None
    advances: int = 0
    grounding: Grounding | None = None
    scene: SignScene | None = None
    origin: np.ndarray | None = None
    hub: np.ndarray | None = None


class ActiveSignScene:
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
        self.config = config or ActiveConfig()
        self.record = record if record is not None else {}
        self.record.setdefault("transitions", [])
        self.record.setdefault("decisions", [])
        self.record.setdefault("timing", {"decision_ms": [], "perception_frames": 0})
        self.done = done or (lambda: False)
        self.on_decision = on_decision
        self.read_positions: list[np.ndarray] = []
        self.blocked: list[tuple[np.ndarray, float]] = []
        """Obstacles met by bumping in this leg (centre, radius), odometry frame."""
        self.goal = ""
        self.heading_hint: float | None = None
        self._leg: _Leg | None = None
        self.legs = 0

    # --- driver ---------------------------------------------------------------------------

    def run_leg(self, goal: str, *, heading_hint: float | None = None, origin_xy: np.ndarray | None = None) -> LegResult:
        """Run SEARCH ... GO once; returns how it ended (``DONE`` also when the destination was reached)."""
        self.begin_leg(goal, heading_hint=heading_hint, origin_xy=origin_xy)
        state, reason = State.SEARCH, "start of leg"
        self._transition(None, state, reason)
        handlers = {State.SEARCH: self.search, State.APPROACH: self.approach, State.PARSE: self.parse,
                    State.EXPLORE: self.explore, State.GROUND: self.ground, State.GO: self.go}
        while state not in (State.DONE, State.FAILED):
            if self.done():
                new, reason = State.DONE, "destination reached"
            else:
                new, reason = handlers[state]()
            self._transition(state, new, reason)
            state = new
        leg = self._leg
        g = leg.grounding
        return LegResult(state=state, reason=reason, grounding=g, scene=leg.scene,
                         heading_rad=None if g is None else g.heading_rad, origin_xy=leg.hub)

    def begin_leg(self, goal: str, *, heading_hint: float | None = None, origin_xy: np.ndarray | None = None) -> None:
        """Start a leg (a fresh local map) without running it: the state methods can then be stepped.

        ``heading_hint`` is the way to search first; ``origin_xy`` the place to move away
        from (the last junction's hub), default the robot's position.
        """
        self.goal = goal
        self.heading_hint = heading_hint if heading_hint is not None else self.robot.pose().yaw
        self._leg = _Leg(builder=SceneBuilder(_FUSION, backends={"signs": "live", "paths": "live"}),
                         origin=self.robot.pose().xy if origin_xy is None else np.asarray(origin_xy, dtype=np.float64))
        self.legs += 1
        self.blocked = []  # odometry drifts: obstacles are remembered for one leg only

    def _transition(self, old: State | None, new: State, reason: str) -> None:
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

    def _new_sign(self, scene: SignScene) -> SceneSign | None:
        """The nearest fused sign facing the robot, not behind it, that has not been read yet."""
        here = self.robot.pose().xy
        best, best_d = None, math.inf
        for s in scene.signs:
            p = s.position[:2]
            if any(np.linalg.norm(p - q) < self.config.seen_radius_m for q in self.read_positions):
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
            found |= bool(self._perceive(self.robot.observe(), signs=signs))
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

    def _travel(self, goal_xy: np.ndarray, yaw: float | None = None, *, tolerance_m: float = 0.15) -> Motion:
        """:func:`~signscene.robot.motion.travel` in this leg's fused floor polygon."""
        assert self._leg is not None
        poly = ground_polygon(self._leg.builder.build().paths)
        return travel(self.robot, goal_xy, poly, self.blocked, done=self.done, yaw=yaw, tolerance_m=tolerance_m,
                      max_replans=self.config.max_replans)

    # --- states ---------------------------------------------------------------------------

    def search(self) -> tuple[State, str]:
        """Look ahead, scan in place, else advance; a new sign facing the robot leads to APPROACH."""
        leg = self._leg
        assert leg is not None
        self._aim(0.0, 0.0)
        self._perceive(self.robot.observe())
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
        self._perceive(self.robot.observe())
        yaw, reach, target = self._open_heading(self.heading_hint, step_m=self.config.advance_m)
        if reach < 1.0 or target is None:
            # Dead end ahead: turn back, and let the way back count as progress.
            self.heading_hint = wrap_angle(self.heading_hint + math.pi)
            leg.origin = self.robot.pose().xy
            return State.SEARCH, "no floor ahead; turning back"
        self.heading_hint = yaw
        m = self._travel(target)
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
        return State.SEARCH, f"no new sign; advanced {m.distance_m:.1f} m" + (" (bumped)" if m.bumped else "")

    def _viewpoint(self, sign: SceneSign) -> tuple[np.ndarray, float, float]:
        """Reading position, heading and camera tilt for a board (head-on, not too steep)."""
        cfg = self.config
        n = sign.normal[:2] / max(np.linalg.norm(sign.normal[:2]), 1e-9)
        cam_h = self._camera_height()
        rise = float(sign.position[2]) - cam_h
        dist = max(cfg.read_distance_m, rise / math.tan(math.radians(cfg.max_read_tilt_deg)))
        xy = sign.position[:2] + n * dist
        yaw = float(math.atan2(-n[1], -n[0]))
        return xy, yaw, float(math.atan2(rise, dist))

    def _camera_height(self) -> float:
        return float(getattr(getattr(self.robot, "config", None), "camera_height_m", 1.3))

    def approach(self) -> tuple[State, str]:
        """Servo to the head-on viewpoint, re-estimating the sign from the new views."""
        leg = self._leg
        assert leg is not None and leg.target is not None
        sign = leg.target
        for it in range(self.config.servo_iterations):
            xy, yaw, tilt = self._viewpoint(sign)
            m = self._travel(xy, yaw)
            far = float(np.linalg.norm(sign.position[:2] - self.robot.pose().xy)) > 2.0 * self.config.read_distance_m
            if far and it + 1 < self.config.servo_iterations:
                continue  # stopped well short (an obstacle): plan again around it
            if not m.reached:
                # Short of the viewpoint: look at the board from where we are.
                turn_to(self.robot, self._heading_to(sign.position[:2]))
                flat = max(float(np.linalg.norm(sign.position[:2] - self.robot.pose().xy)), 0.5)
                tilt = float(math.atan2(float(sign.position[2]) - self._camera_height(), flat))
            self._aim(0.0, tilt)
            w = self.config.read_width
            frame = self.robot.observe(width=w, height=w * 3 // 4)
            det = self._perceive(frame)
            # The pose used for reading comes from the aligned view alone: earlier, distant or
            # cut-off views would only blur it.
            here = SceneBuilder(_FUSION)
            here.add(frame, signs=det)
            near = [s for s in here.build().signs if np.linalg.norm(s.position - sign.position) < self.config.seen_radius_m]
            if not near and leg.read_frames:
                break  # an earlier round's view is still good for reading
            if not near:
                self._aim(0.0, 0.0)
                self.read_positions.append(sign.position[:2])
                return State.SEARCH, f"sign lost from the viewpoint (round {it + 1}{', bumped' if m.bumped else ''})"
            sign = min(near, key=lambda s: float(np.linalg.norm(s.position - sign.position)))
            leg.read_frames.append(frame)
        leg.target = sign
        yaw_err = math.degrees(wrap_angle(self.robot.pose().yaw - math.atan2(-sign.normal[1], -sign.normal[0])))
        self.record.setdefault("alignments", []).append({"leg": self.legs, "yaw_error_deg": round(yaw_err, 3)})
        return State.PARSE, f"facing the sign head-on ({yaw_err:+.1f} deg from its estimated normal)"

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

    def _try_ground(self) -> Grounding:
        t0 = time.perf_counter()
        g = ground(self._scene(), self.goal, self.reasoner, threshold=self.config.threshold)
        self.record["timing"]["decision_ms"].append(round(1000 * (time.perf_counter() - t0), 2))
        return g

    def explore(self) -> tuple[State, str]:
        """Scan the junction; visit frontier candidates until the goal grounds unambiguously."""
        leg = self._leg
        assert leg is not None and leg.parsed is not None
        self._scan(self.config.scan_steps, signs=False)
        sign_xy = leg.parsed.position[:2]
        hub = widest_point(ground_polygon(leg.builder.build().paths), sign_xy)
        if hub is not None and np.linalg.norm(hub - self.robot.pose().xy) > 1.0:
            # The hub sees every arm of the junction: scan once more from there.
            self._travel(hub)
            if self.done():
                return State.DONE, "destination reached while exploring"
            self._scan(self.config.scan_steps, signs=False)
        origin = self.robot.pose().xy
        leg.hub = origin
        visited: list[np.ndarray] = []
        for visit in range(self.config.max_explore_visits + 1):
            g = self._try_ground()
            want = self._wanted_yaw(g)
            if self._grounded_well(g, want):
                leg.grounding = g
                return State.GROUND, f"map complete enough after {visit} frontier visit(s)"
            poly = ground_polygon(leg.builder.build().paths)
            cands = [c for c in frontier_candidates(poly, origin) if all(np.linalg.norm(c - v) > 2.0 for v in visited)] if len(poly) >= 3 else []
            if not cands or visit == self.config.max_explore_visits:
                break
            if want is not None:
                c = min(cands, key=lambda c: abs(wrap_angle(math.atan2(*(c - sign_xy)[::-1]) - want)))
            else:
                c = min(cands, key=lambda c: float(np.linalg.norm(c - self.robot.pose().xy)))
            visited.append(c)
            self._travel(origin + 0.6 * (c - origin))
            if self.done():
                return State.DONE, "destination reached while exploring"
            self._scan(max(4, self.config.scan_steps // 2), signs=False)
        leg.grounding = g
        return State.GROUND, f"exploration ended with {len(visited)} frontier visit(s)"

    def _wanted_yaw(self, g: Grounding) -> float | None:
        """World yaw the matched arrow points along (None for structures and compounds' absence)."""
        if g.matched is None or not is_directional(g.matched.instruction):
            return None
        leg = self._leg
        assert leg is not None and leg.parsed is not None
        x = leg.parsed.world_from_sign[:2, 0]
        return wrap_angle(math.atan2(x[1], x[0]) + bearing(g.matched.instruction))

    def _grounded_well(self, g: Grounding, want: float | None) -> bool:
        """A subgoal without a tie, and for an arrow within ``arrow_tolerance_deg`` of it."""
        if g.subgoal is None or (g.decision is not None and g.decision.tie):
            return False
        if want is None or g.heading_rad is None:
            return True
        return abs(math.degrees(wrap_angle(g.heading_rad - want))) <= self.config.arrow_tolerance_deg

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
