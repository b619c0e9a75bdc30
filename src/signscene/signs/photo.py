"""Parse one sign from an image file's pixels: a frontal crop, or a photo with one board.

This is the library side of ``signscene parse IMAGE``: :func:`parse_sign_image` finds the
board (:func:`find_board`), warps it to a frontal view when its outline is a clear
quadrilateral, and runs a parser on it (by default the offline one).

A board is found from its text: around each detected text line, the board colour is the
median colour of a thin ring outside the line's box, and the board is the connected region
of that colour (holes filled). Regions that run into the image border are surroundings (a
wall, a poster's page), not a board, unless every region does, in which case the image is
taken to be a crop of the board already.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from PIL import Image

from signscene.errors import DataError
from signscene.signs.base import ParseResult, SignParser, check_sign_image
from signscene.signs.ocr import RapidOcrEngine

__all__ = ["BoardCrop", "find_board", "load_rgb", "parse_sign_image"]

_ANALYSIS_MAX_SIDE = 960
_WHOLE_IMAGE = 0.7
"""A board covering more than this share of the image is taken to be the whole image."""
_COLOUR_TOLERANCE = 24.0
"""Largest Lab distance (OpenCV 8-bit units) from the board colour within the board."""


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BoardCrop:
    """Where the board is in the image and its frontal view.

    Attributes:
        image: (h, w, 3) uint8 frontal view of the board (the whole image if no board
            outline was found, or the board fills most of the image).
        quad: (4, 2) float corners in the input image (top-left, top-right, bottom-right,
            bottom-left), or None when the whole image was kept.
    """

    image: np.ndarray
    quad: np.ndarray | None


def _order_quad(points: np.ndarray) -> np.ndarray:
    """Corners ordered top-left, top-right, bottom-right, bottom-left."""
    pts = np.asarray(points, dtype=np.float64).reshape(4, 2)
    s, d = pts.sum(axis=1), pts[:, 0] - pts[:, 1]
    return np.stack([pts[np.argmin(s)], pts[np.argmax(d)], pts[np.argmax(s)], pts[np.argmin(d)]])


def _board_mask(lab: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray | None:
    """The board-coloured region around one text line, holes filled; None if it reaches the border."""
    height, width = lab.shape[:2]
    x0, y0, x1, y1 = box
    h = max(2.0, y1 - y0)
    pad = max(2, int(round(0.35 * h)))
    ox0, oy0 = max(0, int(x0) - pad), max(0, int(y0) - pad)
    ox1, oy1 = min(width, int(np.ceil(x1)) + pad), min(height, int(np.ceil(y1)) + pad)
    ring = np.ones((oy1 - oy0, ox1 - ox0), bool)
    ring[max(0, int(y0) - oy0) : max(0, int(np.ceil(y1)) - oy0), max(0, int(x0) - ox0) : max(0, int(np.ceil(x1)) - ox0)] = False
    samples = lab[oy0:oy1, ox0:ox1][ring]
    if len(samples) < 8:
        return None
    board = np.median(samples, axis=0)
    near = (np.linalg.norm(lab - board, axis=2) < _COLOUR_TOLERANCE).astype(np.uint8)
    count, labels = cv2.connectedComponents(near, connectivity=4)
    ring_labels = labels[oy0:oy1, ox0:ox1][ring]
    ring_labels = ring_labels[ring_labels > 0]
    if len(ring_labels) == 0:
        return None
    region = labels == np.bincount(ring_labels).argmax()
    ys, xs = np.nonzero(region)
    if ys.min() == 0 or xs.min() == 0 or ys.max() == height - 1 or xs.max() == width - 1:
        return None
    filled = np.zeros((height, width), np.uint8)
    contours, _ = cv2.findContours(region.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    return filled.astype(bool)


def find_board(image: np.ndarray, *, ocr: RapidOcrEngine | None = None) -> BoardCrop:
    """Find the one sign board in a photo and return its frontal view.

    Args:
        image: (H, W, 3) uint8 RGB photo or crop.
        ocr: Text detector to use (default: a new single-threaded rapidocr engine).

    Returns:
        The board crop; the whole image when no board outline stands out (a frontal crop).
    """
    image = check_sign_image(image)
    engine = ocr if ocr is not None else RapidOcrEngine(det_max_side=_ANALYSIS_MAX_SIDE)
    scale = min(1.0, _ANALYSIS_MAX_SIDE / max(image.shape[:2]))
    small = image
    if scale < 1.0:
        small = cv2.resize(image, (round(image.shape[1] * scale), round(image.shape[0] * scale)), interpolation=cv2.INTER_AREA)
    lines = engine.detect(small)
    if not lines:
        return BoardCrop(image=image, quad=None)
    lab = cv2.cvtColor(cv2.medianBlur(small, 3), cv2.COLOR_RGB2Lab).astype(np.float32)
    union = np.zeros(small.shape[:2], bool)
    for line in lines:
        mask = _board_mask(lab, line.box_xyxy)
        if mask is not None:
            union |= mask
    if not union.any():
        return BoardCrop(image=image, quad=None)
    h = float(np.median([line.box_xyxy[3] - line.box_xyxy[1] for line in lines]))
    k = max(3, int(round(0.6 * h)) | 1)
    closed = cv2.morphologyEx(union.astype(np.uint8), cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_RECT, (k, k)))
    contours, _ = cv2.findContours(closed, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    contour = max(contours, key=cv2.contourArea)
    hull = cv2.convexHull(contour)
    approx = cv2.approxPolyDP(hull, 0.02 * cv2.arcLength(hull, True), True)
    if len(approx) == 4:
        quad = _order_quad(approx.reshape(4, 2))
    else:
        quad = _order_quad(cv2.boxPoints(cv2.minAreaRect(hull)))
    quad = (quad + 0.5) / scale - 0.5
    height, width = image.shape[:2]
    if cv2.contourArea(quad.astype(np.float32)) > _WHOLE_IMAGE * width * height:
        return BoardCrop(image=image, quad=None)  # the image is a crop of the board already
    centre = quad.mean(axis=0)
    quad = centre + (quad - centre) * 1.03
    quad = np.clip(quad, [-0.5, -0.5], [width - 0.5, height - 0.5])
    top, bottom = np.linalg.norm(quad[1] - quad[0]), np.linalg.norm(quad[2] - quad[3])
    left, right = np.linalg.norm(quad[3] - quad[0]), np.linalg.norm(quad[2] - quad[1])
    out_w, out_h = max(8, int(round((top + bottom) / 2))), max(8, int(round((left + right) / 2)))
    target = np.array([[0, 0], [out_w - 1, 0], [out_w - 1, out_h - 1], [0, out_h - 1]], np.float32)
    warp = cv2.getPerspectiveTransform(quad.astype(np.float32), target)
    frontal = cv2.warpPerspective(image, warp, (out_w, out_h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return BoardCrop(image=frontal, quad=quad)


def load_rgb(path: str | Path) -> np.ndarray:
    """Read an image file as (H, W, 3) uint8 RGB (alpha dropped, grey expanded).

    Raises:
        DataError: The file is missing or not an image.
    """
    try:
        with Image.open(path) as img:
            return np.asarray(img.convert("RGB"), dtype=np.uint8).copy()
    except FileNotFoundError as exc:
        raise DataError("image file not found", path=path) from exc
    except (OSError, ValueError) as exc:
        raise DataError(f"cannot read the image ({exc})", path=path) from exc


def parse_sign_image(
    image: np.ndarray | str | Path, parser: SignParser | None = None, *, find: bool = True
) -> ParseResult:
    """Parse the sign in an image: a frontal crop, or a photo with one board in it.

    This is what ``signscene parse IMAGE`` runs. The board is located first (see
    :func:`find_board`; ``find=False`` parses the image as it is). The result's cues are
    the sign's (location, instruction) pairs in reading order; ``failures`` says what could
    not be read; ``to_json_dict()`` gives the CLI's JSON.

    Args:
        image: (H, W, 3) uint8 RGB, or the path of an image file.
        parser: The sign parser (default: :class:`~signscene.signs.offline.OfflineSignParser`).
        find: Look for the board in the image first.

    Returns:
        The parse. Its cues are untrusted text (locations) with checked instructions.

    Example:
        >>> import numpy as np
        >>> parse_sign_image(np.full((64, 64, 3), 255, np.uint8)).cues
        ()
    """
    if isinstance(image, str | Path):
        image = load_rgb(image)
    image = check_sign_image(image)
    if parser is None:
        from signscene.signs.offline import OfflineSignParser

        parser = OfflineSignParser()
    ocr = getattr(parser, "ocr", None)
    crop = find_board(image, ocr=ocr if isinstance(ocr, RapidOcrEngine) else None).image if find else image
    return parser.parse(crop)
