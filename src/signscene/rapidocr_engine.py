"""One place that builds rapidocr engines: bundled models only, never a download.

Both the OCR sign detector (``perception``) and the offline sign parser (``signs``) use it.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from signscene.errors import BackendError

__all__ = ["DET_MODEL", "REC_MODEL", "create_rapidocr"]

log = logging.getLogger(__name__)

DET_MODEL = "PP-OCRv6_det_small.onnx"
REC_MODEL = "PP-OCRv6_rec_small.onnx"


def create_rapidocr(
    *, user: str, det_max_side: int, box_thresh: float, num_threads: int, text_score: float, use_rec: bool = True
) -> Any:
    """A ``rapidocr.RapidOCR`` on the wheel's own ONNX models, no angle classifier, local font.

    Args:
        user: what needs it, for the error message (e.g. "the 'ocr' sign detector").
        det_max_side: images are shrunk to this long side for text detection.
        box_thresh: detection box threshold.
        num_threads: onnxruntime threads (intra and inter op); -1 lets onnxruntime decide,
            except in a worker process of a multi-process executor, where it means 1
            (:func:`signscene.parallel.in_worker_process`).
        text_score: lines recognised with a lower score are dropped by rapidocr.
        use_rec: load the recogniser too.

    Raises:
        BackendError: rapidocr/onnxruntime missing, or the bundled models missing (rapidocr
            would then try to download them; we never let it).
    """
    try:
        import rapidocr
        from rapidocr import RapidOCR
    except ImportError as exc:
        raise BackendError(
            f"{user} needs rapidocr and onnxruntime ({exc}); pip install rapidocr==3.10.0 onnxruntime "
            "(they are core dependencies of signscene)"
        ) from exc
    models = Path(rapidocr.__file__).parent / "models"
    paths = {name: models / name for name in (DET_MODEL, REC_MODEL)}
    missing = [str(p) for p in paths.values() if not p.is_file()]
    if missing:
        raise BackendError(
            f"rapidocr's bundled ONNX models are missing ({', '.join(missing)}); "
            "reinstall the pinned wheel: pip install --force-reinstall rapidocr==3.10.0"
        )
    from signscene.assets.fonts import font_path
    from signscene.parallel import in_worker_process

    if num_threads == -1 and in_worker_process():
        num_threads = 1

    params = {
        "Global.use_cls": False,
        "Global.use_rec": use_rec,
        "Global.log_level": "error",
        "Global.font_path": str(font_path()),
        "Global.text_score": text_score,
        "Det.model_path": str(paths[DET_MODEL]),
        "Det.limit_type": "max",
        "Det.limit_side_len": det_max_side,
        "Det.box_thresh": box_thresh,
        "Rec.model_path": str(paths[REC_MODEL]),
        "EngineConfig.onnxruntime.intra_op_num_threads": num_threads,
        "EngineConfig.onnxruntime.inter_op_num_threads": num_threads,
    }
    log.debug("building rapidocr engine for %s with %s", user, params)
    return RapidOCR(params=params)
