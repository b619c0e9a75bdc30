"""Down-going escalators and stairs seen from their upper floor (perception.descents), on ray-cast
depth with known answers: a floor opening with a flight falling away between two balustrades,
and the look-alikes that must not be found (a plain floor edge, a balcony's railing, two
balustrades over a floor that goes on)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from signscene.errors import ConfigError
from signscene.geometry import se3
from signscene.perception.depth_geometry import DepthCloud, HeightMap, depth_cloud, estimate_floor
from signscene.perception.descents import Descent, DescentFinder
from signscene.perception.structures_geometric import GeometricStructureDetector
from signscene.types import Frame, Intrinsics

# Camera looking along world +x, level: camera x right = world -y, y down = world -z, z forward = world +x.
WORLD_FROM_LEVEL_CAMERA = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
HEAD_X = 5.0  # the head edge of every opening, world x
RISE_M = 4.5


def _pitched(pitch_deg: float) -> np.ndarray:
    a = -math.radians(pitch_deg)
    c, s = math.cos(a), math.sin(a)
    return WORLD_FROM_LEVEL_CAMERA @ np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _scene(kind: str, *, distance_m: float, width_m: float = 1.6, pitch_deg: float = 20.0, yaw_deg: float = 0.0,
           noise_m: float = 0.005, seed: int = 0) -> tuple[Frame, np.ndarray]:
    """A camera 1.5 m over a floor (z = 0), ``distance_m`` before a head edge at x = HEAD_X.

    ``kind``:
    * ``"descent"``: an opening ``width_m`` wide (|y| <= width_m / 2) from the head edge to a
      pit RISE_M deep, a 30-degree flight falling into it, and two balustrades (vertical
      panels, 1.0 m above the floor or the flight, 0.06 m inside the opening's sides) from
      1.2 m before the edge down the flight;
    * ``"opening"``: the same opening and flight, no balustrades;
    * ``"balcony"``: the floor ends at the head edge across the whole view, with a 1.0 m
      railing along the edge (a handrail on posts; its glass does not return depth) and the
      atrium's far side 6 m beyond;
    * ``"rails"``: the two balustrades standing on a floor that goes on (no opening).
    Returns the frame (640x480 RGB, 256x192 depth) and the (h, w) bool mask of the depth
    pixels on the flight, its balustrades and in its opening.
    """
    w, h = 256, 192
    k = Intrinsics(fx=500.0, fy=500.0, cx=319.5, cy=239.5, width=640, height=480)
    kd = k.scaled(w, h)
    yaw = math.radians(yaw_deg)
    rotation = np.array([[math.cos(yaw), -math.sin(yaw), 0.0], [math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    pose = se3(rotation @ _pitched(pitch_deg), [HEAD_X - distance_m, 0.0, 1.5])
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    d = np.stack([(u - kd.cx) / kd.fx, (v - kd.cy) / kd.fy, np.ones_like(u)], axis=-1) @ pose[:3, :3].T
    o = pose[:3, 3]
    best = np.full((h, w), np.inf)
    structure = np.zeros((h, w), bool)
    slope = math.tan(math.radians(30.0))
    run = RISE_M / slope
    far_x = HEAD_X + run + 1.2
    half = width_m / 2

    def hit(t: np.ndarray, ok: np.ndarray, is_structure: bool) -> None:
        ok = ok & (t > 0) & (t < best)
        best[ok] = t[ok]
        structure[ok] = is_structure

    def at(t: np.ndarray) -> np.ndarray:
        return o + d * t[..., None]

    def profile(x: np.ndarray) -> np.ndarray:
        return -np.clip((x - HEAD_X) * slope, 0.0, RISE_M)

    with np.errstate(divide="ignore", invalid="ignore"):
        t = -o[2] / d[..., 2]
        q = at(t)
        if kind == "balcony":
            hole = q[..., 0] >= HEAD_X
        elif kind in ("descent", "opening"):
            hole = (q[..., 0] >= HEAD_X) & (q[..., 0] <= far_x) & (np.abs(q[..., 1]) <= half)
        else:
            hole = np.zeros((h, w), bool)
        hit(t, (d[..., 2] < 0) & ~hole, False)
        if kind == "balcony":
            # A see-through railing (a sensor's light passes glass): a handrail on posts 1.5 m apart.
            t = (HEAD_X - o[0]) / d[..., 0]
            q = at(t)
            post = np.abs((q[..., 1] + 0.75) % 1.5 - 0.75) <= 0.03
            hit(t, (q[..., 2] >= 0) & (q[..., 2] <= 1.0) & (post | (q[..., 2] >= 0.94)), False)
            # The atrium's far side, 6 m across, from the level below to the ceiling.
            t = (HEAD_X + 6.0 - o[0]) / d[..., 0]
            q = at(t)
            hit(t, (q[..., 2] >= -RISE_M) & (q[..., 2] <= 4.0), False)
        if kind in ("descent", "opening"):
            # The flight (z = -slope * (x - HEAD_X)) and the pit's bottom and far wall.
            n = np.array([slope, 0.0, 1.0])
            t = (slope * HEAD_X - o @ n) / (d @ n)
            q = at(t)
            hit(t, (q[..., 0] >= HEAD_X) & (q[..., 0] <= HEAD_X + run) & (np.abs(q[..., 1]) <= half), True)
            t = (-RISE_M - o[2]) / d[..., 2]
            q = at(t)
            hit(t, (q[..., 0] >= HEAD_X + run) & (q[..., 0] <= far_x) & (np.abs(q[..., 1]) <= half), True)
            t = (far_x - o[0]) / d[..., 0]
            q = at(t)
            hit(t, (q[..., 2] >= -RISE_M) & (q[..., 2] <= 0) & (np.abs(q[..., 1]) <= half), True)
        if kind in ("descent", "rails"):
            for side in (-1.0, 1.0):
                y = side * (half - 0.06)
                t = (y - o[1]) / d[..., 1]
                q = at(t)
                base = profile(q[..., 0]) if kind == "descent" else np.zeros((h, w))
                on = (q[..., 0] >= HEAD_X - 1.2) & (q[..., 0] <= HEAD_X + run) & (q[..., 2] >= base) & (q[..., 2] <= base + 1.0)
                hit(t, on, True)
    depth = np.where(np.isfinite(best) & (best < 12.0), best, 0.0)  # the sensor reaches 12 m
    if noise_m:
        depth = np.where(depth > 0, depth + np.random.default_rng(seed).normal(0.0, noise_m, depth.shape), 0.0)
    frame = Frame(index=0, timestamp=0.0, rgb=np.zeros((480, 640, 3), np.uint8), intrinsics=k, world_from_camera=pose,
                  depth=depth.astype(np.float32))
    return frame, structure & (depth > 0)


def _at_depth(mask: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    import cv2

    return cv2.resize(mask.astype(np.uint8), shape[::-1], interpolation=cv2.INTER_NEAREST).astype(bool)


@pytest.mark.parametrize("distance_m, yaw_deg", [(3.0, 0.0), (4.0, 8.0), (5.0, -5.0)])
def test_down_escalator_seen_from_its_upper_floor(distance_m: float, yaw_deg: float) -> None:
    frame, truth = _scene("descent", distance_m=distance_m, yaw_deg=yaw_deg)
    dets = GeometricStructureDetector().detect_structures(frame)
    assert [(d.label, d.level_change) for d in dets] == [("escalator", -1)]
    mask = _at_depth(dets[0].mask, truth.shape)
    # The mask is the balustrades, the landing between them and what is seen in the opening.
    assert (mask & truth).sum() >= 0.8 * truth.sum()
    assert (mask & truth).sum() >= 0.5 * mask.sum()


def test_descent_geometry_is_measured() -> None:
    frame, _ = _scene("descent", distance_m=4.0)
    detector = GeometricStructureDetector()
    [found] = _descents(detector, frame)
    # Downhill along world +x, balustrades 1.48 m apart, head edge at x = HEAD_X.
    assert found.axis_xy @ np.array([1.0, 0.0]) > 0.99
    assert found.width_m == pytest.approx(1.48, abs=0.08)
    assert found.edge_xy[0] + float(frame.world_from_camera[0, 3]) - detector.radius_m == pytest.approx(HEAD_X, abs=0.1)


def test_wide_descent_is_stairs() -> None:
    # Wider than any escalator between its balustrades (EN 115 steps are at most 1.1 m).
    frame, _ = _scene("descent", distance_m=4.0, width_m=2.3)
    assert [(d.label, d.level_change) for d in GeometricStructureDetector().detect_structures(frame)] == [("stairs", -1)]


@pytest.mark.parametrize("kind", ["opening", "balcony", "rails"])
@pytest.mark.parametrize("distance_m", [3.0, 5.0])
def test_floor_edges_and_railings_without_a_flight_between_balustrades(kind: str, distance_m: float) -> None:
    frame, _ = _scene(kind, distance_m=distance_m)
    detector = GeometricStructureDetector()
    assert _descents(detector, frame) == []
    assert [d for d in detector.detect_structures(frame) if d.level_change < 0] == []


def test_short_sensor_range_is_no_opening() -> None:
    # A sensor that returns nothing past 4 m says nothing of the floor beyond it: no ray counts
    # as passing through the floor (without that guard, over 9000 would).
    frame, _ = _scene("rails", distance_m=3.0, noise_m=0.0)
    depth = np.where(frame.depth <= 4.0, frame.depth, 0.0).astype(np.float32)
    short = Frame(index=0, timestamp=0.0, rgb=frame.rgb, intrinsics=frame.intrinsics,
                  world_from_camera=frame.world_from_camera, depth=depth)
    finder = GeometricStructureDetector().descents
    cloud, grid = _geometry(short)
    assert int(finder.void_rays(short, depth, cloud, grid)[0].sum()) == 0
    assert int(finder.void_rays(frame, frame.depth, *_geometry(frame))[0].sum()) == 0  # the floor goes on


def test_balcony_rays_pass_through_its_floor_edge() -> None:
    # The balcony test above is not empty: its rays do pass the floor edge, only no flight is flanked.
    frame, _ = _scene("balcony", distance_m=3.0)
    assert int(GeometricStructureDetector().descents.void_rays(frame, frame.depth, *_geometry(frame))[0].sum()) > 500


def test_deterministic_and_bad_options() -> None:
    frame, _ = _scene("descent", distance_m=4.0, seed=2)
    a = GeometricStructureDetector().detect_structures(frame)
    b = GeometricStructureDetector().detect_structures(frame)
    assert len(a) == len(b) == 1
    assert a[0].box_xyxy == b[0].box_xyxy and a[0].score == b[0].score and np.array_equal(a[0].mask, b[0].mask)
    with pytest.raises(ConfigError, match="rail_top_m"):
        DescentFinder(rail_top_m=(1.2, 0.8))
    with pytest.raises(ConfigError, match="reach_fraction"):
        DescentFinder(reach_fraction=0.0)


def _geometry(frame: Frame, detector: GeometricStructureDetector | None = None) -> tuple[DepthCloud, HeightMap]:
    """``frame``'s depth cloud and height map as the detector builds them."""
    detector = detector or GeometricStructureDetector()
    assert frame.depth is not None
    wide = depth_cloud(frame, frame.depth, work_width=detector.work_width, max_depth_m=12.5)
    optical_axis = np.asarray(frame.world_from_camera)[:3, 2].astype(np.float32)
    in_range = (wide.points - wide.camera.astype(np.float32)) @ optical_axis <= detector.max_depth_m
    cloud = dataclasses.replace(wide, valid=wide.valid & in_range)
    tilt = np.degrees(np.arccos(np.clip(cloud.up, -1.0, 1.0)))
    floor = estimate_floor(cloud.points[cloud.valid], tilt[cloud.valid], cloud.camera)
    assert floor is not None
    return cloud, HeightMap.build(cloud, tilt, floor.height_m, cell_m=detector.cell_m, radius_m=detector.radius_m)


def _descents(detector: GeometricStructureDetector, frame: Frame) -> list[Descent]:
    """The descent finder's own findings in ``frame`` (before the detector turns them into detections)."""
    assert frame.depth is not None
    return detector.descents.find(frame, frame.depth, *_geometry(frame, detector))
