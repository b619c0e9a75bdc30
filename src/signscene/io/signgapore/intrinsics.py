"""Checking a stored camera matrix against the frames it is used for.

``camera_matrix.csv`` (and the per-frame columns of ``odometry.csv``) hold the intrinsics of
the camera's full resolution; frames cut from the video, or resized, may be smaller. A matrix
whose principal point lies near the centre of the frames is used as it is; one that fits the
frames once uniformly rescaled is scaled (and said so); anything else is rejected with a
message that says why.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from signscene.errors import DataError
from signscene.types import Intrinsics

__all__ = ["FittedIntrinsics", "fit_intrinsics"]


@dataclass(frozen=True, slots=True, kw_only=True)
class FittedIntrinsics:
    """Intrinsics for the frames, and how they were obtained from the stored matrix.

    Attributes:
        intrinsics: for the frames' resolution.
        scale: the factor applied (1.0 when the matrix already fits).
        source_size: ``(width, height)`` the stored matrix belongs to (the frames' own when it fits).
    """

    intrinsics: Intrinsics
    scale: float
    source_size: tuple[int, int]

    @property
    def scaled(self) -> bool:
        return self.scale != 1.0


def _centred(cx: float, cy: float, width: int, height: int, tolerance: float) -> bool:
    return abs(cx + 0.5 - width / 2) <= tolerance * width and abs(cy + 0.5 - height / 2) <= tolerance * height


def fit_intrinsics(
    k: np.ndarray, *, width: int, height: int, path: str | Path | None = None, tolerance: float = 0.15,
    scale_agreement: float = 0.03,
) -> FittedIntrinsics:
    """Intrinsics for ``width`` x ``height`` frames from a stored 3x3 camera matrix.

    Args:
        k: (3, 3) ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` in pixels.
        width: the frames' width, pixels.
        height: the frames' height, pixels.
        path: the file the matrix comes from, for messages.
        tolerance: the principal point may lie this fraction of the image size from its centre.
        scale_agreement: how closely the horizontal and vertical scale must agree (relative)
            for the matrix to count as one of a uniformly rescaled image.

    Raises:
        DataError: the matrix fits neither the frames nor a uniformly rescaled version of
            them; the message says which resolution it seems to belong to.

    >>> k = np.array([[1400.0, 0, 959.5], [0, 1400.0, 719.5], [0, 0, 1]])
    >>> fitted = fit_intrinsics(k, width=480, height=360)
    >>> fitted.scale, fitted.source_size, fitted.intrinsics.fx
    (0.25, (1920, 1440), 350.0)
    """
    k = np.asarray(k, dtype=np.float64)
    fx, fy, cx, cy = float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2])
    if _centred(cx, cy, width, height, tolerance):
        return FittedIntrinsics(
            intrinsics=Intrinsics(fx=fx, fy=fy, cx=cx, cy=cy, width=width, height=height), scale=1.0,
            source_size=(width, height),
        )
    where = f"camera matrix (cx={cx:g}, cy={cy:g})"
    if cx > 0 and cy > 0:
        sx = (width / 2) / (cx + 0.5)
        sy = (height / 2) / (cy + 0.5)
        if abs(sx - sy) <= scale_agreement * max(sx, sy):
            source = (int(round(width / sx)), int(round(height / sy)))
            if source[0] > 0 and source[1] > 0:
                scaled = Intrinsics(fx=fx, fy=fy, cx=cx, cy=cy, width=source[0], height=source[1]).scaled(width, height)
                return FittedIntrinsics(intrinsics=scaled, scale=round(width / source[0], 6), source_size=source)
        if _centred(cx, cy, height, width, tolerance) or abs((width / 2) / (cy + 0.5) - (height / 2) / (cx + 0.5)) <= (
            scale_agreement * max(sx, sy)
        ):
            raise DataError(
                f"{where} belongs to an image of about {int(round(2 * cx + 1))}x{int(round(2 * cy + 1))}, but the "
                f"frames are {width}x{height}: the frames are turned by 90 degrees against the intrinsics; turn them "
                "back or write the intrinsics of the turned frames",
                path=path,
            )
    raise DataError(
        f"{where}: the principal point lies far from the centre of the {width}x{height} frames and the matrix fits "
        f"no uniformly rescaled resolution of them (a {int(round(2 * cx + 1))}x{int(round(2 * cy + 1))} image would "
        "fit); write the intrinsics of these frames",
        path=path,
    )
