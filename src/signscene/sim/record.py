"""Record a simulated scenario in the SiGNgapore layout: frames, sensors, query, ground truth.

:func:`record_scenario` walks the hand-held trajectory around a world's first sign, renders
every frame, degrades depth like an iPhone LiDAR (or keeps it dense), adds odometry drift and
an IMU, and writes it all with :class:`~signscene.io.ScenarioWriter`. It then picks the frame
that sees the most branches and places up to four lettered options there, one per branch
(a floor point a few metres into a path, or the foot of a structure), each visible and with
valid depth (at ``realistic`` and ``hard`` a frame that sees fewer branches is filled up to
four options with extra places that are no branch, :func:`~signscene.sim.queries.query_options`,
and the query view is searched for four); every destination on the signs the recording reads
(their face seen within 60 degrees of head-on and large enough in at least two frames) whose
branch has an option becomes a query, whose correct letter is its branch's option (never an
extra place). ``annotations/`` gets the instance masks, the
world and the queries' truth.

At a ``difficulty`` other than ``easy`` (:mod:`signscene.sim.difficulty`) the recording also has
people crossing between the camera and the signs (:mod:`signscene.sim.people`), glare on some
sign faces, exposure changes and motion blur over each frame's exposure
(:mod:`signscene.sim.camera_effects`), and ``annotations/effects.json`` records them: the
difficulty, the people, the glare lights, and per frame the true ``world_from_camera`` (the
stored odometry drifts), exposure time, blur length and exposure gain. ``easy`` recordings are
unchanged, without that file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation, Slerp
from shapely.ops import unary_union

from signscene.errors import ConfigError
from signscene.geometry import invert
from signscene.io import Query, QueryOption, ScenarioWriter
from signscene.io.annotations import AnnotationWriter, QueryTruth
from signscene.io.signgapore import ImuData
from signscene.sim import camera_effects
from signscene.sim.difficulty import Difficulty, DifficultyPreset, preset
from signscene.sim.instances import InstanceKind, decode_instance
from signscene.sim.people import Person, plan_people, render_people
from signscene.sim.render import Renderer, RenderResult
from signscene.sim.sensor_noise import DriftModel, LidarModel, apply_drift, lidar_depth, synthesize_imu
from signscene.sim.queries import (
    QUERY_VIEW_HEIGHT_M,
    READABLE_MIN_FRAMES,
    extra_places,
    make_query,
    option_points,
    query_options,
    query_view,
    readable_signs,
)
from signscene.sim.trajectory import Trajectory, handheld_trajectory, look_along
from signscene.sim.world import SignBoard, World
from signscene.types import Frame, Intrinsics

__all__ = ["RecordConfig", "RecordedScenario", "record_scenario", "default_intrinsics", "EFFECTS_SCHEMA"]

EFFECTS_SCHEMA = "signscene-sim-effects/1"
"""Value of the ``schema`` key of ``annotations/effects.json``."""

IMU_RATE_HZ = 100.0


@dataclass(frozen=True, slots=True, kw_only=True)
class RecordConfig:
    """How a scenario is recorded.

    Attributes:
        width: RGB width, pixels.
        height: RGB height, pixels.
        hfov_deg: horizontal field of view (an iPhone's wide camera is about 65-70 degrees).
        frames: number of frames over the whole trajectory.
        depth: ``"lidar"`` (256x192 with noise and confidence) or ``"dense"`` (RGB resolution).
        drift: add odometry drift to the stored poses (rendering uses the true poses).
        image_noise: standard deviation of RGB noise, 0..255 scale.
        max_options: options per query (the benchmark uses four).
        option_depth_m: how far into a path branch its option point lies.
        fps: record at this frame rate instead (``frames`` is then ignored): the hand-held
            walk as a phone films it, with no final walk to the query view.
        seconds: with ``fps``, stop after this long (None: the whole walk).
        image_format: ``"png"`` or ``"jpg"`` (quality 95, as phone apps write).
    """

    width: int = 640
    height: int = 480
    hfov_deg: float = 66.0
    frames: int = 60
    depth: str = "lidar"
    drift: bool = True
    image_noise: float = 2.0
    max_options: int = 4
    option_depth_m: float = 0.0
    query_walk_frames: int = 6
    walk_speed_m_s: float = 1.0
    fps: float | None = None
    seconds: float | None = None
    image_format: str = "png"

    def __post_init__(self) -> None:
        if self.depth not in ("lidar", "dense"):
            raise ConfigError(f"depth must be 'lidar' or 'dense', got {self.depth!r}")
        if self.frames < 2 or self.width < 16 or self.height < 16:
            raise ConfigError(f"need at least 2 frames of at least 16x16, got {self.frames} of {self.width}x{self.height}")
        if self.fps is not None and not self.fps > 0 or self.seconds is not None and not self.seconds > 0:
            raise ConfigError(f"fps and seconds must be positive, got {self.fps} and {self.seconds}")


@dataclass(frozen=True, slots=True, kw_only=True)
class RecordedScenario:
    """What was written: where, how many frames, and the queries' truth.

    ``option_branches`` maps each letter to its option id: a branch id, or a negative id for an
    extra place (:func:`~signscene.sim.queries.extra_places`).
    """

    path: Path
    frames: int
    query_frame: int | None
    queries: tuple[QueryTruth, ...]
    option_branches: dict[str, int]


def default_intrinsics(width: int, height: int, hfov_deg: float) -> Intrinsics:
    f = (width / 2) / np.tan(np.radians(hfov_deg) / 2)
    return Intrinsics(fx=f, fy=f, cx=(width - 1) / 2, cy=(height - 1) / 2, width=width, height=height)


def _walk_to(start: np.ndarray, goal: np.ndarray, count: int) -> np.ndarray:
    """``count`` poses from ``start`` to ``goal`` (position linear, rotation by yaw/pitch)."""
    def angles(pose: np.ndarray) -> tuple[float, float]:
        f = pose[:3, 2]
        return float(np.arctan2(f[1], f[0])), float(np.arcsin(np.clip(f[2], -1, 1)))

    (y0, p0), (y1, p1) = angles(start), angles(goal)
    dy = (y1 - y0 + np.pi) % (2 * np.pi) - np.pi
    out = []
    for s in np.linspace(0.0, 1.0, count + 1)[1:]:
        eye = start[:3, 3] + (goal[:3, 3] - start[:3, 3]) * s
        out.append(look_along(eye, y0 + dy * s, p0 + (p1 - p0) * s, 0.0))
    return np.stack(out)


def _glare_light(sign: SignBoard, poses: np.ndarray, k: Intrinsics, rng: np.random.Generator) -> np.ndarray | None:
    """A light (world point) whose reflection on the face one frame that reads it sees.

    A frame whose camera faces the board with its centre in view is drawn, and a point on the
    face; the light lies 1.5-3.5 m out along that view ray mirrored by the face, so the frame
    sees the glare there and the frames near it a part of it. ``None``: no frame faces the board.
    """
    facing = []
    for i, pose in enumerate(poses):
        cam = invert(pose) @ np.append(sign.centre, 1.0)
        if cam[2] > 1.0 and sign.face_normal @ (pose[:3, 3] - sign.centre) > 0 and \
                abs(k.fx * cam[0] / cam[2]) < 0.4 * k.width and abs(k.fy * cam[1] / cam[2]) < 0.4 * k.height:
            facing.append(i)
    if not facing:
        return None
    eye = poses[facing[int(rng.integers(len(facing)))]][:3, 3]
    frame = sign.world_from_sign
    at = sign.centre + frame[:3, 1] * rng.uniform(-0.3, 0.3) * sign.width_m + frame[:3, 2] * rng.uniform(-0.3, 0.3) * sign.height_m
    n = sign.face_normal / np.linalg.norm(sign.face_normal)
    ray = at - eye
    mirrored = ray - 2 * (ray @ n) * n
    return at + mirrored / np.linalg.norm(mirrored) * rng.uniform(1.5, 3.5)


class _Effects:
    """A recording's people, glare and camera effects (see the module docstring)."""

    def __init__(self, world: World, level: DifficultyPreset, path: Trajectory, times: np.ndarray,
                 poses: np.ndarray, k: Intrinsics, rng: np.random.Generator) -> None:
        self.level, self.path, self.times, self.poses, self.k, self.rng = level, path, times, poses, k, rng
        lo, hi = level.people
        footprints = [p.box.footprint().buffer(0.3) for p in world.props]
        floor = world.walkable.difference(unary_union(footprints)) if footprints else world.walkable
        self.people: list[Person] = plan_people(world.signs, times, poses, k, floor,
                                                count=int(rng.integers(lo, hi + 1)),
                                                before_s=float(times[-1]), rng=rng)
        self.lights: dict[int, np.ndarray] = {}
        for sign in world.signs:
            if rng.random() < level.glare_probability:
                light = _glare_light(sign, poses, k, rng)
                if light is not None:
                    self.lights[sign.id] = light
        self.frames: list[dict[str, Any]] = []

    def _pose_after(self, i: int, dt: float) -> np.ndarray:
        t = float(self.times[i]) + dt
        if t <= self.path.duration_s:
            return self.path.poses_at(np.array([t]))[0]
        j = min(i + 1, len(self.times) - 1)
        if j == i:
            return self.poses[i]
        s = min(1.0, dt / max(float(self.times[j] - self.times[i]), 1e-6))
        rot = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([self.poses[i][:3, :3], self.poses[j][:3, :3]])))([s])
        out = np.eye(4)
        out[:3, :3] = rot.as_matrix()[0]
        out[:3, 3] = self.poses[i][:3, 3] + (self.poses[j][:3, 3] - self.poses[i][:3, 3]) * s
        return out

    def apply(self, i: int, res: RenderResult, world: World, noise: float) -> RenderResult:
        """Frame ``i`` with people, glare, exposure, blur and grain; records what was done."""
        level, rng = self.level, self.rng
        res = render_people(self.people, float(self.times[i]), res)
        rgb = res.rgb
        glare_px = 0
        for sign_id, light in self.lights.items():
            sign = world.signs[sign_id]
            if sign.face_normal @ (res.world_from_camera[:3, 3] - sign.centre) <= 0:
                continue
            rgb, n = camera_effects.glare(rgb, res.depth, res.mask(InstanceKind.SIGN, sign_id), self.k,
                                          res.world_from_camera, face_normal=sign.face_normal, light=light,
                                          lobe_rad=0.15, strength=0.75)
            glare_px += n
        lo, hi = level.exposure_s
        exposure_s = hi * float(rng.uniform(0.6, 1.0)) if rng.random() < level.long_exposure_probability             else lo * float(rng.uniform(1.0, 2.0))
        gain = float(np.clip(np.exp(rng.normal(0.0, 0.3)), 0.55, 1.7))             if rng.random() < level.exposure_change_probability else 1.0
        flow = camera_effects.motion_flow(res.depth, self.k, res.world_from_camera, self._pose_after(i, exposure_s))
        rgb = camera_effects.exposure(rgb, gain)
        rgb = camera_effects.motion_blur(rgb, flow)
        rgb = camera_effects.grain(rgb, rng, noise)
        self.frames.append({"index": i, "world_from_camera": np.round(res.world_from_camera, 9).tolist(),
                            "exposure_s": round(exposure_s, 6), "motion_blur_px": round(float(np.hypot(*flow)), 4),
                            "exposure_gain": round(gain, 6), "glare_pixels": glare_px})
        return RenderResult(rgb=rgb, depth=res.depth, instance_ids=res.instance_ids,
                            world_from_camera=res.world_from_camera, intrinsics=res.intrinsics)

    def write(self, path: Path) -> None:
        data = {"schema": EFFECTS_SCHEMA, "difficulty": self.level.difficulty.value,
                "people": [p.to_json_dict() for p in self.people],
                "glare": [{"sign_id": s, "light": [round(float(v), 9) for v in xyz]} for s, xyz in self.lights.items()],
                "frames": self.frames}
        path.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")


def record_scenario(world: World, out_dir: str | Path, *, seed: int, config: RecordConfig | None = None,
                    difficulty: Difficulty | str = Difficulty.EASY) -> RecordedScenario:
    """Render and write one scenario (see the module docstring). Deterministic in ``seed``.

    ``difficulty`` decides the recording's people and camera effects (none for ``easy``).
    """
    cfg = config or RecordConfig()
    level = preset(difficulty)
    out_dir = Path(out_dir)
    rng = np.random.default_rng([seed, 7])
    k = default_intrinsics(cfg.width, cfg.height, cfg.hfov_deg)
    path = handheld_trajectory(world, rng=np.random.default_rng([seed, 1]), branches_entered=level.branches_entered)
    renderer = Renderer(world)
    lidar = LidarModel()
    points = option_points(world, depth_m=cfg.option_depth_m)
    places = extra_places(world, points) if level.four_options else None
    if cfg.fps is not None:
        end = path.duration_s if cfg.seconds is None else min(cfg.seconds, path.duration_s)
        times = np.arange(max(2, int(np.floor(end * cfg.fps + 1e-9)) + 1)) / cfg.fps
        true_poses = path.poses_at(times)
    else:
        # The recording ends by walking to a view of the whole junction, where the query is asked.
        walk = max(1, min(cfg.query_walk_frames, cfg.frames - 2))
        times = path.frame_times(cfg.frames - walk)
        true_poses = path.poses_at(times)
        query_pose = query_view(world, renderer, k, points, QUERY_VIEW_HEIGHT_M, places=places,
                                max_options=cfg.max_options)
        walk_poses = _walk_to(true_poses[-1], query_pose, walk)
        dist = float(np.linalg.norm(query_pose[:3, 3] - true_poses[-1, :3, 3]))
        step = max(dist / cfg.walk_speed_m_s, 2.0) / walk
        times = np.concatenate([times, times[-1] + step * np.arange(1, walk + 1)])
        true_poses = np.concatenate([true_poses, walk_poses])
    stored = apply_drift(true_poses, DriftModel(), np.random.default_rng([seed, 2])) if cfg.drift else true_poses
    effects = _Effects(world, level, path, times, true_poses, k, np.random.default_rng([seed, 11])) \
        if level.has_effects else None
    instances: dict[int, dict[str, object]] = {}
    readable: dict[int, int] = {}
    best: tuple[int, int, dict[int, tuple[float, float]]] | None = None
    annotations = AnnotationWriter(out_dir)
    with ScenarioWriter(out_dir, intrinsics=k, image_format=cfg.image_format) as writer:
        for i, (t, pose, pose_stored) in enumerate(zip(times, true_poses, stored, strict=True)):
            if effects is None:
                res = renderer.render(k, pose, rng=rng if cfg.image_noise > 0 else None, noise_sigma=cfg.image_noise)
            else:
                res = effects.apply(i, renderer.render(k, pose), world, cfg.image_noise)
            if cfg.depth == "lidar":
                depth, conf = lidar_depth(res.depth, lidar, rng)
            else:
                depth, conf = res.depth.astype(np.float32), np.where(res.depth > 0, 2, 0).astype(np.uint8)
            writer.write_frame(
                Frame(index=i, timestamp=round(float(t), 6), rgb=res.rgb, intrinsics=k, world_from_camera=pose_stored,
                      depth=depth, confidence=conf)
            )
            ids = res.instance_ids
            annotations.write_mask(i, ids)
            for iid in np.unique(ids).tolist():
                if iid and iid not in instances:
                    ref = decode_instance(int(iid))
                    info: dict[str, object] = {"kind": ref.kind.value, "object_id": ref.object_id}
                    if ref.kind is InstanceKind.STRUCTURE and ref.object_id is not None:
                        info["class"] = world.structures[ref.object_id].structure_class.value
                    instances[int(iid)] = info
            for sign in readable_signs(world, ids, pose, cfg.width * cfg.height):
                readable[sign] = readable.get(sign, 0) + 1
            if i == len(times) - 1:
                best = (i, 0, query_options(world, res.depth, pose, k, points, places, cfg.max_options))
        imu_t = np.arange(0.0, float(times[-1]) + 1e-9, 1.0 / IMU_RATE_HZ)
        in_path = imu_t <= path.duration_s
        imu_poses = path.poses_at(imu_t)
        # Over the final walk, hold the nearest frame pose (piecewise; IMU there is coarse).
        later = np.searchsorted(times, imu_t[~in_path]).clip(0, len(times) - 1)
        imu_poses[~in_path] = true_poses[later]
        accel, gyro = synthesize_imu(imu_t, imu_poses, np.random.default_rng([seed, 3]))
        writer.write_imu(ImuData(timestamps=np.round(imu_t, 6), accel=accel, gyro=gyro))
        read = {sign for sign, count in readable.items() if count >= READABLE_MIN_FRAMES}
        queries, option_branches, query_frame = make_query(world, best, cfg.max_options, read)
        if option_branches:
            writer.write_query(
                Query(options=tuple(QueryOption(letter=l, point_uv=best[2][b], frame_id=query_frame)  # type: ignore[index]
                                    for l, b in option_branches.items()))
            )
    annotations.write_instances(env_type=world.env.value, instances=instances, world=world.to_json_dict(), queries=queries)
    if effects is not None:
        effects.write(out_dir / "annotations" / "effects.json")
    return RecordedScenario(path=out_dir, frames=len(times), query_frame=query_frame, queries=tuple(queries),
                            option_branches=option_branches)
