"""Sign-following navigation: an active SignScene leg at each new sign until the destination.

Each leg searches for a sign, reads it, explores, grounds the destination and drives to the
subgoal; the next leg starts searching in the direction the robot was sent. The episode
ends when ``at_destination`` says so (success), when a leg fails (the goal on no sign that
could be found, grounding failed), or when the leg, time or step budget is spent (an
honest give-up, with the reason).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from signscene.reason.ground import Grounding
from signscene.robot.active import ActiveConfig, ActiveSignScene, Perception, State
from signscene.robot.base import Robot
from signscene.scene import SceneSign
from signscene.signs.base import SignParser

__all__ = ["NavigateConfig", "EpisodeResult", "navigate"]


@dataclass(frozen=True, slots=True, kw_only=True)
class NavigateConfig:
    """Budgets of one episode.

    Attributes:
        max_legs: Signs acted on at most.
        max_time_s: Robot-clock budget.
        active: Parameters of each leg.
    """

    max_legs: int = 8
    max_time_s: float = 1200.0
    active: ActiveConfig = field(default_factory=ActiveConfig)


@dataclass(slots=True, kw_only=True)
class EpisodeResult:
    """The outcome of one episode.

    Attributes:
        succeeded: The destination was reached.
        reason: Why the episode ended.
        legs: Legs run.
        signs_read: Signs parsed.
        time_s: Robot-clock duration.
        record: Transitions, decisions, signs read, timings.
    """

    succeeded: bool
    reason: str
    legs: int
    signs_read: int
    time_s: float
    record: dict[str, Any]


def navigate(robot: Robot, goal: str, perception: Perception, parser: SignParser, reasoner: Any, *,
             at_destination: Callable[[], bool], config: NavigateConfig | None = None,
             on_decision: Callable[[Grounding, SceneSign], None] | None = None) -> EpisodeResult:
    """Follow signs to ``goal`` (see the module docstring)."""
    cfg = config or NavigateConfig()
    record: dict[str, Any] = {"goal": goal}
    start = robot.time_s
    over_time = lambda: robot.time_s - start > cfg.max_time_s  # noqa: E731
    agent = ActiveSignScene(robot, perception, parser, reasoner, cfg.active, record=record,
                            done=lambda: at_destination() or over_time(), on_decision=on_decision)
    heading = None
    reason = f"leg budget ({cfg.max_legs}) spent"
    t0 = time.perf_counter()
    for _ in range(cfg.max_legs):
        leg = agent.run_leg(goal, heading_hint=heading)
        if at_destination():
            reason = "destination reached"
            break
        if over_time():
            reason = f"time budget ({cfg.max_time_s:.0f} s) spent"
            break
        if leg.state is State.FAILED:
            reason = f"gave up: {leg.reason}"
            break
        # The next leg searches on the way the sign sent us, moving away from the subgoal.
        heading = leg.heading_rad if leg.heading_rad is not None else robot.pose().yaw
    record["wall_s"] = round(time.perf_counter() - t0, 3)
    succeeded = at_destination()
    return EpisodeResult(succeeded=succeeded, reason=reason, legs=agent.legs,
                         signs_read=len(record.get("signs_read", [])), time_s=round(robot.time_s - start, 3),
                         record=record)
