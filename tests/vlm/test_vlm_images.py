"""Image encoding for VLM requests: bounded, deterministic, PNG or JPEG."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from signscene.errors import ConfigError, DataError
from signscene.vlm import encode_image
from vlm_fakes import offline  # noqa: F401 (autouse fixture: no keys, no network beyond 127.0.0.1)


def _image(h: int, w: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)


@pytest.mark.parametrize("shape,expected", [((1200, 1600), (1024, 768)), ((2000, 500), (256, 1024)), ((300, 200), (200, 300))])
def test_long_side_is_bounded_never_enlarged(shape: tuple[int, int], expected: tuple[int, int]) -> None:
    encoded = encode_image(_image(*shape))
    assert (encoded.width, encoded.height) == expected
    with Image.open(io.BytesIO(encoded.data)) as im:
        assert im.size == expected and im.format == "PNG"


def test_png_is_lossless_and_deterministic() -> None:
    rgb = _image(40, 60)
    a, b = encode_image(rgb), encode_image(rgb.copy())
    assert a.data == b.data and a.sha256 == b.sha256
    with Image.open(io.BytesIO(a.data)) as im:
        np.testing.assert_array_equal(np.asarray(im), rgb)


def test_jpeg_quality_and_determinism() -> None:
    rgb = _image(200, 300)
    low = encode_image(rgb, image_format="jpeg", jpeg_quality=30)
    high = encode_image(rgb, image_format="jpg", jpeg_quality=95)
    assert low.mime_type == "image/jpeg" and len(low.data) < len(high.data)
    assert encode_image(rgb, image_format="jpeg", jpeg_quality=30).data == low.data
    assert encode_image(rgb, max_side_px=100, image_format="jpeg").width == 100


def test_bad_inputs() -> None:
    with pytest.raises(DataError):
        encode_image(np.zeros((4, 4), np.uint8))
    with pytest.raises(DataError):
        encode_image(np.zeros((4, 4, 3), np.float32))
    with pytest.raises(DataError):
        encode_image(np.zeros((0, 4, 3), np.uint8))
    with pytest.raises(ConfigError):
        encode_image(_image(4, 4), image_format="webp")
    with pytest.raises(ConfigError):
        encode_image(_image(4, 4), jpeg_quality=0)
    with pytest.raises(ConfigError):
        encode_image(_image(4, 4), max_side_px=8)
