"""The scenario writer: :class:`ScenarioWriter`, one frame at a time, exact round trip with the reader."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from signscene.errors import DataError
from signscene.geometry import OPENGL_FROM_OPENCV, ZUP_FROM_YUP, invert, quaternion_from_pose
from signscene.io import images as imio
from signscene.io.query import Query, write_query
from signscene.io.signgapore.layout import IMU_HEADER, ODOMETRY_HEADER, CameraConvention, ImuData
from signscene.types import Frame, Intrinsics

__all__ = ["ScenarioWriter"]


class ScenarioWriter:
    """Write a scenario in the SiGNgapore layout, one frame at a time.

    ``write`` then :func:`open_scenario` round-trips frames (PNG; ``image_format="jpg"``
    writes JPEG at quality 95, as phone apps do, smaller and faster to read but lossy), poses
    (to float64 precision), intrinsics, IMU, and the query; depth to the millimetre.

    Example:
        >>> with ScenarioWriter(path, intrinsics=k) as w:  # doctest: +SKIP
        ...     for frame in frames:
        ...         w.write_frame(frame)
    """

    def __init__(
        self,
        root: str | Path,
        *,
        intrinsics: Intrinsics,
        depth_format: str = "png",
        image_format: str = "png",
        camera_convention: CameraConvention | str = CameraConvention.OPENCV,
    ) -> None:
        if depth_format not in ("png", "npy"):
            raise DataError(f"depth_format must be 'png' or 'npy', got {depth_format!r}")
        if image_format not in ("png", "jpg"):
            raise DataError(f"image_format must be 'png' or 'jpg', got {image_format!r}")
        self.image_format = image_format
        self.root = Path(root)
        self.intrinsics = intrinsics
        self.depth_format = depth_format
        self.camera_convention = CameraConvention(camera_convention)
        (self.root / "images").mkdir(parents=True, exist_ok=True)
        self._odometry: list[str] = []
        self._last_frame = -1
        self._has_depth: bool | None = None
        self._closed = False

    def __enter__(self) -> ScenarioWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def write_frame(self, frame: Frame) -> None:
        """Write one frame's images now and remember its pose for ``odometry.csv``."""
        if frame.intrinsics != self.intrinsics:
            raise DataError("frame intrinsics differ from the scenario's", field="intrinsics")
        if frame.index <= self._last_frame:
            raise DataError(f"frame indices must increase, got {frame.index} after {self._last_frame}", field="index")
        has_depth = frame.depth is not None
        if self._has_depth is None:
            self._has_depth = has_depth
            if has_depth:
                (self.root / "depth").mkdir(exist_ok=True)
            if frame.confidence is not None:
                (self.root / "confidence").mkdir(exist_ok=True)
        elif has_depth != self._has_depth:
            raise DataError("either every frame has depth or none does", field="depth")
        name = f"{frame.index:06d}"
        imio.write_rgb(self.root / "images" / f"{name}.{self.image_format}", frame.rgb)
        if frame.depth is not None:
            imio.write_depth(self.root / "depth" / f"{name}.{self.depth_format}", frame.depth)
        if frame.confidence is not None:
            imio.write_confidence(self.root / "confidence" / f"{name}.png", frame.confidence)
        world_yup_from_camera = invert(ZUP_FROM_YUP) @ frame.world_from_camera
        if self.camera_convention is CameraConvention.OPENGL:
            world_yup_from_camera = world_yup_from_camera @ OPENGL_FROM_OPENCV
        t, q = quaternion_from_pose(world_yup_from_camera)
        values = [frame.timestamp, *t, *q]
        cells = [repr(float(v)) for v in values]
        self._odometry.append(", ".join([cells[0], str(frame.index), *cells[1:]]))
        self._last_frame = frame.index

    def write_imu(self, imu: ImuData) -> None:
        rows = np.column_stack([imu.timestamps, imu.accel, imu.gyro])
        lines = [", ".join(IMU_HEADER)] + [", ".join(repr(float(v)) for v in row) for row in rows]
        (self.root / "imu.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")

    def write_query(self, query: Query) -> None:
        write_query(self.root / "VQA" / "query.json", query)

    def close(self) -> None:
        """Write ``odometry.csv`` and ``camera_matrix.csv``."""
        if self._closed:
            return
        self._closed = True
        if not self._odometry:
            raise DataError("no frames were written", path=self.root)
        (self.root / "odometry.csv").write_text(
            "\n".join([", ".join(ODOMETRY_HEADER), *self._odometry]) + "\n", encoding="utf-8"
        )
        k = self.intrinsics.matrix
        (self.root / "camera_matrix.csv").write_text(
            "\n".join(",".join(repr(float(v)) for v in row) for row in k) + "\n", encoding="utf-8"
        )
