"""Symbol classification by template matching against our own symbol artwork.

Every instruction's pictogram (:func:`signscene.symbols.draw_symbol`) is rendered at several
sizes and normalised the same way as a candidate: the binary shape is cropped to its
bounding box, centred in a square (so the aspect ratio is kept), resized to a small grid
and made zero-mean, unit-norm. The score of a candidate against a prototype is their
normalised cross-correlation, in [-1, 1]. Rotations and mirror images are not searched:
each direction has its own prototype (``left`` and ``right`` are different symbols).

Example:
    >>> from signscene.symbols import draw_symbol
    >>> mask = draw_symbol(Instruction.FORWARD_LEFT, 40)[..., 3] > 127
    >>> SymbolClassifier().classify(mask).instruction
    <Instruction.FORWARD_LEFT: 'forward-left'>
"""

from __future__ import annotations

import functools
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from signscene.errors import ConfigError, DataError
from signscene.instructions import Instruction
from signscene.symbols import draw_symbol

__all__ = ["DEFAULT_SYMBOLS", "MULTI_PART_SYMBOLS", "SymbolClassifier", "SymbolMatch", "binarize_symbol", "shape_vector"]

DEFAULT_SYMBOLS: tuple[Instruction, ...] = tuple(Instruction)
"""Every instruction has artwork; ``locational`` is the "you are here" pin."""

MULTI_PART_SYMBOLS: frozenset[Instruction] = frozenset(
    {
        Instruction.UP_STAIRS,
        Instruction.DOWN_STAIRS,
        Instruction.ESCALATOR,
        Instruction.UP_ESCALATOR,
        Instruction.DOWN_ESCALATOR,
        Instruction.TRAVELATOR,
        Instruction.LIFT,
    }
)
"""Symbols drawn in several separate pieces; every other symbol is one connected shape."""

_GRID_PX = 32
_PROTOTYPE_SIZES_PX = (20, 28, 40, 64)


@dataclass(frozen=True, slots=True, kw_only=True)
class SymbolMatch:
    """The best prototype for a candidate shape.

    Attributes:
        instruction: The best-matching symbol.
        score: Normalised cross-correlation with its best prototype, in [-1, 1].
        runner_up: The best other symbol.
        margin: ``score`` minus the runner-up's score (0 when there is none).
    """

    instruction: Instruction
    score: float
    runner_up: Instruction | None
    margin: float


def shape_vector(mask: np.ndarray, grid_px: int = _GRID_PX) -> np.ndarray | None:
    """The normalised shape descriptor of a binary or soft mask.

    Args:
        mask: (H, W) bool, or float coverage in [0, 1], or uint8 in 0..255.
        grid_px: Side of the square grid the shape is resampled to.

    Returns:
        (grid_px * grid_px,) float32, zero mean and unit norm; None for an empty or
        constant mask.
    """
    m = np.asarray(mask)
    if m.ndim != 2:
        raise DataError(f"a symbol mask must be (H, W), got shape {m.shape}")
    if m.dtype == np.uint8:
        soft = m.astype(np.float32) / 255.0
    else:
        soft = m.astype(np.float32)
    ys, xs = np.nonzero(soft > 0.5)
    if len(ys) == 0:
        return None
    crop = soft[ys.min() : ys.max() + 1, xs.min() : xs.max() + 1]
    h, w = crop.shape
    side = max(h, w)
    square = np.zeros((side, side), np.float32)
    y0, x0 = (side - h) // 2, (side - w) // 2
    square[y0 : y0 + h, x0 : x0 + w] = crop
    interp = cv2.INTER_AREA if side > grid_px else cv2.INTER_LINEAR
    small = cv2.resize(square, (grid_px, grid_px), interpolation=interp).ravel()
    small = small - small.mean()
    norm = float(np.linalg.norm(small))
    if norm < 1e-6:
        return None
    return (small / norm).astype(np.float32)


def binarize_symbol(rgb: np.ndarray) -> np.ndarray:
    """Foreground mask of a crop holding one symbol on a plain board.

    The board colour is the median of the crop's border pixels; the ink is the colour
    farthest from it; a pixel is foreground when it lies past the midpoint between the two.

    Args:
        rgb: (H, W, 3) uint8.

    Returns:
        (H, W) bool.
    """
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise DataError(f"expected (H, W, 3) uint8 RGB, got {rgb.shape} {rgb.dtype}")
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2Lab).astype(np.float32)
    border = np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]])
    board = np.median(border, axis=0)
    distance = np.linalg.norm(lab - board, axis=2)
    far = distance >= np.quantile(distance, 0.9)
    ink = np.median(lab[far], axis=0)
    axis = ink - board
    length = float(np.linalg.norm(axis))
    if length < 1e-3:
        return np.zeros(rgb.shape[:2], bool)
    return ((lab - board) @ (axis / length)) > 0.5 * length


@functools.lru_cache(maxsize=8)
def _prototypes(symbols: tuple[Instruction, ...], sizes: tuple[int, ...], grid_px: int) -> tuple[np.ndarray, np.ndarray]:
    vectors, owners = [], []
    for k, instr in enumerate(symbols):
        for size in sizes:
            alpha = draw_symbol(instr, size)[..., 3]
            vec = shape_vector(alpha, grid_px)
            assert vec is not None
            vectors.append(vec)
            owners.append(k)
    matrix = np.stack(vectors)
    matrix.flags.writeable = False
    index = np.asarray(owners)
    index.flags.writeable = False
    return matrix, index


class SymbolClassifier:
    """Nearest-prototype classifier for our symbol artwork.

    Args:
        symbols: The instructions it may answer (default: all, incl. the "you are here" pin).
        sizes_px: Sizes the prototypes are rendered at (small sizes capture how thin
            strokes look when a sign is far away).
        grid_px: Side of the comparison grid.
    """

    def __init__(
        self,
        *,
        symbols: Sequence[Instruction] = DEFAULT_SYMBOLS,
        sizes_px: Sequence[int] = _PROTOTYPE_SIZES_PX,
        grid_px: int = _GRID_PX,
    ) -> None:
        syms = tuple(Instruction(s) for s in symbols)
        if not syms:
            raise ConfigError("a symbol classifier needs at least one symbol")
        if not 8 <= grid_px <= 128:
            raise ConfigError(f"grid_px must be in 8..128, got {grid_px}")
        self.symbols = syms
        self.grid_px = int(grid_px)
        self._matrix, self._owner = _prototypes(syms, tuple(int(s) for s in sizes_px), self.grid_px)

    def scores(self, mask: np.ndarray) -> dict[Instruction, float]:
        """Best score of each symbol for one candidate mask (empty dict for an empty mask)."""
        vec = shape_vector(mask, self.grid_px)
        if vec is None:
            return {}
        raw = self._matrix @ vec
        best = np.full(len(self.symbols), -1.0)
        np.maximum.at(best, self._owner, raw)
        return {s: float(v) for s, v in zip(self.symbols, best, strict=True)}

    def classify(self, mask: np.ndarray, *, among: Collection[Instruction] | None = None) -> SymbolMatch | None:
        """The best-matching symbol of a (H, W) mask of one symbol.

        Args:
            mask: The candidate's shape.
            among: Consider only these symbols (None: all of the classifier's).

        Returns:
            The match; None for an empty mask or when ``among`` leaves nothing to consider.
        """
        scores = self.scores(mask)
        if among is not None:
            scores = {s: v for s, v in scores.items() if s in among}
        if not scores:
            return None
        ranked = sorted(scores.items(), key=lambda kv: kv[1], reverse=True)
        best, score = ranked[0]
        if len(ranked) > 1:
            runner_up, second = ranked[1]
        else:
            runner_up, second = None, score
        return SymbolMatch(instruction=best, score=score, runner_up=runner_up, margin=score - second)

    def classify_image(self, rgb: np.ndarray) -> SymbolMatch | None:
        """Classify an RGB crop holding one symbol on a plain background."""
        return self.classify(binarize_symbol(rgb))
