"""Find the one sign board in a photo and warp it to a frontal view (:func:`find_board`).

A board is found from its text: around each detected text line, the board colour is the
median colour of a thin ring just outside the line's (tilted) quad, and the line's region is
the connected area of that colour (holes filled), also with thin bridges cut so a board that
touches something of its colour comes apart from it. Regions that run into the image border
are surroundings (a wall, a poster's page), not a board, unless every region does, in which
case the image is taken to be a crop of the board already. The board is the region that
carries the most text in lines of one size and is close to a quadrilateral, grown again with
its colour modelled as changing linearly across the image (light falls off across a board),
then joined with neighbours that keep it one (a header band, rows split by rules); its four
sides are fitted to the outline (:mod:`signscene.signs.outline`).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import cv2
import numpy as np

from signscene.signs.base import check_sign_image
from signscene.signs.ocr import RapidOcrEngine
from signscene.signs.outline import closed_mask, filled, fit_quad, quad_error, quad_fit

__all__ = ["BoardCrop", "BoardFind", "find_board"]

_ANALYSIS_MAX_SIDE = 640
"""The photo is analysed (text lines, board regions) shrunk to this long side: the text
detector's own working size. At 960 the regions' connected components cost a sixth of a
parse and found no more boards (dev photos, ``benchmarks/parse.py --photo-families dev``);
the frontal view is warped from the full-resolution photo either way."""
_WHOLE_IMAGE = 0.7
"""A board covering more than this share of the image is taken to be the whole image."""
_COLOUR_TOLERANCE = 24.0
"""Largest Lab distance (OpenCV 8-bit units) from a line's board colour within the board."""
_SAME_COLOUR = 8.0
"""Lines whose ring colours are this close (Lab) share one colour mask."""
_MAX_QUAD_ERROR = 0.08
"""Largest 1 - IoU between a board's region and its fitted quadrilateral."""
_JOIN_MISFIT = 0.25
"""A region joins the board only if the outline's misfit grows by less than this share of the
pixels it adds."""
_CROP_MARGIN = 0.03
"""The frontal view extends this share of the board's size past its outline on every side."""


class BoardFind(enum.StrEnum):
    """What :func:`find_board` found."""

    BOARD = "board"
    """A board outline, rectified to a frontal view."""
    WHOLE_IMAGE = "whole_image"
    """The image is taken to be a crop of the board (its region fills or runs out of the image)."""
    NO_TEXT = "no_text"
    """No text was detected: there is no sign to read."""


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BoardCrop:
    """Where the board is in the image and its frontal view.

    Attributes:
        image: (h, w, 3) uint8 frontal view of the board with a small margin (the whole
            image unless ``status`` is ``BOARD``).
        quad: (4, 2) float64 board corners in the input image's pixels (top-left,
            top-right, bottom-right, bottom-left), or None when the whole image was kept.
        status: What was found.
        lines: Text lines detected on the board (all of them when the whole image was kept).
    """

    image: np.ndarray
    quad: np.ndarray | None
    status: BoardFind = BoardFind.WHOLE_IMAGE
    lines: int = 0


@dataclass(slots=True, eq=False)
class _Region:
    mask: np.ndarray
    """(h, w) bool, holes filled."""
    lines: set[int]
    """Indices of the lines whose centre lies in it."""


def _line_height(quad: np.ndarray) -> float:
    """Height of a detected line's quad (mean of its left and right sides), pixels."""
    return max(1.0, float(np.linalg.norm(quad[3] - quad[0]) + np.linalg.norm(quad[2] - quad[1])) / 2)


def _ring(shape: tuple[int, int], quad: np.ndarray) -> tuple[slice, slice, np.ndarray] | None:
    """Window around a line and the mask of a thin ring just outside its (tilted) quad."""
    height, width = shape
    q = np.asarray(quad, np.float64)
    along = q[1] - q[0]
    down = q[3] - q[0]
    along /= max(1e-6, float(np.linalg.norm(along)))
    down /= max(1e-6, float(np.linalg.norm(down)))
    pad = max(2.0, 0.35 * _line_height(q))
    outer = q + pad * np.stack([-along - down, along - down, along + down, -along + down])
    ox0, oy0 = max(0, int(np.floor(outer[:, 0].min()))), max(0, int(np.floor(outer[:, 1].min())))
    ox1, oy1 = min(width, int(np.ceil(outer[:, 0].max())) + 1), min(height, int(np.ceil(outer[:, 1].max())) + 1)
    if ox1 <= ox0 or oy1 <= oy0:
        return None
    ring = np.zeros((oy1 - oy0, ox1 - ox0), np.uint8)
    origin = np.array([ox0, oy0])
    cv2.fillPoly(ring, [np.round(outer - origin).astype(np.int32)], 1)
    cv2.fillPoly(ring, [np.round(q - origin).astype(np.int32)], 0)
    return slice(oy0, oy1), slice(ox0, ox1), ring.astype(bool)


def _colour_distance_sq(lab: np.ndarray, colour: np.ndarray) -> np.ndarray:
    """(h, w) float32 squared Lab distance of every pixel to one colour."""
    diff = cv2.subtract(lab, np.array([*colour.tolist(), 0.0]))
    return cv2.transform(cv2.multiply(diff, diff), np.ones((1, 3), np.float32)).reshape(lab.shape[:2])


def _regions(lab: np.ndarray, quads: list[np.ndarray], openings_px: tuple[int, ...]) -> list[_Region]:
    """Board-coloured regions around the lines, for each opening size.

    Lines with about the same ring colour share one thresholded mask, so the cost grows with
    the number of colours, not of lines; under uneven light, lines across a board each find
    their own part of it and the parts are joined later. An opening of ``k`` pixels cuts
    thin bridges of the same colour between the board and its surroundings (0: none). A
    region that runs into the image border is surroundings (a wall, a poster's page) and
    is left out.
    """
    height, width = lab.shape[:2]
    seeds: list[tuple[int, np.ndarray, tuple[slice, slice, np.ndarray]]] = []
    for k, quad in enumerate(quads):
        ring = _ring((height, width), quad)
        if ring is None:
            continue
        samples = lab[ring[0], ring[1]][ring[2]]
        if len(samples) >= 8:
            seeds.append((k, np.median(samples, axis=0), ring))
    clusters: list[tuple[np.ndarray, list[tuple[int, tuple[slice, slice, np.ndarray]]]]] = []
    for k, colour, ring in seeds:
        for centre, members in clusters:
            if np.linalg.norm(colour - centre) < _SAME_COLOUR:
                members.append((k, ring))
                break
        else:
            clusters.append((colour, [(k, ring)]))
    masks = [(_colour_distance_sq(lab, colour) < _COLOUR_TOLERANCE**2).astype(np.uint8) for colour, _ in clusters]
    centres = [np.asarray(q, np.float64).mean(axis=0) for q in quads]
    out: list[_Region] = []
    for opening_px in openings_px:
        found = _components(masks, [members for _, members in clusters], opening_px)
        out.extend(_merged_regions(found, centres, (height, width)))
    return out


def _components(
    masks: list[np.ndarray], members: list[list[tuple[int, tuple[slice, slice, np.ndarray]]]], opening_px: int
) -> list[np.ndarray]:
    """Per colour, the connected areas under its lines' rings that stay off the border (filled)."""
    opening = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (opening_px, opening_px)) if opening_px > 1 else None
    found: dict[tuple[int, int], np.ndarray] = {}
    for c, (near, rings) in enumerate(zip(masks, members, strict=True)):
        height, width = near.shape
        if opening is not None:
            near = cv2.morphologyEx(near, cv2.MORPH_OPEN, opening)
        _, labels, stats, _ = cv2.connectedComponentsWithStats(near, connectivity=4)
        for _, (ys, xs, ring) in rings:
            ring_labels = labels[ys, xs][ring]
            ring_labels = ring_labels[ring_labels > 0]
            if len(ring_labels) == 0:
                continue
            label = int(np.bincount(ring_labels).argmax())
            x, y, w, h = stats[label, :4]
            if not (x == 0 or y == 0 or x + w == width or y + h == height) and (c, label) not in found:
                found[(c, label)] = filled(labels == label)
    return list(found.values())


def _merged_regions(masks: list[np.ndarray], centres: list[np.ndarray], shape: tuple[int, int]) -> list[_Region]:
    """Regions from masks, two colours of one board (nearly the same area) made one, with their lines."""
    height, width = shape
    regions: list[_Region] = []
    for mask in masks:
        for other in regions:
            inter = np.count_nonzero(mask & other.mask)
            if inter > 0.5 * min(np.count_nonzero(mask), np.count_nonzero(other.mask)):
                other.mask |= mask
                break
        else:
            regions.append(_Region(mask=mask, lines=set()))
    for region in regions:
        region.lines = {k for k, (cx, cy) in enumerate(centres) if region.mask[min(height - 1, int(cy)), min(width - 1, int(cx))]}
    return [r for r in regions if r.lines]


def _sign_score(region: _Region, heights: np.ndarray, areas: np.ndarray) -> tuple[float, int]:
    """The text a region carries in lines of about one height (a sign sets its rows in one or
    two sizes; a poster mixes many), then its area."""
    keys = sorted(region.lines)
    h = heights[keys]
    typical = float(np.median(h))
    consistent = np.abs(h / typical - 1.0) <= 0.3
    return float(areas[keys][consistent].sum()), int(np.count_nonzero(region.mask))


def _regrown(lab: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """A region grown again with its colour modelled as changing linearly across the image.

    Light falls off across a board (a lamp to one side, the lens' vignette), so one colour
    threshold keeps only the part of the board near its lines. The board's colour is fitted
    as an affine function of position to the region's own pixels (twice, leaving out the
    text and symbols the second time) and the region is the connected area within the
    tolerance of that model. The input region is returned when the grown one runs into the
    image border or does not hold most of it.
    """
    height, width = mask.shape
    ys, xs = np.nonzero(mask)
    if len(ys) < 50:
        return mask
    step = max(1, len(ys) // 4000)
    ys, xs = ys[::step], xs[::step]
    design = np.stack([np.ones(len(xs)), xs / width, ys / height], axis=1)
    samples = lab[ys, xs].astype(np.float64)
    keep = np.ones(len(xs), bool)
    for _ in range(2):
        coef, *_ = np.linalg.lstsq(design[keep], samples[keep], rcond=None)
        keep = ((samples - design @ coef) ** 2).sum(axis=1) < _COLOUR_TOLERANCE**2
        if np.count_nonzero(keep) < 30:
            return mask
    gx = (np.arange(width, dtype=np.float32) / width)[None, :, None]
    gy = (np.arange(height, dtype=np.float32) / height)[:, None, None]
    c = coef.astype(np.float32)
    diff = lab - (c[0] + gx * c[1] + gy * c[2])
    near = (np.einsum("hwc,hwc->hw", diff, diff) < _COLOUR_TOLERANCE**2).astype(np.uint8)
    _, labels, stats, _ = cv2.connectedComponentsWithStats(near, connectivity=4)
    inside = labels[mask]
    inside = inside[inside > 0]
    if len(inside) == 0:
        return mask
    label = int(np.bincount(inside).argmax())
    x, y, w, h = stats[label, :4]
    if x == 0 or y == 0 or x + w == width or y + h == height:
        return mask
    grown = filled(labels == label) | mask
    return grown if np.count_nonzero(grown & mask) >= 0.9 * np.count_nonzero(mask) else mask


def _board_mask(
    regions: list[_Region], heights: np.ndarray, areas: np.ndarray, k: int, lab: np.ndarray
) -> tuple[np.ndarray, set[int]] | None:
    """The most sign-like region, joined with neighbours that keep it a quadrilateral (a
    header band of another colour, rows split by rules)."""
    if not regions:
        return None
    quad_like = [r for r in regions if quad_error(r.mask) <= _MAX_QUAD_ERROR] or regions
    order = sorted(quad_like, key=lambda r: _sign_score(r, heights, areas), reverse=True)
    seed = order[0].mask
    grown = _regrown(lab, seed)
    if grown is not seed and quad_error(closed_mask(grown, k)) <= quad_error(closed_mask(seed, k)) + 0.01:
        seed = grown
    board, lines = seed.copy(), set(order[0].lines)
    closed = closed_mask(board, k)
    error, misfit = quad_fit(closed)
    rest = [r for r in regions if r is not order[0]]
    regrown: dict[int, np.ndarray] = {}
    grown = True
    while grown and rest:
        grown = False
        near = cv2.dilate(closed.astype(np.uint8), np.ones((k, k), np.uint8)).astype(bool)
        for region in rest:
            if not (region.mask & near).any():
                continue
            if id(region) not in regrown:  # a header band under the same fall of light
                regrown[id(region)] = _regrown(lab, region.mask)
            best = None
            for mask in (region.mask, regrown[id(region)]):
                union = closed_mask(board | mask, k)
                union_error, union_misfit = quad_fit(union)
                added = np.count_nonzero(union) - np.count_nonzero(closed)
                # A band along a whole side keeps the outline four straight sides; a neighbour
                # that only touches the board (a poster, a panel behind it) bends the outline,
                # and the quadrilateral around both covers much that is neither.
                fits = union_error <= max(_MAX_QUAD_ERROR / 2, error + 0.01) and union_misfit - misfit <= _JOIN_MISFIT * max(0, added)
                if fits and (best is None or union_error < best[0]):
                    best = (union_error, union_misfit, union, mask)
            if best is not None:
                error, misfit, closed, mask = best
                board, lines = board | mask, lines | region.lines
                rest.remove(region)
                grown = True
                break
    return closed, lines


def find_board(image: np.ndarray, *, ocr: RapidOcrEngine | None = None) -> BoardCrop:
    """Find the one sign board in a photo and return its frontal view.

    Text lines are detected; around each, the board colour is the median of a thin ring
    outside the line's box, and the line's region is the connected area of that colour
    (holes filled). Regions running into the image border are surroundings, unless every
    line's region does (the image is a crop of the board). The board is the region holding
    the most lines, joined with the regions next to it that keep it convex (a header band of
    another colour, rows split by rules); its outline is fitted with four straight sides
    and warped to a frontal view.

    Args:
        image: (H, W, 3) uint8 RGB photo or crop.
        ocr: Text detector to use (default: a new single-threaded rapidocr engine).

    Returns:
        The board crop; the whole image when no board outline stands out (a frontal crop).

    Example:
        >>> find_board(np.full((64, 64, 3), 255, np.uint8)).status
        <BoardFind.NO_TEXT: 'no_text'>
    """
    image = check_sign_image(image)
    height, width = image.shape[:2]
    if int(image.max()) == int(image.min()):
        return BoardCrop(image=image, quad=None, status=BoardFind.NO_TEXT)
    engine = ocr if ocr is not None else RapidOcrEngine(det_max_side=_ANALYSIS_MAX_SIDE)
    scale = min(1.0, _ANALYSIS_MAX_SIDE / max(height, width))
    small = image
    if scale < 1.0:
        small = cv2.resize(image, (round(width * scale), round(height * scale)), interpolation=cv2.INTER_AREA)
    lines = engine.detect(small)
    if not lines:
        return BoardCrop(image=image, quad=None, status=BoardFind.NO_TEXT)
    whole = BoardCrop(image=image, quad=None, status=BoardFind.WHOLE_IMAGE, lines=len(lines))
    lab = cv2.cvtColor(cv2.medianBlur(small, 3), cv2.COLOR_RGB2Lab).astype(np.float32)
    quads = [line.quad for line in lines]
    heights = np.array([_line_height(q) for q in quads])
    h = float(np.median(heights))
    # Without an opening the board's region keeps the thin strips between rows; with one,
    # a board that touches something of its colour comes apart from it.
    regions = _regions(lab, quads, (0, max(3, int(round(0.25 * h)) | 1)))
    areas = np.array([abs(cv2.contourArea(np.asarray(q, np.float32))) for q in quads])
    found = _board_mask(regions, heights, areas, max(3, int(round(0.6 * h)) | 1), lab)
    if found is None:
        return whole
    mask, on_board = found
    quad = (fit_quad(mask) + 0.5) / scale - 0.5
    if cv2.contourArea(quad.astype(np.float32)) > _WHOLE_IMAGE * width * height:
        return whole
    top, bottom = np.linalg.norm(quad[1] - quad[0]), np.linalg.norm(quad[2] - quad[3])
    left, right = np.linalg.norm(quad[3] - quad[0]), np.linalg.norm(quad[2] - quad[1])
    board_w, board_h = max(8.0, (top + bottom) / 2), max(8.0, (left + right) / 2)
    mx, my = _CROP_MARGIN * board_w, _CROP_MARGIN * board_h
    out_w, out_h = int(round(board_w + 2 * mx)), int(round(board_h + 2 * my))
    # Board corners (pixel edges) land mx, my inside the crop's edges.
    target = np.array([[mx, my], [mx + board_w, my], [mx + board_w, my + board_h], [mx, my + board_h]], np.float32) - 0.5
    warp = cv2.getPerspectiveTransform(quad.astype(np.float32), target)
    frontal = cv2.warpPerspective(image, warp, (out_w, out_h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return BoardCrop(image=frontal, quad=quad, status=BoardFind.BOARD, lines=len(on_board))
