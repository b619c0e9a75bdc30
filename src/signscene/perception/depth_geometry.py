"""A frame's depth as gravity-aligned geometry: world points with normals, the floor, a height map.

:func:`depth_cloud` back-projects a frame's depth to the z-up world at a bounded work
resolution, with each point's surface normal (its z component: 1 faces up) and range;
:func:`estimate_floor` finds the floor the camera stands on from the near-horizontal points
around its feet; :class:`HeightMap` grids the upward-facing surfaces around the camera (heights
above that floor, cells of ``cell_m``) and fits local slopes over it. Used by
:class:`~signscene.perception.structures_geometric.GeometricStructureDetector`; nothing here
reads annotations or simulator state.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from signscene.types import Frame

__all__ = ["DepthCloud", "FloorEstimate", "HeightMap", "depth_cloud", "estimate_floor", "step_amplitude"]


@dataclass(frozen=True, slots=True, kw_only=True)
class FloorEstimate:
    """The floor the camera stands on.

    Attributes:
        height_m: world z of the floor, metres.
        support: number of near-horizontal depth points within the search radius that voted for it.
    """

    height_m: float
    support: int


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
    min_extent_m: float = 0.6,
) -> FloorEstimate | None:
    """The camera's floor: the most common height of near-horizontal points around its feet
    that spans a floor's extent (a stair tread, 0.22-0.35 m deep, or a bench seat does not).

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
        min_extent_m: a level's points must span at least this across their narrower
            horizontal direction (5th to 95th percentile) to be a floor; the best-supported
            level that does wins. Standing at the foot of stairs, their treads can outnumber
            the floor seen; each is a strip one going deep.

    Returns:
        The floor, or None when too little near-horizontal ground is seen near the camera.

    >>> xy = np.stack(np.meshgrid(np.linspace(1, 3, 21), np.linspace(-1, 1, 21)), -1).reshape(-1, 2)
    >>> pts = np.vstack([np.c_[xy, np.zeros(441)], np.c_[xy[:10], np.full(10, 0.5)]])
    >>> estimate_floor(pts, np.zeros(451), np.array([0.0, 0.0, 1.4])).height_m
    0.0
    """
    d_xy = np.hypot(points_world[:, 0] - camera_xyz[0], points_world[:, 1] - camera_xyz[1])
    below = camera_xyz[2] - points_world[:, 2]
    vote = (d_xy <= radius_m) & (tilt_deg <= max_tilt_deg) & (below >= min_depth_below_m) & (below <= max_depth_below_m)
    z = points_world[vote, 2]
    xy = points_world[vote, :2]
    if len(z) < min_support:
        return None
    lo = camera_xyz[2] - max_depth_below_m
    counts = np.bincount(((z - lo) / bin_m).astype(np.int64))
    # The eight best-supported levels, in order.
    for best in np.argsort(counts, kind="stable")[::-1][:8]:
        # Refine within the bin and its neighbours: the median of those heights.
        near = np.abs(z - (lo + (best + 0.5) * bin_m)) <= 1.5 * bin_m
        if near.sum() < min_support:
            return None
        patch = _largest_patch(xy[near])
        if len(patch) >= min_support and _minor_extent(patch) >= min_extent_m:
            return FloorEstimate(height_m=round(float(np.median(z[near])), 6), support=int(near.sum()))
    return None


def _largest_patch(xy: np.ndarray, cell_m: float = 0.25) -> np.ndarray:
    """The (M, 2) points of the largest 8-connected patch of ``cell_m`` cells that (N, 2) points fill."""
    cells = np.floor((xy - xy.min(axis=0)) / cell_m).astype(np.int64)
    shape = cells.max(axis=0) + 1
    if shape[0] * shape[1] > 4_000_000:
        return xy
    grid = np.zeros((int(shape[1]), int(shape[0])), np.uint8)
    grid[cells[:, 1], cells[:, 0]] = 1
    count, labels, stats, _ = cv2.connectedComponentsWithStats(grid, connectivity=8)
    if count <= 2:
        return xy
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return xy[labels[cells[:, 1], cells[:, 0]] == biggest]


def _minor_extent(xy: np.ndarray) -> float:
    """5th-95th percentile span of (N, 2) points along their narrower principal direction."""
    centred = xy - xy.mean(axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)
    s = centred @ vectors[:, 0]
    lo, hi = np.percentile(s, [5, 95])
    return float(hi - lo)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class DepthCloud:
    """A frame's depth as world points, at the work resolution (h, w)."""

    points: np.ndarray  # (h, w, 3) world, metres, from the smoothed depth
    raw_points: np.ndarray  # (h, w, 3) world, metres, from the depth as measured (step edges kept)
    valid: np.ndarray  # (h, w) bool
    up: np.ndarray  # (h, w) world normal z, oriented toward the camera (1 = faces up)
    range_m: np.ndarray  # (h, w) distance from the camera
    camera: np.ndarray  # (3,)


def depth_cloud(frame: Frame, depth: np.ndarray, *, work_width: int, max_depth_m: float) -> DepthCloud:
    """``frame``'s ``depth`` (metres) as world points with normals, resized (nearest) to at most ``work_width`` wide.

    Pixels without depth, beyond ``max_depth_m``, at silhouettes or at the border are not ``valid``.
    """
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
    raw = np.empty((h, w, 3), np.float32)
    for i in range(3):
        world[..., i] = r[i, 0] * cx + r[i, 1] * cy + r[i, 2] * cz + np.float32(camera[i])
        raw[..., i] = (r[i, 0] * u + r[i, 1] * v + r[i, 2]) * z + np.float32(camera[i])
    range_m = np.sqrt(cx * cx + cy * cy + cz * cz)
    return DepthCloud(points=world, raw_points=raw, valid=valid, up=up, range_m=range_m, camera=camera)


def step_amplitude(xy_m: np.ndarray, height_m: np.ndarray, uphill_xy: np.ndarray, *, goings_m: np.ndarray,
                   turn_deg: float = 10.0, max_points: int = 600) -> tuple[float, float]:
    """How strongly heights along an incline repeat with a stair's period.

    A flight of stairs is a staircase in (along, height): around its pitch line the
    height residual is a sawtooth whose period is the going (tread depth) and whose
    peak-to-peak size is the riser; a smooth incline leaves only noise (pass only the
    flight's inner part: the corner where it meets a floor is a shape of its own). The residual's
    Fourier amplitude at each candidate going is measured (a sawtooth of riser ``a`` has a
    fundamental of ``a / pi``). The steps' edges run across the flight, so the uphill
    direction must be right to a few degrees (5 degrees over a 2 m wide flight shifts the
    edges by half a going); it is searched within ``turn_deg`` of ``uphill_xy``.

    Args:
        xy_m: (N, 2) horizontal position of each point, metres (any origin).
        height_m: (N,) height of each point, metres.
        uphill_xy: (2,) unit uphill direction (its sign does not matter).
        goings_m: (P,) candidate goings, metres.
        turn_deg: uphill directions within this of ``uphill_xy`` are tried, in 2.5 degree steps.
        max_points: at most this many points are used (evenly strided).

    Returns:
        (amplitude, going): the largest fundamental amplitude (metres) and its going.

    >>> g = np.stack(np.meshgrid(np.linspace(0, 3, 300), np.linspace(-1, 1, 20)), -1).reshape(-1, 2)
    >>> up = np.array([np.cos(0.1), np.sin(0.1)])  # 6 degrees off the flight's true uphill (+x)
    >>> amp, going = step_amplitude(g, 0.17 * np.floor(g[:, 0] / 0.3), up, goings_m=np.arange(0.22, 0.37, 0.01))
    >>> round(going, 2), 0.04 < amp < 0.07
    (0.3, True)
    >>> step_amplitude(g, 0.58 * g[:, 0], up, goings_m=np.arange(0.22, 0.37, 0.01))[0] < 0.005
    True
    """
    step = max(1, len(height_m) // max_points)
    xy, height = xy_m[::step] - xy_m[::step].mean(axis=0), height_m[::step]
    base = float(np.arctan2(uphill_xy[1], uphill_xy[0]))
    turns = base + np.radians(np.arange(-turn_deg, turn_deg + 1e-9, 2.5))
    along = np.stack([np.cos(turns), np.sin(turns)], axis=1) @ xy.T  # (T, N)
    # A quadratic trend takes out the bend where a flight meets a floor or landing.
    basis = np.stack([np.ones_like(along), along, along * along], axis=2)  # (T, N, 3)
    coef = np.linalg.solve(np.einsum("tni,tnj->tij", basis, basis) + 1e-9 * np.eye(3),
                           np.einsum("tni,n->ti", basis, height)[..., None])[..., 0]
    residual = height[None, :] - np.einsum("tni,ti->tn", basis, coef)
    phase = np.exp((2j * np.pi / goings_m)[None, :, None] * along[:, None, :])  # (T, P, N)
    amplitude = 2.0 * np.abs(np.einsum("tpn,tn->tp", phase, residual)) / len(height)
    t, p = np.unravel_index(int(np.argmax(amplitude)), amplitude.shape)
    return float(amplitude[t, p]), float(goings_m[p])


_UP_FACING = float(np.cos(np.radians(50.0)))
"""Points whose normal is within 50 degrees of vertical face up (floors, treads, inclines)."""


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class HeightMap:
    """Gravity-aligned grid of the upward-facing surfaces around the camera.

    Cell (row r, column c) covers metric coordinates X in [c, c + 1) * cell_m and Y in
    [r, r + 1) * cell_m, where (X, Y) = world (x, y) - ``origin``.
    """

    cell_m: float
    floor_m: float  # world z of the floor heights are measured from
    origin: np.ndarray  # (2,) world xy of the grid corner
    height: np.ndarray  # (n, n) mean height above the floor of upward-facing points; nan if none
    count: np.ndarray  # (n, n) upward-facing points per cell
    pixel_cell: np.ndarray  # (h, w) flat cell index of every valid pixel, -1 outside
    pixel_height: np.ndarray  # (h, w) height above the floor of every pixel
    camera_cell: np.ndarray  # (2,) metric (X, Y) of the camera

    @classmethod
    def build(cls, cloud: DepthCloud, tilt: np.ndarray, floor_m: float, *, cell_m: float, radius_m: float) -> HeightMap:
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
        return cls(cell_m=cell_m, floor_m=float(floor_m), origin=origin, height=height.reshape(n, n), count=count.reshape(n, n),
                   pixel_cell=pixel_cell, pixel_height=pixel_height, camera_cell=cloud.camera[:2] - origin)

    def local_slope(self, k: int, *, min_fill: float = 0.4) -> np.ndarray:
        """Per cell: slope (rise per metre) of a plane fitted over k x k cells of ``height``.

        Cells with under ``min_fill`` of their window occupied get slope 0.
        """
        gx, gy = self.local_gradient(k, min_fill=min_fill)
        return np.hypot(gx, gy)

    def local_gradient(self, k: int, *, min_fill: float = 0.4) -> tuple[np.ndarray, np.ndarray]:
        """Per cell: the gradient (d height / dX, d height / dY) of a plane fitted over k x k cells.

        Cells with under ``min_fill`` of their window occupied get (0, 0).
        """
        gx, gy = np.zeros_like(self.height), np.zeros_like(self.height)
        occupied = np.isfinite(self.height)
        if not occupied.any():
            return gx, gy
        # Only the occupied part of the grid (and a window around it) can have slopes.
        rows, cols = np.nonzero(occupied)
        r0, r1 = max(0, rows.min() - k), min(occupied.shape[0], rows.max() + k + 1)
        c0, c1 = max(0, cols.min() - k), min(occupied.shape[1], cols.max() + k + 1)
        gx[r0:r1, c0:c1], gy[r0:r1, c0:c1] = _plane_gradient(self.height[r0:r1, c0:c1], k, min_fill, self.cell_m)
        return gx, gy

    def incline_mask(self, cloud: DepthCloud, cells: np.ndarray, plane: tuple[float, float, float], *,
                     grow_m: float = 0.3, below_m: float = 0.3, above_m: float = 1.2) -> np.ndarray:
        """(h, w) bool at the work resolution: pixels on an incline or its balustrades.

        Pixels whose cell lies within ``grow_m`` of the incline's ``cells`` ((N, 2) int, column
        and row) and whose height is between ``below_m`` under and ``above_m`` over its fitted
        surface ``plane`` (``(c0, bx, by)``: ``height = c0 + bx * X + by * Y`` above the floor;
        handrails are about 0.9-1.1 m above the pitch line); the camera's floor around it
        (within 5 cm of the floor, facing up) is not part of it.
        """
        n = self.height.shape[0]
        grid = np.zeros((n, n), np.uint8)
        grid[cells[:, 1], cells[:, 0]] = 1
        r = max(1, int(round(grow_m / self.cell_m)))
        grid = cv2.dilate(grid, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)))
        inside = (self.pixel_cell >= 0) & grid.ravel().astype(bool)[np.maximum(self.pixel_cell, 0)]
        local = cloud.points[..., :2] - self.origin.astype(np.float32)
        c0, bx, by = plane
        surface = c0 + bx * local[..., 0] + by * local[..., 1]
        above = self.pixel_height - surface
        floor = (np.abs(self.pixel_height) <= 0.05) & (cloud.up >= _UP_FACING)
        return inside & (above >= -below_m) & (above <= above_m) & ~floor


def _box_sum(a: np.ndarray, k: int) -> np.ndarray:
    return cv2.boxFilter(a, cv2.CV_64F, (k, k), normalize=False, borderType=cv2.BORDER_CONSTANT)


def _plane_gradient(height: np.ndarray, k: int, min_fill: float, cell_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(gx, gy) per cell of planes fitted over k x k windows of ``height`` (nan = empty); see ``local_gradient``."""
    occupied = np.isfinite(height)
    w = occupied.astype(np.float64)
    h = np.where(occupied, height, 0.0)
    ys, xs = np.mgrid[0 : height.shape[0], 0 : height.shape[1]].astype(np.float64)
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
    gx = np.where(ok, (cyy * cxh - cxy * cyh) / safe, 0.0) / cell_m
    gy = np.where(ok, (cxx * cyh - cxy * cxh) / safe, 0.0) / cell_m
    return gx, gy
