"""Escalators, stairs, travelators and lifts from depth geometry, gravity and edges, no learned weights.

:class:`GeometricStructureDetector` back-projects a frame's depth to the z-up world, finds the
floor the camera stands on, and reads structures off a gravity-aligned height map of the
upward-facing surfaces (cells of ``cell_m``):

* **escalators and stairs** are traversable inclines: connected cells whose local slope
  (a plane fitted over ``slope_window_m``) lies between ``min_incline_deg`` and
  ``max_incline_deg`` (building codes put stairs at 30-42 degrees, escalators at 30-35),
  rising at least ``min_rise_m`` over at least ``min_run_m``. Cells that touch but rise
  opposite ways (an up and a down escalator side by side) are split apart. A stair's
  profile is a staircase: about its pitch line, the surface height as measured (before the
  smoothing that steadies normals, which rounds steps off) is a sawtooth with the period of
  a stair's going, while an escalator's band is one smooth slope (a real escalator's steps
  are deeper than any stair going); the sawtooth's amplitude decides.
  **Up or down** is read from the floor the camera is on: an incline whose foot stands on
  it and which climbs leads up, one whose head is on it and which falls into a floor
  opening leads down; when no floor is seen (standing at the foot of a flight, the treads
  can fill the view), it leads up when it rises away from the viewer.
* **travelators** are long, low, flat decks between balustrades
  (:class:`~signscene.perception.walkways.WalkwayFinder`);
* **lifts** are door-sized, centre-opening leaves in a wall, found on the wall's rectified
  image (:class:`~signscene.perception.lift_doors.LiftDoorFinder`): their few centimetres of
  relief are within the depth noise, so their edges decide, out to 12 m.

A down escalator or stairs is seen from its own floor mostly as its balustrades (its band
falls away out of sight): a floor that ends between two of them is found by
:class:`~signscene.perception.descents.DescentFinder`.

Every detection has a mask (the pixels of the structure's points, at the RGB resolution),
its box, a score in [0, 1] and ``level_change`` (+1 up, -1 down).
Nothing here reads annotations or simulator state; the thresholds are physical (metres,
degrees) and documented on the constructor.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass

import cv2
import numpy as np

from signscene.errors import ConfigError
from signscene.perception.base import box_from_mask, require_depth, resize_mask
from signscene.perception.descents import DescentFinder
from signscene.perception.depth_geometry import (
    DepthCloud,
    HeightMap,
    depth_cloud,
    estimate_floor,
    step_amplitude,
)
from signscene.perception.lift_doors import LiftDoorFinder
from signscene.perception.step_edges import image_step_ratio
from signscene.perception.walkways import WalkwayFinder
from signscene.types import Detection, Frame

__all__ = ["GeometricStructureDetector", "Incline"]

log = logging.getLogger(__name__)

BACKEND = "geometric"
_ON_FLOOR_M = 0.3
"""An incline end within this of the camera's floor height stands on that floor."""


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Incline:
    """One inclined traversable surface found in a frame (before it becomes a Detection).

    Attributes:
        label: ``"escalator"`` or ``"stairs"``.
        level_change: +1 above the camera's floor (leads up), -1 below it (leads down).
        slope_deg: mean inclination of its cells.
        rise_m: height difference it spans.
        run_m: horizontal length along its uphill direction.
        step_amplitude_m: fundamental amplitude of its surface's height about the pitch line at
            a stair's going (see :func:`~signscene.perception.depth_geometry.step_amplitude`);
            nan when too far to measure (the image decided).
        uphill_xy: (2,) unit uphill direction, world frame.
        cells: (N, 2) int grid cells (column, row) of the height map.
        plane: (c0, bx, by) of its surface ``height = c0 + bx * X + by * Y`` over the height
            map's metric coordinates (X, Y), heights above the floor.
    """

    label: str
    level_change: int
    slope_deg: float
    rise_m: float
    run_m: float
    step_amplitude_m: float
    uphill_xy: np.ndarray
    cells: np.ndarray
    plane: tuple[float, float, float]


class GeometricStructureDetector:
    """Escalators and stairs from depth and gravity (see the module docstring).

    Args:
        cell_m: Height-map cell, metres.
        radius_m: Only depth within this horizontal distance of the camera is used.
        max_depth_m: Depth beyond this is ignored (too noisy for slopes and steps).
        work_width: Depth wider than this is resized (nearest) to it first.
        slope_window_m: Side of the square over which each cell's local slope is fitted;
            about two stair treads, so a staircase reads as one incline.
        min_incline_deg, max_incline_deg: Inclines between these are stairs or escalators
            (ramps for wheelchairs, under 7 degrees, and walls are neither).
        min_rise_m: An incline must climb at least this much (about three stair risers).
        min_run_m: ... over at least this horizontal length.
        stairs_min_amplitude_m: An incline whose surface height, about its pitch line,
            repeats with a stair's going with at least this amplitude is stairs, else an
            escalator (a sawtooth of riser ``a`` has a fundamental of ``a / pi``: 0.032 m for
            the 0.10 m lowest riser building codes allow; range noise shrinks it).
        escalator_max_amplitude_m: ... and one with at most this is an escalator (a smooth
            band); in between, the frame does not decide.
        goings_m: (shortest, longest) stair going (tread depth) searched, metres: building
            codes allow 0.22-0.36 m; escalator steps are at least 0.38 m deep (EN 115), so a
            real escalator's steps do not read as stairs.
        steps_range_m: Steps are judged on points this close only (depth noise grows with
            range and smooths the treads away).
        stairs_min_image_ratio: An incline whose grey level, sampled up its fitted plane in the
            RGB, repeats at a stair's going at least this many times more strongly than at
            other periods is stairs, whatever the depth says
            (:func:`~signscene.perception.step_edges.image_step_ratio`; on simulated dev
            scenes, flights seen from 5 m read 8-20, escalator bands 1.4-2.8) ...
        escalator_max_image_ratio: ... and one whose depth looks stepped but whose image
            repeats less than this is left to nearer frames.
        min_score: Detections scoring below this are dropped.
    """

    name = BACKEND

    def __init__(
        self,
        *,
        cell_m: float = 0.1,
        radius_m: float = 10.0,
        max_depth_m: float = 10.0,
        work_width: int = 256,
        slope_window_m: float = 0.5,
        min_incline_deg: float = 20.0,
        max_incline_deg: float = 45.0,
        min_rise_m: float = 0.5,
        min_run_m: float = 1.0,
        stairs_min_amplitude_m: float = 0.022,
        escalator_max_amplitude_m: float = 0.016,
        goings_m: tuple[float, float] = (0.22, 0.36),
        steps_range_m: float = 8.0,
        stairs_min_image_ratio: float = 4.0,
        escalator_max_image_ratio: float = 2.5,
        min_score: float = 0.3,
    ) -> None:
        for option, value in (("cell_m", cell_m), ("radius_m", radius_m), ("max_depth_m", max_depth_m),
                              ("slope_window_m", slope_window_m), ("min_rise_m", min_rise_m), ("min_run_m", min_run_m)):
            if not value > 0:
                raise ConfigError(f"{option} must be positive, got {value}")
        if not 0 < min_incline_deg < max_incline_deg < 90:
            raise ConfigError(f"need 0 < min_incline_deg < max_incline_deg < 90, got {min_incline_deg}, {max_incline_deg}")
        if work_width < 32:
            raise ConfigError(f"work_width must be at least 32, got {work_width}")
        if not 0 <= escalator_max_amplitude_m <= stairs_min_amplitude_m:
            raise ConfigError("need 0 <= escalator_max_amplitude_m <= stairs_min_amplitude_m, got "
                              f"{escalator_max_amplitude_m}, {stairs_min_amplitude_m}")
        if not 0 <= min_score <= 1:
            raise ConfigError(f"min_score must be in [0, 1], got {min_score}")
        if not 0 < goings_m[0] < goings_m[1]:
            raise ConfigError(f"goings_m must be (shortest, longest) going, got {goings_m}")
        self.cell_m = float(cell_m)
        self.radius_m = float(radius_m)
        self.max_depth_m = float(max_depth_m)
        self.work_width = int(work_width)
        self.slope_window_m = float(slope_window_m)
        self.min_incline_deg = float(min_incline_deg)
        self.max_incline_deg = float(max_incline_deg)
        self.min_rise_m = float(min_rise_m)
        self.min_run_m = float(min_run_m)
        self.stairs_min_amplitude_m = float(stairs_min_amplitude_m)
        self.escalator_max_amplitude_m = float(escalator_max_amplitude_m)
        self.goings_m = (float(goings_m[0]), float(goings_m[1]))
        self._goings = np.arange(goings_m[0], goings_m[1] + 1e-9, 0.01)
        self.steps_range_m = float(steps_range_m)
        self.stairs_min_image_ratio = float(stairs_min_image_ratio)
        self.escalator_max_image_ratio = float(escalator_max_image_ratio)
        self.min_score = float(min_score)
        self.walkways = WalkwayFinder()
        self.lift_doors = LiftDoorFinder()
        self.descents = DescentFinder()

    # --- entry point ----------------------------------------------------------------------

    def detect_structures(self, frame: Frame) -> list[Detection]:
        """Structures seen in ``frame``; each with a mask at the RGB resolution.

        Raises:
            DataError: the frame has no depth.
        """
        depth = require_depth(frame, self.name)
        # One cloud out to the lift doors' range; slopes and steps use the part within max_depth_m.
        wide = depth_cloud(frame, depth, work_width=self.work_width,
                           max_depth_m=max(self.max_depth_m, self.lift_doors.max_range_m + 0.5))
        optical_axis = np.asarray(frame.world_from_camera, dtype=np.float64)[:3, 2].astype(np.float32)
        depth_m = (wide.points - wide.camera.astype(np.float32)) @ optical_axis
        cloud = dataclasses.replace(wide, valid=wide.valid & (depth_m <= self.max_depth_m))
        tilt = np.degrees(np.arccos(np.clip(cloud.up, -1.0, 1.0)))
        floor = estimate_floor(cloud.points[cloud.valid], tilt[cloud.valid], cloud.camera)
        floor_seen = floor is not None
        if floor is None:
            # Standing at the foot of a flight, its treads can fill the view: heights are then
            # measured from the lowest level seen, and up or down only from the incline's slope.
            floor = estimate_floor(cloud.points[cloud.valid], tilt[cloud.valid], cloud.camera, min_extent_m=0.0)
        if floor is None:
            log.debug("frame %d: no floor seen near the camera, no structures", frame.index)
            return []
        grid = HeightMap.build(cloud, tilt, floor.height_m, cell_m=self.cell_m, radius_m=self.radius_m)
        out: list[Detection] = []
        width, height = frame.intrinsics.width, frame.intrinsics.height
        taken = np.zeros(grid.height.shape, bool)  # cells of down inclines, seen from near their head
        for incline in self.inclines(cloud, tilt, grid, floor_seen=floor_seen, frame=frame):
            mask = grid.incline_mask(cloud, incline.cells, incline.plane)
            taken[incline.cells[:, 1], incline.cells[:, 0]] |= incline.level_change < 0
            det = self._detection(incline.label, mask, self._incline_score(incline), width, height, incline.level_change)
            if det is not None:
                out.append(det)
        taken = cv2.dilate(taken.astype(np.uint8), np.ones((11, 11), np.uint8)) > 0
        for descent in self.descents.find(frame, depth, cloud, grid, taken=taken):
            det = self._detection(descent.label, self.descents.mask(cloud, grid, descent), descent.score, width, height, -1)
            if det is not None:
                out.append(det)
        for walkway in self.walkways.find(cloud, grid):
            mask = self.walkways.mask(cloud, grid, walkway)
            score = 0.3 + 0.7 * min(walkway.length_m / 4.0, 1.0) * walkway.rail_cover
            det = self._detection("travelator", mask, score, width, height)
            if det is not None:
                out.append(det)
        # Lift doors are told by their edges, which stay sharp farther than slopes and steps do.
        for door in self.lift_doors.find(frame, wide, floor.height_m):
            det = self._detection("lift", self.lift_doors.mask(frame, door), door.score, width, height)
            if det is not None:
                out.append(det)
        return out

    def _detection(self, label: str, mask: np.ndarray, score: float, width: int, height: int,
                   level_change: int = 0) -> Detection | None:
        if score < self.min_score or not mask.any():
            return None
        full = resize_mask(mask, width, height)
        box = box_from_mask(full)
        if box is None:
            return None
        return Detection(label=label, box_xyxy=box, score=round(float(score), 4), backend=BACKEND, mask=full,
                         level_change=level_change)

    def _incline_score(self, incline: Incline) -> float:
        # Evidence grows with the rise seen (one storey is about 4 m) and the run.
        return float(np.clip(0.3 + 0.7 * min(incline.rise_m / 2.0, 1.0) * min(incline.run_m / 3.0, 1.0), 0.0, 1.0))

    # --- escalators and stairs ------------------------------------------------------------

    def inclines(self, cloud: DepthCloud, tilt: np.ndarray, grid: HeightMap, *, floor_seen: bool = True,
                 frame: Frame | None = None) -> list[Incline]:
        """The inclined traversable surfaces of one frame's height map.

        ``floor_seen``: the height map's floor is the camera's own (else only the lowest level
        seen, and up or down is read from which way the incline rises).
        """
        k = max(3, int(round(self.slope_window_m / self.cell_m)) | 1)
        gx, gy = grid.local_gradient(k)
        slope = np.hypot(gx, gy)
        lo, hi = np.tan(np.radians(self.min_incline_deg)), np.tan(np.radians(self.max_incline_deg))
        inclined = (slope >= lo) & (slope <= hi) & np.isfinite(grid.height)
        # A walkway at least 0.5 m wide.
        min_cells = (self.min_run_m / self.cell_m) * (0.5 / self.cell_m)
        out = []
        for rows, cols in _uphill_parts(inclined, gx, gy, min_cells):
            h = grid.height[rows, cols]
            x, y = (cols + 0.5) * self.cell_m, (rows + 0.5) * self.cell_m
            a = np.stack([np.ones_like(x), x, y], axis=1)
            (c0, bx, by), *_ = np.linalg.lstsq(a, h, rcond=None)
            grad = float(np.hypot(bx, by))
            if grad < 1e-6:
                continue
            uphill = np.array([bx, by]) / grad
            s = x * uphill[0] + y * uphill[1]
            s_lo, s_hi = np.percentile(s, [2, 98])
            run = float(s_hi - s_lo)
            rise = run * grad
            if run < self.min_run_m or rise < self.min_rise_m:
                continue
            slope_deg = float(np.degrees(np.arctan(grad)))
            if not self.min_incline_deg <= slope_deg <= self.max_incline_deg:
                continue
            amplitude = self._step_amplitude(cloud, grid, rows, cols, (float(c0), float(bx), float(by)), uphill)
            label = None
            if amplitude is not None and amplitude >= self.stairs_min_amplitude_m:
                label = "stairs"
            elif amplitude is not None and amplitude <= self.escalator_max_amplitude_m:
                label = "escalator"
            ratio = None if frame is None else self._image_steps(frame, grid, x, y, uphill, run, (float(c0), float(bx), float(by)))
            if ratio is not None and ratio >= self.stairs_min_image_ratio:
                label = "stairs"  # the RGB repeats with a stair's going where the depth is too smooth to tell
            elif label == "stairs" and ratio is not None and ratio < self.escalator_max_image_ratio:
                label = None  # stepped depth, but nothing repeats in the image: nearer frames decide
            if label is None:
                # Neither clearly stepped nor clearly smooth (or too far to see steps): a guess
                # would start a track of the wrong class; nearer frames decide.
                continue
            level = self._level_change(h if floor_seen else None, grid, uphill, rows, cols)
            out.append(Incline(label=label, level_change=level, slope_deg=slope_deg, rise_m=rise, run_m=run,
                               step_amplitude_m=float("nan") if amplitude is None else amplitude, uphill_xy=uphill, cells=np.stack([cols, rows], axis=1),
                               plane=(float(c0), float(bx), float(by))))
        return out

    def _step_amplitude(self, cloud: DepthCloud, grid: HeightMap, rows: np.ndarray, cols: np.ndarray,
                        plane: tuple[float, float, float], uphill: np.ndarray, *, band_m: float = 0.15,
                        min_points: int = 60) -> float | None:
        # The incline's own surface (treads and risers; not its balustrades) as measured: the
        # smoothing that steadies normals rounds steps off.
        n = grid.height.shape[0]
        member = np.zeros(n * n, bool)
        member[rows * n + cols] = True
        pick = (grid.pixel_cell >= 0) & member[np.maximum(grid.pixel_cell, 0)] & (cloud.range_m <= self.steps_range_m)
        raw = cloud.raw_points[pick]
        local = raw[:, :2] - grid.origin.astype(np.float32)
        height = raw[:, 2] - grid.floor_m
        c0, bx, by = plane
        surface = c0 + bx * local[:, 0] + by * local[:, 1]
        # The flight's inner part: its foot and head meet flat floors and landings.
        h_lo, h_hi = np.percentile(grid.height[rows, cols], [5, 95])
        inner = (surface > h_lo + 0.15 * (h_hi - h_lo)) & (surface < h_hi - 0.15 * (h_hi - h_lo))
        near = inner & (np.abs(height - surface) <= band_m)
        if int(near.sum()) < min_points:
            return None
        amplitude, _ = step_amplitude(local[near].astype(np.float64), height[near].astype(np.float64), uphill,
                                      goings_m=self._goings)
        return amplitude

    def _image_steps(self, frame: Frame, grid: HeightMap, x: np.ndarray, y: np.ndarray, uphill: np.ndarray, run: float,
                     plane: tuple[float, float, float]) -> float | None:
        # The inner 80 % of the flight along its pitch, the middle 60 % across it.
        across = np.array([-uphill[1], uphill[0]])
        s, t = x * uphill[0] + y * uphill[1], x * across[0] + y * across[1]
        s_lo, s_hi = np.percentile(s, [2, 98])
        t_lo, t_hi = np.percentile(t, [5, 95])
        origin, floor = grid.origin, grid.floor_m
        c0, bx, by = plane
        centre = origin + uphill * (s_lo + s_hi) / 2 + across * (t_lo + t_hi) / 2
        return image_step_ratio(
            frame, centre_xy=centre, uphill_xy=uphill, run_m=0.8 * run, half_width_m=0.3 * float(t_hi - t_lo),
            height_at=lambda xy: floor + c0 + bx * (xy[:, 0] - origin[0]) + by * (xy[:, 1] - origin[1]),
            goings_m=self._goings,
        )

    @staticmethod
    def _level_change(heights_m: np.ndarray | None, grid: HeightMap, uphill: np.ndarray, rows: np.ndarray,
                      cols: np.ndarray) -> int:
        # From the camera's floor: an incline whose foot is on it and which climbs leads up, one
        # whose head is on it and which falls (into an opening) leads down; one seen wholly
        # above or below it leads that way. Otherwise it leads up when it rises away from the viewer.
        if heights_m is not None:
            lo, hi = np.percentile(heights_m, [5, 95])
            if abs(lo) <= _ON_FLOOR_M < hi:
                return 1
            if abs(hi) <= _ON_FLOOR_M < -lo:
                return -1
            if lo > _ON_FLOOR_M or hi < -_ON_FLOOR_M:
                return 1 if lo > 0 else -1
        centre = (np.array([cols.mean(), rows.mean()]) + 0.5) * grid.cell_m
        away = centre - grid.camera_cell
        return 1 if float(away @ uphill) >= 0 else -1


def _uphill_parts(inclined: np.ndarray, gx: np.ndarray, gy: np.ndarray, min_cells: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """(rows, cols) of each connected part of ``inclined`` cells that rises one way.

    An up and a down escalator side by side touch in the height map; their cells' gradients
    point opposite ways, so each touching group is split along its dominant uphill axis.
    """
    count, labels, stats, _ = cv2.connectedComponentsWithStats(inclined.astype(np.uint8), connectivity=8)
    out = []
    for c in range(1, count):
        if stats[c, cv2.CC_STAT_AREA] < min_cells:
            continue
        part = labels == c
        ux, uy = gx[part], gy[part]
        # The dominant axis from doubled angles (opposite gradients add up, not cancel).
        angle = 0.5 * np.arctan2(np.sum(2 * ux * uy), np.sum(ux * ux - uy * uy))
        along = np.cos(angle) * gx + np.sin(angle) * gy
        for side in (along > 0, along <= 0):
            sub = (part & side).astype(np.uint8)
            n, lab, st, _ = cv2.connectedComponentsWithStats(sub, connectivity=8)
            for j in range(1, n):
                if st[j, cv2.CC_STAT_AREA] >= min_cells:
                    rows, cols = np.nonzero(lab == j)
                    out.append((rows, cols))
    return out
