"""Board regions around text lines, and which lines make one sign: the grouping half of
:class:`~signscene.perception.signs_ocr.OcrSignDetector`.

A :class:`Board` is the region of board colour found around one text line (or a padded text
box where no board stood out); :func:`group_lines` joins lines whose boards contain each
other's text, overlap or abut, or that are laid out as one text block; :func:`hull_mask` is a
group's mask at full resolution.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["ABUT_FRACTION", "Board", "abutting", "group_lines", "hull_mask", "same_text_block"]

ABUT_FRACTION = 0.25
"""Two boards with evidence abut when their facing edges are within this share of the lower
text height (at least 2 px) and share 80 % of an edge: one two-tone board."""


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Board:
    """A board region: 0/1 ``mask`` whose top-left pixel is (``x0``, ``y0``) of the analysis image."""

    x0: int
    y0: int
    mask: np.ndarray
    evidence: bool

    def contains(self, point: np.ndarray) -> bool:
        x, y = int(round(float(point[0]))) - self.x0, int(round(float(point[1]))) - self.y0
        return 0 <= y < self.mask.shape[0] and 0 <= x < self.mask.shape[1] and bool(self.mask[y, x])

    def bounds(self) -> tuple[int, int, int, int]:
        """Tight (x0, y0, x1, y1) of the mask, exclusive ends, analysis-image pixels."""
        rows = np.flatnonzero(self.mask.any(axis=1))
        cols = np.flatnonzero(self.mask.any(axis=0))
        if rows.size == 0:
            return (self.x0, self.y0, self.x0, self.y0)
        return (self.x0 + int(cols[0]), self.y0 + int(rows[0]), self.x0 + int(cols[-1]) + 1, self.y0 + int(rows[-1]) + 1)

    def overlap(self, other: Board) -> int:
        x0, y0 = max(self.x0, other.x0), max(self.y0, other.y0)
        x1 = min(self.x0 + self.mask.shape[1], other.x0 + other.mask.shape[1])
        y1 = min(self.y0 + self.mask.shape[0], other.y0 + other.mask.shape[0])
        if x1 <= x0 or y1 <= y0:
            return 0
        a = self.mask[y0 - self.y0 : y1 - self.y0, x0 - self.x0 : x1 - self.x0]
        b = other.mask[y0 - other.y0 : y1 - other.y0, x0 - other.x0 : x1 - other.x0]
        return int(np.count_nonzero(a & b))


def abutting(a: tuple[int, int, int, int], b: tuple[int, int, int, int], gap: float) -> bool:
    """Two boxes that share (80 %) an edge's extent and lie within ``gap`` of each other: one two-tone board."""
    def shared(lo_a: int, hi_a: int, lo_b: int, hi_b: int) -> bool:
        return min(hi_a, hi_b) - max(lo_a, lo_b) >= 0.8 * min(hi_a - lo_a, hi_b - lo_b) > 0

    def close(lo_a: int, hi_a: int, lo_b: int, hi_b: int) -> bool:
        return max(lo_a, lo_b) - min(hi_a, hi_b) <= gap

    stacked = shared(a[0], a[2], b[0], b[2]) and close(a[1], a[3], b[1], b[3])
    side_by_side = shared(a[1], a[3], b[1], b[3]) and close(a[0], a[2], b[0], b[2])
    return stacked or side_by_side


def same_text_block(a: np.ndarray, b: np.ndarray, height_a: float, height_b: float) -> bool:
    """Two text-line boxes (x0, y0, x1, y1) laid out as one block: stacked lines or one row."""
    if max(height_a, height_b) > 1.5 * min(height_a, height_b):
        return False
    h = 0.5 * (height_a + height_b)
    x_overlap = min(a[2], b[2]) - max(a[0], b[0])
    y_gap = max(a[1], b[1]) - min(a[3], b[3])
    stacked = x_overlap > 0 and y_gap <= 0.8 * h
    same_row = abs((a[1] + a[3]) - (b[1] + b[3])) / 2 < 0.5 * h and -x_overlap <= 2.0 * h
    return stacked or same_row


def group_lines(
    centres: list[np.ndarray], heights: list[float], text_boxes: list[np.ndarray], boards: list[Board]
) -> list[list[int]]:
    """Union lines whose boards contain each other's text centre, overlap by half, or abut.

    Lines without board evidence are also joined by layout (stacked lines, one row), so a
    board whose outline is too faint still comes out as one sign covering its text block.
    """
    parent = list(range(len(boards)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    areas = [int(np.count_nonzero(b.mask)) for b in boards]
    bounds = [b.bounds() for b in boards]
    for i in range(len(boards)):
        for j in range(i + 1, len(boards)):
            linked = boards[i].contains(centres[j]) or boards[j].contains(centres[i])
            if not linked:
                linked = boards[i].overlap(boards[j]) >= 0.5 * min(areas[i], areas[j]) > 0
            if not linked and boards[i].evidence and boards[j].evidence:
                gap = max(2.0, ABUT_FRACTION * min(heights[i], heights[j]))
                linked = abutting(bounds[i], bounds[j], gap)
            elif not linked:
                linked = same_text_block(text_boxes[i], text_boxes[j], heights[i], heights[j])
            if linked:
                parent[find(j)] = find(i)
    groups: dict[int, list[int]] = {}
    for i in range(len(boards)):
        groups.setdefault(find(i), []).append(i)
    return list(groups.values())


def hull_mask(boards: list[Board], scale: float, shape: tuple[int, int]) -> np.ndarray:
    """(H, W) bool at full resolution: the filled convex hull of the boards' largest region."""
    x0 = min(b.x0 for b in boards)
    y0 = min(b.y0 for b in boards)
    x1 = max(b.x0 + b.mask.shape[1] for b in boards)
    y1 = max(b.y0 + b.mask.shape[0] for b in boards)
    union = np.zeros((y1 - y0, x1 - x0), np.uint8)
    for b in boards:
        union[b.y0 - y0 : b.y0 - y0 + b.mask.shape[0], b.x0 - x0 : b.x0 - x0 + b.mask.shape[1]] |= b.mask
    out = np.zeros(shape, np.uint8)
    contours, _ = cv2.findContours(union, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if contours:
        hull = cv2.convexHull(max(contours, key=cv2.contourArea)).reshape(-1, 2).astype(np.float64)
        hull += (x0, y0)
        if scale < 1.0:
            hull = (hull + 0.5) / scale - 0.5
        cv2.fillPoly(out, [np.round(hull).astype(np.int32)], 1)
    return out.astype(bool)
