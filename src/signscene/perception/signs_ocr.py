"""Sign boards from OCR text detection plus board colour evidence (no learned sign detector).

rapidocr's text detector (its ONNX model ships in the wheel; run on the luminance image)
finds text lines. A sign board is the roughly uniform-colour region that encloses text and
stops before its surroundings do. For each line, the board colour is the median Lab colour
inside the line's box; the connected pixels of that colour, not crossing luminance edges
(a board's outline bounds it even on a wall of nearly its colour), are grown in a window of
3, then 6, then 12 text heights until they stop inside it. They may run out of the image
only near the text (a board cut off by the frame). The line has board evidence when they
stop and also fill the band just outside the line's box (a board encloses its text);
otherwise (text painted on a wall, lettering on clutter, a board too far away for its
outline to show) a padded text box stands in and the detection's score is multiplied by 0.6.

Lines are one sign when one's board contains the other's centre, their boards overlap by
half, their boards abut along a shared edge (a two-tone board: a dark header bar over a
lighter body), or, when either lacks board evidence, they are laid out as one text block. Each sign's mask is the filled convex hull of its lines' boards; its text is
the recognised lines in reading order. With recognition on, a group with no board evidence
and fewer than two characters read is dropped (texture, or a lone pictogram).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from signscene.errors import BackendError, ConfigError
from signscene.perception.base import SIGN_LABEL, box_from_mask
from signscene.perception.sign_boards import Board, group_lines, hull_mask
from signscene.rapidocr_engine import create_rapidocr
from signscene.types import Detection, Frame

__all__ = ["OcrSignDetector", "TextLine"]

log = logging.getLogger(__name__)

_NO_BOARD_SCORE_FACTOR = 0.6
_ANALYSIS_MAX_SIDE = 1280
_BAND_FRACTION = 0.2
_MIN_RING_COVER = 0.6
_FIRST_GROWTH = 3.0
_EDGE_LOW, _EDGE_HIGH = 20, 60


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class TextLine:
    """One detected text line.

    Attributes:
        quad: (4, 2) float32 corner pixels (x, y) of the RGB image, clockwise from top-left.
        score: text detector confidence in [0, 1].
        text: recognised text, empty when not recognised or below ``min_text_score``.
    """

    quad: np.ndarray
    score: float
    text: str = ""

    @property
    def height(self) -> float:
        """Mean length of the quad's shorter pair of sides (the text height), pixels."""
        return _quad_height(self.quad)

    @property
    def centre(self) -> np.ndarray:
        return self.quad.mean(axis=0)


def _quad_height(q: np.ndarray) -> float:
    side_a = (np.linalg.norm(q[1] - q[0]) + np.linalg.norm(q[2] - q[3])) / 2
    side_b = (np.linalg.norm(q[3] - q[0]) + np.linalg.norm(q[2] - q[1])) / 2
    return float(min(side_a, side_b))


class OcrSignDetector:
    """Sign boards around OCR text lines, each with its mask and (optionally) its text.

    Args:
        recognize: Read text where it decides: a group of lines without board evidence is
            kept only when it reads as at least two characters (about 15 ms per line on a
            CPU core). Off, every group is kept and no text is read.
        read_all_text: Also read the lines of boards that have board evidence, for the
            detections' ``text`` (and the scene's sign text). Off by default: it changes no
            detection, costs a third of the detector's time on sign-rich frames, and the
            sign parser reads each board's best views anyway.
        det_max_side: The text detector sees the image scaled so its longer side is at most
            this (smaller is faster, larger finds smaller text).
        box_thresh: Text detector box score threshold (rapidocr ``Det.box_thresh``).
        min_text_score: Recognised lines below this recognition score contribute no text.
        min_text_height_px: Text lines lower than this are ignored.
        board_color_tolerance: Largest Lab distance (OpenCV 8-bit units) from the board colour
            for a pixel to belong to the board.
        max_board_growth: The board may extend at most this many text heights beyond its text.
        detect_in_grey: Run the text detector on the luminance image. Signage is designed
            with luminance contrast, and the detector then misses far less text in scenes
            dominated by one hue (text on green boards among vegetation: 0.58 -> 0.83 of
            outdoor sign views found in the simulator).
        num_threads: onnxruntime intra-op threads; -1 lets onnxruntime decide.
    """

    name = "ocr"

    def __init__(
        self,
        *,
        recognize: bool = True,
        read_all_text: bool = False,
        det_max_side: int = 960,
        box_thresh: float = 0.5,
        min_text_score: float = 0.5,
        min_text_height_px: float = 5.0,
        board_color_tolerance: float = 20.0,
        max_board_growth: float = 12.0,
        detect_in_grey: bool = True,
        num_threads: int = -1,
    ) -> None:
        if det_max_side < 32:
            raise ConfigError(f"det_max_side must be at least 32, got {det_max_side}")
        if not 0 < box_thresh < 1 or not 0 <= min_text_score <= 1:
            raise ConfigError("box_thresh must be in (0, 1) and min_text_score in [0, 1]")
        if not board_color_tolerance > 0 or not max_board_growth > 0:
            raise ConfigError("board_color_tolerance and max_board_growth must be positive")
        self.recognize = bool(recognize)
        self.read_all_text = bool(read_all_text)
        self.det_max_side = int(det_max_side)
        self.min_text_score = float(min_text_score)
        self.min_text_height_px = float(min_text_height_px)
        self.board_color_tolerance = float(board_color_tolerance)
        self.max_board_growth = float(max_board_growth)
        self.detect_in_grey = bool(detect_in_grey)
        self._engine = self._make_engine(box_thresh=float(box_thresh), num_threads=int(num_threads))

    def _make_engine(self, *, box_thresh: float, num_threads: int) -> Any:
        return create_rapidocr(
            user="the 'ocr' sign detector", det_max_side=self.det_max_side, box_thresh=box_thresh,
            num_threads=num_threads, text_score=self.min_text_score, use_rec=self.recognize,
        )

    def read_lines(self, rgb: np.ndarray) -> list[TextLine]:
        """Text lines of an (H, W, 3) uint8 RGB image, in the detector's order, each read
        when ``recognize`` is on."""
        lines = self._find_lines(rgb)
        if self.recognize and lines:
            lines = self._read_text(np.ascontiguousarray(rgb[..., ::-1]), lines)
        return lines

    def _find_lines(self, rgb: np.ndarray) -> list[TextLine]:
        """Text lines of an (H, W, 3) uint8 RGB image, not read."""
        if rgb.ndim != 3 or min(rgb.shape[:2]) < 8 or int(rgb.max()) == int(rgb.min()):
            return []
        bgr = np.ascontiguousarray(rgb[..., ::-1])  # rapidocr's models take OpenCV channel order
        det_input = bgr
        if self.detect_in_grey:
            det_input = cv2.cvtColor(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), cv2.COLOR_GRAY2BGR)
        det = self._run(lambda: self._engine(det_input, use_det=True, use_cls=False, use_rec=False))
        if getattr(det, "boxes", None) is None or len(det.boxes) == 0:
            return []
        quads = np.asarray(det.boxes, dtype=np.float32).reshape(-1, 4, 2)
        lines = [
            TextLine(quad=q, score=min(1.0, max(0.0, float(s))))
            for q, s in zip(quads, det.scores, strict=True)
            if _quad_height(q) >= self.min_text_height_px
        ]
        return lines

    @staticmethod
    def _run(call: Callable[[], Any]) -> Any:
        """Call into rapidocr, turning its failures (bad image sizes, onnxruntime errors) into BackendError."""
        from onnxruntime.capi.onnxruntime_pybind11_state import Fail, InvalidArgument, RuntimeException
        from rapidocr.ch_ppocr_det.utils import ResizeImgError
        from rapidocr.utils.load_image import LoadImageError

        try:
            return call()
        except (ResizeImgError, LoadImageError, Fail, InvalidArgument, RuntimeException) as exc:
            raise BackendError(f"the 'ocr' sign detector's rapidocr call failed: {exc!r}") from exc

    def _read_text(self, bgr: np.ndarray, lines: list[TextLine]) -> list[TextLine]:
        crops = [_crop_quad(bgr, line.quad) for line in lines]
        from rapidocr.main import RapidOCRError

        try:
            rec = self._run(lambda: self._engine.recognize_txt(crops))
        except RapidOCRError:  # rapidocr's way of saying "no text in these crops"
            return lines
        out = []
        for line, text, score in zip(lines, rec.txts, rec.scores, strict=True):
            keep = float(score) >= self.min_text_score
            out.append(TextLine(quad=line.quad, score=line.score, text=text.strip() if keep else ""))
        return out

    def detect_signs(self, frame: Frame) -> list[Detection]:
        """Sign boards in ``frame``, ordered top to bottom then left to right."""
        lines = self._find_lines(frame.rgb)
        if not lines:
            return []
        h, w = frame.rgb.shape[:2]
        # Board evidence is judged on an image of bounded size; only the hulls go back to full size.
        scale = min(1.0, _ANALYSIS_MAX_SIDE / max(h, w))
        small = frame.rgb
        if scale < 1.0:
            small = cv2.resize(frame.rgb, (max(1, round(w * scale)), max(1, round(h * scale))), interpolation=cv2.INTER_AREA)
        lab_u8 = cv2.cvtColor(cv2.medianBlur(small, 3), cv2.COLOR_RGB2Lab)
        # Board outlines are edges even where the board's colour is close to its surroundings'.
        barrier = cv2.Canny(lab_u8[..., 0], _EDGE_LOW, _EDGE_HIGH) > 0
        lab = lab_u8.astype(np.float32)
        boards = [self._board_of(lab, barrier, line.quad * scale, line.height * scale) for line in lines]
        detections = []
        groups = group_lines(
            [line.centre * scale for line in lines],
            [line.height * scale for line in lines],
            [np.concatenate([line.quad.min(axis=0), line.quad.max(axis=0)]) * scale for line in lines],
            boards,
        )
        if self.recognize:
            # Only a group without board evidence needs its text (to tell words from texture).
            unread = [i for members in groups if self.read_all_text or not any(boards[i].evidence for i in members) for i in members]
            if unread:
                read = self._read_text(np.ascontiguousarray(frame.rgb[..., ::-1]), [lines[i] for i in unread])
                for i, line in zip(unread, read, strict=True):
                    lines[i] = line
        for members in groups:
            hull = hull_mask([boards[i] for i in members], scale, (h, w))
            box = box_from_mask(hull)
            if box is None:
                continue
            evidence = any(boards[i].evidence for i in members)
            score = float(np.mean([lines[i].score for i in members])) * (1.0 if evidence else _NO_BOARD_SCORE_FACTOR)
            text = "\n".join(lines[i].text for i in _reading_order(lines, members) if lines[i].text)
            if self.recognize and not evidence and len(text.strip()) < 2:
                continue  # no board, and no word read: texture, or a lone pictogram
            detections.append(
                Detection(label=SIGN_LABEL, box_xyxy=box, score=min(1.0, score), backend=self.name, mask=hull, text=text)
            )
        detections.sort(key=lambda d: (d.box_xyxy[1], d.box_xyxy[0]))
        return detections

    def _board_of(self, lab: np.ndarray, barrier: np.ndarray, quad: np.ndarray, text_height: float) -> Board:
        """The board region around one text line (quad and height in ``lab``'s pixels).

        ``barrier`` (H, W) bool marks luminance edges, which a board region never crosses.
        """
        h, w = lab.shape[:2]
        text_h = max(1.0, text_height)
        x0, y0 = np.floor(quad.min(axis=0)).astype(int)
        x1, y1 = np.ceil(quad.max(axis=0)).astype(int) + 1
        x0, y0, x1, y1 = max(0, x0), max(0, y0), min(w, x1), min(h, y1)
        if x1 <= x0 or y1 <= y0:
            return Board(x0=0, y0=0, mask=np.zeros((1, 1), np.uint8), evidence=False)
        board_colour = np.median(lab[y0:y1, x0:x1].reshape(-1, 3), axis=0)
        # Grow the search window until the board colour stops inside it (or the limit is hit).
        factor = min(_FIRST_GROWTH, self.max_board_growth)
        while True:
            grow = int(np.ceil(factor * text_h))
            wx0, wy0, wx1, wy1 = max(0, x0 - grow), max(0, y0 - grow), min(w, x1 + grow), min(h, y1 + grow)
            diff = lab[wy0:wy1, wx0:wx1] - board_colour
            similar = np.einsum("ijk,ijk->ij", diff, diff) <= self.board_color_tolerance**2
            similar = (similar & ~barrier[wy0:wy1, wx0:wx1]).astype(np.uint8)
            _, labels = cv2.connectedComponents(similar, connectivity=4)
            in_text = labels[y0 - wy0 : y1 - wy0, x0 - wx0 : x1 - wx0]
            ids, hits = np.unique(in_text[in_text > 0], return_counts=True)
            board = np.zeros_like(similar)
            if len(ids):
                board = np.isin(labels, ids[hits >= 0.2 * hits.sum()]).astype(np.uint8)
            # The board must stop before the window's edge. It may run out of the image only
            # where its text is near that border (a board cut off by the frame); reaching a
            # far border means the colour runs on (a wall, a ceiling).
            near = _FIRST_GROWTH * text_h
            leaks = bool(
                ((wy0 > 0 or y0 > near) and board[0].any())
                or ((wy1 < h or h - y1 > near) and board[-1].any())
                or ((wx0 > 0 or x0 > near) and board[:, 0].any())
                or ((wx1 < w or w - x1 > near) and board[:, -1].any())
            )
            if not leaks or not len(ids) or factor >= self.max_board_growth:
                break
            factor = min(2 * factor, self.max_board_growth)
        # A board encloses its text: the band just outside the text box is board colour too.
        band = max(1, int(round(_BAND_FRACTION * text_h)))
        bx0, by0, bx1, by1 = max(0, x0 - band), max(0, y0 - band), min(w, x1 + band), min(h, y1 + band)
        outer = board[by0 - wy0 : by1 - wy0, bx0 - wx0 : bx1 - wx0]
        ring_pixels = outer.size - (y1 - y0) * (x1 - x0)
        ring_cover = (int(outer.sum()) - int(board[y0 - wy0 : y1 - wy0, x0 - wx0 : x1 - wx0].sum())) / max(1, ring_pixels)
        log.debug("text line at (%d, %d): ring cover %.2f, leaks %s", x0, y0, ring_cover, leaks)
        if not len(ids) or leaks or ring_cover < _MIN_RING_COVER:
            pad = int(round(0.3 * text_h))
            px0, py0 = max(0, x0 - pad), max(0, y0 - pad)
            return Board(x0=px0, y0=py0, mask=np.ones((min(h, y1 + pad) - py0, min(w, x1 + pad) - px0), np.uint8), evidence=False)
        board[y0 - wy0 : y1 - wy0, x0 - wx0 : x1 - wx0] = 1
        return Board(x0=wx0, y0=wy0, mask=board, evidence=True)


def _reading_order(lines: list[TextLine], members: list[int]) -> list[int]:
    """Members top to bottom, each row left to right, without symbols read as text.

    Lines whose centres are within half a text height form a row. A one-character line that
    shares its row with other lines is an arrow or pictogram beside a caption (the
    recogniser reads it as "1" or a CJK glyph) and is left out.
    """
    by_y = sorted(members, key=lambda i: float(lines[i].centre[1]))
    rows: list[list[int]] = []
    for i in by_y:
        if rows and abs(lines[i].centre[1] - lines[rows[-1][0]].centre[1]) < 0.5 * lines[rows[-1][0]].height:
            rows[-1].append(i)
        else:
            rows.append([i])
    out = []
    for row in rows:
        row.sort(key=lambda i: float(lines[i].centre[0]))
        out.extend(i for i in row if len(row) == 1 or len(lines[i].text) > 1)
    return out


def _crop_quad(image: np.ndarray, quad: np.ndarray) -> np.ndarray:
    """The quad's content warped upright to its own size (at least 1x1)."""
    q = quad.astype(np.float32)
    width = int(max(1, round(max(np.linalg.norm(q[1] - q[0]), np.linalg.norm(q[2] - q[3])))))
    height = int(max(1, round(max(np.linalg.norm(q[3] - q[0]), np.linalg.norm(q[2] - q[1])))))
    target = np.array([[0, 0], [width, 0], [width, height], [0, height]], np.float32)
    warp = cv2.getPerspectiveTransform(q, target)
    crop = cv2.warpPerspective(image, warp, (width, height), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REPLICATE)
    if height >= 1.5 * width:  # vertical text line: rotate to reading direction
        crop = np.rot90(crop)
    return np.ascontiguousarray(crop)
