"""Travelators and lift doors found by the offline geometric structure detector, on hand-built
scenes of boxes ray-cast here (depth at 256x192, RGB at 640x480), with known answers and the
look-alikes each test must reject: a raised platform without balustrades, a corridor, a
single-leaf door, wall panels whose joints run up the whole wall."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

from signscene.errors import ConfigError
from signscene.geometry import se3
from signscene.perception.lift_doors import LiftDoorFinder
from signscene.perception.structures_geometric import GeometricStructureDetector
from signscene.perception.walkways import WalkwayFinder
from signscene.types import Frame, Intrinsics

# Camera looking along world +x, level: camera x right = world -y, y down = world -z, z forward = world +x.
WORLD_FROM_LEVEL_CAMERA = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
K = Intrinsics(fx=500.0, fy=500.0, cx=319.5, cy=239.5, width=640, height=480)


@dataclass(frozen=True)
class Box:
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    grey: float | Callable[[np.ndarray], np.ndarray] = 150.0


FLOOR = Box((-5.0, -10.0, -0.2), (30.0, 10.0, 0.0), 170.0)


def _pose(pitch_deg: float, height: float = 1.5, x: float = 0.0) -> np.ndarray:
    c, s = np.cos(np.radians(-pitch_deg)), np.sin(np.radians(-pitch_deg))
    tilt = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    return se3(WORLD_FROM_LEVEL_CAMERA @ tilt, [x, 0.0, height])


def _cast(boxes: list[Box], pose: np.ndarray, k: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """(depth, grey) of the nearest box surface along each pixel's ray."""
    v, u = np.mgrid[0 : k.height, 0 : k.width].astype(np.float64)
    d = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u)], axis=-1) @ pose[:3, :3].T
    o = pose[:3, 3]
    best = np.full(u.shape, np.inf)
    grey = np.zeros(u.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        for box in boxes:
            lo, hi = np.asarray(box.lo), np.asarray(box.hi)
            t0, t1 = (lo - o) / d, (hi - o) / d
            near = np.nanmax(np.minimum(t0, t1), axis=-1)
            far = np.nanmin(np.maximum(t0, t1), axis=-1)
            hit = (near <= far) & (near > 0) & (near < best)
            best[hit] = near[hit]
            value = box.grey(o + d[hit] * near[hit][:, None]) if callable(box.grey) else box.grey
            grey[hit] = value
    depth = np.where(np.isfinite(best) & (best < 20.0), best, 0.0)  # t is the camera z: the rays have unit z
    return depth.astype(np.float32), grey


def _frame(boxes: list[Box], pose: np.ndarray) -> Frame:
    depth, _ = _cast(boxes, pose, K.scaled(256, 192))
    _, grey = _cast(boxes, pose, K)
    rgb = np.repeat(np.clip(grey, 0, 255).astype(np.uint8)[..., None], 3, axis=2)
    return Frame(index=0, timestamp=0.0, rgb=rgb, intrinsics=K, world_from_camera=pose, depth=depth)


def _labels(frame: Frame) -> list[str]:
    return [d.label for d in GeometricStructureDetector().detect_structures(frame)]


# --- travelators ----------------------------------------------------------------------------------


def _walkway(*, rails: bool, deck_m: float = 0.1, walls: bool = False) -> list[Box]:
    """A 1.5 m wide deck from x = 2 to 10, with balustrades (1 m above the deck) along both sides."""
    boxes = [FLOOR]
    if deck_m:
        boxes.append(Box((2.0, -0.75, 0.0), (10.0, 0.75, deck_m), 120.0))
    if rails:
        for y in (-0.71, 0.69):
            boxes.append(Box((2.0, y, deck_m), (10.0, y + 0.02, deck_m + 1.0), 200.0))
    if walls:
        for y in (-0.95, 0.75):
            boxes.append(Box((0.0, y, 0.0), (12.0, y + 0.2, 3.0), 140.0))
    return boxes


def test_deck_between_balustrades_is_a_travelator() -> None:
    frame = _frame(_walkway(rails=True), _pose(20.0))
    dets = GeometricStructureDetector().detect_structures(frame)
    assert [(d.label, d.level_change) for d in dets] == [("travelator", 0)]
    walkways = WalkwayFinder()
    from signscene.perception.depth_geometry import HeightMap, depth_cloud

    cloud = depth_cloud(frame, frame.depth, work_width=256, max_depth_m=10.0)
    tilt = np.degrees(np.arccos(np.clip(cloud.up, -1.0, 1.0)))
    (found,) = walkways.find(cloud, HeightMap.build(cloud, tilt, 0.0, cell_m=0.1, radius_m=10.0))
    assert 1.3 <= found.width_m <= 1.7 and found.length_m >= 4.0
    # Seen along its length, the far balustrades are grazing surfaces the depth loses.
    assert abs(found.height_m - 0.1) < 0.03 and found.rail_cover >= 0.35
    assert abs(abs(found.axis_xy[0]) - 1.0) < 0.02  # it runs along x
    # The detection's pixels are the deck's and balustrades' (right of centre, low in the image).
    box = dets[0].box_xyxy
    assert box[0] < 320 < box[2] and box[3] > 300


@pytest.mark.parametrize(("name", "boxes"), [
    ("platform without balustrades", _walkway(rails=False)),
    ("corridor with no deck", _walkway(rails=False, deck_m=0.0, walls=True)),
    ("balustrades on a bench-high platform", _walkway(rails=True, deck_m=0.45)),
])
def test_look_alikes_are_not_travelators(name: str, boxes: list[Box]) -> None:
    assert "travelator" not in _labels(_frame(boxes, _pose(20.0))), name


def test_walkway_options_are_checked() -> None:
    with pytest.raises(ConfigError, match="deck_height_m"):
        WalkwayFinder(deck_height_m=(0.2, 0.1))
    with pytest.raises(ConfigError, match="min_rail_cover"):
        WalkwayFinder(min_rail_cover=0.0)


# --- lift doors ---------------------------------------------------------------------------------


def _painted(doors: list[float], *, seam: bool = True, joints_m: float | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """Grey levels of a wall facing -x: lift doors centred at y in ``doors`` (frame 1.26 x 2.25 m,
    leaves 1.1 x 2.15 m, their meeting line 2 cm wide), or panel joints every ``joints_m``."""

    def paint(p: np.ndarray) -> np.ndarray:
        y, z = p[:, 1], p[:, 2]
        out = np.full(len(p), 175.0)
        for c in doors:
            out[(np.abs(y - c) <= 0.63) & (z <= 2.25)] = 70.0
            out[(np.abs(y - c) <= 0.55) & (z <= 2.15)] = 110.0
            if seam:
                out[(np.abs(y - c) <= 0.01) & (z <= 2.15)] = 75.0
        if joints_m:
            out[np.abs((y + 10.0) % joints_m - joints_m / 2) <= 0.015] = 110.0
        return out

    return paint


def _wall(paint: Callable[[np.ndarray], np.ndarray], x: float = 6.0) -> list[Box]:
    return [FLOOR, Box((x, -6.0, 0.0), (x + 0.2, 6.0, 3.2), paint)]


def test_two_leaf_lift_doors_are_a_lift() -> None:
    frame = _frame(_wall(_painted([0.3])), _pose(0.0))
    dets = GeometricStructureDetector().detect_structures(frame)
    assert [(d.label, d.level_change) for d in dets] == [("lift", 0)]
    from signscene.perception.depth_geometry import depth_cloud

    cloud = depth_cloud(frame, frame.depth, work_width=256, max_depth_m=12.5)
    (door,) = LiftDoorFinder().find(frame, cloud, 0.0)
    assert door.doors == 1 and 1.0 <= door.width_m <= 1.35 and 2.05 <= door.head_m <= 2.35
    assert np.allclose(door.corners_world[:, 0], 6.0, atol=0.1)  # on the wall
    centre_y = door.corners_world[:, 1].mean()
    assert abs(centre_y - 0.3) < 0.1
    # Its mask is the opening as seen: y = 0.3 is left of the image centre (camera x is world -y),
    # its foot on the floor 1.5 m below the level camera, 6 m away.
    x0, y0, x1, y1 = dets[0].box_xyxy
    assert x0 < 319.5 - 500 * 0.3 / 6.0 < x1 and abs(y1 - (239.5 + 500 * 1.5 / 6.0)) < 4


def test_a_bank_of_two_lifts_is_one_detection() -> None:
    frame = _frame(_wall(_painted([-0.85, 0.85]), x=7.0), _pose(0.0))
    from signscene.perception.depth_geometry import depth_cloud

    cloud = depth_cloud(frame, frame.depth, work_width=256, max_depth_m=12.5)
    (bank,) = LiftDoorFinder().find(frame, cloud, 0.0)
    assert bank.doors == 2 and 2.6 <= bank.width_m <= 3.0


@pytest.mark.parametrize(("name", "paint"), [
    ("plain wall", _painted([])),
    ("single-leaf door (no meeting line)", _painted([0.3], seam=False)),
    ("panel joints every 1.1 m up the whole wall", _painted([], joints_m=1.1)),
])
def test_look_alikes_are_not_lifts(name: str, paint: Callable[[np.ndarray], np.ndarray]) -> None:
    assert "lift" not in _labels(_frame(_wall(paint), _pose(0.0))), name


def test_lift_options_are_checked() -> None:
    with pytest.raises(ConfigError, match="door_width_m"):
        LiftDoorFinder(door_width_m=(1.4, 0.8))
    with pytest.raises(ConfigError, match="min_seam_cover"):
        LiftDoorFinder(min_seam_cover=1.5)


# --- stairs told by the image where the depth cannot --------------------------------------------


def _far_flight(*, shaded: bool) -> list[Box]:
    """Twelve steps (0.3 m going, 0.17 m riser, 1.6 m wide) from x = 7.5 m: beyond the range
    (8 m) at which the depth's steps are judged. ``shaded``: risers darker than treads."""
    boxes = [FLOOR]
    for i in range(12):
        x0 = 7.5 + 0.3 * i

        def paint(p: np.ndarray, x0: float = x0) -> np.ndarray:
            return np.where(np.abs(p[:, 0] - x0) < 1e-4, 90.0, 160.0) if shaded else np.full(len(p), 140.0)

        boxes.append(Box((x0, -0.8, 0.0), (11.1, 0.8, 0.17 * (i + 1)), paint))
    return boxes


def test_far_flight_is_stairs_by_its_image() -> None:
    frame = _frame(_far_flight(shaded=True), _pose(5.0))
    assert _labels(frame) == ["stairs"]
    # The same flight in one flat grey: the image says nothing, the depth cannot tell stairs
    # from an escalator that far, and no class is guessed.
    assert _labels(_frame(_far_flight(shaded=False), _pose(5.0))) == []


def test_a_wall_narrower_than_a_door_has_no_doors() -> None:
    """A wall whose points span less than a door (seen edge-on: the robot's navigation once
    crashed on one in OpenCV's remap with an empty map) is skipped, not read."""
    from signscene.perception.lift_doors import _Wall

    frame = _frame(_wall(_painted([0.3])), _pose(0.0))
    gray = np.full((480, 640), 128, np.uint8)
    for width_m in (0.0, 0.005, 0.5):
        wall = _Wall(normal=np.array([-1.0, 0.0]), along=np.array([0.0, 1.0]), offset=-6.0, s_range=(0.3, 0.3 + width_m))
        assert LiftDoorFinder()._doors(frame, gray, wall, 0.0) == []
