"""The EXPLORE state of the active SignScene: scan the junction, visit frontier candidates.

A mixin of :class:`signscene.robot.active.ActiveSignScene`. Whether the map is complete
enough is judged by grounding it with the geometric reasoner (cheap, offline) after each
visit: a subgoal with no tie, within ``arrow_tolerance_deg`` of the matched arrow and
``ambiguity_deg`` clear of the runner-up. A VLM reasoner is then asked once, in GROUND.
:func:`wanted_yaw` (the world direction a matched arrow points along) is also what
backtracking ranks alternatives by.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from signscene.instructions import bearing, is_directional
from signscene.reason.ground import Grounding
from signscene.robot.base import wrap_angle
from signscene.robot.frontier import frontier_candidates, ground_polygon, widest_point
from signscene.robot.states import State
from signscene.scene import SceneSign

if TYPE_CHECKING:
    from signscene.robot.active import ActiveSignScene

__all__ = ["ExploreMixin", "wanted_yaw"]


def wanted_yaw(sign: SceneSign, g: Grounding) -> float | None:
    """World yaw (radians) the matched cue's arrow on ``sign`` points along; None for structures and no match."""
    if g.matched is None or not is_directional(g.matched.instruction):
        return None
    x = sign.world_from_sign[:2, 0]
    return wrap_angle(math.atan2(x[1], x[0]) + bearing(g.matched.instruction))


class ExploreMixin:
    """EXPLORE: complete the junction's local map until the goal grounds unambiguously."""

    def explore(self: ActiveSignScene) -> tuple[State, str]:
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
        # The geometric probe judges the map (a VLM would be asked at every visit); GROUND then
        # asks the agent's reasoner once, unless the probe is that reasoner.
        final = self.probe is self.reasoner
        for visit in range(self.config.max_explore_visits + 1):
            g = self._try_ground(self.probe)
            want = self._wanted_yaw(g)
            if self._grounded_well(g, want):
                leg.grounding = g if final else None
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
        leg.grounding = g if final else None
        return State.GROUND, f"exploration ended with {len(visited)} frontier visit(s)"

    def _wanted_yaw(self: ActiveSignScene, g: Grounding) -> float | None:
        """:func:`wanted_yaw` of the sign this leg parsed."""
        leg = self._leg
        assert leg is not None and leg.parsed is not None
        return wanted_yaw(leg.parsed, g)

    def _grounded_well(self: ActiveSignScene, g: Grounding, want: float | None) -> bool:
        """A subgoal without a tie; for an arrow, within ``arrow_tolerance_deg`` of it and
        ``ambiguity_deg`` clear of the runner-up (a reasoner that scores its options)."""
        if g.subgoal is None or (g.decision is not None and g.decision.tie):
            return False
        if want is None or g.heading_rad is None:
            return True
        if abs(math.degrees(wrap_angle(g.heading_rad - want))) > self.config.arrow_tolerance_deg:
            return False
        errors = sorted(g.decision.scores.values()) if g.decision is not None else []
        return len(errors) < 2 or errors[1] - errors[0] >= self.config.ambiguity_deg

