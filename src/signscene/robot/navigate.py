"""Sign-following navigation: an active SignScene leg at each new sign until the destination.

Each leg searches for a sign, reads it, explores, grounds the destination and drives to the
subgoal; the next leg starts searching in the direction the robot was sent. When a leg's
search fails (no unread sign found within its advances, or a dead end), the robot backtracks
(:mod:`.backtrack`): back along its own trail to the last junction's hub, then on along the
next-best candidate there, and a new leg searches from it; when every branch there has been
tried, it goes back one junction further, and so on to the first. Each return to a junction
is logged in the record's ``backtracks`` (:class:`~signscene.robot.record.BacktrackRecord`).
The episode ends when the robot decides it has arrived: a sign it reads names the goal on a
"you are here" line, and it walks up to that board and stops (``ARRIVE``, :mod:`.active`,
:func:`~signscene.robot.active.run_leg` runs each leg); whether that is the right place is for whoever
placed the robot to judge. With ``at_destination`` (an oracle, e.g. the simulator's word)
the episode ends instead when it says so, and reading does not stop the robot. It also ends
when a leg fails with nothing left to try (the goal on no sign that could be
found, every branch of every junction tried, grounding failed), or when the leg, backtrack,
time or step budget is spent (an honest give-up, with the reason).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from signscene.map.scene import SceneSign
from signscene.reason.ground import Grounding
from signscene.robot.active import ActiveSignScene, Perception, State, run_leg
from signscene.robot.backtrack import JunctionChoice, junction_choice, rank_alternatives, retrace, take_alternative
from signscene.robot.base import Robot
from signscene.robot.config import NavigateConfig
from signscene.robot.frontier import frontier_candidates
from signscene.robot.record import BacktrackRecord, EpisodeRecord, RankedBranch
from signscene.signs.base import SignParser

__all__ = ["NavigateConfig", "EpisodeResult", "navigate"]


@dataclass(slots=True, kw_only=True)
class EpisodeResult:
    """The outcome of one episode.

    Attributes:
        arrived: The robot stopped, deciding it had arrived (with an ``at_destination``
            oracle: the oracle said so).
        reason: Why the episode ended.
        legs: Legs run.
        signs_read: Signs parsed.
        backtracks: Returns to a junction to take another branch.
        time_s: Robot-clock duration.
        episode: Transitions, decisions, signs read, backtracks, timings.
    """

    arrived: bool
    reason: str
    legs: int
    signs_read: int
    time_s: float
    backtracks: int
    episode: EpisodeRecord

    @property
    def record(self) -> dict[str, Any]:
        """The JSON form of :attr:`episode` (an episode file's ``record``)."""
        return self.episode.to_json_dict()


def navigate(robot: Robot, goal: str, perception: Perception, parser: SignParser, reasoner: Any, *,
             at_destination: Callable[[], bool] | None = None, config: NavigateConfig | None = None,
             on_decision: Callable[[Grounding, SceneSign], None] | None = None) -> EpisodeResult:
    """Follow signs to ``goal`` (see the module docstring).

    Args:
        at_destination: An oracle of arrival, asked between motions; None (the default): the
            robot decides by reading.
    """
    cfg = config or NavigateConfig()
    if at_destination is not None:
        cfg = replace(cfg, active=replace(cfg.active, arrive_by_reading=False))

    def reached() -> bool:
        return at_destination is not None and at_destination()

    record = EpisodeRecord(goal=goal)
    start = robot.time_s
    over_time = lambda: robot.time_s - start > cfg.max_time_s  # noqa: E731
    # Odometry positions passed (every trail_step_m, sampled between motions): the way back.
    trail: list[np.ndarray] = []
    decided_at = 0

    def done() -> bool:
        p = robot.pose().xy
        if not trail or float(np.linalg.norm(p - trail[-1])) >= cfg.trail_step_m:
            trail.append(p)
        return reached() or over_time()

    def decided(g: Grounding, sign: SceneSign) -> None:
        nonlocal decided_at
        decided_at = len(trail)
        if on_decision is not None:
            on_decision(g, sign)

    agent = ActiveSignScene(robot, perception, parser, reasoner, cfg.active, record=record, done=done,
                            on_decision=decided)
    # The junctions decided at, oldest first; one whose branches are all tried is dropped
    # and the robot goes back one junction further.
    choices: list[JunctionChoice] = []
    exhausted: list[JunctionChoice] = []
    heading = origin = None
    reason = f"leg budget ({cfg.max_legs}) spent"
    stopped = False
    t0 = time.perf_counter()
    for _ in range(cfg.max_legs):
        can_backtrack = bool(choices) and len(record.backtracks) < cfg.max_backtracks
        agent.fail_at_dead_end = can_backtrack
        leg_start = robot.pose().xy
        leg = run_leg(agent, goal, heading_hint=heading, origin_xy=origin)
        if leg.arrived:
            stopped, reason = True, leg.reason
            break
        if reached():
            reason = "destination reached"
            break
        if over_time():
            reason = f"time budget ({cfg.max_time_s:.0f} s) spent"
            break
        if leg.state is State.FAILED:
            if leg.last_state is State.SEARCH and can_backtrack:
                back = None
                while choices and len(record.backtracks) < cfg.max_backtracks:
                    back = _backtrack(robot, agent, choices[-1], trail, leg.reason, done, record)
                    if back is not None or done():
                        break
                    exhausted.append(choices.pop())
                if back is not None:
                    heading, origin = back
                    continue
                if reached() or over_time():  # reached (or out of time) on the way back
                    reason = "destination reached" if reached() else f"time budget ({cfg.max_time_s:.0f} s) spent"
                    break
                tried = "; ".join(f"leg {c.leg}'s junction ({', '.join(c.tried)})" for c in exhausted)
                reason = f"gave up: {leg.reason}; every branch tried at {tried}" if exhausted else f"gave up: {leg.reason}"
                if choices:
                    reason += f" (backtrack budget ({cfg.max_backtracks}) spent)"
            else:
                reason = f"gave up: {leg.reason}"
                if leg.last_state is State.SEARCH and choices:
                    reason += f" (backtrack budget ({cfg.max_backtracks}) spent)"
            break
        g = leg.grounding
        if g is not None and leg.origin_xy is not None and leg.scene is not None and leg.scene.signs:
            # The scene's first sign is the one the leg read (see ActiveSignScene.scene).
            choice = junction_choice(g, leg.scene.signs[0], leg.origin_xy, leg=agent.legs, crumb=decided_at,
                                     came_from_xy=leg_start)
            if choice is not None:
                choices.append(choice)
        # The next leg searches on the way the sign sent us, moving away from the subgoal.
        heading = leg.heading_rad if leg.heading_rad is not None else robot.pose().yaw
        origin = None
    record.wall_s = time.perf_counter() - t0
    arrived = reached() if at_destination is not None else stopped
    return EpisodeResult(arrived=arrived, reason=reason, legs=agent.legs, signs_read=len(record.signs_read),
                         time_s=round(robot.time_s - start, 3), backtracks=len(record.backtracks), episode=record)


def _backtrack(robot: Robot, agent: ActiveSignScene, choice: JunctionChoice, trail: list[np.ndarray], why: str,
               done: Callable[[], bool], record: EpisodeRecord) -> tuple[float, np.ndarray] | None:
    """Back to ``choice``'s hub and on to its best untried candidate (old or seen from the hub now).

    Returns:
        The next leg's heading and origin, or None when no candidate is left (the robot
        stays at the hub).
    """
    t = robot.time_s
    choice.failed_try(trail[choice.crumb:])
    back_m = retrace(robot, trail[choice.crumb:], choice.hub_xy, done=done)
    polygon = agent.survey()
    choice.crumb = len(trail)
    fresh = frontier_candidates(polygon, robot.pose().xy) if len(polygon) >= 3 else []
    ranked = rank_alternatives(choice, choice.alternatives + [(f"new {k + 1}", c) for k, c in enumerate(fresh)])
    entry = BacktrackRecord(leg=agent.legs, t=t, to_leg=choice.leg, after=why, retrace_m=back_m, tried=tuple(choice.tried),
                            ranked=tuple(RankedBranch(label=l, position=p, error_deg=e) for l, p, e in ranked))
    if not ranked:
        record.backtracks.append(entry)
        agent.log_transition(State.FAILED, State.BACKTRACK,
                             f"back at leg {choice.leg}'s junction ({back_m:.1f} m): no untried branch ({why})")
        return None
    label, xy, err = ranked[0]
    record.backtracks.append(replace(entry, take=label, position=xy))
    agent.log_transition(State.FAILED, State.BACKTRACK, f"back to leg {choice.leg}'s junction ({back_m:.1f} m), "
                         f"taking {label} ({err:.0f} deg from the arrow) after: {why}")
    heading = take_alternative(robot, choice, label, xy, polygon, done=done)
    return heading, choice.hub_xy
