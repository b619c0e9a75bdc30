"""The robot interface: a mobile base with an RGB-D camera, and its closed-loop motions.

A robot implements :class:`Robot`: ``observe`` (a :class:`~signscene.types.Frame` whose
``world_from_camera`` is the odometry estimate), ``drive`` (a velocity for a time),
``pose`` (odometry, the ``odom`` frame: z up, metres, yaw counter-clockwise from +x) and
``time_s``. A robot with an arm or a pan-tilt head also implements :class:`AimableCamera`.
:func:`turn_to` and :func:`drive_to` are the closed-loop motions on top of ``drive``, driven
by the odometry estimate alone, as a real robot's would be.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from signscene.types import Frame

__all__ = ["Pose2D", "Motion", "Robot", "AimableCamera", "wrap_angle", "turn_to", "drive_to", "CONTROL_DT_S"]

CONTROL_DT_S = 0.1
"""Control period of the closed-loop motions (a 10 Hz loop)."""


def wrap_angle(a: float) -> float:
    """``a`` wrapped into [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True, slots=True, kw_only=True)
class Pose2D:
    """A planar pose: position (metres) and yaw (radians, counter-clockwise from +x)."""

    x: float
    y: float
    yaw: float

    @property
    def xy(self) -> np.ndarray:
        """(2,) position."""
        return np.array([self.x, self.y])

    def to_json_dict(self) -> dict[str, float]:
        return {"x": round(self.x, 4), "y": round(self.y, 4), "yaw": round(self.yaw, 5)}


@dataclass(frozen=True, slots=True, kw_only=True)
class Motion:
    """What a motion did.

    Attributes:
        duration_s: Time it took.
        distance_m: Distance travelled (odometry).
        bumped: The robot touched an obstacle and stopped short.
        reached: The motion's target was reached within tolerance.
    """

    duration_s: float
    distance_m: float
    bumped: bool
    reached: bool = True


@runtime_checkable
class Robot(Protocol):
    """A mobile robot with an RGB-D camera."""

    def observe(self, *, width: int | None = None, height: int | None = None) -> Frame:
        """One RGB-D frame at the current pose (optionally at a lower resolution)."""
        ...

    def drive(self, v_m_s: float, w_rad_s: float, seconds: float) -> Motion:
        """Drive at linear speed ``v_m_s`` and turn rate ``w_rad_s`` for ``seconds`` (stops on contact)."""
        ...

    def pose(self) -> Pose2D:
        """The odometry estimate of the base pose."""
        ...

    @property
    def time_s(self) -> float:
        """Robot clock, seconds since start."""
        ...


@runtime_checkable
class AimableCamera(Protocol):
    """A camera on an arm or a pan-tilt head."""

    def aim_camera(self, pan_rad: float, tilt_rad: float) -> None:
        """Point the camera: ``pan`` left of the base heading, ``tilt`` up from horizontal."""
        ...


def turn_to(robot: Robot, yaw: float, *, max_w_rad_s: float = 1.0, tolerance_rad: float = 0.02,
            max_s: float = 20.0) -> Motion:
    """Turn in place to odometry heading ``yaw`` (proportional control at :data:`CONTROL_DT_S`)."""
    total = 0.0
    for _ in range(int(max_s / CONTROL_DT_S)):
        err = wrap_angle(yaw - robot.pose().yaw)
        if abs(err) <= tolerance_rad:
            return Motion(duration_s=total, distance_m=0.0, bumped=False)
        w = float(np.clip(err / CONTROL_DT_S, -max_w_rad_s, max_w_rad_s))
        robot.drive(0.0, w, CONTROL_DT_S)
        total += CONTROL_DT_S
    return Motion(duration_s=total, distance_m=0.0, bumped=False, reached=False)


def drive_to(robot: Robot, xy: np.ndarray, yaw: float | None = None, *, max_v_m_s: float = 1.0,
             max_w_rad_s: float = 1.0, tolerance_m: float = 0.1, max_s: float = 120.0) -> Motion:
    """Drive to odometry position ``xy`` (then turn to ``yaw`` if given).

    Turns towards the target first when it is more than 0.5 rad off, then drives with
    heading correction, slowing down near it. Stops at the first contact.
    """
    target = np.asarray(xy, dtype=np.float64)[:2]
    total = dist = 0.0
    bumped = reached = False
    for _ in range(int(max_s / CONTROL_DT_S)):
        p = robot.pose()
        d = target - p.xy
        rng = float(np.linalg.norm(d))
        if rng <= tolerance_m:
            reached = True
            break
        err = wrap_angle(math.atan2(d[1], d[0]) - p.yaw)
        if abs(err) > 0.5:
            m = turn_to(robot, math.atan2(d[1], d[0]), max_w_rad_s=max_w_rad_s, tolerance_rad=0.05)
            total += m.duration_s
            continue
        v = min(max_v_m_s, rng / (2 * CONTROL_DT_S) if rng < 0.5 else max_v_m_s) * math.cos(err)
        w = float(np.clip(2.0 * err, -max_w_rad_s, max_w_rad_s))
        m = robot.drive(v, w, CONTROL_DT_S)
        total += m.duration_s
        dist += m.distance_m
        if m.bumped:
            bumped = True
            break
    if yaw is not None and not bumped:
        total += turn_to(robot, yaw, max_w_rad_s=max_w_rad_s).duration_s
    return Motion(duration_s=total, distance_m=dist, bumped=bumped, reached=reached)
