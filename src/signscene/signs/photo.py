"""Parse one sign from an image file's pixels: a frontal crop, or a photo with one board.

This is the library side of ``signscene parse IMAGE``: :func:`parse_sign_image` finds the
board (:func:`signscene.signs.board.find_board`), warps it to a frontal view when its
outline is a clear quadrilateral, and runs a parser on it (by default the offline one).
:func:`read_photo` returns the board found with the parse.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from signscene.errors import DataError
from signscene.signs.base import ParseResult, SignParser, check_sign_image
from signscene.signs.board import BoardCrop, BoardFind, find_board
from signscene.signs.ocr import RapidOcrEngine

__all__ = ["BoardCrop", "BoardFind", "PhotoParse", "find_board", "load_rgb", "parse_sign_image", "read_photo"]


def load_rgb(path: str | Path) -> np.ndarray:
    """Read an image file as (H, W, 3) uint8 RGB (alpha dropped, grey expanded).

    Raises:
        DataError: The file is missing or not an image.
    """
    try:
        with Image.open(path) as img:
            return np.asarray(img.convert("RGB"), dtype=np.uint8).copy()
    except FileNotFoundError as exc:
        raise DataError("image file not found", path=path) from exc
    except (OSError, ValueError) as exc:
        raise DataError(f"cannot read the image ({exc})", path=path) from exc


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class PhotoParse:
    """A parse of a photo and where its board was found.

    Attributes:
        board: The board found (its frontal view is what was parsed).
        result: The parse.
    """

    board: BoardCrop
    result: ParseResult


def read_photo(image: np.ndarray, parser: SignParser, *, find: bool = True) -> PhotoParse:
    """Find the board in an (H, W, 3) uint8 RGB image and parse it (see :func:`parse_sign_image`).

    A photo with no text gives no cues and one failure saying so; the parser is not run.
    """
    image = check_sign_image(image)
    if not find:
        return PhotoParse(board=BoardCrop(image=image, quad=None), result=parser.parse(image))
    ocr = getattr(parser, "ocr", None)
    board = find_board(image, ocr=ocr if isinstance(ocr, RapidOcrEngine) else None)
    if board.status is BoardFind.NO_TEXT:
        failure = "no text found in the image: no sign board to read"
        return PhotoParse(board=board, result=ParseResult(cues=(), failures=(failure,), parser=parser.name))
    return PhotoParse(board=board, result=parser.parse(board.image))


def parse_sign_image(
    image: np.ndarray | str | Path, parser: SignParser | None = None, *, find: bool = True
) -> ParseResult:
    """Parse the sign in an image: a frontal crop, or a photo with one board in it.

    This is what ``signscene parse IMAGE`` runs. The board is located first (see
    :func:`find_board`; ``find=False`` parses the image as it is). The result's cues are
    the sign's (location, instruction) pairs in reading order; ``failures`` says what could
    not be read (an image without text gives no cues and says so); ``to_json_dict()`` gives
    the CLI's JSON.

    Args:
        image: (H, W, 3) uint8 RGB, or the path of an image file.
        parser: The sign parser (default: :class:`~signscene.signs.offline.OfflineSignParser`).
        find: Look for the board in the image first.

    Returns:
        The parse. Its cues are untrusted text (locations) with checked instructions.

    Example:
        >>> import numpy as np
        >>> result = parse_sign_image(np.full((64, 64, 3), 255, np.uint8))
        >>> result.cues, result.failures
        ((), ('no text found in the image: no sign board to read',))
    """
    if isinstance(image, str | Path):
        image = load_rgb(image)
    image = check_sign_image(image)
    if parser is None:
        from signscene.signs.offline import OfflineSignParser

        parser = OfflineSignParser()
    return read_photo(image, parser, find=find).result
