"""Down-going escalators and stairs seen from their own (upper) floor: a floor that ends between two balustrades.

From more than about 2.3 m before its head, a descending flight hides behind the edge it
falls from (a camera 1.5 m up looks down at under 33 degrees, the flight falls at 30-35), so
its treads are not seen; what shows is:

* **a floor that ends**: rays that would have met the camera's floor within the sensor's
  reach pass through it instead, and either return nothing (the opening's bottom is out of
  range) or hit something clearly *below* the floor (the pit, the lower landing). Each such
  ray crosses the floor plane where the floor is missing: those crossings are the opening
  (*void*). The *head edge* is where the floor seen along a ray gives way to void;
* **two balustrades flanking it**: near-vertical panels topped by a handrail about 0.9-1.1 m
  above the floor at the head, one at each end of the head edge, parallel to the descent,
  which *continue beyond the edge* over the opening (their tops then fall with the flight, or
  a parapet round the opening keeps them level). No wall: nothing stands 1.4-2.2 m high on
  them.

A balcony or an atrium's railing runs *along* its floor edge, not beside it, and its opening
is wider than the edge between any two posts; an ordinary floor edge at the end of the
sensor's range gives no void (rays past the reach are not evidence); benches and planters
are too low, walls and people too tall, to be balustrades.

Whether it is stairs or an escalator cannot be told from treads that are not seen; an
escalator is at most about 1.6 m between its balustrades (EN 115 allows steps of at most
1.1 m), so a wider descent is stairs, and a narrower one is called an escalator.
Nothing here reads annotations or simulator state; the thresholds are physical (metres) and
documented on :class:`DescentFinder`.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from signscene.errors import ConfigError
from signscene.perception.depth_geometry import DepthCloud, HeightMap
from signscene.types import Frame

__all__ = ["Descent", "DescentFinder"]

_S_BIN_M = 0.1
"""Balustrades are measured along the descent in bins of this."""
_T_BIN_M = 0.05
"""... and placed across it in bins of this."""


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Descent:
    """One floor opening between balustrades found in a frame.

    Coordinates (s, t) are metres in the height map's metric frame about ``edge_xy``:
    ``s`` along ``axis_xy`` (into the opening, downhill), ``t`` along ``across_xy``.

    Attributes:
        label: ``"escalator"`` or ``"stairs"`` (by the width between its balustrades).
        edge_xy: (2,) height-map metric (X, Y) of the head edge's centre.
        axis_xy: (2,) unit direction from the head edge into the opening.
        across_xy: (2,) unit direction along the head edge.
        rails_t: (left, right) ``t`` of the two balustrades.
        start_s: where the balustrades begin before the edge (``s`` <= 0).
        reach_s: how far beyond the edge the opening is seen.
        rail_cover: smaller of the two balustrades' seen lengths over the descent's span, in [0, 1].
        score: evidence in [0, 1].
    """

    label: str
    edge_xy: np.ndarray
    axis_xy: np.ndarray
    across_xy: np.ndarray
    rails_t: tuple[float, float]
    start_s: float
    reach_s: float
    rail_cover: float
    score: float

    @property
    def width_m(self) -> float:
        """Distance between the two balustrades."""
        return self.rails_t[1] - self.rails_t[0]


class DescentFinder:
    """Floor openings between balustrades: descending escalators and stairs (see the module docstring).

    Args:
        floor_band_m: a pixel within this of the camera's floor height is on the floor.
        below_m: a ray whose hit lies at least this far below the floor passed through it
            (well above range noise at the reach).
        reach_fraction: rays that return nothing count as passing through the floor only where
            they would have met it within this fraction of the farthest range the frame returned
            (a sensor that reaches 5 m says nothing of a floor at 7 m) ...
        max_reach_m: ... and within this.
        min_edge_m: the head edge seen at least this long.
        max_edge_residual_m: ... and straight: its points within this (standard deviation) of a line.
        min_void_m: the opening seen at least this far beyond the edge.
        rail_height_m: (lowest, highest) height above the floor of balustrade points.
        rail_top_m: (lowest, highest) top of a balustrade at the head (handrails stand 0.9-1.1 m).
        wall_height_m: (lowest, highest): a balustrade's band with points at these heights is
            a wall (or a person), not a balustrade ...
        max_wall_fraction: ... when more than this fraction of its points are there.
        rail_band_m: a balustrade's points lie within this of its line (across the descent).
        rail_reach_m: a balustrade lies within this of the head edge's end (it bounds the floor edge).
        landing_m: balustrades are looked for this far before the edge (an escalator's newel
            and landing plate are 1-2 m long) ...
        span_m: ... and this far beyond it.
        min_rail_m: each balustrade seen along at least this much of the span ...
        min_beyond_m: ... of which at least this beyond the edge (over the opening).
        width_m: (narrowest, widest) distance between the balustrades (a one-person escalator
            is 0.8 m; wider openings are atria, not flights).
        escalator_max_width_m: descents at most this wide between balustrades are escalators,
            wider ones stairs (an escalator's steps are at most 1.1 m wide, EN 115).
        min_score: descents scoring below this are dropped.
    """

    def __init__(
        self,
        *,
        floor_band_m: float = 0.08,
        below_m: float = 0.3,
        reach_fraction: float = 0.8,
        max_reach_m: float = 10.0,
        min_edge_m: float = 0.5,
        max_edge_residual_m: float = 0.12,
        min_void_m: float = 1.0,
        rail_height_m: tuple[float, float] = (0.3, 1.25),
        rail_top_m: tuple[float, float] = (0.8, 1.25),
        wall_height_m: tuple[float, float] = (1.4, 2.2),
        max_wall_fraction: float = 0.05,
        rail_band_m: float = 0.1,
        rail_reach_m: float = 0.4,
        landing_m: float = 1.5,
        span_m: float = 3.0,
        min_rail_m: float = 0.8,
        min_beyond_m: float = 0.3,
        width_m: tuple[float, float] = (0.8, 3.0),
        escalator_max_width_m: float = 1.6,
        min_score: float = 0.3,
    ) -> None:
        for option, pair in (("rail_height_m", rail_height_m), ("rail_top_m", rail_top_m),
                             ("wall_height_m", wall_height_m), ("width_m", width_m)):
            if not 0 < pair[0] < pair[1]:
                raise ConfigError(f"{option} must be (lowest, highest) with 0 < lowest < highest, got {pair}")
        for option, value in (("floor_band_m", floor_band_m), ("below_m", below_m), ("max_reach_m", max_reach_m),
                              ("min_edge_m", min_edge_m), ("max_edge_residual_m", max_edge_residual_m),
                              ("min_void_m", min_void_m), ("rail_band_m", rail_band_m), ("rail_reach_m", rail_reach_m),
                              ("landing_m", landing_m), ("span_m", span_m), ("min_rail_m", min_rail_m)):
            if not value > 0:
                raise ConfigError(f"{option} must be positive, got {value}")
        if not 0 < reach_fraction <= 1:
            raise ConfigError(f"reach_fraction must be in (0, 1], got {reach_fraction}")
        if not 0 <= max_wall_fraction < 1 or not 0 <= min_score <= 1 or min_beyond_m < 0:
            raise ConfigError("need 0 <= max_wall_fraction < 1, 0 <= min_score <= 1 and min_beyond_m >= 0")
        self.floor_band_m, self.below_m = float(floor_band_m), float(below_m)
        self.reach_fraction, self.max_reach_m = float(reach_fraction), float(max_reach_m)
        self.min_edge_m, self.max_edge_residual_m = float(min_edge_m), float(max_edge_residual_m)
        self.min_void_m = float(min_void_m)
        self.rail_height_m = (float(rail_height_m[0]), float(rail_height_m[1]))
        self.rail_top_m = (float(rail_top_m[0]), float(rail_top_m[1]))
        self.wall_height_m = (float(wall_height_m[0]), float(wall_height_m[1]))
        self.max_wall_fraction = float(max_wall_fraction)
        self.rail_band_m, self.rail_reach_m = float(rail_band_m), float(rail_reach_m)
        self.landing_m, self.span_m = float(landing_m), float(span_m)
        self.min_rail_m, self.min_beyond_m = float(min_rail_m), float(min_beyond_m)
        self.width_m = (float(width_m[0]), float(width_m[1]))
        self.escalator_max_width_m = float(escalator_max_width_m)
        self.min_score = float(min_score)

    # --- evidence per pixel ---------------------------------------------------------------

    def void_rays(self, frame: Frame, depth: np.ndarray, cloud: DepthCloud, grid: HeightMap
              ) -> tuple[np.ndarray, np.ndarray]:
        """(h, w) bool: rays that passed through the floor plane; (h, w, 2) metric (X, Y) where they crossed it."""
        h, w = cloud.valid.shape
        if depth.shape != (h, w):
            depth = cv2.resize(depth, (w, h), interpolation=cv2.INTER_NEAREST)
        k = frame.depth_intrinsics.scaled(w, h)
        pose = np.asarray(frame.world_from_camera, dtype=np.float64)
        u = (np.arange(w, dtype=np.float64) - k.cx) / k.fx
        v = (np.arange(h, dtype=np.float64) - k.cy) / k.fy
        rays = np.stack(np.broadcast_arrays(u[None, :], v[:, None], np.ones((1, 1))), axis=-1) @ pose[:3, :3].T
        camera_h = float(cloud.camera[2] - grid.floor_m)
        returned = np.isfinite(depth) & (depth > 0)
        if camera_h <= 0.2 or not returned.any():
            return np.zeros((h, w), bool), np.zeros((h, w, 2))
        reach = min(self.max_reach_m, self.reach_fraction * float(np.percentile(depth[returned], 99)))
        with np.errstate(divide="ignore", invalid="ignore"):
            t_floor = np.where(rays[..., 2] < -1e-6, -camera_h / rays[..., 2], np.inf)  # camera z-depth at the floor
        meets = t_floor <= reach
        # Past the floor plane by at least below_m of height: t > t_floor * (camera_h + below_m) / camera_h.
        through = returned & (depth >= t_floor * (camera_h + self.below_m) / camera_h)
        void = meets & (through | ~returned)
        crossing = (pose[:2, 3] - grid.origin)[None, None, :] + rays[..., :2] * np.where(meets, t_floor, 0.0)[..., None]
        return void, crossing

    # --- entry point ----------------------------------------------------------------------

    def find(self, frame: Frame, depth: np.ndarray, cloud: DepthCloud, grid: HeightMap, *,
             taken: np.ndarray | None = None) -> list[Descent]:
        """The descents of one frame (its depth as measured, ``cloud`` and height map ``grid``).

        ``taken``: (n, n) bool height-map cells already explained by a structure (a down incline
        seen from near its head); an opening whose head edge lies there is not reported again.
        """
        void, crossing = self.void_rays(frame, depth, cloud, grid)
        if int(void.sum()) < 20:
            return []
        raw = cloud.raw_points
        seen = np.isfinite(raw).all(axis=-1) & (np.linalg.norm(raw - cloud.camera.astype(np.float32), axis=-1) > 0.1)
        height = raw[..., 2] - np.float32(grid.floor_m)
        floor = seen & ~void & (np.abs(height) <= self.floor_band_m)
        # The head edge: floor pixels with void just beyond them along the ray (above them in the image).
        beyond = np.zeros_like(void)
        for dv in (1, 2, 3):
            beyond[dv:] |= void[:-dv]
        edge = floor & beyond
        if int(edge.sum()) < 5:
            return []
        cell = grid.cell_m
        n = grid.height.shape[0]
        local = raw[..., :2] - grid.origin.astype(np.float32)
        edge_xy = local[edge].astype(np.float64)
        cells = np.floor(edge_xy / cell).astype(np.int64)
        inside = (cells >= 0).all(axis=1) & (cells < n).all(axis=1)
        edge_xy, cells = edge_xy[inside], cells[inside]
        occupied = np.zeros((n, n), np.uint8)
        occupied[cells[:, 1], cells[:, 0]] = 1
        occupied = cv2.dilate(occupied, np.ones((3, 3), np.uint8))
        count, labels = cv2.connectedComponents(occupied, connectivity=8)
        void_xy = crossing[void]
        rail_pick = seen & (height >= self.rail_height_m[0]) & (height <= self.wall_height_m[1])
        rail_xy, rail_h = local[rail_pick].astype(np.float64), height[rail_pick].astype(np.float64)
        out = []
        for c in range(1, count):
            part = labels[cells[:, 1], cells[:, 0]] == c
            if int(part.sum()) < 5:
                continue
            if taken is not None and taken[cells[part, 1], cells[part, 0]].mean() > 0.3:
                continue
            descent = self._descent(edge_xy[part], void_xy, rail_xy, rail_h)
            if descent is not None and descent.score >= self.min_score:
                out.append(descent)
        return out

    def _descent(self, edge_xy: np.ndarray, void_xy: np.ndarray, rail_xy: np.ndarray, rail_h: np.ndarray
                 ) -> Descent | None:
        centre = edge_xy.mean(axis=0)
        _, vectors = np.linalg.eigh((edge_xy - centre).T @ (edge_xy - centre))
        across, axis = vectors[:, 1], vectors[:, 0]
        t_edge = (edge_xy - centre) @ across
        if float(np.std((edge_xy - centre) @ axis)) > self.max_edge_residual_m:
            return None
        t0, t1 = (float(v) for v in np.percentile(t_edge, [2, 98]))
        if t1 - t0 < self.min_edge_m:
            return None
        # The opening lies beyond the edge: flip the axis toward the void seen next to it.
        rel = void_xy - centre
        near = (np.abs(rel @ across) <= (t1 - t0) / 2 + 0.2) & (np.abs(rel @ axis) <= self.span_m)
        if int(near.sum()) < 10:
            return None
        if float(np.median(rel[near] @ axis)) < 0:
            axis = -axis
        s_void = rel[near] @ axis
        s_void = s_void[s_void > -0.2]
        if len(s_void) < 10 or float(np.percentile(s_void, 90)) < self.min_void_m:
            return None
        reach = float(np.percentile(s_void, 95))
        s_rail, t_rail = (rail_xy - centre) @ axis, (rail_xy - centre) @ across
        span = (s_rail >= -self.landing_m) & (s_rail <= self.span_m)
        rails = []
        for end in (t0, t1):
            found = self._rail(s_rail[span], t_rail[span], rail_h[span], end)
            if found is None:
                return None
            rails.append(found)
        (t_left, cover_left, start_left), (t_right, cover_right, start_right) = rails
        width = t_right - t_left
        if not self.width_m[0] <= width <= self.width_m[1]:
            return None
        # The floor edge lies between the balustrades (a balcony's railing runs past its posts).
        if float(np.mean((t_edge < t_left - 0.2) | (t_edge > t_right + 0.2))) > 0.1:
            return None
        cover = min(cover_left, cover_right) / (self.landing_m + self.span_m)
        score = float(np.clip(0.3 + 0.7 * min(1.0, 2.0 * cover) * min(1.0, reach / 3.0), 0.0, 1.0))
        label = "escalator" if width <= self.escalator_max_width_m else "stairs"
        return Descent(label=label, edge_xy=centre, axis_xy=axis, across_xy=across, rails_t=(t_left, t_right),
                       start_s=max(-self.landing_m, min(start_left, start_right)), reach_s=reach,
                       rail_cover=round(cover, 4), score=round(score, 4))

    def _rail(self, s: np.ndarray, t: np.ndarray, h: np.ndarray, end: float) -> tuple[float, float, float] | None:
        """(t, seen length, first s) of the balustrade bounding the head edge's ``end``, or None."""
        near = np.abs(t - end) <= self.rail_reach_m
        rail = near & (h <= self.rail_height_m[1])
        if int(rail.sum()) < 10:
            return None
        t_bins = np.floor((t[rail] - end + self.rail_reach_m) / _T_BIN_M).astype(np.int64)
        s_bins = np.floor((s[rail] + self.landing_m) / _S_BIN_M).astype(np.int64)
        n_t = int(np.ceil(2 * self.rail_reach_m / _T_BIN_M)) + 1
        n_s = int(np.ceil((self.landing_m + self.span_m) / _S_BIN_M)) + 1
        grid = np.zeros((n_t, n_s), bool)
        grid[np.clip(t_bins, 0, n_t - 1), np.clip(s_bins, 0, n_s - 1)] = True
        # A balustrade's band is rail_band_m wide: each t bin with its neighbours.
        half = max(0, int(round(self.rail_band_m / _T_BIN_M)) - 1)
        banded = grid.copy()
        for d in range(1, half + 1):
            banded[d:] |= grid[:-d]
            banded[:-d] |= grid[d:]
        covered = banded.sum(axis=1)
        edge_bin = int(round(self.landing_m / _S_BIN_M))
        # The line nearest the edge's end that is a balustrade (the next one out may be an up
        # escalator's beside it, or a wall).
        offset = np.abs((np.arange(n_t) + 0.5) * _T_BIN_M - self.rail_reach_m)
        for best in np.argsort(offset, kind="stable"):
            if covered[best] * _S_BIN_M < self.min_rail_m:
                continue
            if banded[best, edge_bin + 2:].sum() * _S_BIN_M < self.min_beyond_m:
                continue  # it does not go on over the opening
            centre = end - self.rail_reach_m + (best + 0.5) * _T_BIN_M
            band = np.abs(t - centre) <= self.rail_band_m
            head = band & (s <= 0.3) & (s >= -self.landing_m) & (h <= self.wall_height_m[0])
            if int(head.sum()) < 5:
                continue
            top = float(np.percentile(h[head], 98))
            if not self.rail_top_m[0] <= top <= self.rail_top_m[1]:
                continue
            if float((band & (h >= self.wall_height_m[0])).sum()) > self.max_wall_fraction * int(band.sum()):
                continue
            over = band & (s >= 0.5)
            if int(over.sum()) >= 5 and float(np.percentile(h[over], 95)) > top + 0.2:
                continue  # it climbs beyond the edge: an up escalator's or stairs' balustrade
            on = band & (h <= self.rail_height_m[1])
            return float(np.median(t[on])), float(covered[best] * _S_BIN_M), float(np.min(s[on]))
        return None

    # --- output ---------------------------------------------------------------------------

    def mask(self, cloud: DepthCloud, grid: HeightMap, descent: Descent) -> np.ndarray:
        """(h, w) bool at the work resolution: the landing, the balustrades and what is seen in the opening."""
        raw = cloud.raw_points
        seen = np.isfinite(raw).all(axis=-1) & (np.linalg.norm(raw - cloud.camera.astype(np.float32), axis=-1) > 0.1)
        rel = raw[..., :2] - grid.origin.astype(np.float32) - descent.edge_xy.astype(np.float32)
        s = rel @ descent.axis_xy.astype(np.float32)
        t = rel @ descent.across_xy.astype(np.float32)
        height = raw[..., 2] - np.float32(grid.floor_m)
        left, right = descent.rails_t
        return (seen & (s >= descent.start_s) & (s <= descent.reach_s + 0.3) & (t >= left - 0.15) & (t <= right + 0.15)
                & (height <= self.rail_height_m[1]))
