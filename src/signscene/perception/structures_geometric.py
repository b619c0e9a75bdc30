"""Escalators and stairs from depth geometry and gravity, no learned weights.

:class:`GeometricStructureDetector` back-projects a frame's depth to the z-up world, finds the
floor the camera stands on, and reads structures off a gravity-aligned height map of the
upward-facing surfaces (cells of ``cell_m``):

* **escalators and stairs** are traversable inclines: connected cells whose local slope
  (a plane fitted over ``slope_window_m``) lies between ``min_incline_deg`` and
  ``max_incline_deg`` (building codes put stairs at 30-42 degrees, escalators at 30-35),
  rising at least ``min_rise_m`` over at least ``min_run_m``. A stair's profile is a
  staircase: its treads are flat, so many of its upward-facing points have a near-vertical
  normal although the incline is steep, while an escalator's band (at depth resolution) is
  one smooth slope; ``stairs_flat_fraction`` of flat points near the camera decides.
  **Up or down** is read from the floor the camera is on: an incline above it (rising away
  from the viewer) leads up, one below it (into a floor opening) leads down.

Travelators (flat walkways) and lifts (doors in a wall) have no geometric signature this
detector reads yet: it never returns them.

Every detection has a mask (the pixels of the structure's points, at the RGB resolution),
its box, a score in [0, 1] and ``level_change`` (+1 up, -1 down).
Nothing here reads annotations or simulator state; the thresholds are physical (metres,
degrees) and documented on the constructor.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np

from signscene.errors import ConfigError
from signscene.perception.base import box_from_mask, require_depth, resize_mask
from signscene.types import Detection, Frame

__all__ = ["GeometricStructureDetector", "FloorEstimate", "Incline", "estimate_floor"]

log = logging.getLogger(__name__)

BACKEND = "geometric"


@dataclass(frozen=True, slots=True, kw_only=True)
class FloorEstimate:
    """The floor the camera stands on.

    Attributes:
        height_m: world z of the floor, metres.
        support: number of near-horizontal depth points within the search radius that voted for it.
    """

    height_m: float
    support: int


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Incline:
    """One inclined traversable surface found in a frame (before it becomes a Detection).

    Attributes:
        label: ``"escalator"`` or ``"stairs"``.
        level_change: +1 above the camera's floor (leads up), -1 below it (leads down).
        slope_deg: mean inclination of its cells.
        rise_m: height difference it spans.
        run_m: horizontal length along its uphill direction.
        flat_fraction: fraction of its near upward-facing points whose normal is within
            ``flat_deg`` of vertical (treads).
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
    flat_fraction: float
    uphill_xy: np.ndarray
    cells: np.ndarray
    plane: tuple[float, float, float]


def estimate_floor(
    points_world: np.ndarray,
    tilt_deg: np.ndarray,
    camera_xyz: np.ndarray,
    *,
    radius_m: float = 6.0,
    max_tilt_deg: float = 10.0,
    min_depth_below_m: float = 0.5,
    max_depth_below_m: float = 2.5,
    bin_m: float = 0.02,
    min_support: int = 30,
) -> FloorEstimate | None:
    """The camera's floor: the most common height of near-horizontal points around its feet.

    Args:
        points_world: (N, 3) world points (z up), metres.
        tilt_deg: (N,) angle of each point's surface normal from vertical, degrees.
        camera_xyz: (3,) camera centre, world frame.
        radius_m: only points within this horizontal distance of the camera vote.
        max_tilt_deg: only points whose normal is within this angle of vertical vote.
        min_depth_below_m, max_depth_below_m: the floor lies this far below the camera
            (hand-held or robot-mounted cameras are 0.5-2.5 m above the floor).
        bin_m: histogram bin of the vote.
        min_support: fewer votes and there is no floor estimate.

    Returns:
        The floor, or None when too little near-horizontal ground is seen near the camera.

    >>> pts = np.array([[1.0, 0.0, 0.0]] * 40 + [[1.0, 0.0, 0.5]] * 10)
    >>> estimate_floor(pts, np.zeros(50), np.array([0.0, 0.0, 1.4])).height_m
    0.0
    """
    d_xy = np.hypot(points_world[:, 0] - camera_xyz[0], points_world[:, 1] - camera_xyz[1])
    below = camera_xyz[2] - points_world[:, 2]
    vote = (d_xy <= radius_m) & (tilt_deg <= max_tilt_deg) & (below >= min_depth_below_m) & (below <= max_depth_below_m)
    z = points_world[vote, 2]
    if len(z) < min_support:
        return None
    lo = camera_xyz[2] - max_depth_below_m
    counts = np.bincount(((z - lo) / bin_m).astype(np.int64))
    best = int(np.argmax(counts))
    # Refine within the winning bin and its neighbours: the median of those heights.
    near = np.abs(z - (lo + (best + 0.5) * bin_m)) <= 1.5 * bin_m
    return FloorEstimate(height_m=round(float(np.median(z[near])), 6), support=int(near.sum()))


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class _Cloud:
    """A frame's depth as world points, at the work resolution (h, w)."""

    points: np.ndarray  # (h, w, 3) world, metres
    valid: np.ndarray  # (h, w) bool
    up: np.ndarray  # (h, w) world normal z, oriented toward the camera (1 = faces up)
    range_m: np.ndarray  # (h, w) distance from the camera
    camera: np.ndarray  # (3,)


def _cloud(frame: Frame, depth: np.ndarray, *, work_width: int, max_depth_m: float) -> _Cloud:
    k = frame.depth_intrinsics
    h, w = depth.shape
    if w > work_width:
        w2, h2 = work_width, max(1, round(h * work_width / w))
        depth = cv2.resize(depth, (w2, h2), interpolation=cv2.INTER_NEAREST)
        k = k.scaled(w2, h2)
        h, w = h2, w2
    z = np.where(np.isfinite(depth) & (depth > 0) & (depth <= max_depth_m), depth, 0.0).astype(np.float32)
    valid = z > 0
    # Median then box smoothing (validity-weighted) keeps normals steady under sensor noise.
    zs = cv2.medianBlur(z, 5)
    valid &= zs > 0
    weight = cv2.boxFilter(valid.astype(np.float32), -1, (5, 5), normalize=False)
    zs = cv2.boxFilter(np.where(valid, zs, 0.0).astype(np.float32), -1, (5, 5), normalize=False) / np.maximum(weight, 1.0)
    # Depth discontinuities (silhouettes) have no surface normal.
    z_max = cv2.dilate(z, np.ones((3, 3), np.uint8))
    z_min = cv2.erode(np.where(valid, z, np.inf).astype(np.float32), np.ones((3, 3), np.uint8))
    valid &= (z_max - z_min) < 0.05 + 0.05 * z
    u = ((np.arange(w, dtype=np.float32) - k.cx) / k.fx)[None, :]
    v = ((np.arange(h, dtype=np.float32) - k.cy) / k.fy)[:, None]
    cx, cy, cz = u * zs, v * zs, zs
    pose = np.asarray(frame.world_from_camera, dtype=np.float64)
    rotation = pose[:3, :3].astype(np.float32)
    camera = pose[:3, 3]
    step = 2

    def diff(a: np.ndarray, axis: int) -> np.ndarray:
        out = np.zeros_like(a)
        if axis == 1:
            out[:, step:-step] = a[:, 2 * step :] - a[:, : -2 * step]
        else:
            out[step:-step] = a[2 * step :] - a[: -2 * step]
        return out

    ux, uy, uz = diff(cx, 1), diff(cy, 1), diff(cz, 1)
    vx, vy, vz = diff(cx, 0), diff(cy, 0), diff(cz, 0)
    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    length = np.sqrt(nx * nx + ny * ny + nz * nz)
    valid[:, :step] = valid[:, -step:] = False
    valid[:step] = valid[-step:] = False
    valid &= length > 1e-12
    # Oriented toward the camera (at the origin of its own frame): flip where n . p > 0.
    sign = np.where(nx * cx + ny * cy + nz * cz > 0, -1.0, 1.0).astype(np.float32)
    r = rotation
    up = sign * (r[2, 0] * nx + r[2, 1] * ny + r[2, 2] * nz) / np.maximum(length, 1e-12)
    world = np.empty((h, w, 3), np.float32)
    for i in range(3):
        world[..., i] = r[i, 0] * cx + r[i, 1] * cy + r[i, 2] * cz + np.float32(camera[i])
    range_m = np.sqrt(cx * cx + cy * cy + cz * cz)
    return _Cloud(points=world, valid=valid, up=up, range_m=range_m, camera=camera)


_UP_FACING = float(np.cos(np.radians(50.0)))
"""Points whose normal is within 50 degrees of vertical face up (floors, treads, inclines)."""


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class _HeightMap:
    """Gravity-aligned grid of the upward-facing surfaces around the camera.

    Cell (row r, column c) covers metric coordinates X in [c, c + 1) * cell_m and Y in
    [r, r + 1) * cell_m, where (X, Y) = world (x, y) - ``origin``.
    """

    cell_m: float
    origin: np.ndarray  # (2,) world xy of the grid corner
    height: np.ndarray  # (n, n) mean height above the floor of upward-facing points; nan if none
    count: np.ndarray  # (n, n) upward-facing points per cell
    pixel_cell: np.ndarray  # (h, w) flat cell index of every valid pixel, -1 outside
    pixel_height: np.ndarray  # (h, w) height above the floor of every pixel
    camera_cell: np.ndarray  # (2,) metric (X, Y) of the camera

    @classmethod
    def build(cls, cloud: _Cloud, tilt: np.ndarray, floor_m: float, *, cell_m: float, radius_m: float) -> _HeightMap:
        n = int(np.ceil(2 * radius_m / cell_m))
        origin = cloud.camera[:2] - radius_m
        local = cloud.points[..., :2] - origin.astype(np.float32)
        col = np.floor(local[..., 0] / cell_m).astype(np.int64)
        row = np.floor(local[..., 1] / cell_m).astype(np.int64)
        inside = cloud.valid & (col >= 0) & (col < n) & (row >= 0) & (row < n)
        pixel_cell = np.where(inside, row * n + col, -1)
        pixel_height = cloud.points[..., 2] - np.float32(floor_m)
        up = inside & (cloud.up >= _UP_FACING) & (pixel_height <= cloud.camera[2] - floor_m + 3.0)
        idx = pixel_cell[up]
        count = np.bincount(idx, minlength=n * n).astype(np.float64)
        total = np.bincount(idx, weights=pixel_height[up].astype(np.float64), minlength=n * n)
        with np.errstate(invalid="ignore", divide="ignore"):
            height = np.where(count > 0, total / count, np.nan)
        return cls(cell_m=cell_m, origin=origin, height=height.reshape(n, n), count=count.reshape(n, n),
                   pixel_cell=pixel_cell, pixel_height=pixel_height, camera_cell=cloud.camera[:2] - origin)

    def local_slope(self, k: int, *, min_fill: float = 0.4) -> np.ndarray:
        """Per cell: slope (rise per metre) of a plane fitted over k x k cells of ``height``.

        Cells with under ``min_fill`` of their window occupied get slope 0.
        """
        occupied = np.isfinite(self.height)
        w = occupied.astype(np.float64)
        h = np.where(occupied, self.height, 0.0)
        n = self.height.shape[0]
        ys, xs = np.mgrid[0:n, 0:n].astype(np.float64)
        s_w = _box_sum(w, k)
        ok = s_w >= max(3.0, min_fill * k * k)
        inv = 1.0 / np.maximum(s_w, 1.0)
        mx, my, mh = _box_sum(w * xs, k) * inv, _box_sum(w * ys, k) * inv, _box_sum(h, k) * inv
        cxx = _box_sum(w * xs * xs, k) * inv - mx * mx
        cyy = _box_sum(w * ys * ys, k) * inv - my * my
        cxy = _box_sum(w * xs * ys, k) * inv - mx * my
        cxh = _box_sum(h * xs, k) * inv - mx * mh
        cyh = _box_sum(h * ys, k) * inv - my * mh
        det = cxx * cyy - cxy * cxy
        ok &= det > 1e-6
        safe = np.where(ok, det, 1.0)
        gx = np.where(ok, (cyy * cxh - cxy * cyh) / safe, 0.0) / self.cell_m
        gy = np.where(ok, (cxx * cyh - cxy * cxh) / safe, 0.0) / self.cell_m
        return np.hypot(gx, gy)

    def flat_fraction(self, cloud: _Cloud, tilt: np.ndarray, rows: np.ndarray, cols: np.ndarray, *,
                      flat_deg: float, max_range_m: float, min_points: int = 40) -> float | None:
        """Fraction of the upward-facing points in these cells, within range, that are flat."""
        n = self.height.shape[0]
        member = np.zeros(n * n, bool)
        member[rows * n + cols] = True
        pick = (self.pixel_cell >= 0) & (cloud.up >= _UP_FACING) & (cloud.range_m <= max_range_m)
        pick &= member[np.maximum(self.pixel_cell, 0)]
        if int(pick.sum()) < min_points:
            return None
        return float((tilt[pick] <= flat_deg).mean())

    def incline_mask(self, cloud: _Cloud, incline: Incline, *, grow_m: float = 0.3, below_m: float = 0.3,
                     above_m: float = 1.2) -> np.ndarray:
        """(h, w) bool at the work resolution: pixels on the incline or its balustrades.

        Pixels whose cell lies within ``grow_m`` of the incline's cells and whose height is
        between ``below_m`` under and ``above_m`` over its fitted surface (handrails are
        about 0.9-1.1 m above the pitch line); the camera's floor around it (within 5 cm of
        the floor, facing up) is not part of it.
        """
        n = self.height.shape[0]
        grid = np.zeros((n, n), np.uint8)
        grid[incline.cells[:, 1], incline.cells[:, 0]] = 1
        r = max(1, int(round(grow_m / self.cell_m)))
        grid = cv2.dilate(grid, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)))
        inside = (self.pixel_cell >= 0) & grid.ravel().astype(bool)[np.maximum(self.pixel_cell, 0)]
        local = cloud.points[..., :2] - self.origin.astype(np.float32)
        c0, bx, by = incline.plane
        surface = c0 + bx * local[..., 0] + by * local[..., 1]
        above = self.pixel_height - surface
        floor = (np.abs(self.pixel_height) <= 0.05) & (cloud.up >= _UP_FACING)
        return inside & (above >= -below_m) & (above <= above_m) & ~floor


def _box_sum(a: np.ndarray, k: int) -> np.ndarray:
    return cv2.boxFilter(a, cv2.CV_64F, (k, k), normalize=False, borderType=cv2.BORDER_CONSTANT)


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
        flat_deg: An upward-facing point whose normal is within this of vertical is flat.
        stairs_flat_fraction: Inclines with at least this fraction of flat points (treads)
            among their points within ``steps_range_m`` are stairs, else escalators.
        steps_range_m: Steps are judged on points this close only (depth noise grows with
            range and smooths the treads away).
        min_score: Detections scoring below this are dropped.
    """

    name = BACKEND

    def __init__(
        self,
        *,
        cell_m: float = 0.1,
        radius_m: float = 8.0,
        max_depth_m: float = 8.0,
        work_width: int = 256,
        slope_window_m: float = 0.5,
        min_incline_deg: float = 20.0,
        max_incline_deg: float = 45.0,
        min_rise_m: float = 0.5,
        min_run_m: float = 1.0,
        flat_deg: float = 12.0,
        stairs_flat_fraction: float = 0.15,
        steps_range_m: float = 4.5,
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
        if not 0 <= stairs_flat_fraction <= 1 or not 0 <= min_score <= 1:
            raise ConfigError("stairs_flat_fraction and min_score must be in [0, 1]")
        self.cell_m = float(cell_m)
        self.radius_m = float(radius_m)
        self.max_depth_m = float(max_depth_m)
        self.work_width = int(work_width)
        self.slope_window_m = float(slope_window_m)
        self.min_incline_deg = float(min_incline_deg)
        self.max_incline_deg = float(max_incline_deg)
        self.min_rise_m = float(min_rise_m)
        self.min_run_m = float(min_run_m)
        self.flat_deg = float(flat_deg)
        self.stairs_flat_fraction = float(stairs_flat_fraction)
        self.steps_range_m = float(steps_range_m)
        self.min_score = float(min_score)

    # --- entry point ----------------------------------------------------------------------

    def detect_structures(self, frame: Frame) -> list[Detection]:
        """Structures seen in ``frame``; each with a mask at the RGB resolution.

        Raises:
            DataError: the frame has no depth.
        """
        depth = require_depth(frame, self.name)
        cloud = _cloud(frame, depth, work_width=self.work_width, max_depth_m=self.max_depth_m)
        tilt = np.degrees(np.arccos(np.clip(cloud.up, -1.0, 1.0)))
        floor = estimate_floor(cloud.points[cloud.valid], tilt[cloud.valid], cloud.camera)
        if floor is None:
            log.debug("frame %d: no floor seen near the camera, no structures", frame.index)
            return []
        grid = _HeightMap.build(cloud, tilt, floor.height_m, cell_m=self.cell_m, radius_m=self.radius_m)
        out: list[Detection] = []
        width, height = frame.intrinsics.width, frame.intrinsics.height
        for incline in self.inclines(cloud, tilt, grid):
            mask = grid.incline_mask(cloud, incline)
            det = self._detection(incline.label, mask, self._incline_score(incline), width, height, incline.level_change)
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

    def inclines(self, cloud: _Cloud, tilt: np.ndarray, grid: _HeightMap) -> list[Incline]:
        """The inclined traversable surfaces of one frame's height map."""
        k = max(3, int(round(self.slope_window_m / self.cell_m)) | 1)
        slope = grid.local_slope(k)
        lo, hi = np.tan(np.radians(self.min_incline_deg)), np.tan(np.radians(self.max_incline_deg))
        inclined = ((slope >= lo) & (slope <= hi) & np.isfinite(grid.height)).astype(np.uint8)
        count, labels, stats, _ = cv2.connectedComponentsWithStats(inclined, connectivity=8)
        # A walkway at least 0.5 m wide.
        min_cells = (self.min_run_m / self.cell_m) * (0.5 / self.cell_m)
        out = []
        for c in range(1, count):
            if stats[c, cv2.CC_STAT_AREA] < min_cells:
                continue
            rows, cols = np.nonzero(labels == c)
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
            # Steps are judged inside the incline: its foot and head meet flat floors and landings.
            h_lo, h_hi = np.percentile(h, [5, 95])
            inner = (h > h_lo + 0.15 * (h_hi - h_lo)) & (h < h_hi - 0.15 * (h_hi - h_lo))
            flat = grid.flat_fraction(cloud, tilt, rows[inner], cols[inner], flat_deg=self.flat_deg,
                                      max_range_m=self.steps_range_m)
            if flat is None:
                # Too far to see steps: escalator or stairs cannot be told, and a guess would
                # start a track of the wrong class; nearer frames decide.
                continue
            label = "stairs" if flat >= self.stairs_flat_fraction else "escalator"
            level = self._level_change(float(np.median(h)), grid, uphill, rows, cols)
            out.append(Incline(label=label, level_change=level, slope_deg=slope_deg, rise_m=rise, run_m=run,
                               flat_fraction=flat, uphill_xy=uphill, cells=np.stack([cols, rows], axis=1),
                               plane=(float(c0), float(bx), float(by))))
        return out

    @staticmethod
    def _level_change(median_height_m: float, grid: _HeightMap, uphill: np.ndarray, rows: np.ndarray,
                      cols: np.ndarray) -> int:
        # On the camera's floor, a surface above it leads up and one below leads down; an
        # incline straddling the floor leads up when it rises away from the viewer.
        if abs(median_height_m) >= 0.1:
            return 1 if median_height_m > 0 else -1
        centre = (np.array([cols.mean(), rows.mean()]) + 0.5) * grid.cell_m
        away = centre - grid.camera_cell
        return 1 if float(away @ uphill) >= 0 else -1
