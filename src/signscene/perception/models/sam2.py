"""SAM2 (transformers ``Sam2Model``): box-prompted masks and bottom-point path masks.

* :class:`Sam2MaskRefiner` turns detector boxes into masks (one prompt box per detection,
  one image encoding per frame). A mask is kept to its box grown by ``box_margin`` so a
  stray blob elsewhere in the image cannot become part of a sign; an empty mask falls back
  to the filled box, and the detection's backend string says which happened.
* :class:`Sam2PathSegmenter` is the GeNIE recipe: positive points along the bottom of the
  image, where a robot standing on a path sees it; the mask with the best predicted IoU is
  kept, and only its connected parts that contain a seed point. A fine-tuned path model can
  be a whole model folder (``model=``) or a state dict over the base model (``checkpoint=``).

Pre- and post-processing are done here rather than by ``Sam2Processor``, whose image
processor needs torchvision (not part of the ``[models]`` extra); they follow it exactly:
resize to the model's square input size (bilinear), scale to [0, 1], normalise with the
folder's ``image_mean``/``image_std`` (ImageNet by default), prompts in input pixels, mask
logits resized bilinearly to the image and thresholded at ``mask_threshold``.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from PIL import Image

from signscene.errors import BackendError, ConfigError
from signscene.perception.models.common import (
    ModelSpec,
    StageTimer,
    check_batch_size,
    choose_device,
    choose_dtype,
    chunks,
    load_pretrained,
    resolve_model_dir,
)
from signscene.perception.models.detect import box_mask
from signscene.types import Detection, Frame

__all__ = ["Sam2MaskRefiner", "Sam2PathSegmenter", "bottom_points"]

log = logging.getLogger(__name__)

SAM2 = ModelSpec(folder="sam2.1-hiera-tiny", hub_id="facebook/sam2.1-hiera-tiny", description="SAM2 mask model")
_IMAGENET_MEAN = (0.485, 0.456, 0.406)
_IMAGENET_STD = (0.229, 0.224, 0.225)


def bottom_points(width: int, height: int, *, n_points: int, row_fraction: float, span_fraction: float) -> np.ndarray:
    """(n, 2) float (u, v) pixel prompts spread evenly along one row near the image bottom.

    >>> bottom_points(100, 50, n_points=3, row_fraction=0.9, span_fraction=0.5).tolist()
    [[25.0, 45.0], [50.0, 45.0], [75.0, 45.0]]
    """
    u = np.linspace(width * (1 - span_fraction) / 2, width * (1 + span_fraction) / 2, n_points)
    return np.column_stack([u, np.full(n_points, height * row_fraction)])


class _Sam2:
    """A loaded Sam2Model with its input size and normalisation."""

    def __init__(
        self,
        *,
        models_dir: str | os.PathLike[str] | None,
        model: str | None,
        checkpoint: str | os.PathLike[str] | None,
        mask_threshold: float,
        device: str,
        dtype: str,
    ) -> None:
        self.folder = resolve_model_dir(model, models_dir, spec=SAM2)
        from transformers import Sam2Model

        self.device = choose_device(device)
        self.dtype = choose_dtype(dtype, self.device)
        self.mask_threshold = float(mask_threshold)
        self.model = load_pretrained(Sam2Model, self.folder, what=SAM2.description)
        self.checkpoint = None if checkpoint is None else Path(checkpoint).expanduser()
        if self.checkpoint is not None:
            self._load_checkpoint(self.checkpoint)
        self.model.to(device=self.device, dtype=self.dtype).eval()
        self.size = int(self.model.config.prompt_encoder_config.image_size)
        self.mean, self.std = self._normalisation()
        self.timer = StageTimer()

    def _normalisation(self) -> tuple[np.ndarray, np.ndarray]:
        path = self.folder / "preprocessor_config.json"
        mean, std = _IMAGENET_MEAN, _IMAGENET_STD
        if path.is_file():
            try:
                config = json.loads(path.read_text())
                mean, std = config.get("image_mean", mean), config.get("image_std", std)
            except (OSError, json.JSONDecodeError) as exc:
                raise BackendError(f"{path}: unreadable SAM2 preprocessor config ({exc}); fix or delete it") from exc
        return np.asarray(mean, np.float32), np.asarray(std, np.float32)

    def _load_checkpoint(self, path: Path) -> None:
        import torch

        if not path.is_file():
            raise BackendError(f"SAM2 checkpoint not found: {path}; pass the path of a .safetensors or .pt state dict")
        try:
            if path.suffix == ".safetensors":
                from safetensors.torch import load_file

                state = load_file(str(path))
            else:
                state = torch.load(str(path), map_location="cpu", weights_only=True)
        except (OSError, RuntimeError, ValueError) as exc:
            raise BackendError(f"could not read SAM2 checkpoint {path}: {exc}") from exc
        if isinstance(state, dict) and isinstance(state.get("model"), dict):
            state = state["model"]
        result = self.model.load_state_dict(state, strict=False)
        matched = len(state) - len(result.unexpected_keys)
        if result.unexpected_keys or matched == 0:
            raise BackendError(
                f"SAM2 checkpoint {path} does not fit the transformers Sam2Model in {self.folder}: "
                f"{len(result.unexpected_keys)} unexpected key(s) (e.g. {result.unexpected_keys[:3]}), {matched} matched; "
                "convert an original SAM2 checkpoint with transformers' convert_sam2_to_hf.py first"
            )
        log.info("SAM2: loaded %d tensors from %s (%d left from the base model)", matched, path, len(result.missing_keys))

    def pixel_values(self, images: Sequence[np.ndarray]) -> Any:
        """(B, 3, S, S) normalised model input of RGB uint8 images."""
        import torch

        batch = []
        for rgb in images:
            resized = np.asarray(Image.fromarray(rgb).resize((self.size, self.size), Image.Resampling.BILINEAR), np.float32)
            batch.append(((resized / 255.0 - self.mean) / self.std).transpose(2, 0, 1))
        return torch.from_numpy(np.stack(batch)).to(device=self.device, dtype=self.dtype)

    def masks(self, logits: Any, height: int, width: int) -> np.ndarray:
        """(N, h, w) mask logits -> (N, height, width) bool at the image resolution."""
        import torch

        up = torch.nn.functional.interpolate(logits[:, None].float(), (height, width), mode="bilinear", align_corners=False)
        return (up[:, 0] > self.mask_threshold).cpu().numpy()

    def name(self, base: str) -> str:
        return base if self.checkpoint is None else f"{base}(checkpoint={self.checkpoint.name})"


class Sam2MaskRefiner:
    """Masks for detections from SAM2 prompted with their boxes.

    Args:
        models_dir: Folder of model folders; default ``$SIGNSCENE_MODELS``.
        model: Sub-folder name or path of the SAM2 folder (default ``sam2.1-hiera-tiny``).
        checkpoint: Optional state dict (transformers key names) loaded over the model.
        box_margin: The mask is kept within its box grown by this fraction of the box size
            on each side.
        mask_threshold: Logit threshold of the mask.
        device: ``"auto"`` (CUDA if present), ``"cpu"``, ``"cuda:N"``.
        dtype: ``"auto"`` (float16 on CUDA), ``"float32"``, ``"float16"``, ``"bfloat16"``.
    """

    def __init__(
        self,
        *,
        models_dir: str | os.PathLike[str] | None = None,
        model: str | None = None,
        checkpoint: str | os.PathLike[str] | None = None,
        box_margin: float = 0.1,
        mask_threshold: float = 0.0,
        device: str = "auto",
        dtype: str = "auto",
    ) -> None:
        if not 0.0 <= box_margin <= 1.0:
            raise ConfigError(f"box_margin must be in [0, 1], got {box_margin}")
        self.box_margin = float(box_margin)
        self.sam = _Sam2(models_dir=models_dir, model=model, checkpoint=checkpoint, mask_threshold=mask_threshold, device=device, dtype=dtype)
        self.timer = self.sam.timer
        self.folder = self.sam.folder
        self.backend = self.sam.name("sam2")

    def refine_masks(self, frame: Frame, detections: Sequence[Detection]) -> list[Detection]:
        """The detections with SAM2 masks (same order, boxes and scores)."""
        import torch

        if not detections:
            return []
        height, width = frame.rgb.shape[:2]
        sx, sy = self.sam.size / width, self.sam.size / height
        with self.timer.stage("preprocess"):
            pixels = self.sam.pixel_values([frame.rgb])
            boxes = [[d.box_xyxy[0] * sx, d.box_xyxy[1] * sy, d.box_xyxy[2] * sx, d.box_xyxy[3] * sy] for d in detections]
            input_boxes = torch.tensor([boxes], dtype=torch.float32).to(device=self.sam.device, dtype=self.sam.dtype)
        with self.timer.stage("forward", self.sam.device), torch.inference_mode():
            out = self.sam.model(pixel_values=pixels, input_boxes=input_boxes, multimask_output=False)
        with self.timer.stage("postprocess"):
            masks = self.sam.masks(out.pred_masks[0, :, 0], height, width)
            return [self._refined(d, m, width, height) for d, m in zip(detections, masks, strict=True)]

    def _refined(self, det: Detection, mask: np.ndarray, width: int, height: int) -> Detection:
        x0, y0, x1, y1 = det.box_xyxy
        mx, my = self.box_margin * (x1 - x0), self.box_margin * (y1 - y0)
        mask = mask & box_mask((x0 - mx, y0 - my, x1 + mx, y1 + my), width, height)
        base = det.backend.removesuffix("(box-mask)")
        if not mask.any():
            return replace(det, mask=box_mask(det.box_xyxy, width, height), backend=f"{base}+{self.backend}(empty: box-mask)")
        return replace(det, mask=mask, backend=f"{base}+{self.backend}")


class Sam2PathSegmenter:
    """Traversable area from SAM2 prompted with points along the image bottom (GeNIE).

    Args:
        models_dir: Folder of model folders; default ``$SIGNSCENE_MODELS``.
        model: SAM2 folder (name or path); a fine-tuned path model saved in the Hugging Face
            layout goes here.
        checkpoint: Optional fine-tuned state dict (.safetensors or .pt, transformers key
            names) loaded over ``model``.
        n_points: Positive prompt points.
        row_fraction: Their row, as a fraction of the image height from the top.
        span_fraction: The fraction of the image width they spread over, centred.
        mask_threshold: Logit threshold of the mask.
        device: ``"auto"`` (CUDA if present), ``"cpu"``, ``"cuda:N"``.
        dtype: ``"auto"`` (float16 on CUDA), ``"float32"``, ``"float16"``, ``"bfloat16"``.
        batch_size: Frames per forward pass in :meth:`segment_paths_batch`.
    """

    def __init__(
        self,
        *,
        models_dir: str | os.PathLike[str] | None = None,
        model: str | None = None,
        checkpoint: str | os.PathLike[str] | None = None,
        n_points: int = 5,
        row_fraction: float = 0.95,
        span_fraction: float = 0.6,
        mask_threshold: float = 0.0,
        device: str = "auto",
        dtype: str = "auto",
        batch_size: int = 4,
    ) -> None:
        if int(n_points) < 1:
            raise ConfigError(f"n_points must be >= 1, got {n_points}")
        if not 0.0 < row_fraction < 1.0 or not 0.0 <= span_fraction <= 1.0:
            raise ConfigError(f"row_fraction must be in (0, 1) and span_fraction in [0, 1], got {row_fraction}, {span_fraction}")
        self.n_points, self.row_fraction, self.span_fraction = int(n_points), float(row_fraction), float(span_fraction)
        self.batch_size = check_batch_size(batch_size)
        self.sam = _Sam2(models_dir=models_dir, model=model, checkpoint=checkpoint, mask_threshold=mask_threshold, device=device, dtype=dtype)
        self.timer = self.sam.timer
        self.folder = self.sam.folder
        self.backend = self.sam.name("sam2-path")

    def segment_paths(self, frame: Frame) -> np.ndarray:
        """(H, W) bool at the RGB resolution: the connected path region under the seed points."""
        return self.segment_paths_batch([frame])[0]

    def segment_paths_batch(self, frames: Sequence[Frame]) -> list[np.ndarray]:
        """:meth:`segment_paths` of many frames, ``batch_size`` per forward pass."""
        import torch

        out: list[np.ndarray] = []
        for chunk in chunks(list(frames), self.batch_size):
            with self.timer.stage("preprocess"):
                pixels = self.sam.pixel_values([f.rgb for f in chunk])
                seeds = [self._seeds(f) for f in chunk]
                prompts = [
                    [[[u * self.sam.size / f.rgb.shape[1], v * self.sam.size / f.rgb.shape[0]] for u, v in s]]
                    for f, s in zip(chunk, seeds, strict=True)
                ]
                points = torch.tensor(prompts, dtype=torch.float32).to(device=self.sam.device, dtype=self.sam.dtype)
                labels = torch.ones(points.shape[:3], dtype=torch.long, device=self.sam.device)
            with self.timer.stage("forward", self.sam.device), torch.inference_mode():
                result = self.sam.model(pixel_values=pixels, input_points=points, input_labels=labels, multimask_output=True)
            with self.timer.stage("postprocess"):
                best = result.iou_scores[:, 0].float().argmax(dim=-1)  # (B,)
                for b, frame in enumerate(chunk):
                    h, w = frame.rgb.shape[:2]
                    mask = self.sam.masks(result.pred_masks[b, 0, best[b]][None], h, w)[0]
                    out.append(_seeded_components(mask, seeds[b]))
        return out

    def _seeds(self, frame: Frame) -> np.ndarray:
        h, w = frame.rgb.shape[:2]
        return bottom_points(w, h, n_points=self.n_points, row_fraction=self.row_fraction, span_fraction=self.span_fraction)


def _seeded_components(mask: np.ndarray, seeds_uv: np.ndarray) -> np.ndarray:
    """The connected components (8-connected) of ``mask`` that contain a seed pixel."""
    if not mask.any():
        return mask
    _, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    h, w = mask.shape
    cols = np.clip(np.floor(seeds_uv[:, 0]).astype(int), 0, w - 1)
    rows = np.clip(np.floor(seeds_uv[:, 1]).astype(int), 0, h - 1)
    keep = np.unique(labels[rows, cols])
    keep = keep[keep > 0]
    return np.isin(labels, keep)
