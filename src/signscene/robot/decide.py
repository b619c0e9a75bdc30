"""The GROUND, GO and ARRIVE states of the active SignScene: decide, then drive.

GROUND matches the goal, renders the sign-centric map, asks the reasoner (one VLM call, or
the geometric probe's answer when that is the reasoner) and lifts the answer to a 3D
subgoal; GO drives to it; ARRIVE walks up to the board whose "you are here" line names the
goal and stops: the robot's own decision that it has arrived.
"""

from __future__ import annotations

import numpy as np

from signscene.robot.context import ActiveSignScene
from signscene.robot.record import DecisionRecord
from signscene.robot.states import State, Step

__all__ = ["ground", "go", "arrive"]


def ground(ctx: ActiveSignScene) -> Step:
    """Ground the goal in the acquired SignScene (EXPLORE's grounding when it was the reasoner's)."""
    leg = ctx.current()
    assert leg.parsed is not None
    g = leg.grounding if leg.grounding is not None else ctx.try_ground()
    leg.grounding, leg.scene = g, ctx.scene()
    ctx.record.decisions.append(DecisionRecord(leg=ctx.legs, t=ctx.robot.time_s, robot=ctx.robot.pose(), grounding=g))
    if ctx.on_decision is not None:
        ctx.on_decision(g, leg.parsed)
    if g.subgoal is None:
        why = g.failures[0].message if g.failures else "no subgoal"
        return Step(State.FAILED, f"grounding failed: {why}")
    return Step(State.GO, f"answer {g.answer!r}: {g.decision.reason if g.decision else ''}")


def go(ctx: ActiveSignScene) -> Step:
    """Drive to the subgoal (in chunks, checking for the destination)."""
    leg = ctx.current()
    assert leg.grounding is not None and leg.grounding.subgoal is not None
    goal = leg.grounding.subgoal[:2]
    m = ctx.travel(goal, tolerance_m=ctx.config.goal_tolerance_m)
    if ctx.done():
        return Step(State.DONE, "destination reached on the way to the subgoal")
    if m.bumped:
        return Step(State.DONE, f"stopped {np.linalg.norm(goal - ctx.robot.pose().xy):.1f} m short of the subgoal (bumped)")
    return Step(State.DONE, "subgoal reached")


def arrive(ctx: ActiveSignScene) -> Step:
    """Walk up to ``arrive_distance_m`` in front of the board that names the goal, and stop there."""
    leg = ctx.current()
    assert leg.arrival is not None
    cfg = ctx.config
    sign = leg.arrival
    normal = np.asarray(sign.normal[:2], dtype=np.float64)
    spot = sign.position[:2] + cfg.arrive_distance_m * normal / max(float(np.linalg.norm(normal)), 1e-9)
    m = ctx.travel(spot, tolerance_m=cfg.goal_tolerance_m)
    left = float(np.linalg.norm(spot - ctx.robot.pose().xy))
    return Step(State.DONE, f"arrived: stopped {left:.1f} m from the spot {cfg.arrive_distance_m:.1f} m in front "
                            f"of the board naming {ctx.goal!r}" + (" (bumped)" if m.bumped else ""))
