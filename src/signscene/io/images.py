"""Image, depth and video decoding with errors that name the file.

BGR and millimetres never leave ``signscene.io``: everything returned here is RGB uint8,
depth float32 metres, or confidence uint8.
"""

from __future__ import annotations

import io
import threading
from collections import OrderedDict
from pathlib import Path

import cv2
import numpy as np
from PIL import Image, UnidentifiedImageError

from signscene.errors import DataError

__all__ = [
    "read_rgb",
    "write_rgb",
    "read_depth",
    "write_depth",
    "read_confidence",
    "write_confidence",
    "VideoReader",
    "write_video",
]

MM_PER_M = 1000.0


def open_image_strict(path: Path, data: bytes | None = None) -> Image.Image:
    """Open and fully decode an image so truncation is detected here, not later.

    ``data``, when given, is the file's content (a member of a zip archive named ``path``).
    """
    try:
        with Image.open(path if data is None else io.BytesIO(data)) as im:
            im.load()
            return im.copy()
    except FileNotFoundError as exc:
        raise DataError("file not found", path=path) from exc
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise DataError(f"cannot decode image ({exc}); the file is corrupt or truncated", path=path) from exc


def read_rgb(path: str | Path, *, data: bytes | None = None) -> np.ndarray:
    """Read an image file (or its ``data``) as (H, W, 3) uint8 RGB (grey and RGBA are converted)."""
    path = Path(path)
    im = open_image_strict(path, data)
    if im.mode != "RGB":
        if im.mode not in ("L", "RGBA", "P", "LA", "RGBX"):
            raise DataError(f"expected an 8-bit colour image, got PIL mode {im.mode}", path=path)
        im = im.convert("RGB")
    return np.asarray(im, dtype=np.uint8).copy()


def write_rgb(path: str | Path, rgb: np.ndarray) -> None:
    """Write (H, W, 3) uint8 RGB to PNG (or JPEG at quality 95 by suffix)."""
    path = Path(path)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise DataError(f"rgb must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}", path=path)
    params = [cv2.IMWRITE_JPEG_QUALITY, 95] if path.suffix.lower() in (".jpg", ".jpeg") else []
    if not cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), params):
        raise DataError("could not write image", path=path)


def read_depth(path: str | Path, *, depth_scale: float = 1.0 / MM_PER_M, data: bytes | None = None) -> np.ndarray:
    """Read a depth image (16-bit PNG or ``.npy``) as (h, w) float32 metres, 0 = invalid.

    Args:
        path: ``.png`` (uint16) or ``.npy`` (any numeric 2D array).
        depth_scale: metres per stored unit; the SiGNgapore layout stores millimetres.
        data: the file's content, when it is read from elsewhere (a zip archive); ``path``
            then only names it.
    """
    path = Path(path)
    if path.suffix == ".npy":
        try:
            raw = np.load(path if data is None else io.BytesIO(data), allow_pickle=False)
        except FileNotFoundError as exc:
            raise DataError("file not found", path=path) from exc
        except (ValueError, OSError, EOFError) as exc:
            raise DataError(f"cannot read depth array ({exc})", path=path) from exc
        if not np.issubdtype(raw.dtype, np.number):
            raise DataError(f"depth array must be numeric, got {raw.dtype}", path=path)
    else:
        im = open_image_strict(path, data)
        if im.mode not in ("I;16", "I;16B", "I", "L"):
            raise DataError(f"depth PNG must be 16-bit greyscale, got PIL mode {im.mode}", path=path)
        raw = np.asarray(im)
    if raw.ndim != 2:
        raise DataError(f"depth must be 2D, got shape {raw.shape}", path=path)
    # Scale in float64, then round once to float32, so millimetre values round-trip exactly.
    depth = (raw.astype(np.float64) * depth_scale).astype(np.float32)
    depth[~np.isfinite(depth) | (depth < 0)] = 0.0
    return depth


def write_depth(path: str | Path, depth_m: np.ndarray) -> None:
    """Write (h, w) float metres as uint16 millimetres (PNG or ``.npy`` by suffix).

    Depth is rounded to the nearest millimetre; values beyond 65.535 m become 0 (invalid).
    """
    path = Path(path)
    if depth_m.ndim != 2:
        raise DataError(f"depth must be 2D, got shape {depth_m.shape}", path=path)
    mm = np.rint(np.nan_to_num(depth_m.astype(np.float64), nan=0.0, posinf=0.0) * MM_PER_M)
    mm[(mm < 0) | (mm > 65535)] = 0
    mm16 = mm.astype(np.uint16)
    if path.suffix == ".npy":
        np.save(path, mm16, allow_pickle=False)
    elif not cv2.imwrite(str(path), mm16):
        raise DataError("could not write depth image", path=path)


def read_confidence(path: str | Path, *, data: bytes | None = None) -> np.ndarray:
    """Read a confidence PNG (or its ``data``) as (h, w) uint8 in 0..2."""
    path = Path(path)
    im = open_image_strict(path, data)
    if im.mode != "L":
        raise DataError(f"confidence PNG must be 8-bit greyscale, got PIL mode {im.mode}", path=path)
    conf = np.asarray(im, dtype=np.uint8).copy()
    if conf.size and int(conf.max()) > 2:
        raise DataError(f"confidence values must be 0..2, found {int(conf.max())}", path=path)
    return conf


def write_confidence(path: str | Path, confidence: np.ndarray) -> None:
    """Write (h, w) uint8 confidence (0..2) as PNG."""
    path = Path(path)
    if confidence.ndim != 2 or confidence.dtype != np.uint8:
        raise DataError(f"confidence must be (h, w) uint8, got {confidence.shape} {confidence.dtype}", path=path)
    if not cv2.imwrite(str(path), confidence):
        raise DataError("could not write confidence image", path=path)


class VideoReader:
    """The frames of ``rgb.mp4`` by index, decoded in order and never by seeking.

    Seeking is not frame-exact on HEVC (the iPhone's codec): a seek can land on a neighbouring
    picture, and RGB then drifts from depth and pose. Here frame ``i`` is always the ``i``-th
    picture the decoder returns from the start of the file: reads ahead decode forward; a read
    behind the decoder reopens the file and decodes from the start again (``restarts`` counts
    it). The last ``cache_frames`` frames read are kept, so repeated and nearby reads are cheap.
    Thread-safe (one lock around the decoder).

    Attributes:
        frame_count: frames the container says it holds (a read past the real end raises).
        restarts: how often a read behind the decoder restarted it from the first frame.
    """

    def __init__(self, path: str | Path, *, cache_frames: int = 8) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise DataError("video file not found", path=self.path)
        if cache_frames < 1:
            raise DataError(f"cache_frames must be at least 1, got {cache_frames}", path=self.path)
        self.cache_frames = cache_frames
        self._lock = threading.Lock()
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        self.restarts = 0
        self._open()
        self.frame_count = int(self._cap.get(cv2.CAP_PROP_FRAME_COUNT))
        self.width = int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.height = int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT))

    def _open(self) -> None:
        self._cap = cv2.VideoCapture(str(self.path))
        if not self._cap.isOpened():
            raise DataError("cannot open video (corrupt or unsupported codec)", path=self.path)
        self._next = 0

    def __len__(self) -> int:
        return self.frame_count

    def read(self, index: int) -> np.ndarray:
        """Frame ``index`` as (H, W, 3) uint8 RGB (a copy the caller may change)."""
        if not 0 <= index < self.frame_count:
            raise DataError(f"frame {index} out of range 0..{self.frame_count - 1}", path=self.path)
        with self._lock:
            if index in self._cache:
                self._cache.move_to_end(index)
                return self._cache[index].copy()
            if index < self._next:
                self._cap.release()
                self._open()
                self.restarts += 1
            while self._next < index:
                if not self._cap.grab():
                    raise DataError(
                        f"the video ends after {self._next} frames, but its header says {self.frame_count}", path=self.path
                    )
                self._next += 1
            ok, bgr = self._cap.read()
            self._next += 1
            if not ok or bgr is None:
                raise DataError(
                    f"cannot decode video frame {index} (header says {self.frame_count} frames)", path=self.path
                )
            rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
            self._cache[index] = rgb
            while len(self._cache) > self.cache_frames:
                self._cache.popitem(last=False)
            return rgb.copy()

    def close(self) -> None:
        self._cap.release()

    def __getstate__(self) -> dict[str, object]:
        return {"path": self.path, "cache_frames": self.cache_frames}

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__init__(state["path"], cache_frames=state.get("cache_frames", 8))  # type: ignore[misc]


def write_video(path: str | Path, frames: list[np.ndarray], *, fps: float = 30.0) -> None:
    """Write RGB frames to an MPEG-4 video (lossy; PNG frames round-trip exactly, video does not)."""
    path = Path(path)
    if not frames:
        raise DataError("no frames to write", path=path)
    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    if not writer.isOpened():
        raise DataError("cannot open video writer", path=path)
    try:
        for rgb in frames:
            writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    finally:
        writer.release()
