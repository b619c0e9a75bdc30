"""Deterministic image encoding for VLM requests: bounded size, PNG or JPEG.

Every provider receives the bytes made here, and the response cache hashes the same bytes,
so the encoding must be a pure function of (pixels, options).
"""

from __future__ import annotations

import enum
import hashlib
import io
from dataclasses import dataclass

import numpy as np
from PIL import Image

from signscene.errors import ConfigError, DataError

__all__ = ["EncodedImage", "ImageFormat", "encode_image"]


class ImageFormat(enum.StrEnum):
    """Wire format of images sent to a VLM."""

    PNG = "png"
    JPEG = "jpeg"

    @property
    def mime_type(self) -> str:
        return f"image/{self.value}"


@dataclass(frozen=True, slots=True, kw_only=True)
class EncodedImage:
    """An image as sent on the wire.

    Attributes:
        data: The encoded file bytes.
        mime_type: ``"image/png"`` or ``"image/jpeg"``.
        width: Width of the encoded image, pixels (after resizing).
        height: Height of the encoded image, pixels.
        sha256: Hex digest of ``data`` (the cache key uses it instead of the bytes).
    """

    data: bytes
    mime_type: str
    width: int
    height: int
    sha256: str

    def __repr__(self) -> str:
        return f"EncodedImage({self.mime_type}, {self.width}x{self.height}, {len(self.data)} bytes, sha256={self.sha256[:12]})"


def encode_image(
    rgb: np.ndarray,
    *,
    max_side_px: int = 1024,
    image_format: ImageFormat | str = ImageFormat.PNG,
    jpeg_quality: int = 90,
) -> EncodedImage:
    """Encode an RGB image for a VLM, shrinking it so its long side is at most ``max_side_px``.

    Images are never enlarged. Resizing uses Lanczos filtering on the exact pixel grid, and
    neither encoder writes timestamps, so equal inputs give equal bytes.

    Args:
        rgb: (H, W, 3) uint8, RGB order.
        max_side_px: Largest allowed width or height of the encoded image, pixels.
        image_format: ``"png"`` (lossless, default) or ``"jpeg"``.
        jpeg_quality: JPEG quality 1..95 (ignored for PNG).

    Returns:
        The encoded image with its size and SHA-256.

    Example:
        >>> im = encode_image(np.zeros((600, 2000, 3), np.uint8), max_side_px=1000)
        >>> (im.width, im.height, im.mime_type)
        (1000, 300, 'image/png')
    """
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise DataError(f"VLM images must be (H, W, 3) uint8 RGB, got {rgb.shape} {rgb.dtype}", field="image")
    if rgb.shape[0] == 0 or rgb.shape[1] == 0:
        raise DataError(f"VLM image is empty: shape {rgb.shape}", field="image")
    if max_side_px < 16:
        raise ConfigError(f"image max_side_px must be at least 16, got {max_side_px}")
    try:
        fmt = ImageFormat(str(image_format).lower().replace("jpg", "jpeg"))
    except ValueError as exc:
        raise ConfigError(f"image_format must be 'png' or 'jpeg', got {image_format!r}") from exc
    if not 1 <= jpeg_quality <= 95:
        raise ConfigError(f"jpeg_quality must be in 1..95, got {jpeg_quality}")

    h, w = rgb.shape[:2]
    im = Image.fromarray(np.ascontiguousarray(rgb))
    scale = max_side_px / max(h, w)
    if scale < 1.0:
        size = (max(1, round(w * scale)), max(1, round(h * scale)))
        im = im.resize(size, Image.Resampling.LANCZOS)
    buffer = io.BytesIO()
    if fmt is ImageFormat.PNG:
        im.save(buffer, format="PNG", compress_level=6, optimize=False)
    else:
        im.save(buffer, format="JPEG", quality=jpeg_quality, subsampling=0, optimize=False, progressive=False)
    data = buffer.getvalue()
    return EncodedImage(
        data=data,
        mime_type=fmt.mime_type,
        width=im.width,
        height=im.height,
        sha256=hashlib.sha256(data).hexdigest(),
    )
