"""The SiGNgapore / Stray Scanner scenario layout: lazy reader and exact writer.

Layout of one scenario folder (``<root>/E<env>/S<n>/``)::

    images/000000.png ...   RGB frames (or rgb.mp4)
    depth/000000.png ...    uint16 depth, millimetres (or .npy); may be lower resolution
    confidence/000000.png   uint8 0..2
    odometry.csv            timestamp, frame, x, y, z, qx, qy, qz, qw (world_from_camera)
    imu.csv                 timestamp, ax, ay, az, gx, gy, gz
    camera_matrix.csv       3x3 intrinsics of the RGB images
    VQA/query.json          lettered options (see signscene.io.query)
    annotations/            simulator ground truth (ignored unless asked for)

The recorder's world is gravity-aligned with y up (ARKit); the reader returns our z-up world
and OpenCV camera axes. Which camera axes the stored poses use is an option
(``camera_convention``), checked against the floor seen in depth.
"""

from __future__ import annotations

import csv
import logging
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

import numpy as np
from PIL import Image

from signscene.errors import DataError
from signscene.geometry import OPENGL_FROM_OPENCV, ZUP_FROM_YUP, invert, pose_from_quaternion, quaternion_from_pose
from signscene.io import images as imio
from signscene.io.query import Query, read_query, write_query
from signscene.types import Frame, Intrinsics

__all__ = [
    "CameraConvention",
    "ImuData",
    "GravityCheck",
    "Odometry",
    "Scenario",
    "ScenarioWriter",
    "open_scenario",
    "read_odometry",
    "read_imu",
    "read_camera_matrix",
]

log = logging.getLogger(__name__)

ODOMETRY_HEADER = ["timestamp", "frame", "x", "y", "z", "qx", "qy", "qz", "qw"]
IMU_HEADER = ["timestamp", "ax", "ay", "az", "gx", "gy", "gz"]
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
DEPTH_SUFFIXES = (".png", ".npy")


class CameraConvention(StrEnum):
    """Camera axes of the poses stored in ``odometry.csv``."""

    OPENCV = "opencv"
    """x right, y down, z forward (what Stray Scanner's own tools assume)."""
    OPENGL = "opengl"
    """x right, y up, z backward (ARKit's native camera axes)."""


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ImuData:
    """IMU samples: ``timestamps`` (M,) s, ``accel`` (M, 3) m/s^2, ``gyro`` (M, 3) rad/s, device frame."""

    timestamps: np.ndarray
    accel: np.ndarray
    gyro: np.ndarray


@dataclass(frozen=True, slots=True, kw_only=True)
class GravityCheck:
    """Result of checking the camera convention against the floor seen in depth.

    Attributes:
        ok: the floor lies below the camera along gravity.
        floor_offset_m: median height of bottom-of-image points relative to the camera
            (negative when the floor is below, as it should be).
        frames_used: how many frames had enough depth to judge.
    """

    ok: bool
    floor_offset_m: float
    frames_used: int


def _read_csv_rows(path: Path, expected: list[str], *, what: str) -> list[tuple[int, list[str]]]:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise DataError("file not found", path=path) from exc
    except UnicodeDecodeError as exc:
        raise DataError(f"not UTF-8 text ({exc})", path=path) from exc
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise DataError(f"empty file; expected a header row {', '.join(expected)}", path=path)
    header = [h.strip() for h in rows[0]]
    if len(header) != len(expected) or any(_is_number(h) for h in header):
        raise DataError(
            f"expected a {what} header row with {len(expected)} columns ({', '.join(expected)}), got {rows[0]}",
            path=path,
            line=1,
        )
    out = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(expected):
            raise DataError(f"expected {len(expected)} fields, got {len(row)}", path=path, line=lineno)
        out.append((lineno, row))
    return out


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _parse_floats(path: Path, lineno: int, row: list[str], names: Sequence[str]) -> list[float]:
    values = []
    for name, cell in zip(names, row, strict=True):
        try:
            value = float(cell)
        except ValueError as exc:
            raise DataError(f"not a number: {cell.strip()!r}", path=path, line=lineno, field=name) from exc
        if not math.isfinite(value):
            raise DataError(f"not finite: {cell.strip()!r}", path=path, line=lineno, field=name)
        values.append(value)
    return values


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Odometry:
    """The poses of ``odometry.csv``.

    Attributes:
        timestamps: (N,) float64 seconds, valid rows only.
        frame_ids: (N,) int64, valid rows only.
        world_from_camera: (N, 4, 4) float64, z-up world, OpenCV camera axes.
        all_frame_ids: (M,) int64 frame numbers of every row, skipped ones included.
        skipped: ``(line, frame, reason)`` of rows skipped with ``bad_poses="skip"``.
    """

    timestamps: np.ndarray
    frame_ids: np.ndarray
    world_from_camera: np.ndarray
    all_frame_ids: np.ndarray
    skipped: tuple[tuple[int, int, str], ...]


def read_odometry(
    path: str | Path,
    *,
    camera_convention: CameraConvention | str = CameraConvention.OPENCV,
    bad_poses: str = "raise",
) -> Odometry:
    """Read ``odometry.csv``.

    Args:
        path: the file.
        camera_convention: camera axes of the stored poses.
        bad_poses: ``"raise"`` (default) or ``"skip"``: rows whose pose is NaN, infinite or has
            a zero / unnormalised quaternion (tracking loss) are recorded in ``skipped`` and
            left out. Rows with a wrong field count or frame number always raise.

    Raises:
        DataError: naming the file, the line and the field.
    """
    if bad_poses not in ("raise", "skip"):
        raise DataError(f"bad_poses must be 'raise' or 'skip', got {bad_poses!r}")
    path = Path(path)
    convention = CameraConvention(camera_convention)
    rows = _read_csv_rows(path, ODOMETRY_HEADER, what="odometry")
    if not rows:
        raise DataError("no poses (only a header row)", path=path)
    timestamps: list[float] = []
    frame_ids: list[int] = []
    all_ids: list[int] = []
    poses: list[np.ndarray] = []
    skipped: list[tuple[int, int, str]] = []
    for lineno, row in rows:
        frame_cell = row[1].strip()
        try:
            frame = float(frame_cell)
        except ValueError as exc:
            raise DataError(f"not a number: {frame_cell!r}", path=path, line=lineno, field="frame") from exc
        if not np.isfinite(frame) or frame != int(frame) or frame < 0:
            raise DataError(f"frame must be a non-negative integer, got {frame_cell!r}", path=path, line=lineno, field="frame")
        if all_ids and frame <= all_ids[-1]:
            raise DataError(f"frame numbers must increase, got {int(frame)} after {all_ids[-1]}", path=path, line=lineno, field="frame")
        all_ids.append(int(frame))
        try:
            t, _, x, y, z, qx, qy, qz, qw = _parse_floats(path, lineno, row, ODOMETRY_HEADER)
            q = np.array([qx, qy, qz, qw])
            if np.linalg.norm(q) < 1e-6:
                raise DataError("zero quaternion", path=path, line=lineno, field="qx/qy/qz/qw")
            if abs(np.linalg.norm(q) - 1.0) > 1e-2:
                raise DataError(
                    f"quaternion norm is {np.linalg.norm(q):.4f}, expected 1 (are the columns in the order qx, qy, qz, qw?)",
                    path=path,
                    line=lineno,
                    field="qx/qy/qz/qw",
                )
        except DataError as exc:
            if bad_poses == "raise":
                raise
            skipped.append((lineno, int(frame), exc.message))
            continue
        timestamps.append(t)
        frame_ids.append(int(frame))
        world_yup_from_camera = pose_from_quaternion(np.array([x, y, z]), q)
        if convention is CameraConvention.OPENGL:
            world_yup_from_camera = world_yup_from_camera @ OPENGL_FROM_OPENCV
        poses.append(ZUP_FROM_YUP @ world_yup_from_camera)
    if not poses:
        raise DataError("every pose row was skipped as invalid", path=path)
    return Odometry(
        timestamps=np.array(timestamps),
        frame_ids=np.array(frame_ids, dtype=np.int64),
        world_from_camera=np.stack(poses),
        all_frame_ids=np.array(all_ids, dtype=np.int64),
        skipped=tuple(skipped),
    )


def read_imu(path: str | Path) -> ImuData:
    """Read ``imu.csv`` (timestamp, 3 accelerations, 3 angular rates)."""
    path = Path(path)
    rows = _read_csv_rows(path, IMU_HEADER, what="imu")
    values = np.array([_parse_floats(path, lineno, row, IMU_HEADER) for lineno, row in rows]).reshape(-1, 7)
    return ImuData(timestamps=values[:, 0].copy(), accel=values[:, 1:4].copy(), gyro=values[:, 4:7].copy())


def read_camera_matrix(path: str | Path) -> np.ndarray:
    """Read ``camera_matrix.csv`` (3 rows of 3 comma-separated numbers) as a (3, 3) float64 array."""
    path = Path(path)
    try:
        lines = [ln for ln in path.read_text(encoding="utf-8").splitlines() if ln.strip()]
    except FileNotFoundError as exc:
        raise DataError("file not found", path=path) from exc
    if len(lines) != 3:
        raise DataError(f"expected 3 rows, got {len(lines)}", path=path)
    k = np.empty((3, 3))
    for r, line in enumerate(lines):
        cells = line.split(",")
        if len(cells) != 3:
            raise DataError(f"expected 3 fields, got {len(cells)}", path=path, line=r + 1)
        k[r] = _parse_floats(path, r + 1, cells, [f"K[{r}][{c}]" for c in range(3)])
    if k[0, 0] <= 0 or k[1, 1] <= 0 or not np.allclose(k[2], [0, 0, 1]) or k[1, 0] != 0 or k[0, 1] != 0:
        raise DataError(f"not a camera matrix [[fx,0,cx],[0,fy,cy],[0,0,1]]: {k.tolist()}", path=path)
    return k


def _frame_files(
    folder: Path, suffixes: tuple[str, ...], frame_ids: np.ndarray, *, what: str, all_frame_ids: np.ndarray
) -> list[Path]:
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in suffixes and p.stem.isdigit())
    if not files:
        raise DataError(f"no {what} files ({', '.join(suffixes)}) found", path=folder)
    if len(files) != len(all_frame_ids):
        raise DataError(
            f"{len(files)} {what} files but odometry.csv has {len(all_frame_ids)} poses; every frame needs one",
            path=folder,
        )
    by_id = {int(p.stem): p for p in files}
    missing = [int(f) for f in frame_ids if int(f) not in by_id]
    if missing:
        raise DataError(f"no {what} file for frame(s) {missing[:5]}", path=folder)
    return [by_id[int(f)] for f in frame_ids]


class Scenario:
    """One recorded (or simulated) scenario, read lazily: frames load on access.

    Use :func:`open_scenario`. Indexing is by position (``0 .. len - 1``); ``frame_ids`` maps a
    position to the recording's frame number (what ``query.json`` refers to).
    """

    def __init__(
        self,
        root: str | Path,
        *,
        camera_convention: CameraConvention | str = CameraConvention.OPENCV,
        depth_scale: float = 1.0 / imio.MM_PER_M,
        bad_poses: str = "raise",
    ) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise DataError("scenario folder not found", path=self.root)
        self.camera_convention = CameraConvention(camera_convention)
        self.depth_scale = depth_scale
        odometry = read_odometry(self.root / "odometry.csv", camera_convention=self.camera_convention, bad_poses=bad_poses)
        self.timestamps = odometry.timestamps
        self.frame_ids = odometry.frame_ids
        self.world_from_camera = odometry.world_from_camera
        self._all_frame_ids = odometry.all_frame_ids
        self.skipped_poses = odometry.skipped
        """Rows of odometry.csv left out with ``bad_poses="skip"``: (line, frame, reason)."""
        self._position = {int(f): i for i, f in enumerate(self.frame_ids)}
        self._video: imio.VideoReader | None = None
        self._rgb_files: list[Path] | None = None
        images = self.root / "images"
        video = self.root / "rgb.mp4"
        if images.is_dir():
            self._rgb_files = _frame_files(
                images, IMAGE_SUFFIXES, self.frame_ids, what="image", all_frame_ids=self._all_frame_ids
            )
            width, height = self._image_size(self._rgb_files[0])
        elif video.is_file():
            self._video = imio.VideoReader(video)
            if len(self._video) != len(self._all_frame_ids):
                raise DataError(
                    f"video has {len(self._video)} frames but odometry.csv has {len(self._all_frame_ids)} poses",
                    path=video,
                )
            self._video_positions = [int(np.searchsorted(self._all_frame_ids, f)) for f in self.frame_ids]
            width, height = self._video.width, self._video.height
        else:
            raise DataError("no images/ folder and no rgb.mp4", path=self.root)
        self.intrinsics = Intrinsics.from_matrix(
            read_camera_matrix(self.root / "camera_matrix.csv"), width=width, height=height
        )
        self._depth_files = self._optional_files("depth", DEPTH_SUFFIXES)
        self._confidence_files = self._optional_files("confidence", (".png",))
        if self._confidence_files is not None and self._depth_files is None:
            raise DataError("confidence/ exists but depth/ does not", path=self.root / "confidence")
        self.depth_size: tuple[int, int] | None = None
        if self._depth_files is not None:
            first = self._depth_files[0]
            self.depth_size = (
                tuple(reversed(np.load(first, mmap_mode="r").shape[:2])) if first.suffix == ".npy" else self._image_size(first)
            )
        self.imu = read_imu(self.root / "imu.csv") if (self.root / "imu.csv").exists() else None
        query_path = self.root / "VQA" / "query.json"
        self.query: Query | None = (
            read_query(query_path, image_size=(width, height), frame_count=None)
            if query_path.exists()
            else None
        )
        if self.query is not None:
            for i, option in enumerate(self.query.options):
                if option.frame_id not in self._position:
                    raise DataError(
                        f"frame_id {option.frame_id} is not a frame of this scenario",
                        path=query_path,
                        field=f"answers[{i}].{option.letter}.frame_id",
                    )

    @staticmethod
    def _image_size(path: Path) -> tuple[int, int]:
        try:
            with Image.open(path) as im:
                return im.size
        except (OSError, SyntaxError, ValueError) as exc:
            raise DataError(f"cannot read image header ({exc})", path=path) from exc

    def _optional_files(self, name: str, suffixes: tuple[str, ...]) -> list[Path] | None:
        folder = self.root / name
        if not folder.is_dir():
            return None
        return _frame_files(folder, suffixes, self.frame_ids, what=name, all_frame_ids=self._all_frame_ids)

    @property
    def name(self) -> str:
        return self.root.name

    @property
    def env(self) -> str:
        """The environment folder name (``E<env>``) this scenario lies in."""
        return self.root.parent.name

    @property
    def has_depth(self) -> bool:
        return self._depth_files is not None

    @property
    def annotations_dir(self) -> Path | None:
        folder = self.root / "annotations"
        return folder if folder.is_dir() else None

    @property
    def duration_s(self) -> float:
        return float(self.timestamps[-1] - self.timestamps[0])

    @property
    def trajectory_length_m(self) -> float:
        positions = self.world_from_camera[:, :3, 3]
        return float(np.linalg.norm(np.diff(positions, axis=0), axis=1).sum())

    def position_of(self, frame_id: int) -> int:
        """Position (0-based index) of the frame with recording number ``frame_id``."""
        try:
            return self._position[int(frame_id)]
        except KeyError as exc:
            raise DataError(f"no frame {frame_id} in this scenario", path=self.root) from exc

    def __len__(self) -> int:
        return len(self.frame_ids)

    def __getitem__(self, i: int) -> Frame:
        if not -len(self) <= i < len(self):
            raise IndexError(f"frame position {i} out of range for {len(self)} frames")
        i %= len(self)
        if self._rgb_files is not None:
            source = self._rgb_files[i]
            rgb = imio.read_rgb(source)
        else:
            assert self._video is not None
            source = self._video.path
            rgb = self._video.read(self._video_positions[i])
        if rgb.shape[:2] != (self.intrinsics.height, self.intrinsics.width):
            raise DataError(
                f"image is {rgb.shape[1]}x{rgb.shape[0]}, other frames are "
                f"{self.intrinsics.width}x{self.intrinsics.height}",
                path=source,
            )
        depth = confidence = None
        if self._depth_files is not None:
            depth = imio.read_depth(self._depth_files[i], depth_scale=self.depth_scale)
            if self.depth_size is not None and depth.shape[::-1] != self.depth_size:
                raise DataError(f"depth is {depth.shape[1]}x{depth.shape[0]}, expected {self.depth_size[0]}x{self.depth_size[1]}", path=self._depth_files[i])
        if self._confidence_files is not None:
            confidence = imio.read_confidence(self._confidence_files[i])
            if depth is not None and confidence.shape != depth.shape:
                raise DataError(
                    f"confidence is {confidence.shape[1]}x{confidence.shape[0]} but depth is {depth.shape[1]}x{depth.shape[0]}",
                    path=self._confidence_files[i],
                )
        return Frame(
            index=int(self.frame_ids[i]),
            timestamp=float(self.timestamps[i]),
            rgb=rgb,
            intrinsics=self.intrinsics,
            world_from_camera=self.world_from_camera[i].copy(),
            depth=depth,
            confidence=confidence,
            source=str(source),
        )

    def frames(self, *, stride: int = 1) -> Iterator[Frame]:
        """Iterate over frames in order, loading one at a time."""
        for i in range(0, len(self), stride):
            yield self[i]

    def frame_by_id(self, frame_id: int) -> Frame:
        return self[self.position_of(frame_id)]

    def check_gravity(self, *, samples: int = 5, min_points: int = 50) -> GravityCheck:
        """Check that the floor seen at the bottom of the depth images lies below the camera.

        With the wrong ``camera_convention`` the camera's y axis is flipped, and what the
        bottom rows see appears above the camera.
        """
        from signscene.geometry import backproject_depth, transform_points

        if self._depth_files is None:
            return GravityCheck(ok=True, floor_offset_m=float("nan"), frames_used=0)
        offsets: list[float] = []
        for i in np.linspace(0, len(self) - 1, num=min(samples, len(self))).round().astype(int):
            depth = imio.read_depth(self._depth_files[i], depth_scale=self.depth_scale)
            h, w = depth.shape
            k = self.intrinsics.scaled(w, h)
            mask = np.zeros_like(depth, dtype=bool)
            mask[int(0.8 * h) :, :] = True
            points, _ = backproject_depth(depth, k, mask)
            if len(points) < min_points:
                continue
            world = transform_points(self.world_from_camera[i], points)
            offsets.append(float(np.median(world[:, 2]) - self.world_from_camera[i, 2, 3]))
        if not offsets:
            return GravityCheck(ok=True, floor_offset_m=float("nan"), frames_used=0)
        offset = float(np.median(offsets))
        return GravityCheck(ok=offset < 0.0, floor_offset_m=offset, frames_used=len(offsets))

    def close(self) -> None:
        if self._video is not None:
            self._video.close()


def open_scenario(
    root: str | Path,
    *,
    camera_convention: CameraConvention | str = CameraConvention.OPENCV,
    check_gravity: bool = True,
    strict: bool = False,
    bad_poses: str = "raise",
) -> Scenario:
    """Open a scenario folder, validating its files (frames themselves load lazily).

    Args:
        root: the ``S<n>`` folder.
        camera_convention: camera axes of the stored poses (``"opencv"`` or ``"opengl"``).
        check_gravity: check the convention against depth and warn when it looks wrong.
        strict: raise a DataError instead of warning.
        bad_poses: ``"raise"`` or ``"skip"`` rows with invalid poses (see :func:`read_odometry`).

    Raises:
        DataError: naming the file, line and field at fault.
    """
    scenario = Scenario(root, camera_convention=camera_convention, bad_poses=bad_poses)
    if scenario.skipped_poses:
        log.warning("%s: skipped %d frame(s) with invalid poses", scenario.root, len(scenario.skipped_poses))
    if check_gravity:
        check = scenario.check_gravity()
        if not check.ok:
            other = "opengl" if scenario.camera_convention is CameraConvention.OPENCV else "opencv"
            message = (
                f"the floor seen in depth lies {check.floor_offset_m:+.2f} m above the camera: the poses look "
                f"like {other} camera axes; pass camera_convention='{other}' (CLI: --camera-convention {other})"
            )
            if strict:
                raise DataError(message, path=scenario.root / "odometry.csv")
            log.warning("%s: %s", scenario.root, message)
    return scenario


class ScenarioWriter:
    """Write a scenario in the SiGNgapore layout, one frame at a time.

    ``write`` then :func:`open_scenario` round-trips frames (PNG), poses (to float64
    precision), intrinsics, IMU, and the query; depth to the millimetre.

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
        camera_convention: CameraConvention | str = CameraConvention.OPENCV,
    ) -> None:
        if depth_format not in ("png", "npy"):
            raise DataError(f"depth_format must be 'png' or 'npy', got {depth_format!r}")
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
        imio.write_rgb(self.root / "images" / f"{name}.png", frame.rgb)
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
