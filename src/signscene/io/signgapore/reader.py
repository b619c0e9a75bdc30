"""The lazy scenario reader: :class:`Scenario` (frames load on access).

Open one with :func:`~signscene.io.signgapore.opening.open_scenario`, which also warns about
what the reader tolerated and checks the camera convention against gravity.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from PIL import Image

from signscene.errors import DataError
from signscene.io import images as imio
from signscene.io.query import Query, read_query
from signscene.io.sequence import FrameSequence
from signscene.io.signgapore.csvfiles import read_camera_matrix, read_imu, read_odometry
from signscene.io.signgapore.intrinsics import fit_intrinsics
from signscene.io.signgapore.layout import DEPTH_SUFFIXES, IMAGE_SUFFIXES, CameraConvention, GravityCheck
from signscene.io.signgapore.sources import FrameFiles
from signscene.io.signgapore.upright import turn_image, turn_intrinsics, turn_point, turn_pose, upright_turns
from signscene.types import Frame, Intrinsics

__all__ = ["Scenario"]

class Scenario(FrameSequence):
    """One recorded (or simulated) scenario, read lazily: frames load on access.

    Use :func:`open_scenario`. Indexing is by position (``0 .. len - 1``); ``frame_ids`` maps a
    position to the recording's frame number (what ``query.json`` refers to).

    Reads the layouts the app and the authors' release write: frames from ``images/`` or
    ``rgb.mp4`` (decoded in order, never by seeking), depth and confidence from their folders
    or from ``depth.zip`` / ``confidence.zip`` in place, 9- or 15-column ``odometry.csv``
    (per-frame intrinsics). What does not line up is kept, counted and warned about rather
    than refused: a video one frame shorter or longer than the poses (aligned from the first
    frame), frames without a depth or confidence file (kept without them).

    Attributes:
        skipped_poses: rows of odometry.csv left out with ``bad_poses="skip"``: (line, frame, reason).
        query_error: why ``VQA/query.json`` could not be read, or None; :attr:`query` raises it.
        dropped_frames: ``(frame, reason)`` of poses left out because they have no picture
            (the video is one frame shorter, or one image file is missing).
        unused_video_frames: video frames beyond the last pose (0 or 1).
        missing_depth: frame numbers kept without depth (no depth file for them).
        missing_confidence: frame numbers with depth but no confidence file.
        intrinsics_scale: the factor the stored camera matrix was scaled by to fit the frames
            (1.0 when it already fit; see :func:`~signscene.io.signgapore.intrinsics.fit_intrinsics`).
        turns: counter-clockwise quarter turns applied to every frame to make it upright (a
            recording held on its side; see :mod:`~signscene.io.signgapore.upright`); pictures,
            depth, confidence, intrinsics, poses and query points are all of the turned view.
    """

    missing_frame_message = "no frame {frame_id} in this scenario"

    def __init__(
        self,
        root: str | Path,
        *,
        camera_convention: CameraConvention | str = CameraConvention.OPENCV,
        depth_scale: float = 1.0 / imio.MM_PER_M,
        bad_poses: str = "raise",
        upright: bool = True,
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
        self._frame_k = odometry.intrinsics
        self._all_frame_ids = odometry.all_frame_ids
        self.skipped_poses = odometry.skipped
        self.dropped_frames: tuple[tuple[int, str], ...] = ()
        self.unused_video_frames = 0
        self._video: imio.VideoReader | None = None
        self._rgb: FrameFiles | None = None
        self._video_index: dict[int, int] = {}
        images = self.root / "images"
        video = self.root / "rgb.mp4"
        if images.is_dir():
            self._rgb = FrameFiles.find(self.root, "images", IMAGE_SUFFIXES)
            if self._rgb is None:
                raise DataError(f"no image files ({', '.join(IMAGE_SUFFIXES)}) found", path=images)
            missing = [int(f) for f in self.frame_ids if int(f) not in self._rgb]
            if len(missing) > 1:
                raise DataError(
                    f"no image file for frame(s) {missing[:5]}{' ...' if len(missing) > 5 else ''} "
                    f"({len(missing)} of {len(self.frame_ids)} poses); every pose but one needs its image",
                    path=images,
                )
            self._drop_frames(missing, "no image file")
            width, height = self._image_size(self._rgb.path_of(int(self.frame_ids[0])))
        elif video.is_file():
            self._video = imio.VideoReader(video)
            self._align_video(video)
            width, height = self._video.width, self._video.height
        else:
            raise DataError("no images/ folder and no rgb.mp4", path=self.root)
        self._index_frames()
        self._fit_intrinsics(width, height)
        self.turns = upright_turns(self.world_from_camera) if upright else 0
        if self.turns:
            self.intrinsics = turn_intrinsics(self.intrinsics, self.turns)
            self.world_from_camera = turn_pose(self.world_from_camera, self.turns)
            if self._frame_k is not None:
                self._frame_intrinsics = [turn_intrinsics(k, self.turns) for k in self._frame_intrinsics]
        self._depth = FrameFiles.find(self.root, "depth", DEPTH_SUFFIXES)
        self._confidence = FrameFiles.find(self.root, "confidence", (".png",))
        if self._confidence is not None and self._depth is None:
            raise DataError("confidence exists but depth does not (no depth/ folder or depth.zip)", path=self._confidence.location)
        self.missing_depth: tuple[int, ...] = ()
        self.missing_confidence: tuple[int, ...] = ()
        self.depth_size: tuple[int, int] | None = None
        if self._depth is not None:
            self.missing_depth = tuple(int(f) for f in self.frame_ids if int(f) not in self._depth)
            if len(self.missing_depth) == len(self.frame_ids):
                raise DataError(
                    f"no depth file matches a frame of odometry.csv (depth frames {self._depth.frame_ids[:3]}..., "
                    f"poses {self.frame_ids[:3].tolist()}...)",
                    path=self._depth.location,
                )
            if self._confidence is not None:
                self.missing_confidence = tuple(
                    int(f) for f in self.frame_ids if int(f) in self._depth and int(f) not in self._confidence
                )
            first = next(int(f) for f in self.frame_ids if int(f) in self._depth)
            self.depth_size = self._read_depth(first).shape[::-1]
        self.imu = read_imu(self.root / "imu.csv") if (self.root / "imu.csv").exists() else None
        query_path = self.root / "VQA" / "query.json"
        self._query: Query | None = None
        self.query_error: DataError | None = None
        if query_path.exists():
            # Building a scene needs no query: a malformed one is kept as an error for whoever reads it.
            try:
                self._query = self._read_query(query_path, width, height)
            except DataError as exc:
                self.query_error = exc

    def _read_query(self, path: Path, width: int, height: int) -> Query:
        query = read_query(path, image_size=(width, height), frame_count=None)
        if self.turns:
            query = Query(options=tuple(
                replace(o, point_uv=turn_point(o.point_uv, width, height, self.turns)) for o in query.options
            ))
        for i, option in enumerate(query.options):
            if option.frame_id not in self._position:
                raise DataError(
                    f"frame_id {option.frame_id} is not a frame of this scenario",
                    path=path,
                    field=f"answers[{i}].{option.letter}.frame_id",
                )
        return query

    @property
    def query(self) -> Query | None:
        """The lettered options of ``VQA/query.json``; None when the scenario has no such file.

        Raises:
            DataError: The file is malformed (naming the file and field). Opening the scenario
                only records that in :attr:`query_error` (a scene builds without a query); a
                benchmark, which needs the options, gets the error here.
        """
        error = self.query_error
        if error is not None:
            raise DataError(error.message, path=error.path, line=error.line, field=error.field) from error
        return self._query

    def _drop_frames(self, frame_ids: list[int], reason: str) -> None:
        if not frame_ids:
            return
        keep = ~np.isin(self.frame_ids, frame_ids)
        self.timestamps = self.timestamps[keep]
        self.frame_ids = self.frame_ids[keep]
        self.world_from_camera = self.world_from_camera[keep]
        if self._frame_k is not None:
            self._frame_k = self._frame_k[keep]
        self.dropped_frames += tuple((int(f), reason) for f in frame_ids)
        if not len(self.frame_ids):
            raise DataError(f"no frame left: {reason} for every pose", path=self.root)

    def _align_video(self, video: Path) -> None:
        """Pair video frame i with pose row i, tolerating one frame more or fewer."""
        assert self._video is not None
        n_video, n_poses = len(self._video), len(self._all_frame_ids)
        if abs(n_video - n_poses) > 1:
            raise DataError(
                f"video has {n_video} frames but odometry.csv has {n_poses} poses; at most one frame more or fewer "
                "can be aligned",
                path=video,
            )
        row = {int(f): i for i, f in enumerate(self._all_frame_ids)}
        self._video_index = {int(f): row[int(f)] for f in self.frame_ids if row[int(f)] < n_video}
        self.unused_video_frames = max(0, n_video - n_poses)
        self._drop_frames([int(f) for f in self.frame_ids if int(f) not in self._video_index], "beyond the video's last frame")

    def _fit_intrinsics(self, width: int, height: int) -> None:
        path = self.root / "camera_matrix.csv"
        if path.exists() or self._frame_k is None:
            k = read_camera_matrix(path)
        else:
            path = self.root / "odometry.csv"
            fx, fy, cx, cy = self._frame_k[0]
            k = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        fitted = fit_intrinsics(k, width=width, height=height, path=path)
        self.intrinsics = fitted.intrinsics
        self.intrinsics_scale = fitted.scale
        self.intrinsics_source_size = fitted.source_size
        """``(width, height)`` the stored camera matrix belongs to."""
        if self._frame_k is not None:
            # Per-frame intrinsics share the stored matrix's resolution.
            self._frame_intrinsics = [
                Intrinsics(fx=fx, fy=fy, cx=cx, cy=cy, width=fitted.source_size[0], height=fitted.source_size[1]).scaled(
                    width, height
                )
                for fx, fy, cx, cy in self._frame_k
            ]

    def _read_depth(self, frame_id: int) -> np.ndarray:
        assert self._depth is not None
        file = self._depth.get(frame_id)
        return turn_image(imio.read_depth(file.path, depth_scale=self.depth_scale, data=file.data), self.turns)

    @staticmethod
    def _image_size(path: Path) -> tuple[int, int]:
        try:
            with Image.open(path) as im:
                return im.size
        except (OSError, SyntaxError, ValueError) as exc:
            raise DataError(f"cannot read image header ({exc})", path=path) from exc

    @property
    def name(self) -> str:
        return self.root.name

    @property
    def has_depth(self) -> bool:
        return self._depth is not None

    @property
    def has_confidence(self) -> bool:
        return self._confidence is not None

    @property
    def rgb_source(self) -> str:
        """Where the pictures come from: ``images`` or ``rgb.mp4``."""
        return "images" if self._rgb is not None else "rgb.mp4"

    @property
    def depth_source(self) -> str | None:
        """Where depth comes from: ``depth`` (the folder), ``depth.zip``, or None."""
        return None if self._depth is None else self._depth.location.name

    @property
    def annotations_dir(self) -> Path | None:
        folder = self.root / "annotations"
        return folder if folder.is_dir() else None

    def _load(self, i: int) -> Frame:
        frame_id = int(self.frame_ids[i])
        if self._rgb is not None:
            file = self._rgb.get(frame_id)
            source = file.path
            rgb = imio.read_rgb(file.path, data=file.data)
        else:
            assert self._video is not None
            source = self._video.path
            rgb = self._video.read(self._video_index[frame_id])
        rgb = turn_image(rgb, self.turns)
        if rgb.shape[:2] != (self.intrinsics.height, self.intrinsics.width):
            raise DataError(
                f"image is {rgb.shape[1]}x{rgb.shape[0]}, other frames are "
                f"{self.intrinsics.width}x{self.intrinsics.height}",
                path=source,
            )
        depth = confidence = None
        if self._depth is not None and frame_id in self._depth:
            depth = self._read_depth(frame_id)
            if self.depth_size is not None and depth.shape[::-1] != self.depth_size:
                raise DataError(
                    f"depth is {depth.shape[1]}x{depth.shape[0]}, expected {self.depth_size[0]}x{self.depth_size[1]}",
                    path=self._depth.path_of(frame_id),
                )
            if self._confidence is not None and frame_id in self._confidence:
                file = self._confidence.get(frame_id)
                confidence = turn_image(imio.read_confidence(file.path, data=file.data), self.turns)
                if confidence.shape != depth.shape:
                    raise DataError(
                        f"confidence is {confidence.shape[1]}x{confidence.shape[0]} but depth is {depth.shape[1]}x{depth.shape[0]}",
                        path=file.path,
                    )
        return Frame(
            index=frame_id,
            timestamp=float(self.timestamps[i]),
            rgb=rgb,
            intrinsics=self.intrinsics if self._frame_k is None else self._frame_intrinsics[i],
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

        if self._depth is None:
            return GravityCheck.from_offsets([])
        with_depth = [i for i, f in enumerate(self.frame_ids) if int(f) in self._depth]
        offsets: list[float] = []
        for j in np.linspace(0, len(with_depth) - 1, num=min(samples, len(with_depth))).round().astype(int):
            i = with_depth[j]
            depth = self._read_depth(int(self.frame_ids[i]))
            h, w = depth.shape
            k = self.intrinsics.scaled(w, h)
            mask = np.zeros_like(depth, dtype=bool)
            mask[int(0.8 * h) :, :] = True
            points, _ = backproject_depth(depth, k, mask)
            if len(points) < min_points:
                continue
            world = transform_points(self.world_from_camera[i], points)
            offsets.append(float(np.median(world[:, 2]) - self.world_from_camera[i, 2, 3]))
        return GravityCheck.from_offsets(offsets)

    def close(self) -> None:
        if self._video is not None:
            self._video.close()
        for files in (self._rgb, self._depth, self._confidence):
            if files is not None:
                files.close()

