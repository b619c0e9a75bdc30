"""Open-vocabulary sign and structure detection: GroundingDINO and OWLv2 (transformers).

Signs are found with the prompt ``"sign"``; structures with the sign dictionary's structure
classes (:class:`~signscene.instructions.StructureClass`: escalator, stairs, lift,
travelator), so a detector can only return labels the fusion knows. Each class has its own
score threshold (a threshold that suits signs in a bright station does not suit lifts in a
dim car park).

Outputs follow :mod:`signscene.perception.base`: boxes are xyxy float pixels of the
original RGB image (whatever the processor resized it to), clipped to the image; the mask is
the filled box, because a detector has no mask. Run a mask refiner (``--masks sam2``) for
real masks; until then the detection's backend string ends in ``(box-mask)``.

Example:
    >>> from signscene.perception import create
    >>> detector = create("signs", "grounding-dino", models_dir="/models", thresholds="sign=0.35")  # doctest: +SKIP
"""

from __future__ import annotations

import abc
import logging
import os
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np

from signscene.errors import BackendError, ConfigError
from signscene.instructions import StructureClass
from signscene.perception.base import SIGN_LABEL
from signscene.perception.models.common import (
    ModelSpec,
    StageTimer,
    check_batch_size,
    choose_device,
    choose_dtype,
    chunks,
    load_pretrained,
    parse_thresholds,
    resolve_model_dir,
    to_device,
)
from signscene.types import Detection, Frame

__all__ = [
    "STRUCTURE_VOCABULARY",
    "GroundingDinoSignDetector",
    "GroundingDinoStructureDetector",
    "Owlv2SignDetector",
    "Owlv2StructureDetector",
    "box_mask",
    "nms",
]

log = logging.getLogger(__name__)

STRUCTURE_VOCABULARY: tuple[str, ...] = tuple(c.value for c in StructureClass)
"""Structure classes prompted for, drawn from the instruction dictionary."""

GROUNDING_DINO = ModelSpec(
    folder="grounding-dino-tiny", hub_id="IDEA-Research/grounding-dino-tiny", description="GroundingDINO detector"
)
OWLV2 = ModelSpec(
    folder="owlv2-base-patch16-ensemble", hub_id="google/owlv2-base-patch16-ensemble", description="OWLv2 detector"
)


def box_mask(box_xyxy: tuple[float, float, float, float], width: int, height: int) -> np.ndarray:
    """(height, width) bool mask of the pixels whose centres lie in the box (at least one pixel).

    >>> box_mask((1.0, 0.0, 3.0, 2.0), 4, 3).astype(int).tolist()
    [[0, 1, 1, 0], [0, 1, 1, 0], [0, 0, 0, 0]]
    """
    x0, y0, x1, y1 = box_xyxy
    c0 = min(max(int(np.floor(x0 + 0.5)), 0), width - 1)
    r0 = min(max(int(np.floor(y0 + 0.5)), 0), height - 1)
    c1 = min(max(int(np.floor(x1 + 0.5)), c0 + 1), width)
    r1 = min(max(int(np.floor(y1 + 0.5)), r0 + 1), height)
    mask = np.zeros((height, width), bool)
    mask[r0:r1, c0:c1] = True
    return mask


def nms(boxes: np.ndarray, scores: np.ndarray, iou_threshold: float) -> np.ndarray:
    """Indices kept by greedy non-maximum suppression, best score first.

    Args:
        boxes: (N, 4) xyxy pixels.
        scores: (N,) scores.
        iou_threshold: a box overlapping a kept one by more than this IoU is dropped.
    """
    order = np.argsort(-scores, kind="stable")
    area = np.clip(boxes[:, 2] - boxes[:, 0], 0, None) * np.clip(boxes[:, 3] - boxes[:, 1], 0, None)
    keep: list[int] = []
    while order.size:
        best, rest = order[0], order[1:]
        keep.append(int(best))
        ix = np.clip(np.minimum(boxes[best, 2], boxes[rest, 2]) - np.maximum(boxes[best, 0], boxes[rest, 0]), 0, None)
        iy = np.clip(np.minimum(boxes[best, 3], boxes[rest, 3]) - np.maximum(boxes[best, 1], boxes[rest, 1]), 0, None)
        inter = ix * iy
        iou = inter / np.maximum(area[best] + area[rest] - inter, 1e-12)
        order = rest[iou <= iou_threshold]
    return np.asarray(keep, dtype=np.int64)


class _ZeroShotDetector(abc.ABC):
    """Shared loading, batching, thresholds, NMS and conversion to Detections.

    Subclasses say which model they load (``SPEC``, ``FAMILY``), which labels they prompt
    for (``LABELS``), how to make the model inputs, and how to read boxes in original pixels
    and per-class scores from its outputs.
    """

    SPEC: ClassVar[ModelSpec]
    FAMILY: ClassVar[str]
    LABELS: ClassVar[tuple[str, ...]]
    DEFAULT_THRESHOLD: ClassVar[float] = 0.3

    def __init__(
        self,
        *,
        models_dir: str | os.PathLike[str] | None = None,
        model: str | None = None,
        threshold: float | None = None,
        thresholds: Mapping[str, float] | str | None = None,
        prompts: Mapping[str, str] | None = None,
        nms_iou: float = 0.5,
        max_detections: int = 50,
        device: str = "auto",
        dtype: str = "auto",
        batch_size: int = 4,
    ) -> None:
        """Load the model from its local folder.

        Args:
            models_dir: Folder of model folders; default ``$SIGNSCENE_MODELS``.
            model: Sub-folder name or path of the model folder (default: the hub model's name).
            threshold: Score threshold of every class not in ``thresholds``.
            thresholds: Per-class thresholds, ``{"stairs": 0.4}`` or ``"stairs=0.4,lift=0.25"``.
            prompts: Text prompted for a class instead of its label, e.g. ``{"lift": "elevator"}``.
            nms_iou: Per-class non-maximum suppression IoU.
            max_detections: At most this many detections per frame (best first).
            device: ``"auto"`` (CUDA if present), ``"cpu"``, ``"cuda:N"``.
            dtype: ``"auto"`` (float16 on CUDA, float32 on CPU), ``"float32"``, ``"float16"``, ``"bfloat16"``.
            batch_size: Frames per forward pass in :meth:`detect_batch`.
        """
        default = self.DEFAULT_THRESHOLD if threshold is None else float(threshold)
        self.thresholds = parse_thresholds(thresholds, labels=self.LABELS, default=default)
        prompts = dict(prompts or {})
        unknown = sorted(set(prompts) - set(self.LABELS))
        if unknown:
            raise ConfigError(f"prompts for unknown class(es) {', '.join(unknown)}; classes: {', '.join(self.LABELS)}")
        self.prompts = tuple(str(prompts.get(label, label)).strip().lower() for label in self.LABELS)
        if not 0.0 <= nms_iou <= 1.0:
            raise ConfigError(f"nms_iou must be in [0, 1], got {nms_iou}")
        if int(max_detections) < 1:
            raise ConfigError(f"max_detections must be >= 1, got {max_detections}")
        self.nms_iou = float(nms_iou)
        self.max_detections = int(max_detections)
        self.batch_size = check_batch_size(batch_size)
        self.folder = resolve_model_dir(model, models_dir, spec=self.SPEC)
        self.device = choose_device(device)
        self.dtype = choose_dtype(dtype, self.device)
        self.timer = StageTimer()
        self.processor, self.model = self._load()
        self.model.to(device=self.device, dtype=self.dtype).eval()
        self.backend = f"{self.FAMILY}(box-mask)"
        log.info("%s: loaded %s on %s (%s)", self.FAMILY, self.folder, self.device, self.dtype)

    def _load(self) -> tuple[Any, Any]:
        from transformers import AutoModelForZeroShotObjectDetection, AutoProcessor

        processor = load_pretrained(AutoProcessor, self.folder, what=f"{self.SPEC.description} processor")
        model = load_pretrained(AutoModelForZeroShotObjectDetection, self.folder, what=self.SPEC.description)
        return processor, model

    @abc.abstractmethod
    def _inputs(self, images: list[np.ndarray]) -> Any:
        """The model family's processor inputs for a batch of RGB images."""

    @abc.abstractmethod
    def _read(self, outputs: Any, inputs: Any, sizes: list[tuple[int, int]]) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per image: (Q, 4) xyxy boxes in original pixels and (Q, len(LABELS)) scores in [0, 1]."""

    def detect_batch(self, frames: Sequence[Frame]) -> list[list[Detection]]:
        """Detections of each frame, ``batch_size`` frames per forward pass.

        Returns:
            One list per frame, best score first; labels from ``LABELS``; boxes in the
            frame's RGB pixels, clipped to the image; box-filled masks.
        """
        import torch

        results: list[list[Detection]] = []
        for chunk in chunks(list(frames), self.batch_size):
            images = [f.rgb for f in chunk]
            sizes = [(int(im.shape[0]), int(im.shape[1])) for im in images]
            with self.timer.stage("preprocess"):
                inputs = self._inputs(images)
                model_inputs = to_device(inputs, self.device, self.dtype)
            with self.timer.stage("forward", self.device), torch.inference_mode():
                outputs = self.model(**model_inputs)
            with self.timer.stage("postprocess"):
                for (boxes, scores), (h, w) in zip(self._read(outputs, inputs, sizes), sizes, strict=True):
                    results.append(self._select(boxes, scores, w, h))
        return results

    def _select(self, boxes: np.ndarray, scores: np.ndarray, width: int, height: int) -> list[Detection]:
        if not np.all(np.isfinite(boxes)) or not np.all(np.isfinite(scores)):
            raise BackendError(f"{self.FAMILY} produced non-finite boxes or scores (dtype {self.dtype}); try dtype='float32'")
        label_idx = np.argmax(scores, axis=1)
        best = scores[np.arange(len(scores)), label_idx]
        limits = np.array([self.thresholds[label] for label in self.LABELS])[label_idx]
        clipped = np.column_stack(
            [np.clip(boxes[:, 0], 0, width), np.clip(boxes[:, 1], 0, height), np.clip(boxes[:, 2], 0, width), np.clip(boxes[:, 3], 0, height)]
        )
        # A box under one pixel wide or high once clipped lay off the image (models do predict those).
        big = (clipped[:, 2] - clipped[:, 0] >= 1.0) & (clipped[:, 3] - clipped[:, 1] >= 1.0)
        candidates = np.flatnonzero((best >= limits) & big)
        kept: list[int] = []
        for c in range(len(self.LABELS)):
            idx = candidates[label_idx[candidates] == c]
            if idx.size:
                kept.extend(idx[nms(clipped[idx], best[idx], self.nms_iou)].tolist())
        kept.sort(key=lambda i: (-best[i], i))
        detections = []
        for i in kept[: self.max_detections]:
            box = tuple(float(v) for v in clipped[i])
            detections.append(
                Detection(
                    label=self.LABELS[label_idx[i]],
                    box_xyxy=box,  # type: ignore[arg-type]
                    score=float(np.clip(best[i], 0.0, 1.0)),
                    backend=self.backend,
                    mask=box_mask(box, width, height),  # type: ignore[arg-type]
                )
            )
        return detections


class _GroundingDino(_ZeroShotDetector):
    SPEC = GROUNDING_DINO
    FAMILY = "grounding-dino"

    @property
    def text(self) -> str:
        """The prompt: classes separated by dots, as GroundingDINO was trained (and its processor merges labels)."""
        return ". ".join(self.prompts) + "."

    def _inputs(self, images: list[np.ndarray]) -> Any:
        return self.processor(images=images, text=[self.text] * len(images), return_tensors="pt")

    def _spans(self, input_ids: list[int]) -> list[list[int]]:
        """Token positions of each class's phrase in the prompt's token ids (cached per prompt)."""
        cache: dict[tuple[int, ...], list[list[int]]] = self.__dict__.setdefault("_span_cache", {})
        key = tuple(input_ids)
        if key not in cache:
            cache[key] = self._find_spans(input_ids)
        return cache[key]

    def _find_spans(self, input_ids: list[int]) -> list[list[int]]:
        spans = []
        for label, prompt in zip(self.LABELS, self.prompts, strict=True):
            phrase = self.processor.tokenizer(prompt, add_special_tokens=False)["input_ids"]
            starts = [i for i in range(len(input_ids) - len(phrase) + 1) if input_ids[i : i + len(phrase)] == phrase]
            if not phrase or not starts:
                raise BackendError(f"{self.FAMILY}: the tokenizer in {self.folder} does not reproduce the prompt of {label!r}")
            spans.append(list(range(starts[0], starts[0] + len(phrase))))
        return spans

    def _read(self, outputs: Any, inputs: Any, sizes: list[tuple[int, int]]) -> list[tuple[np.ndarray, np.ndarray]]:
        import torch

        logits = outputs.logits.float()
        probs = torch.sigmoid(logits).cpu().numpy()  # (B, Q, max_text_len), one column per token
        cxcywh = outputs.pred_boxes.float().cpu().numpy()  # (B, Q, 4), fractions of the unpadded image
        out = []
        for b, (h, w) in enumerate(sizes):
            spans = self._spans(inputs["input_ids"][b].tolist())
            scores = np.stack([probs[b][:, span].max(axis=1) for span in spans], axis=1)
            cx, cy, bw, bh = cxcywh[b].T
            boxes = np.stack([(cx - bw / 2) * w, (cy - bh / 2) * h, (cx + bw / 2) * w, (cy + bh / 2) * h], axis=1)
            out.append((boxes.astype(np.float64), scores.astype(np.float64)))
        return out


class _Owlv2(_ZeroShotDetector):
    SPEC = OWLV2
    FAMILY = "owlv2"
    DEFAULT_THRESHOLD = 0.2

    def _inputs(self, images: list[np.ndarray]) -> Any:
        return self.processor(text=[list(self.prompts)] * len(images), images=images, return_tensors="pt")

    def _read(self, outputs: Any, inputs: Any, sizes: list[tuple[int, int]]) -> list[tuple[np.ndarray, np.ndarray]]:
        import torch

        outputs.logits = outputs.logits.float()
        outputs.pred_boxes = outputs.pred_boxes.float()
        # The processor pads each image to a square before resizing; its post-processing
        # scales boxes by the padded size, which gives original pixels. threshold=-1 keeps
        # every query in order, so the rows line up with the per-class logits.
        posted = self.processor.post_process_grounded_object_detection(outputs, threshold=-1.0, target_sizes=sizes)
        scores = torch.sigmoid(outputs.logits).cpu().numpy()
        return [(p["boxes"].cpu().numpy().astype(np.float64), scores[b].astype(np.float64)) for b, p in enumerate(posted)]


class GroundingDinoSignDetector(_GroundingDino):
    """Sign boards from GroundingDINO prompted with ``"sign"`` (options: see ``__init__``)."""

    LABELS = (SIGN_LABEL,)

    def detect_signs(self, frame: Frame) -> list[Detection]:
        """Sign boards in ``frame``, best first (label ``"sign"``, no text)."""
        return self.detect_batch([frame])[0]

    def detect_signs_batch(self, frames: Sequence[Frame]) -> list[list[Detection]]:
        """:meth:`detect_signs` of many frames, batched."""
        return self.detect_batch(frames)


class GroundingDinoStructureDetector(_GroundingDino):
    """Escalators, stairs, lifts and travelators from GroundingDINO."""

    LABELS = STRUCTURE_VOCABULARY
    DEFAULT_THRESHOLD = 0.35

    def detect_structures(self, frame: Frame) -> list[Detection]:
        """Structures in ``frame``, best first, labelled with :data:`STRUCTURE_VOCABULARY`."""
        return self.detect_batch([frame])[0]

    def detect_structures_batch(self, frames: Sequence[Frame]) -> list[list[Detection]]:
        """:meth:`detect_structures` of many frames, batched."""
        return self.detect_batch(frames)


class Owlv2SignDetector(_Owlv2):
    """Sign boards from OWLv2 prompted with ``"sign"``."""

    LABELS = (SIGN_LABEL,)

    def detect_signs(self, frame: Frame) -> list[Detection]:
        """Sign boards in ``frame``, best first (label ``"sign"``, no text)."""
        return self.detect_batch([frame])[0]

    def detect_signs_batch(self, frames: Sequence[Frame]) -> list[list[Detection]]:
        """:meth:`detect_signs` of many frames, batched."""
        return self.detect_batch(frames)


class Owlv2StructureDetector(_Owlv2):
    """Escalators, stairs, lifts and travelators from OWLv2."""

    LABELS = STRUCTURE_VOCABULARY

    def detect_structures(self, frame: Frame) -> list[Detection]:
        """Structures in ``frame``, best first, labelled with :data:`STRUCTURE_VOCABULARY`."""
        return self.detect_batch([frame])[0]

    def detect_structures_batch(self, frames: Sequence[Frame]) -> list[list[Detection]]:
        """:meth:`detect_structures` of many frames, batched."""
        return self.detect_batch(frames)
