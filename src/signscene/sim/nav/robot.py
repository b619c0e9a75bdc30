"""A simulated mobile robot with a pan-tilt RGB-D camera in a :class:`~signscene.sim.nav.world.NavWorld`.

Kinematics: a unicycle (disc of ``radius_m``) integrated at ``sim_dt_s``. Collision: the
disc must stay inside the junction's free area (walkable floor minus props, totems and
structures); a motion that would leave it stops at the contact point (found by bisection
along the step) and reports ``bumped``. Odometry: each step's travelled distance and turn
are corrupted with zero-mean Gaussian noise whose variance grows with the step
(``sigma_d_m^2`` per metre, ``sigma_yaw_rad^2`` per radian turned plus ``sigma_yaw_per_m^2``
per metre), from the robot's own ``np.random.Generator``; the true pose is kept apart for
scoring. Frames carry the odometry pose; rendering uses the true one. The odometry frame
is the navigation (global) frame at the start.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import Point
from shapely.prepared import prep

from signscene.robot.base import Motion, Pose2D, wrap_angle
from signscene.sim.nav.config import SimRobotConfig
from signscene.sim.nav.world import NavWorld
from signscene.sim.record import default_intrinsics
from signscene.sim.render import Renderer, RenderResult
from signscene.types import Frame

__all__ = ["SimRobotConfig", "SimRobot", "TrackPoint", "camera_pose"]


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackPoint:
    """One logged instant: true pose (global frame), odometry pose, junction."""

    t: float
    true: Pose2D
    odom: Pose2D
    junction: int


def camera_pose(x: float, y: float, yaw: float, height_m: float, pan_rad: float, tilt_rad: float) -> np.ndarray:
    """``world_from_camera`` (OpenCV axes) of a camera at ``height_m`` over base pose (x, y, yaw).

    The optical axis points along ``yaw + pan``, tilted up by ``tilt``.
    """
    a, t = yaw + pan_rad, tilt_rad
    forward = np.array([math.cos(t) * math.cos(a), math.cos(t) * math.sin(a), math.sin(t)])
    right = np.array([math.sin(a), -math.cos(a), 0.0])
    down = np.cross(forward, right)
    out = np.eye(4)
    out[:3, 0], out[:3, 1], out[:3, 2] = right, down, forward
    out[:3, 3] = [x, y, height_m]
    return out


@dataclass(slots=True)
class _State:
    junction: int
    x: float
    y: float
    yaw: float
    odom: np.ndarray
    t: float = 0.0
    pan: float = 0.0
    tilt: float = 0.0
    frames: int = 0
    path_m: float = 0.0
    bumps: int = 0
    track: list[TrackPoint] = field(default_factory=list)


class SimRobot:
    """The simulated robot (implements :class:`signscene.robot.base.Robot` and ``AimableCamera``).

    Args:
        nav: The world.
        rng: Odometry noise generator.
        config: Robot parameters.
        keep_renders: How many recent renders are kept for :meth:`render_of` (sim-truth perception).
    """

    def __init__(self, nav: NavWorld, rng: np.random.Generator, config: SimRobotConfig | None = None,
                 *, keep_renders: int = 32) -> None:
        self.nav = nav
        self.config = config or SimRobotConfig()
        self.rng = rng
        self._renderers: dict[int, Renderer] = {}
        self._free = {}
        self._renders: dict[int, tuple[int, RenderResult]] = {}
        self._keep = keep_renders
        self.on_frame: Callable[[Frame], None] | None = None
        """Called with every observed frame (e.g. to record it)."""
        self._tick_s = 0.0
        self._ticks = 0
        self._render_s = 0.0
        g = nav.to_global(0, np.array(nav.start_xy))[0]
        yaw0 = nav.start_yaw + self._junction_yaw(0)
        self.s = _State(junction=0, x=nav.start_xy[0], y=nav.start_xy[1], yaw=nav.start_yaw,
                        odom=np.array([g[0], g[1], yaw0]))
        self._log()

    # --- state ----------------------------------------------------------------------------

    def _junction_yaw(self, j: int) -> float:
        g = self.nav.junctions[j].global_from_local
        return math.atan2(g[1, 0], g[0, 0])

    @property
    def junction(self) -> int:
        """The junction the robot is in (ground truth)."""
        return self.s.junction

    @property
    def time_s(self) -> float:
        """Simulated seconds since the start."""
        return self.s.t

    @property
    def path_length_m(self) -> float:
        """True distance driven."""
        return self.s.path_m

    @property
    def control_tick_ms(self) -> float:
        """Mean wall time of one :meth:`drive` call (a control tick with its simulation step)."""
        return 1000.0 * self._tick_s / max(self._ticks, 1)

    @property
    def simulator_s(self) -> float:
        """Wall time spent simulating the world: motion steps and rendering (not the robot's own computing)."""
        return self._tick_s + self._render_s

    @property
    def bumps(self) -> int:
        """Contacts so far."""
        return self.s.bumps

    @property
    def track(self) -> list[TrackPoint]:
        """Logged poses (one per control step)."""
        return self.s.track

    def true_pose(self) -> Pose2D:
        """Ground-truth base pose, global frame."""
        g = self.nav.to_global(self.s.junction, np.array([self.s.x, self.s.y]))[0]
        return Pose2D(x=float(g[0]), y=float(g[1]), yaw=wrap_angle(self.s.yaw + self._junction_yaw(self.s.junction)))

    def pose(self) -> Pose2D:
        """Odometry estimate, odometry (= global at the start) frame."""
        o = self.s.odom
        return Pose2D(x=float(o[0]), y=float(o[1]), yaw=wrap_angle(float(o[2])))

    def at_destination(self) -> bool:
        """The simulator's word: the robot is in the destination region."""
        return self.nav.at_destination(self.s.junction, np.array([self.s.x, self.s.y]))

    def stop_error_m(self) -> float:
        """The simulator's judge of a stop here: true distance to the destination point (inf in another junction)."""
        return self.nav.stop_error_m(self.s.junction, np.array([self.s.x, self.s.y]))

    def _log(self) -> None:
        self.s.track.append(TrackPoint(t=round(self.s.t, 4), true=self.true_pose(), odom=self.pose(), junction=self.s.junction))

    # --- motion ---------------------------------------------------------------------------

    def _free_area(self, j: int):  # type: ignore[no-untyped-def]
        if j not in self._free:
            self._free[j] = prep(self.nav.junctions[j].free.buffer(-self.config.radius_m))
        return self._free[j]

    def _ok(self, x: float, y: float) -> bool:
        return bool(self._free_area(self.s.junction).contains(Point(x, y)))

    def drive(self, v_m_s: float, w_rad_s: float, seconds: float) -> Motion:
        """Unicycle motion for ``seconds`` (limits applied); stops at the first contact."""
        t0 = time.perf_counter()
        try:
            return self._drive(v_m_s, w_rad_s, seconds)
        finally:
            self._tick_s += time.perf_counter() - t0
            self._ticks += 1

    def _drive(self, v_m_s: float, w_rad_s: float, seconds: float) -> Motion:
        cfg = self.config
        v = float(np.clip(v_m_s, -cfg.max_v_m_s, cfg.max_v_m_s))
        w = float(np.clip(w_rad_s, -cfg.max_w_rad_s, cfg.max_w_rad_s))
        steps = max(1, int(round(seconds / cfg.sim_dt_s)))
        dt = seconds / steps
        moved = 0.0
        for _ in range(steps):
            ds, dth = v * dt, w * dt
            mid = self.s.yaw + 0.5 * dth
            nx_, ny_ = self.s.x + ds * math.cos(mid), self.s.y + ds * math.sin(mid)
            frac = 1.0
            if ds != 0.0 and not self._ok(nx_, ny_):
                lo, hi = 0.0, 1.0
                for _ in range(12):
                    m = 0.5 * (lo + hi)
                    if self._ok(self.s.x + m * ds * math.cos(mid), self.s.y + m * ds * math.sin(mid)):
                        lo = m
                    else:
                        hi = m
                frac = lo
            ds_true, dth_true = frac * ds, frac * dth
            self.s.x += ds_true * math.cos(mid)
            self.s.y += ds_true * math.sin(mid)
            self.s.yaw = wrap_angle(self.s.yaw + dth_true)
            self.s.t += dt * frac if frac < 1.0 else dt
            self.s.path_m += abs(ds_true)
            moved += abs(ds_true)
            self._odometry(ds_true, dth_true)
            self._cross_portal()
            if frac < 1.0:
                self.s.bumps += 1
                self._log()
                return Motion(duration_s=seconds, distance_m=moved, bumped=True, reached=False)
        self._log()
        return Motion(duration_s=seconds, distance_m=moved, bumped=False)

    def _odometry(self, ds: float, dth: float) -> None:
        cfg = self.config
        ds_m = ds + self.rng.normal(0.0, cfg.sigma_d_m * math.sqrt(abs(ds))) if ds else 0.0
        var = cfg.sigma_yaw_rad ** 2 * abs(dth) + cfg.sigma_yaw_per_m ** 2 * abs(ds)
        dth_m = dth + (self.rng.normal(0.0, math.sqrt(var)) if var > 0 else 0.0)
        o = self.s.odom
        mid = o[2] + 0.5 * dth_m
        o[0] += ds_m * math.cos(mid)
        o[1] += ds_m * math.sin(mid)
        o[2] = wrap_angle(o[2] + dth_m)

    def _cross_portal(self) -> None:
        to = self.nav.portal(self.s.junction, np.array([self.s.x, self.s.y]))
        if to is None:
            return
        a = self.nav.junctions[self.s.junction].global_from_local
        b = self.nav.junctions[to].global_from_local
        rel = np.linalg.inv(b) @ a
        p = rel @ np.array([self.s.x, self.s.y, 0.0, 1.0])
        self.s.yaw = wrap_angle(self.s.yaw + math.atan2(rel[1, 0], rel[0, 0]))
        self.s.x, self.s.y, self.s.junction = float(p[0]), float(p[1]), to
        if not self._ok(self.s.x, self.s.y):
            # The corridors meeting at a portal may differ in width: step onto the narrower
            # one, towards its centreline, just enough to be clear of its walls.
            j = self.nav.junctions[to]
            line = j.arrival_line() if to > 0 and j.arrival_line().distance(Point(self.s.x, self.s.y)) < 3.0 else j.route_line()
            c = line.interpolate(line.project(Point(self.s.x, self.s.y)))
            for f in np.linspace(0.0, 1.0, 21):
                x, y = self.s.x + f * (c.x - self.s.x), self.s.y + f * (c.y - self.s.y)
                if self._ok(x, y):
                    self.s.x, self.s.y = x, y
                    break

    # --- camera ---------------------------------------------------------------------------

    def aim_camera(self, pan_rad: float, tilt_rad: float) -> None:
        """Point the pan-tilt head (tilt clipped to ``max_tilt_rad``)."""
        lim = self.config.max_tilt_rad
        self.s.pan = wrap_angle(float(pan_rad))
        self.s.tilt = float(np.clip(tilt_rad, -lim, lim))

    def _renderer(self, j: int) -> Renderer:
        if j not in self._renderers:
            self._renderers = {j: Renderer(self.nav.junctions[j].world)}  # only the current junction
        return self._renderers[j]

    def observe(self, *, width: int | None = None, height: int | None = None) -> Frame:
        """Render the current view; the frame's pose is the odometry estimate."""
        cfg = self.config
        k = default_intrinsics(width or cfg.width, height or cfg.height, cfg.hfov_deg)
        local = camera_pose(self.s.x, self.s.y, self.s.yaw, cfg.camera_height_m, self.s.pan, self.s.tilt)
        t0 = time.perf_counter()
        res = self._renderer(self.s.junction).render(k, local)
        self._render_s += time.perf_counter() - t0
        o = self.pose()
        est = camera_pose(o.x, o.y, o.yaw, cfg.camera_height_m, self.s.pan, self.s.tilt)
        index = self.s.frames
        self.s.frames += 1
        self._renders[index] = (self.s.junction, res)
        for old in [i for i in self._renders if i <= index - self._keep]:
            del self._renders[old]
        frame = Frame(index=index, timestamp=round(self.s.t, 6), rgb=res.rgb, intrinsics=k, world_from_camera=est,
                      depth=res.depth.astype(np.float32), source="sim-robot")
        if self.on_frame is not None:
            self.on_frame(frame)
        return frame

    def render_of(self, frame_index: int) -> tuple[int, RenderResult] | None:
        """The junction and render behind a recent frame (for simulator-truth perception)."""
        return self._renders.get(frame_index)
