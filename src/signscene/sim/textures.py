"""Procedural surface textures and a mip-mapped texture atlas with a vectorised sampler.

Every material is an image covering a known size in metres. Tiled materials (floors, walls,
grass) repeat; clamped ones (sign faces, posters) do not. All images and their mip levels
(2x2 box-filtered down to 1 px) live in one flat packed-RGBA array, so sampling any mix of
materials at any level is a handful of gathers with no per-material loop.

Texture coordinates are metres along a surface's own (u, v) axes; ``v`` runs down the image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from signscene.sim.envs import Pattern, Rgb, SurfaceLook

__all__ = ["surface_texture", "facade_texture", "TextureAtlas", "AtlasBuilder"]

_N = 256


def _periodic_noise(rng: np.random.Generator, n: int, cutoff: float, aspect: float = 1.0) -> np.ndarray:
    """Tileable smooth noise in [-1, 1], (n, n); ``cutoff`` in cycles per image."""
    white = rng.standard_normal((n, n))
    fy = np.fft.fftfreq(n)[:, None] * n
    fx = np.fft.fftfreq(n)[None, :] * n
    filt = np.exp(-((fx / (cutoff * aspect)) ** 2 + (fy / cutoff) ** 2))
    field = np.real(np.fft.ifft2(np.fft.fft2(white) * filt))
    return field / (np.abs(field).max() + 1e-9)


def _grid_lines(n: int, cells: int, width: float) -> np.ndarray:
    """(n,) 1 on grid lines (``cells`` per image, ``width`` fraction of a cell), else 0."""
    x = (np.arange(n) + 0.5) / n * cells
    d = np.abs(x - np.round(x))
    return np.clip(1.0 - (d - width / 2) * n / cells, 0, 1) * (d < width)


def _mix(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    return a * (1 - t[..., None]) + b * t[..., None]


def _cells(n: int, cells: int, rng: np.random.Generator, offset_rows: bool = False) -> np.ndarray:
    """(n, n) random value per grid cell (running bond if ``offset_rows``)."""
    values = rng.uniform(-1, 1, size=(cells, cells))
    iy = (np.arange(n) * cells // n)[:, None]
    x = np.arange(n)[None, :] * cells / n
    if offset_rows:
        x = x + 0.5 * (iy % 2)
    ix = np.floor(x).astype(int) % cells
    return values[iy, ix]


def surface_texture(look: SurfaceLook, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """A tileable image of a surface and the metres it spans (square).

    Returns:
        image: (256, 256, 3) uint8 RGB.
        size_m: Edge length in metres the image covers.
    """
    n = _N
    base = np.asarray(look.base_rgb, dtype=np.float64)
    accent = np.asarray(look.accent_rgb, dtype=np.float64)
    fine = _periodic_noise(rng, n, 60.0)
    broad = _periodic_noise(rng, n, 4.0)
    p = look.pattern
    size_m = look.period_m * 4
    if p in (Pattern.TILES, Pattern.MARBLE, Pattern.CEILING_TILES):
        cells = 4 if p is not Pattern.MARBLE else 2
        size_m = look.period_m * cells
        tint = _cells(n, cells, rng) * (0.04 if p is not Pattern.MARBLE else 0.03)
        img = base * (1 + tint[..., None] + 0.04 * fine[..., None] + 0.03 * broad[..., None])
        if p is Pattern.MARBLE:
            veins = np.abs(np.sin(np.linspace(0, 6 * math.pi, n)[None, :] + 5 * broad +
                                  2 * _periodic_noise(rng, n, 12.0)))
            img = _mix(img, accent, np.clip(1 - veins * 6, 0, 1) * 0.6)
        if p is Pattern.CEILING_TILES:
            light = (_cells(n, cells, rng) > 0.55).astype(np.float64)
            img = _mix(img, np.array([255.0, 255.0, 250.0]), light * 0.9)
        lines = np.maximum(_grid_lines(n, cells, 0.025)[None, :], _grid_lines(n, cells, 0.025)[:, None])
        img = _mix(img, accent, lines * (0.5 if p is Pattern.MARBLE else 0.9))
    elif p is Pattern.PAVERS:
        rows = 8
        tint = _cells(n, rows, rng, offset_rows=True)
        img = _mix(base, accent, np.clip(0.5 + 0.5 * tint, 0, 1) * 0.7)
        img = img * (1 + 0.06 * fine[..., None])
        x = (np.arange(n)[None, :] * 4 / n + 0.5 * ((np.arange(n)[:, None] * rows // n) % 2)) % 1
        vertical = (np.minimum(x, 1 - x) < 0.03).astype(np.float64)
        joints = np.maximum(_grid_lines(n, rows, 0.1)[:, None], vertical)
        img = _mix(img, base * 0.55, joints * 0.8)
        size_m = look.period_m * 4
    elif p is Pattern.CARPET:
        motif = np.sin(np.linspace(0, 8 * math.pi, n))[None, :] * np.sin(np.linspace(0, 8 * math.pi, n))[:, None]
        swirl = np.clip((np.abs(motif + 0.5 * broad) - 0.55) * 5, 0, 1)
        img = _mix(base * (1 + 0.12 * fine[..., None]), accent, swirl)
        size_m = look.period_m * 2
    elif p is Pattern.GRASS:
        blades = _periodic_noise(rng, n, 90.0, aspect=0.3)
        img = _mix(base, accent, np.clip(0.5 + 0.6 * broad + 0.3 * blades, 0, 1))
        img = img * (1 + 0.18 * fine[..., None])
        size_m = look.period_m * 3
    elif p is Pattern.ASPHALT:
        specks = (rng.random((n, n)) > 0.93).astype(np.float64)
        img = base * (1 + 0.12 * fine[..., None] + 0.06 * broad[..., None])
        img = _mix(img, accent, specks * 0.5)
    elif p is Pattern.CONCRETE:
        img = base * (1 + 0.05 * fine[..., None] + 0.08 * broad[..., None])
        img = _mix(img, accent, _grid_lines(n, 1, 0.01)[None, :] * 0.7)
    elif p is Pattern.PANELS:
        tint = _cells(n, 4, rng) * 0.03
        img = base * (1 + tint[..., None] + 0.02 * fine[..., None])
        lines = np.maximum(_grid_lines(n, 4, 0.012)[None, :], _grid_lines(n, 2, 0.006)[:, None])
        img = _mix(img, accent, lines)
    elif p is Pattern.METAL:
        brushed = _periodic_noise(rng, n, 80.0, aspect=0.05)
        img = base * (1 + 0.05 * brushed[..., None] + 0.03 * broad[..., None])
        img = _mix(img, accent, _grid_lines(n, 2, 0.02)[None, :])
    elif p is Pattern.STEPS:
        grooves = (np.sin(np.linspace(0, 2 * math.pi * 64, n)) > 0.3).astype(np.float64)
        img = _mix(base, accent, grooves[:, None] * np.ones((1, n)) * 0.6)
        size_m = 1.0
    else:
        img = base * (1 + 0.03 * fine[..., None])
    return np.clip(img, 0, 255).round().astype(np.uint8), float(size_m)


def facade_texture(rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """A tileable building facade (one 3.2 m storey, two window bays), grey, to be tinted.

    Returns:
        image: (256, 256, 3) uint8.
        size_m: Edge length in metres the image covers.
    """
    n = _N
    img = np.full((n, n, 3), 215.0) * (1 + 0.04 * _periodic_noise(rng, n, 30.0)[..., None])
    x = (np.arange(n) + 0.5) / n * 2 % 1
    y = (np.arange(n) + 0.5) / n
    window = ((np.abs(x - 0.5) < 0.32)[None, :] & ((y > 0.25) & (y < 0.8))[:, None]).astype(float)
    glass = np.array([70.0, 92.0, 118.0]) * (1 + 0.15 * _periodic_noise(rng, n, 6.0)[..., None])
    img = _mix(img, glass, window)
    return np.clip(img, 0, 255).round().astype(np.uint8), 3.2


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class TextureAtlas:
    """All materials' mip pyramids, packed for vectorised bilinear sampling.

    Each level is stored on a power-of-two canvas (content at the top-left), so wrapping is
    a bit mask; clamped materials clip their coordinates to the content first.

    Attributes:
        texels: (T,) uint32 packed RGBA (little-endian R first).
        offset: (M, L) int32 index of each material level's first texel.
        log2_width: (M, L) int32 log2 of each level's canvas width.
        mask_x: (M, L) int32 canvas width - 1.
        mask_y: (M, L) int32 canvas height - 1.
        content: (M, L, 2) float32 content (width, height) of each level, texels.
        levels: (M,) int32 number of levels per material.
        texels_per_m: (M,) float32 level-0 texels per metre (same along u and v).
        wrap: (M,) bool, tile (True) or clamp to the edge (False).
    """

    texels: np.ndarray
    offset: np.ndarray
    log2_width: np.ndarray
    mask_x: np.ndarray
    mask_y: np.ndarray
    content: np.ndarray
    levels: np.ndarray
    texels_per_m: np.ndarray
    wrap: np.ndarray

    def sample(self, material: np.ndarray, uv_m: np.ndarray, footprint_m: np.ndarray) -> np.ndarray:
        """Bilinear sample at the mip level matching each pixel's footprint.

        Args:
            material: (K,) int material ids.
            uv_m: (K, 2) float32 texture coordinates in metres (u right, v down the image).
            footprint_m: (K,) float32 size of one pixel on the surface, metres.

        Returns:
            (K, 3) float32 RGB in 0..255.
        """
        tpm = self.texels_per_m[material]
        lod = np.log2(np.maximum(footprint_m * tpm, np.float32(1.0)))
        level = np.minimum((lod + 0.5).astype(np.int32), self.levels[material] - 1)
        flat = material * np.int32(self.offset.shape[1]) + level
        scale = tpm / np.left_shift(1, level).astype(np.float32)
        x = uv_m[:, 0] * scale - np.float32(0.5)
        y = uv_m[:, 1] * scale - np.float32(0.5)
        clamp = np.flatnonzero(~self.wrap[material])
        if len(clamp):
            size = self.content.reshape(-1, 2)[flat[clamp]] - np.float32(1.001)
            x[clamp] = np.clip(x[clamp], 0.0, size[:, 0])
            y[clamp] = np.clip(y[clamp], 0.0, size[:, 1])
        x0 = np.floor(x)
        y0 = np.floor(y)
        fx = (x - x0)[:, None]
        fy = (y - y0)[:, None]
        xi = x0.astype(np.int32)
        yi = y0.astype(np.int32)
        mx = self.mask_x.reshape(-1)[flat]
        my = self.mask_y.reshape(-1)[flat]
        shift = self.log2_width.reshape(-1)[flat]
        base = self.offset.reshape(-1)[flat]
        x_a, x_b = xi & mx, (xi + 1) & mx
        row_a = base + np.left_shift(yi & my, shift)
        row_b = base + np.left_shift((yi + 1) & my, shift)
        t = self.texels
        top = _unpack(t[row_a + x_a])
        top += (_unpack(t[row_a + x_b]) - top) * fx
        bottom = _unpack(t[row_b + x_a])
        bottom += (_unpack(t[row_b + x_b]) - bottom) * fx
        top += (bottom - top) * fy
        return top[:, :3]


def _unpack(packed: np.ndarray) -> np.ndarray:
    """(K,) packed uint32 RGBA to (K, 4) float32."""
    return packed.view(np.uint8).reshape(-1, 4).astype(np.float32)


class AtlasBuilder:
    """Collects material images; :meth:`build` packs them into a :class:`TextureAtlas`."""

    def __init__(self) -> None:
        self._images: list[np.ndarray] = []
        self._tpm: list[float] = []
        self._wrap: list[bool] = []

    def add(self, image: np.ndarray, *, texels_per_m: float, wrap: bool) -> int:
        """Register an (H, W, 3) uint8 image; returns its material id.

        Tiled images must have power-of-two sides.
        """
        assert image.ndim == 3 and image.shape[2] == 3 and image.dtype == np.uint8
        if wrap:
            assert all(n & (n - 1) == 0 for n in image.shape[:2]), "tiled textures need 2^k sides"
        self._images.append(image)
        self._tpm.append(float(texels_per_m))
        self._wrap.append(bool(wrap))
        return len(self._images) - 1

    def add_flat(self, rgb: Rgb) -> int:
        """A single-colour material."""
        return self.add(np.asarray(rgb, dtype=np.uint8).reshape(1, 1, 3), texels_per_m=1.0, wrap=True)

    def build(self) -> TextureAtlas:
        """Pack every image and its mip levels."""
        pyramids = [_pyramid(img) for img in self._images]
        max_levels = max(len(p) for p in pyramids)
        m = len(pyramids)
        offset = np.zeros((m, max_levels), dtype=np.int64)
        log2_w = np.zeros((m, max_levels), dtype=np.int32)
        mask_x = np.zeros((m, max_levels), dtype=np.int32)
        mask_y = np.zeros((m, max_levels), dtype=np.int32)
        content = np.ones((m, max_levels, 2), dtype=np.float32)
        chunks = []
        cursor = 0
        for i, pyramid in enumerate(pyramids):
            for level, img in enumerate(pyramid):
                h, w = img.shape[:2]
                cw, ch = _pow2(w), _pow2(h)
                canvas = np.zeros((ch, cw, 4), dtype=np.uint8)
                canvas[:h, :w, :3] = img
                canvas[:h, :w, 3] = 255
                offset[i, level] = cursor
                log2_w[i, level] = cw.bit_length() - 1
                mask_x[i, level], mask_y[i, level] = cw - 1, ch - 1
                content[i, level] = (w, h)
                chunks.append(canvas.reshape(-1, 4).view(np.uint32).reshape(-1))
                cursor += ch * cw
        assert cursor < 2**31, "texture atlas too large for int32 indexing"
        return TextureAtlas(texels=np.concatenate(chunks), offset=offset.astype(np.int32),
                            log2_width=log2_w, mask_x=mask_x, mask_y=mask_y, content=content,
                            levels=np.array([len(p) for p in pyramids], dtype=np.int32),
                            texels_per_m=np.asarray(self._tpm, dtype=np.float32),
                            wrap=np.asarray(self._wrap))


def _pow2(n: int) -> int:
    return 1 << max(0, (int(n) - 1).bit_length())


def _pyramid(image: np.ndarray) -> list[np.ndarray]:
    levels = [image]
    current = image.astype(np.float32)
    while max(current.shape[:2]) > 1:
        h, w = current.shape[:2]
        h2, w2 = max(1, h // 2), max(1, w // 2)
        current = current[: h2 * (h // h2), : w2 * (w // w2)]
        current = current.reshape(h2, h // h2, w2, w // w2, 3).mean(axis=(1, 3))
        levels.append(np.clip(current.round(), 0, 255).astype(np.uint8))
    return levels
