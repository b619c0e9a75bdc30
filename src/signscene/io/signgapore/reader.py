"""The lazy scenario reader: :class:`Scenario` (frames load on access) and :func:`open_scenario`."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from PIL import Image

from signscene.errors import DataError
from signscene.io import images as imio
from signscene.io.query import Query, read_query
from signscene.io.sequence import FrameSequence
from signscene.io.signgapore.csvfiles import read_camera_matrix, read_imu, read_odometry
from signscene.io.signgapore.layout import DEPTH_SUFFIXES, IMAGE_SUFFIXES, CameraConvention, GravityCheck
from signscene.types import Frame, Intrinsics

__all__ = ["Scenario", "open_scenario"]

log = logging.getLogger(__package__)  # warnings name the package, signscene.io.signgapore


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


class Scenario(FrameSequence):
    """One recorded (or simulated) scenario, read lazily: frames load on access.

    Use :func:`open_scenario`. Indexing is by position (``0 .. len - 1``); ``frame_ids`` maps a
    position to the recording's frame number (what ``query.json`` refers to).
    """

    missing_frame_message = "no frame {frame_id} in this scenario"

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
        self._index_frames()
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

    def _load(self, i: int) -> Frame:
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
