"""A hand-held recording path around a world's first sign.

The recorder walks in along the arrival branch, stops to read the sign head-on, steps to
each side to see it at an angle, goes to the junction's centre, and for every branch turns
to look along it and walks a few metres in (to the foot of a structure), looks around, and
comes back; at the end it looks at the sign again. With ``branches_entered`` it looks along
every branch but walks into only that many (drawn from the generator among the branches in
a fixed order, never from what the signs say), as a person would. Camera height about 1.5 m, with a small
smooth hand sway.

>>> from signscene.sim.generate import generate_world
>>> path = handheld_trajectory(generate_world("mrt", 0), rng=np.random.default_rng(0))
>>> poses = path.poses_at(path.frame_times(60))
>>> poses.shape
(60, 4, 4)

A :class:`Trajectory` is continuous: :meth:`Trajectory.poses_at` gives ``world_from_camera``
(OpenCV axes) at any time, so IMU can be synthesised at a higher rate than the frames.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from shapely.geometry import LineString, Point
from shapely.ops import unary_union

from signscene.errors import ConfigError
from signscene.sim.envs import Mount
from signscene.sim.render import look_at
from signscene.sim.world import BranchKind, World

__all__ = ["Phase", "Keyframe", "Trajectory", "handheld_trajectory", "look_along"]


class Phase(enum.StrEnum):
    """What the recorder is doing."""

    APPROACH = "approach"
    READ = "read"
    OBLIQUE = "oblique"
    SCAN = "scan"
    EXPLORE = "explore"
    RETURN = "return"


@dataclass(frozen=True, slots=True, kw_only=True)
class Keyframe:
    """The recorder's state at one instant; motion between keyframes is linear.

    Attributes:
        time_s: Seconds from the start.
        position: (x, y, z) camera centre, world.
        yaw_rad: Heading of the optical axis, counter-clockwise from world +x.
        pitch_rad: Elevation of the optical axis (positive looks up).
        phase: What happens from this keyframe to the next.
    """

    time_s: float
    position: tuple[float, float, float]
    yaw_rad: float
    pitch_rad: float
    phase: Phase


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Trajectory:
    """A continuous camera path.

    Attributes:
        keyframes: In time order, the first at 0 s.
        sway_freq_hz: (3, K) frequencies of the yaw, pitch and roll sway terms.
        sway_phase: (3, K) their phases, radians.
        sway_amplitude_rad: Amplitude of each sway term.
        bob_m: Vertical walking bob amplitude, metres.
    """

    keyframes: tuple[Keyframe, ...]
    sway_freq_hz: np.ndarray
    sway_phase: np.ndarray
    sway_amplitude_rad: float = math.radians(0.8)
    bob_m: float = 0.015

    @property
    def duration_s(self) -> float:
        """Total length in seconds."""
        return self.keyframes[-1].time_s

    def frame_times(self, count: int) -> np.ndarray:
        """``count`` timestamps spread evenly over the whole path, seconds."""
        if count < 2:
            raise ConfigError(f"a trajectory needs at least 2 frames, got {count}")
        return np.linspace(0.0, self.duration_s, count)

    def phases_at(self, times: np.ndarray) -> list[Phase]:
        """The phase at each time."""
        starts = np.array([k.time_s for k in self.keyframes])
        idx = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(starts) - 1)
        return [self.keyframes[int(i)].phase for i in idx]

    def poses_at(self, times: np.ndarray) -> np.ndarray:
        """(N, 4, 4) ``world_from_camera`` (OpenCV axes) at each time, clamped to the path."""
        times = np.clip(np.asarray(times, dtype=np.float64), 0.0, self.duration_s)
        starts = np.array([k.time_s for k in self.keyframes])
        pos = np.array([k.position for k in self.keyframes])
        yaw = np.unwrap(np.array([k.yaw_rad for k in self.keyframes]))
        pitch = np.array([k.pitch_rad for k in self.keyframes])
        p = np.stack([np.interp(times, starts, pos[:, i]) for i in range(3)], axis=1)
        y = np.interp(times, starts, yaw)
        pt = np.interp(times, starts, pitch)
        sway = self.sway_amplitude_rad * np.sin(
            2 * math.pi * self.sway_freq_hz[:, :, None] * times[None, None, :] + self.sway_phase[:, :, None]
        ).sum(axis=1)
        speed = np.linalg.norm(np.gradient(p, axis=0), axis=1) if len(times) > 1 else np.zeros(1)
        walking = (speed > 1e-6).astype(np.float64)
        p[:, 2] += self.bob_m * walking * np.sin(2 * math.pi * 1.8 * times)
        return _poses(p, y + sway[0], pt + sway[1], sway[2])


def look_along(eye: np.ndarray, yaw: float, pitch: float, roll: float) -> np.ndarray:
    """(4, 4) ``world_from_camera`` of an OpenCV camera at ``eye`` (world, metres) looking along
    ``yaw`` (about world z, from +x) and ``pitch`` (up positive), rolled by ``roll`` about its
    optical axis; radians."""
    forward = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch)])
    pose = look_at(eye, eye + forward)
    c, s = math.cos(roll), math.sin(roll)
    pose[:3, :3] = pose[:3, :3] @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return pose


def _poses(eye: np.ndarray, yaw: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """(N, 4, 4) :func:`look_along` of each row, bit for bit, without its per-call overhead.

    The products and quotients are vectorised; the dot products (norms), the trigonometry and
    the 3x3 roll products stay per row, as in :func:`look_along`, so rounding is the same.
    """
    n = len(eye)
    forward = np.array([[math.cos(pt) * math.cos(yw), math.cos(pt) * math.sin(yw), math.sin(pt)]
                        for yw, pt in zip(yaw.tolist(), pitch.tolist(), strict=True)]).reshape(n, 3)
    f = (eye + forward) - eye
    z = f / np.sqrt(np.array([r @ r for r in f]))[:, None]
    x = np.cross(z, np.array([0.0, 0.0, 1.0]))
    x /= np.sqrt(np.array([r @ r for r in x]))[:, None]
    y = np.cross(z, x)
    rot = np.stack([x, y, z], axis=2)
    out = np.zeros((n, 4, 4))
    out[:, 3, 3] = 1.0
    for i, r in enumerate(roll.tolist()):
        c, s = math.cos(r), math.sin(r)
        out[i, :3, :3] = rot[i] @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out[:, :3, 3] = eye
    return out


class _Builder:
    """Appends keyframes, timing each move by walking speed and turning rate."""

    def __init__(self, height: float, speed: float, turn_rate: float, free: object) -> None:
        self.height = height
        self.speed = speed
        self.turn_rate = turn_rate
        self.free = free
        self.keys: list[Keyframe] = []

    @property
    def here(self) -> np.ndarray:
        return np.asarray(self.keys[-1].position[:2])

    def start(self, xy: np.ndarray, yaw: float, pitch: float) -> None:
        self.keys.append(Keyframe(time_s=0.0, position=(float(xy[0]), float(xy[1]), self.height),
                                  yaw_rad=float(yaw), pitch_rad=float(pitch), phase=Phase.APPROACH))

    def go(self, xy: np.ndarray, yaw: float, pitch: float, phase: Phase, hold_s: float = 0.0) -> None:
        """Move (and turn) to a pose, then optionally hold it."""
        last = self.keys[-1]
        dist = float(np.linalg.norm(np.asarray(xy) - self.here))
        turn = abs((yaw - last.yaw_rad + math.pi) % (2 * math.pi) - math.pi)
        duration = max(dist / self.speed, turn / self.turn_rate, 0.3)
        prev = self.keys[-1]
        self.keys[-1] = Keyframe(time_s=prev.time_s, position=prev.position, yaw_rad=prev.yaw_rad,
                                 pitch_rad=prev.pitch_rad, phase=phase)
        t = last.time_s + duration
        # Keep the yaw continuous (shortest turn) so interpolation turns the short way.
        yaw = last.yaw_rad + ((yaw - last.yaw_rad + math.pi) % (2 * math.pi) - math.pi)
        key = Keyframe(time_s=t, position=(float(xy[0]), float(xy[1]), self.height),
                       yaw_rad=float(yaw), pitch_rad=float(pitch), phase=phase)
        self.keys.append(key)
        if hold_s > 0:
            self.keys.append(Keyframe(time_s=t + hold_s, position=key.position, yaw_rad=key.yaw_rad,
                                      pitch_rad=key.pitch_rad, phase=phase))

    def walkable(self, a: np.ndarray, b: np.ndarray) -> bool:
        return bool(self.free.contains(LineString([a, b]) if np.linalg.norm(a - b) > 1e-6 else Point(a)))


def _heading(a: np.ndarray, b: np.ndarray) -> float:
    return math.atan2(b[1] - a[1], b[0] - a[0])


def _pitch_to(eye_xy: np.ndarray, eye_z: float, target: np.ndarray) -> float:
    return math.atan2(target[2] - eye_z, max(float(np.linalg.norm(target[:2] - eye_xy)), 0.3))


def handheld_trajectory(world: World, *, rng: np.random.Generator, camera_height_m: float = 1.5,
                        walk_speed_m_s: float = 1.0, turn_rate_rad_s: float = 1.0,
                        explore_m: float = 3.0, branches_entered: tuple[int, int] | None = None) -> Trajectory:
    """The recording path around ``world.signs[0]`` (see the module docstring).

    Args:
        world: The world.
        rng: Draws the camera height jitter, side-step angles and hand sway.
        camera_height_m: Nominal camera height above the floor.
        walk_speed_m_s: Walking speed.
        turn_rate_rad_s: Turning speed.
        explore_m: How far to walk into each branch past its entry.
        branches_entered: (min, max) branches (other than the reader's) to walk into, the rest
            only looked along; ``None`` walks into all of them.
    """
    sign = world.signs[0]
    centre, normal = sign.centre, sign.face_normal[:2] / np.linalg.norm(sign.face_normal[:2])
    height = camera_height_m + float(rng.uniform(-0.08, 0.08))
    obstacles = unary_union([p.box.footprint().buffer(0.35) for p in world.props] +
                            [s.box.footprint().buffer(0.2) for s in world.structures] +
                            [Point(s.centre[:2]).buffer(0.5) for s in world.signs if s.mount is Mount.TOTEM])
    free = world.floor.buffer(-0.35).difference(obstacles) if not world.outdoor else \
        world.floor.buffer(6.0).difference(obstacles)
    b = _Builder(height, walk_speed_m_s, turn_rate_rad_s, free)

    reader = world.branches[sign.reader_branch_id]
    out = np.asarray(reader.centreline_xy[1]) / np.linalg.norm(reader.centreline_xy[1])
    # Read from 2.8 m, or further back (up to 4 m) so a high board is seen at most ~18 deg up.
    read_m = float(np.clip((centre[2] - height) / math.tan(math.radians(18.0)), 2.8, 4.0))
    read_xy = centre[:2] + normal * read_m
    start = read_xy + out * 5.0
    if not b.walkable(start, read_xy):
        start = read_xy + normal * 3.0
    if not b.walkable(start, read_xy):
        start = read_xy
    look = lambda xy: (_heading(xy, centre[:2]), _pitch_to(xy, height, centre))  # noqa: E731
    b.start(start, *look(start))
    b.go(read_xy, *look(read_xy), Phase.APPROACH)
    b.go(read_xy, *look(read_xy), Phase.READ, hold_s=3.0)
    for side in (1.0, -1.0):
        for angle in (35.0, 25.0, 15.0):
            a = math.radians(angle + float(rng.uniform(-5, 5))) * side
            c, s = math.cos(a), math.sin(a)
            xy = centre[:2] + np.array([c * normal[0] - s * normal[1], s * normal[0] + c * normal[1]]) * 3.0
            if b.walkable(b.here, xy):
                b.go(xy, *look(xy), Phase.OBLIQUE, hold_s=1.5)
                break
    hub = np.zeros(2)
    if not b.walkable(b.here, hub):
        hub = read_xy
    b.go(read_xy, *look(read_xy), Phase.RETURN)
    b.go(hub, b.keys[-1].yaw_rad, 0.0, Phase.RETURN)
    order = sorted(world.branches, key=lambda br: _heading(hub, np.asarray(br.entry_point[:2])))
    enter: set[int] | None = None
    if branches_entered is not None:
        others = [br.id for br in world.branches if br.id != sign.reader_branch_id]
        count = int(rng.integers(branches_entered[0], branches_entered[1] + 1))
        enter = {others[int(j)] for j in rng.permutation(len(others))[:count]}
    for br in order:
        entry = np.asarray(br.entry_point[:2])
        b.go(hub, _heading(hub, entry), -0.1, Phase.SCAN, hold_s=1.0)
        if br.id == sign.reader_branch_id or (enter is not None and br.id not in enter):
            continue
        if br.kind is BranchKind.STRUCTURE:
            s = world.structures[br.structure_id]
            target = entry - s.box.axis_x * 0.8
            far = np.asarray(s.far_point)
        else:
            line = LineString(br.centreline_xy)
            target = np.asarray(line.interpolate(min(line.length, np.linalg.norm(entry) + explore_m)).coords[0])
            far = np.array([*br.exit_point[:2], height])
        while not b.walkable(hub, target) and np.linalg.norm(target - hub) > 0.5:
            target = hub + (target - hub) * 0.7
        if np.linalg.norm(target - hub) <= 0.5:
            continue
        yaw = _heading(target, far[:2]) if np.linalg.norm(far[:2] - target) > 0.5 else _heading(hub, target)
        b.go(target, yaw, _pitch_to(target, height, far) * 0.5, Phase.EXPLORE, hold_s=0.8)
        for swing in (0.6, -0.6):
            b.go(target, yaw + swing, -0.05, Phase.EXPLORE, hold_s=0.4)
        b.go(hub, _heading(target, hub), 0.0, Phase.RETURN)
    end = read_xy if b.walkable(hub, read_xy) else hub
    b.go(end, *look(end), Phase.READ, hold_s=1.5)
    freq = rng.uniform(0.15, 0.9, size=(3, 3))
    phase = rng.uniform(0, 2 * math.pi, size=(3, 3))
    return Trajectory(keyframes=tuple(b.keys), sway_freq_hz=freq, sway_phase=phase)
