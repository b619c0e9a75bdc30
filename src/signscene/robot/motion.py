"""Motions of the active SignScene on its local map: advancing along open floor, planned travel.

Plain functions over a robot, the fused floor and the obstacles met so far, so that the state
machine in :mod:`signscene.robot.active` stays readable.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from signscene.robot.base import Motion, Robot, drive_to, turn_to
from signscene.robot.frontier import plan_path

__all__ = ["open_heading", "travel"]


def open_heading(floor_xy: np.ndarray, here: np.ndarray, origin: np.ndarray, prefer: float, *, step_m: float = 3.0,
                 span_deg: float = 70.0) -> tuple[float, float, np.ndarray | None]:
    """Where to advance: the heading (within ``span_deg`` of ``prefer``) along which the floor
    reaches farthest, that reach, and a floor point about ``step_m`` along it.

    Args:
        floor_xy: (N, 2) fused floor points (path voxel centres), odometry frame.
        here: (2,) the robot.
        origin: (2,) where the leg began: only floor farther from it than the robot (by
            0.5 m) counts, so the robot does not double back.
        prefer: Preferred heading, radians.
        step_m: Wanted advance.
        span_deg: Largest turn away from ``prefer``.

    Reach is the 95th percentile distance of the floor points in a 10 degree sector, less
    0.3 m per radian of turn (straight on wins near-ties). Returns ``(prefer, 0, None)``
    when no sector has floor.
    """
    if len(floor_xy) == 0:
        return prefer, 0.0, None
    d = floor_xy - here
    rng = np.linalg.norm(d, axis=1)
    bearing = (np.arctan2(d[:, 1], d[:, 0]) - prefer + math.pi) % (2 * math.pi) - math.pi
    away = np.linalg.norm(floor_xy - origin, axis=1) >= np.linalg.norm(here - origin) + 0.5
    best, best_r, target = prefer, 0.0, None
    for b in np.radians(np.arange(-span_deg, span_deg + 1e-9, 10.0)):
        sel = (np.abs(bearing - b) <= np.radians(5)) & away
        if sel.sum() >= 5:
            r = float(np.percentile(rng[sel], 95)) - 0.3 * abs(float(b))
            if r > best_r:
                k = int(np.argmin(np.abs(rng[sel] - min(step_m, r))))
                best, best_r, target = prefer + float(b), r, floor_xy[sel][k]
    return (best + math.pi) % (2 * math.pi) - math.pi, best_r, target


def travel(robot: Robot, goal_xy: np.ndarray, polygon_xy: np.ndarray, blocked: list[tuple[np.ndarray, float]],
           *, done: Callable[[], bool], yaw: float | None = None, tolerance_m: float = 0.15,
           max_replans: int = 4, max_distance_m: float = math.inf) -> Motion:
    """Drive to ``goal_xy`` along a route planned in the floor polygon (straight if none).

    Moves in steps of at most 1 m, stopping early when ``done`` says so or after
    ``max_distance_m`` (a detour around an obstacle must not carry a searching robot far
    past what it has not looked at). After a contact it remembers the obstacle just ahead in
    ``blocked`` (appended in place), backs off and plans around it, up to ``max_replans`` times.
    """
    goal = np.asarray(goal_xy, dtype=np.float64)[:2]
    total = dist = 0.0
    for _ in range(max_replans + 1):
        route = plan_path(polygon_xy, robot.pose().xy, goal, obstacles=blocked) if len(polygon_xy) >= 3 else None
        bumped = False
        for wp in route if route else [goal]:
            while True:
                here = robot.pose().xy
                d = wp - here
                n = float(np.linalg.norm(d))
                if n <= tolerance_m:
                    break
                m = drive_to(robot, here + d / n * min(n, 1.0), tolerance_m=tolerance_m)
                total += m.duration_s
                dist += m.distance_m
                if m.bumped:
                    p = robot.pose()
                    blocked.append((p.xy + 0.45 * np.array([math.cos(p.yaw), math.sin(p.yaw)]), 0.35))
                    robot.drive(-0.3, 0.0, 1.0)
                    bumped = True
                    break
                if done() or dist >= max_distance_m:
                    return Motion(duration_s=total, distance_m=dist, bumped=bumped, reached=False)
            if bumped:
                break
        if not bumped:
            break
    else:
        return Motion(duration_s=total, distance_m=dist, bumped=True, reached=False)
    if yaw is not None:
        total += turn_to(robot, yaw).duration_s
    return Motion(duration_s=total, distance_m=dist, bumped=False, reached=True)
