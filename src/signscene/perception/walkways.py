"""Travelators (moving walkways) from depth geometry: a long, low, flat deck between balustrades.

A travelator's deck stands a little above the floor it runs on (building products put it at
0.1-0.2 m, with ramped comb plates at its ends), it is a strip about 1-2 m wide and several
metres long, and balustrades about 1 m tall run along both its long sides. In a frame's
gravity-aligned height map (:class:`~signscene.perception.depth_geometry.HeightMap`) that is:

* a connected, elongated group of *deck* cells whose upward-facing surface lies
  ``deck_height_m`` above the camera's floor and is flat (a kerb or a platform is also low and
  flat, but has no balustrades);
* beside at least one of its long edges, *rail* points: vertical surfaces (normal within 60
  degrees of horizontal) between ``rail_height_m`` above the floor, along at least
  ``min_rail_cover`` of the deck's length.

Nothing here reads annotations or simulator state; the thresholds are physical (metres) and
documented on :class:`WalkwayFinder`.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from signscene.errors import ConfigError
from signscene.perception.depth_geometry import DepthCloud, HeightMap

__all__ = ["Walkway", "WalkwayFinder"]

_VERTICAL = 0.5
"""A point whose surface normal has an up component under this (60 degrees from vertical) is on a vertical surface."""


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Walkway:
    """One travelator deck found in a frame.

    Attributes:
        cells: (N, 2) int grid cells (column, row) of the deck in the frame's height map.
        length_m: deck length seen (2nd to 98th percentile along its long axis).
        width_m: deck width (5th to 95th percentile across it).
        height_m: median deck height above the camera's floor.
        rail_cover: largest fraction of the deck's length with a balustrade beside it (of its two sides).
        axis_xy: (2,) unit direction of its long axis, world frame (sign arbitrary).
    """

    cells: np.ndarray
    length_m: float
    width_m: float
    height_m: float
    rail_cover: float
    axis_xy: np.ndarray


class WalkwayFinder:
    """Travelator decks in a frame's height map (see the module docstring).

    Args:
        deck_height_m: (lowest, highest) deck height above the camera's floor, metres. The
            lower bound stays clear of the floor's own range noise (a cell's mean over several
            points); the upper one below a bench seat (0.4 m and more).
        min_length_m: the deck seen at least this long ...
        width_m: ... and (narrowest, widest) across, metres (one-person 0.8 m to two-lane 1.6 m
            walkways, with margin; the deck box is wider than the tread by its skirts).
        min_aspect: ... at least this many times longer than wide.
        max_roughness_m: the deck's cell heights vary (standard deviation) by at most this.
        rail_height_m: (lowest, highest) height above the floor of balustrade points.
        rail_band_m: balustrade points lie within this of the deck's long edge (either way:
            the glass stands on the deck's skirt, or just beside it).
        rail_bin_m: the deck's length is cut into bins of this; a bin is covered when a
            balustrade point lies beside it.
        min_rail_cover: at least this fraction of the bins of one long side are covered.
    """

    def __init__(
        self,
        *,
        deck_height_m: tuple[float, float] = (0.05, 0.22),
        min_length_m: float = 2.0,
        width_m: tuple[float, float] = (0.5, 2.2),
        min_aspect: float = 1.6,
        max_roughness_m: float = 0.04,
        rail_height_m: tuple[float, float] = (0.35, 1.3),
        rail_band_m: float = 0.3,
        rail_bin_m: float = 0.25,
        min_rail_cover: float = 0.3,
    ) -> None:
        if not 0 < deck_height_m[0] < deck_height_m[1]:
            raise ConfigError(f"deck_height_m must be (lowest, highest) with 0 < lowest < highest, got {deck_height_m}")
        if not 0 < width_m[0] < width_m[1]:
            raise ConfigError(f"width_m must be (narrowest, widest), got {width_m}")
        if not 0 < rail_height_m[0] < rail_height_m[1]:
            raise ConfigError(f"rail_height_m must be (lowest, highest), got {rail_height_m}")
        for option, value in (("min_length_m", min_length_m), ("min_aspect", min_aspect),
                              ("max_roughness_m", max_roughness_m), ("rail_band_m", rail_band_m),
                              ("rail_bin_m", rail_bin_m)):
            if not value > 0:
                raise ConfigError(f"{option} must be positive, got {value}")
        if not 0 < min_rail_cover <= 1:
            raise ConfigError(f"min_rail_cover must be in (0, 1], got {min_rail_cover}")
        self.deck_height_m = (float(deck_height_m[0]), float(deck_height_m[1]))
        self.min_length_m = float(min_length_m)
        self.width_m = (float(width_m[0]), float(width_m[1]))
        self.min_aspect = float(min_aspect)
        self.max_roughness_m = float(max_roughness_m)
        self.rail_height_m = (float(rail_height_m[0]), float(rail_height_m[1]))
        self.rail_band_m = float(rail_band_m)
        self.rail_bin_m = float(rail_bin_m)
        self.min_rail_cover = float(min_rail_cover)

    def find(self, cloud: DepthCloud, grid: HeightMap) -> list[Walkway]:
        """The travelator decks of one frame (its depth ``cloud`` and height map ``grid``)."""
        lo, hi = self.deck_height_m
        with np.errstate(invalid="ignore"):
            deck = np.isfinite(grid.height) & (grid.height >= lo) & (grid.height <= hi)
        if not deck.any():
            return []
        cell = grid.cell_m
        # Small holes (a cell with no upward-facing point) do not split a deck.
        deck = cv2.morphologyEx(deck.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8)).astype(bool)
        deck &= ~(np.isfinite(grid.height) & ((grid.height < lo) | (grid.height > hi)))
        count, labels, stats, _ = cv2.connectedComponentsWithStats(deck.astype(np.uint8), connectivity=8)
        min_cells = (self.min_length_m / cell) * (self.width_m[0] / cell)
        rail_xy = None
        out = []
        for c in range(1, count):
            if stats[c, cv2.CC_STAT_AREA] < min_cells:
                continue
            rows, cols = np.nonzero(labels == c)
            xy = np.stack([(cols + 0.5) * cell, (rows + 0.5) * cell], axis=1)
            centre = xy.mean(axis=0)
            _, vectors = np.linalg.eigh((xy - centre).T @ (xy - centre))
            axis, across_axis = vectors[:, 1], vectors[:, 0]
            along, across = (xy - centre) @ axis, (xy - centre) @ across_axis
            a_lo, a_hi = np.percentile(along, [2, 98])
            c_lo, c_hi = np.percentile(across, [5, 95])
            length, width = float(a_hi - a_lo), float(c_hi - c_lo) + cell
            if length < self.min_length_m or not self.width_m[0] <= width <= self.width_m[1] or length < self.min_aspect * width:
                continue
            heights = grid.height[rows, cols]
            heights = heights[np.isfinite(heights)]
            if len(heights) < 3 or float(np.std(heights)) > self.max_roughness_m:
                continue
            if rail_xy is None:
                rail_xy = self._rail_points(cloud, grid)
            cover = self._rail_cover(rail_xy, centre, axis, across_axis, (float(a_lo), float(a_hi)), (float(c_lo), float(c_hi)))
            if cover < self.min_rail_cover:
                continue
            out.append(Walkway(cells=np.stack([cols, rows], axis=1), length_m=round(length, 4), width_m=round(width, 4),
                               height_m=round(float(np.median(heights)), 4), rail_cover=round(cover, 4),
                               axis_xy=np.asarray(axis, dtype=np.float64)))
        return out

    def _rail_points(self, cloud: DepthCloud, grid: HeightMap) -> np.ndarray:
        """(M, 2) height-map metric (X, Y) of points on vertical surfaces at balustrade height."""
        h = grid.pixel_height
        pick = (grid.pixel_cell >= 0) & (np.abs(cloud.up) < _VERTICAL) & (h >= self.rail_height_m[0]) & (h <= self.rail_height_m[1])
        return (cloud.points[pick][:, :2] - grid.origin.astype(np.float32)).astype(np.float64)

    def _rail_cover(self, rail_xy: np.ndarray, centre: np.ndarray, axis: np.ndarray, across_axis: np.ndarray,
                    along_range: tuple[float, float], across_range: tuple[float, float]) -> float:
        """Largest fraction of the deck's length bins with a balustrade point beside one long edge."""
        if not len(rail_xy):
            return 0.0
        along = (rail_xy - centre) @ axis
        across = (rail_xy - centre) @ across_axis
        bins = max(1, int(np.ceil((along_range[1] - along_range[0]) / self.rail_bin_m)))
        within = (along >= along_range[0]) & (along <= along_range[1])
        best = 0.0
        for edge in across_range:
            beside = within & (np.abs(across - edge) <= self.rail_band_m)
            if not beside.any():
                continue
            index = np.clip(((along[beside] - along_range[0]) / self.rail_bin_m).astype(np.int64), 0, bins - 1)
            best = max(best, len(np.unique(index)) / bins)
        return best

    @staticmethod
    def mask(cloud: DepthCloud, grid: HeightMap, walkway: Walkway, *, grow_m: float = 0.3, top_m: float = 1.35) -> np.ndarray:
        """(h, w) bool at the work resolution: the deck's and its balustrades' pixels."""
        n = grid.height.shape[0]
        cells = np.zeros((n, n), np.uint8)
        cells[walkway.cells[:, 1], walkway.cells[:, 0]] = 1
        r = max(1, int(round(grow_m / grid.cell_m)))
        cells = cv2.dilate(cells, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)))
        inside = (grid.pixel_cell >= 0) & cells.ravel().astype(bool)[np.maximum(grid.pixel_cell, 0)]
        h = grid.pixel_height
        return inside & (h >= 0.5 * walkway.height_m) & (h <= top_m) & cloud.valid
