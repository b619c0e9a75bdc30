"""Symbol classification: a small CNN that names a binarised shape, or says it is none.

The network was trained (``tools/train_symbol_classifier.py``) on procedurally varied
artwork (:mod:`signscene.signs.symbol_art`: block, line-and-chevron, filled-triangle,
outlined, rounded and knocked-out arrows; silhouette, outline and figure pictograms) and on
the reference dictionary artwork (:mod:`signscene.assets.symbols`), against a ``none`` class of
letters, digits, bars, frames and specks. It never saw the simulator's artwork, so the
benchmark's numbers on simulated boards are held-out numbers.

Input is the candidate's binary shape, cropped to its bounding box, centred in a square
(so the aspect ratio is kept) and resampled to 32 x 32 (:func:`shape_input`); the network
is run in numpy from the weights shipped in ``signs/models/symbols.npz`` (no torch at run
time). Scores are softmax probabilities; each direction has its own class (``left`` and
``right`` are different symbols), so nothing is searched over rotations or mirrors.

Example:
    >>> from signscene.assets.symbols import draw_symbol
    >>> mask = draw_symbol(Instruction.FORWARD_LEFT, 40)[..., 3] > 127
    >>> SymbolClassifier().classify(mask).instruction
    <Instruction.FORWARD_LEFT: 'forward-left'>
"""

from __future__ import annotations

import functools
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from importlib import resources

import cv2
import numpy as np

from signscene.errors import ConfigError, DataError
from signscene.instructions import Instruction

__all__ = [
    "CLASS_NAMES",
    "DEFAULT_SYMBOLS",
    "INPUT_PX",
    "BROKEN_SCORE",
    "MULTI_PART_SYMBOLS",
    "NONE_CLASS",
    "SymbolClassifier",
    "SymbolMatch",
    "KNOCKOUT_SURE",
    "binarize_symbol",
    "knockout_holes",
    "shape_input",
]

DEFAULT_SYMBOLS: tuple[Instruction, ...] = tuple(Instruction)
"""Every instruction has a class; ``locational`` is the "you are here" pin."""

NONE_CLASS = "none"
"""The class of shapes that are no symbol (letters, digits, bars, frames, specks)."""

CLASS_NAMES: tuple[str, ...] = (*(i.value for i in Instruction), NONE_CLASS)
"""The network's output classes, in order."""

INPUT_PX = 32
"""Side of the network's square input."""

MULTI_PART_SYMBOLS: frozenset[Instruction] = frozenset(
    {
        Instruction.STAIRS,
        Instruction.UP_STAIRS,
        Instruction.DOWN_STAIRS,
        Instruction.ESCALATOR,
        Instruction.UP_ESCALATOR,
        Instruction.DOWN_ESCALATOR,
        Instruction.TRAVELATOR,
        Instruction.LIFT,
    }
)
"""Symbols that may be drawn in several separate pieces; an arrow is one connected shape."""

BROKEN_SCORE = 0.75
"""Lowest probability at which a shape in several pieces is taken for a one-piece symbol."""

KNOCKOUT_SURE = 0.75
"""Below this probability a disc or panel symbol is also classified by its holes."""
KNOCKOUT_ALONE = 0.9
"""The holes' answer may change the symbol's kind (arrow or pictogram) only this sure."""
_PANEL_SOLIDITY, _PANEL_CONVEXITY, _PANEL_HOLES = 0.55, 0.9, 0.06
"""A panel is solid (ink over its filled outline), convex (filled outline over its hull), and
its holes are at least this share of it."""

_WEIGHTS = "symbols.npz"


@dataclass(frozen=True, slots=True, kw_only=True)
class SymbolMatch:
    """The classifier's answer for a candidate shape.

    Attributes:
        instruction: The most probable symbol.
        score: Its probability, in [0, 1].
        runner_up: The most probable other symbol.
        margin: ``score`` minus the runner-up's probability.
        none_score: Probability that the shape is no symbol at all.
    """

    instruction: Instruction
    score: float
    runner_up: Instruction | None
    margin: float
    none_score: float = 0.0


def shape_input(mask: np.ndarray, size_px: int = INPUT_PX) -> np.ndarray | None:
    """The network input of a binary or soft mask: cropped, squared, resampled.

    Args:
        mask: (H, W) bool, or float coverage in [0, 1], or uint8 in 0..255.
        size_px: Side of the output.

    Returns:
        (size_px, size_px) float32 in [0, 1]; None for an empty mask.
    """
    m = np.asarray(mask)
    if m.ndim != 2:
        raise DataError(f"a symbol mask must be (H, W), got shape {m.shape}")
    soft = m.astype(np.float32) / 255.0 if m.dtype == np.uint8 else m.astype(np.float32)
    ys, xs = np.nonzero(soft > 0.5)
    if len(ys) == 0:
        return None
    crop = soft[ys.min() : ys.max() + 1, xs.min() : xs.max() + 1]
    h, w = crop.shape
    side = max(h, w)
    square = np.zeros((side, side), np.float32)
    y0, x0 = (side - h) // 2, (side - w) // 2
    square[y0 : y0 + h, x0 : x0 + w] = crop
    interp = cv2.INTER_AREA if side > size_px else cv2.INTER_LINEAR
    return cv2.resize(square, (size_px, size_px), interpolation=interp)


def knockout_holes(mask: np.ndarray) -> np.ndarray | None:
    """The drawing knocked out of a disc or rounded panel (its holes), or None when the
    shape is not such a panel (an arrow, a letter, a pictogram drawn in ink)."""
    shape = np.ascontiguousarray(mask, dtype=np.uint8)
    contours, _ = cv2.findContours(shape, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if len(contours) != 1 or len(contours[0]) < 5:
        return None
    outline = np.zeros(shape.shape, np.uint8)
    cv2.drawContours(outline, contours, -1, 1, thickness=cv2.FILLED)
    area = float(np.count_nonzero(outline))
    hull = float(cv2.contourArea(cv2.convexHull(contours[0])))
    ink = float(np.count_nonzero(shape & outline))
    holes = outline.astype(bool) & ~shape.astype(bool)
    if area <= 0 or hull <= 0 or area / hull < _PANEL_CONVEXITY or ink / area < _PANEL_SOLIDITY:
        return None
    if np.count_nonzero(holes) < _PANEL_HOLES * area:
        return None
    return holes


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


@functools.lru_cache(maxsize=1)
def _weights() -> dict[str, np.ndarray]:
    path = resources.files("signscene.signs") / "models" / _WEIGHTS
    try:
        with resources.as_file(path) as file, np.load(file) as data:
            out = {k: np.ascontiguousarray(data[k], dtype=np.float32) for k in data.files if k != "classes"}
            classes = tuple(str(c) for c in data["classes"])
    except (OSError, KeyError, ValueError) as exc:
        raise DataError(f"the symbol classifier's weights are missing or damaged; reinstall signscene ({exc})", path=str(path)) from exc
    if classes != CLASS_NAMES:
        raise DataError(f"the symbol classifier's weights are for classes {classes}, expected {CLASS_NAMES}; retrain with tools/train_symbol_classifier.py", path=str(path))
    for v in out.values():
        v.flags.writeable = False
    return out


def _conv3x3_relu_pool(x: np.ndarray, w: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, C, H, W) -> (N, O, H/2, W/2): 3x3 convolution (zero padding 1), ReLU, 2x2 max pool."""
    n, c, h, wd = x.shape
    padded = np.pad(x, ((0, 0), (0, 0), (1, 1), (1, 1)))
    cols = np.lib.stride_tricks.sliding_window_view(padded, (3, 3), axis=(2, 3))  # N, C, H, W, 3, 3
    cols = cols.transpose(0, 2, 3, 1, 4, 5).reshape(n * h * wd, c * 9)
    out = cols @ w.reshape(w.shape[0], -1).T + b
    out = np.maximum(out, 0.0).reshape(n, h, wd, -1).transpose(0, 3, 1, 2)
    return out.reshape(n, -1, h // 2, 2, wd // 2, 2).max(axis=(3, 5))


def _logits(batch: np.ndarray) -> np.ndarray:
    """(N, 32, 32) float32 inputs -> (N, classes) logits."""
    p = _weights()
    x = batch[:, None].astype(np.float32)
    for k in (1, 2, 3):
        x = _conv3x3_relu_pool(x, p[f"conv{k}.weight"], p[f"conv{k}.bias"])
    x = x.reshape(len(x), -1)
    x = np.maximum(x @ p["fc1.weight"].T + p["fc1.bias"], 0.0)
    return x @ p["fc2.weight"].T + p["fc2.bias"]


class SymbolClassifier:
    """Names a binarised shape as one of the instructions' symbols, or as no symbol.

    Args:
        symbols: The instructions it may answer (default: all, incl. the "you are here" pin);
            the others' probability goes to no one (it is left out of the ranking).
    """

    def __init__(self, *, symbols: Sequence[Instruction] = DEFAULT_SYMBOLS) -> None:
        syms = tuple(Instruction(s) for s in symbols)
        if not syms:
            raise ConfigError("a symbol classifier needs at least one symbol")
        self.symbols = syms
        _weights()  # fail at construction, not at the first sign, if the weights are broken

    def probabilities(self, masks: Sequence[np.ndarray]) -> np.ndarray:
        """(N, classes) softmax probabilities for N masks, columns in :data:`CLASS_NAMES` order.

        An empty mask's row is all ``none``.
        """
        inputs = [shape_input(m) for m in masks]
        out = np.zeros((len(inputs), len(CLASS_NAMES)), np.float64)
        out[:, -1] = 1.0
        live = [k for k, x in enumerate(inputs) if x is not None]
        if live:
            logits = _logits(np.stack([inputs[k] for k in live])).astype(np.float64)
            logits -= logits.max(axis=1, keepdims=True)
            e = np.exp(logits)
            out[live] = e / e.sum(axis=1, keepdims=True)
        return out

    def scores(self, mask: np.ndarray) -> dict[Instruction, float]:
        """Probability of each of the classifier's symbols for one mask (empty for an empty mask)."""
        if shape_input(mask) is None:
            return {}
        probs = self.probabilities([mask])[0]
        return {s: float(probs[CLASS_NAMES.index(s.value)]) for s in self.symbols}

    def match(self, probs: np.ndarray, *, among: Collection[Instruction] | None = None) -> SymbolMatch | None:
        """The answer for one row of :meth:`probabilities`.

        Returns:
            The most probable allowed symbol, or None when the shape is more likely no
            symbol than any allowed one, or nothing is allowed.
        """
        allowed = [s for s in self.symbols if among is None or s in among]
        if not allowed:
            return None
        ranked = sorted(((float(probs[CLASS_NAMES.index(s.value)]), s) for s in allowed), key=lambda t: (-t[0], t[1].value))
        none = float(probs[-1])
        score, best = ranked[0]
        if none >= score:
            return None
        second, runner_up = ranked[1] if len(ranked) > 1 else (0.0, None)
        return SymbolMatch(instruction=best, score=score, runner_up=runner_up, margin=score - second, none_score=none)

    def classify(self, mask: np.ndarray, *, among: Collection[Instruction] | None = None) -> SymbolMatch | None:
        """The symbol a (H, W) mask of one shape shows.

        Args:
            mask: The candidate's shape.
            among: Consider only these symbols (None: all of the classifier's).

        Returns:
            The match; None for an empty mask, a shape that is no symbol, or when ``among``
            leaves nothing to consider.
        """
        # An empty mask's row is all "none", which match() answers with None.
        return self.match(self.probabilities([mask])[0], among=among)

    def classify_pieces(self, mask: np.ndarray, pieces: int) -> SymbolMatch | None:
        """The symbol a shape drawn in ``pieces`` separate parts shows.

        Several pieces are a pictogram (:data:`MULTI_PART_SYMBOLS`) unless the classifier is
        sure (probability >= :data:`BROKEN_SCORE`, 0.75) of another symbol: an arrow broken apart
        by blur or by thresholding a thin outline.

        A symbol knocked out of a disc or a rounded panel is a solid shape whose holes are
        the drawing; blur fills thin knocked-out strokes first, so the solid shape may say
        little. When the shape is such a panel and the classifier is not sure of it
        (below :data:`KNOCKOUT_SURE`), its holes are classified too and the surer answer
        is taken, if it is of the kind (arrow or pictogram) the shape itself looks most
        like, or very sure (:data:`KNOCKOUT_ALONE`).
        """
        holes = knockout_holes(mask) if pieces <= 1 else None
        rows = self.probabilities([mask] if holes is None else [mask, holes])
        match = self.match(rows[0])
        if pieces > 1 and match is not None and match.instruction not in MULTI_PART_SYMBOLS and match.score < BROKEN_SCORE:
            return self.match(rows[0], among=MULTI_PART_SYMBOLS)
        if holes is not None and (match is None or match.score < KNOCKOUT_SURE):
            inner = self.match(rows[1])
            # The holes of a blurred pictogram can look like an arrow (an escalator's
            # diagonal): they may only sharpen the shape's own reading of its kind (arrow
            # or pictogram), unless they are sure on their own.
            outer = CLASS_NAMES[int(np.argmax(rows[0][:-1]))]
            same_kind = inner is not None and (inner.instruction in MULTI_PART_SYMBOLS) == (Instruction(outer) in MULTI_PART_SYMBOLS)
            if inner is not None and (same_kind or inner.score >= KNOCKOUT_ALONE) and (match is None or inner.score > match.score):
                return inner
        return match

    def classify_image(self, rgb: np.ndarray) -> SymbolMatch | None:
        """Classify an RGB crop holding one symbol on a plain background."""
        return self.classify(binarize_symbol(rgb))
