"""Which frames of a stream are worth the full perception pass: :class:`KeyframeSelector`.

A recording at 30 or 60 frames/s sees the same board from nearly the same place dozens of
times; the sign detector (OCR text detection and recognition, about a second per frame on a
CPU core) need not run on every one. A frame becomes a *keyframe* when the camera has moved
at least ``min_translation_m`` or turned at least ``min_rotation_deg`` since the last
keyframe, or ``max_interval_s`` have passed (new boards, people walking away); the first
frame always is one. A candidate that is blurred (its sharpness, the variance of the
Laplacian of a small grey copy, below ``min_sharpness_ratio`` times the median of the last
``sharpness_window`` frames) is deferred to the next frame, for at most ``max_defer_s``
(and only when frames come faster than that: at 1 frame/s each frame is its own viewpoint),
so the keyframe is the sharp frame just after a fast turn rather than the smeared one
during it.

Between keyframes the pipeline tracks the boards it has already fused: each is projected
into the frame from the pose (:meth:`~signscene.fuse.SceneBuilder.predict_signs`), so the
sign's views (what parsing reads) keep improving as the camera closes in, with no detector
call. Nothing here reads image content beyond the sharpness measure; the decisions depend
only on the poses, timestamps and pixels of the frames seen so far (a live stream can use it).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np

from signscene.errors import ConfigError
from signscene.types import Frame

__all__ = ["KeyframeConfig", "KeyframeSelector", "sharpness"]

_SHARPNESS_WIDTH = 320
"""Sharpness is measured on a grey copy this wide (cheap, and comparable across resolutions)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class KeyframeConfig:
    """When a frame gets the full perception pass.

    Attributes:
        enabled: keyframes on: the sign detector runs on keyframes (when the camera has
            moved ``min_translation_m``, turned ``min_rotation_deg`` or ``max_interval_s``
            has passed) and the boards already fused are tracked between them; off: every
            frame is a keyframe, through every backend (the behaviour before keyframes existed).
        min_translation_m: camera motion since the last keyframe that makes a new one.
        min_rotation_deg: camera rotation since the last keyframe that makes a new one.
        max_interval_s: a keyframe at least this often, moving or not.
        min_sharpness_ratio: a candidate sharper than this fraction of the recent median is
            taken; a blurrier one is deferred to the next frame.
        sharpness_window: frames in the recent sharpness median.
        max_defer_s: a blurred candidate is deferred for at most this long.
        track_signs: between keyframes, project the fused boards into the frame and add
            them as observations (views for parsing) without a detector call.
    """

    enabled: bool = True
    min_translation_m: float = 0.5
    min_rotation_deg: float = 15.0
    max_interval_s: float = 1.0
    min_sharpness_ratio: float = 0.6
    sharpness_window: int = 15
    max_defer_s: float = 0.25
    track_signs: bool = True

    def __post_init__(self) -> None:
        if self.min_translation_m < 0 or self.min_rotation_deg < 0 or self.max_interval_s < 0:
            raise ConfigError("keyframe thresholds must not be negative")
        if not 0 <= self.min_sharpness_ratio <= 1:
            raise ConfigError(f"min_sharpness_ratio must be in [0, 1], got {self.min_sharpness_ratio}")
        if self.sharpness_window < 1 or self.max_defer_s < 0:
            raise ConfigError("sharpness_window must be at least 1 and max_defer_s at least 0")


def sharpness(rgb: np.ndarray) -> float:
    """Variance of the Laplacian of a ``_SHARPNESS_WIDTH``-wide grey copy of ``rgb`` (higher: sharper)."""
    h, w = rgb.shape[:2]
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    if w > _SHARPNESS_WIDTH:
        grey = cv2.resize(grey, (_SHARPNESS_WIDTH, max(1, round(h * _SHARPNESS_WIDTH / w))), interpolation=cv2.INTER_AREA)
    return float(cv2.Laplacian(grey, cv2.CV_32F).var())


def _rotation_deg(a: np.ndarray, b: np.ndarray) -> float:
    cos = (float(np.trace(a[:3, :3].T @ b[:3, :3])) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


class KeyframeSelector:
    """Online keyframe decisions for one stream (see the module docstring).

    Attributes:
        keyframes: frames judged keyframes so far.
        deferred: candidates deferred for blur so far.
    """

    def __init__(self, config: KeyframeConfig | None = None) -> None:
        self.config = config or KeyframeConfig()
        self._last: tuple[np.ndarray, float] | None = None  # the last keyframe's pose and timestamp
        self._recent: deque[float] = deque(maxlen=self.config.sharpness_window)
        self._due_since: float | None = None  # when the deferred candidate became due
        self._previous: float | None = None  # the previous frame's timestamp
        self.keyframes = 0
        self.deferred = 0

    def is_keyframe(self, frame: Frame) -> bool:
        """Decide for ``frame`` (call once per frame, in order)."""
        cfg = self.config
        if not cfg.enabled:
            self.keyframes += 1
            return True
        score = sharpness(frame.rgb) if cfg.min_sharpness_ratio > 0 else 0.0
        reference = float(np.median(self._recent)) if self._recent else 0.0
        self._recent.append(score)
        previous, self._previous = self._previous, float(frame.timestamp)
        if self._last is not None:
            pose, stamp = self._last
            moved = float(np.linalg.norm(frame.world_from_camera[:3, 3] - pose[:3, 3]))
            turned = _rotation_deg(frame.world_from_camera, pose)
            waited = frame.timestamp - stamp
            eps = 1e-6  # rounding: 4 turns of 2 degrees are 8 degrees
            due = (moved >= cfg.min_translation_m - eps or turned >= cfg.min_rotation_deg - eps
                   or waited >= cfg.max_interval_s - eps)
            if not due:
                return False
            if score < cfg.min_sharpness_ratio * reference and previous is not None:
                since = frame.timestamp if self._due_since is None else self._due_since
                interval = frame.timestamp - previous
                if frame.timestamp - since + interval <= cfg.max_defer_s:
                    self._due_since = since
                    self.deferred += 1
                    return False
        self._last = (np.array(frame.world_from_camera, dtype=np.float64), float(frame.timestamp))
        self._due_since = None
        self.keyframes += 1
        return True
