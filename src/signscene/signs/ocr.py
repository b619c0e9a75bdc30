"""Text detection and recognition with rapidocr, configured never to download anything.

rapidocr 3.10 ships its ONNX models (PP-OCRv6 small detector and recogniser) in the wheel;
we point it at them explicitly, turn the angle classifier off (signs are upright after
rectification), give it matplotlib's DejaVu Sans so it never fetches a font, and pin
onnxruntime's thread counts. The engine is built on first use, not at import.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from signscene.errors import BackendError, ConfigError
from signscene.symbols import font_path

__all__ = ["DetectedText", "RapidOcrEngine", "RecognizedText"]

log = logging.getLogger(__name__)

_DET_MODEL = "PP-OCRv6_det_small.onnx"
_REC_MODEL = "PP-OCRv6_rec_small.onnx"


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class DetectedText:
    """One text line found by the detector.

    Attributes:
        quad: (4, 2) float32 corners (x, y) in image pixels, clockwise from top-left.
        score: Detector confidence in [0, 1].
    """

    quad: np.ndarray
    score: float

    @property
    def box_xyxy(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounds of the quad, pixels."""
        q = self.quad
        return float(q[:, 0].min()), float(q[:, 1].min()), float(q[:, 0].max()), float(q[:, 1].max())


@dataclass(frozen=True, slots=True, kw_only=True)
class RecognizedText:
    """The text of one line crop and the recogniser's confidence in [0, 1]."""

    text: str
    score: float


class RapidOcrEngine:
    """rapidocr's detector and recogniser on RGB images, offline and single-threaded by default.

    Args:
        det_max_side: The detector sees the image shrunk so that its long side is at most
            this (rapidocr ``Det.limit_side_len`` with ``limit_type="max"``).
        box_thresh: Detector box score threshold (``Det.box_thresh``).
        num_threads: onnxruntime intra- and inter-op threads (1: one core per parse).
    """

    def __init__(self, *, det_max_side: int = 640, box_thresh: float = 0.5, num_threads: int = 1) -> None:
        if det_max_side < 32:
            raise ConfigError(f"det_max_side must be at least 32, got {det_max_side}")
        if not 0.0 < box_thresh < 1.0:
            raise ConfigError(f"box_thresh must be in (0, 1), got {box_thresh}")
        if num_threads < 1 and num_threads != -1:
            raise ConfigError(f"num_threads must be positive (or -1: onnxruntime decides), got {num_threads}")
        self.det_max_side = int(det_max_side)
        self.box_thresh = float(box_thresh)
        self.num_threads = int(num_threads)
        self._engine: Any = None
        self._lock = threading.Lock()

    def _get(self) -> Any:
        with self._lock:
            if self._engine is None:
                self._engine = self._build()
            return self._engine

    def _build(self) -> Any:
        try:
            import rapidocr
            from rapidocr import RapidOCR
        except ImportError as exc:
            raise BackendError(
                f"the offline sign parser needs rapidocr and onnxruntime ({exc}); "
                "pip install rapidocr==3.10.0 onnxruntime"
            ) from exc
        models = Path(rapidocr.__file__).parent / "models"
        paths = {name: models / name for name in (_DET_MODEL, _REC_MODEL)}
        missing = [str(p) for p in paths.values() if not p.is_file()]
        if missing:
            # Without the files rapidocr would download them; we never let it.
            raise BackendError(
                f"rapidocr's bundled ONNX models are missing ({', '.join(missing)}); "
                "reinstall the wheel: pip install --force-reinstall rapidocr==3.10.0"
            )
        params = {
            "Global.use_cls": False,
            "Global.log_level": "error",
            "Global.font_path": str(font_path()),
            "Global.text_score": 0.0,
            "Det.model_path": str(paths[_DET_MODEL]),
            "Det.limit_type": "max",
            "Det.limit_side_len": self.det_max_side,
            "Det.box_thresh": self.box_thresh,
            "Rec.model_path": str(paths[_REC_MODEL]),
            "EngineConfig.onnxruntime.intra_op_num_threads": self.num_threads,
            "EngineConfig.onnxruntime.inter_op_num_threads": self.num_threads,
        }
        log.debug("building rapidocr engine with %s", params)
        return RapidOCR(params=params)

    def detect(self, rgb: np.ndarray) -> list[DetectedText]:
        """Text lines of an (H, W, 3) uint8 RGB image, in the detector's order."""
        if rgb.ndim != 3 or min(rgb.shape[:2]) < 8 or int(rgb.max()) == int(rgb.min()):
            return []
        bgr = np.ascontiguousarray(rgb[..., ::-1])  # rapidocr's models take OpenCV channel order
        out = self._get()(bgr, use_det=True, use_cls=False, use_rec=False)
        boxes = getattr(out, "boxes", None)
        if boxes is None or len(boxes) == 0:
            return []
        quads = np.asarray(boxes, dtype=np.float32).reshape(-1, 4, 2)
        scores = [min(1.0, max(0.0, float(s))) for s in out.scores]
        return [DetectedText(quad=q, score=s) for q, s in zip(quads, scores, strict=True)]

    def recognize(self, crops: Sequence[np.ndarray]) -> list[RecognizedText]:
        """Read each (h, w, 3) uint8 RGB line crop; one result per crop, in order."""
        if not crops:
            return []
        from rapidocr.main import RapidOCRError

        bgr = [np.ascontiguousarray(c[..., ::-1]) for c in crops]
        try:
            rec = self._get().recognize_txt(bgr)
        except RapidOCRError:
            return [RecognizedText(text="", score=0.0) for _ in crops]
        return [
            RecognizedText(text=str(t), score=min(1.0, max(0.0, float(s))))
            for t, s in zip(rec.txts, rec.scores, strict=True)
        ]
