"""ROS 1 and ROS 2 bags as a frame stream, read with ``rosbags`` (no ROS install needed).

:func:`open_rosbag` indexes the bag once (header stamps of the image topics, every odometry
and tf message) and decodes images only when a frame is asked for, so a
:class:`RosbagSequence` behaves like a :class:`~signscene.io.signgapore.Scenario`:
``build_scene``, ``signscene build`` and :func:`convert_rosbag` take either.

Topics left as ``None`` are found by message type (the names of common drivers are preferred):

=================  ===========================  =====================================  ===========================
driver             rgb                          depth (registered to rgb)              camera_info
=================  ===========================  =====================================  ===========================
realsense2_camera  /camera/color/image_raw      /camera/aligned_depth_to_color/        /camera/color/camera_info
                                                image_raw
Azure Kinect       /rgb/image_raw               /depth_to_rgb/image_raw                /rgb/camera_info
ZED wrapper        /zed/zed_node/rgb/           /zed/zed_node/depth/depth_registered   /zed/zed_node/rgb/
                   image_rect_color                                                    camera_info
=================  ===========================  =====================================  ===========================

(ROS 2 realsense launches add a namespace, ``/camera/camera/color/image_raw``; the same rules
find it.) rgb: a ``sensor_msgs/Image`` or ``CompressedImage`` without "depth" in its name,
preferring "color"/"rgb" names and raw over compressed. depth: an image topic with "depth" in
its name, preferring aligned/registered ones. camera_info: the ``CameraInfo`` topic sharing the
longest namespace with the rgb topic. Poses: the one ``nav_msgs/Odometry`` topic, else ``/tf``
and ``/tf_static``. Anything ambiguous or missing raises a DataError listing the candidates.

Frames. ROS optical frames (``*_optical_frame``) already have OpenCV axes and REP-103 world
frames (``odom``, ``map``) are z up, so no axis change is made: ``world_from_camera =
world_from_base(t) @ base_from_camera``. With odometry, ``world`` is its ``header.frame_id``
and ``base`` its ``child_frame_id``; ``base_from_camera`` is the tf chain from ``base`` to the
rgb images' ``frame_id`` when the bag has one, else the ``base_from_camera`` argument, else
(with a warning; an error when ``strict``) :data:`BASE_FROM_OPTICAL`: a camera at the base
origin looking along the base's +x. Without odometry the whole chain comes from tf, with
``world_frame`` defaulting to ``odom`` (else ``map``, else the tree's root).

Synchronisation: each rgb message is paired with the nearest depth message by header stamp
within ``max_dt``; its pose is interpolated at the rgb stamp (linear translation, slerp
rotation) between samples at most ``max_pose_gap_s`` apart. Other rgb messages are skipped
and listed in :attr:`RosbagSequence.skipped`.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from signscene.errors import BackendError, DataError
from signscene.geometry import pose_from_quaternion
from signscene.types import Frame, Intrinsics

__all__ = [
    "BASE_FROM_OPTICAL",
    "DEPTH_ENCODINGS",
    "RGB_ENCODINGS",
    "PoseTrack",
    "RosbagSequence",
    "RosbagTopics",
    "SkipReason",
    "SkippedFrame",
    "convert_rosbag",
    "decode_depth",
    "decode_rgb",
    "is_rosbag",
    "open_rosbag",
    "open_sequence",
]

log = logging.getLogger(__name__)

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
ODOMETRY = "nav_msgs/msg/Odometry"
TF_MESSAGES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
"""tf2's message, and the older ROS 1 ``tf/tfMessage`` (same fields)."""

RGB_ENCODINGS = ("rgb8", "bgr8", "rgba8", "bgra8", "mono8", "CompressedImage jpeg", "CompressedImage png")
DEPTH_ENCODINGS = ("16UC1 (mm)", "mono16 (mm)", "32FC1 (m)", "CompressedImage compressedDepth png")

KNOWN_RGB = (
    "/camera/color/image_raw",
    "/camera/camera/color/image_raw",
    "/rgb/image_raw",
    "/zed/zed_node/rgb/image_rect_color",
    "/zed2/zed_node/rgb/image_rect_color",
)
KNOWN_DEPTH = (
    "/camera/aligned_depth_to_color/image_raw",
    "/camera/camera/aligned_depth_to_color/image_raw",
    "/depth_to_rgb/image_raw",
    "/zed/zed_node/depth/depth_registered",
    "/zed2/zed_node/depth/depth_registered",
)

PREFETCH = 8
"""Messages read per bag query when frames are read in order."""

BASE_FROM_OPTICAL = np.array(
    [[0.0, 0.0, 1.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
"""A REP-103 body frame (x forward, y left, z up) from an optical frame at its origin looking
forward (x right, y down, z forward): the fallback ``base_from_camera``."""


@dataclass(frozen=True, slots=True, kw_only=True)
class RosbagTopics:
    """The topics a sequence was read from (``odom`` None: poses from tf)."""

    rgb: str
    depth: str
    info: str
    odom: str | None
    tf: tuple[str, ...]


class SkipReason(StrEnum):
    """Why an rgb message did not become a frame."""

    NO_DEPTH = "no_depth"
    """No depth message within ``max_dt`` of its stamp."""
    NO_POSE = "no_pose"
    """Its stamp lies outside the pose stamps, or in a gap longer than ``max_pose_gap_s``."""


@dataclass(frozen=True, slots=True, kw_only=True)
class SkippedFrame:
    """An rgb message left out: ``index`` in its topic, header ``stamp`` s, why, and the numbers (``detail``)."""

    index: int
    stamp: float
    reason: SkipReason
    detail: str


def _norm_frame(name: str) -> str:
    return name.lstrip("/")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class PoseTrack:
    """Timed rigid transforms ``parent_from_child`` (one tf edge or an odometry stream).

    Attributes:
        parent: parent frame id. child: child frame id.
        stamps: (N,) float64 seconds, strictly increasing.
        translations: (N, 3) metres. quaternions: (N, 4) unit, scalar last.
        static: one transform valid at every time (``/tf_static``).
    """

    parent: str
    child: str
    stamps: np.ndarray
    translations: np.ndarray
    quaternions: np.ndarray
    static: bool = False

    @classmethod
    def from_samples(cls, parent: str, child: str, samples: list[tuple[float, Any, Any]], *, static: bool = False) -> PoseTrack:
        """Sort ``(stamp, translation, quaternion)`` samples; a repeated stamp keeps its last sample."""
        by_stamp = {float(s): (t, q) for s, t, q in sorted(samples, key=lambda x: x[0])}
        stamps = np.array(sorted(by_stamp))
        if static:
            stamps = stamps[-1:]
        trans = np.array([by_stamp[s][0] for s in stamps], dtype=np.float64).reshape(-1, 3)
        quats = np.array([by_stamp[s][1] for s in stamps], dtype=np.float64).reshape(-1, 4)
        norms = np.linalg.norm(quats, axis=1, keepdims=True)
        if np.any(~np.isfinite(norms)) or np.any(norms < 1e-6):
            raise DataError(f"zero or non-finite quaternion in {parent} -> {child}", field="rotation")
        return cls(parent=parent, child=child, stamps=stamps, translations=trans, quaternions=quats / norms, static=static)

    def interpolate(self, t: np.ndarray, *, max_gap_s: float) -> tuple[np.ndarray, np.ndarray]:
        """``parent_from_child`` at times ``t`` (M,): (M, 4, 4) float64 and (M,) bool valid.

        A time is valid inside ``[stamps[0], stamps[-1]]`` with its two bracketing samples at
        most ``max_gap_s`` apart (or on a sample). Rotation by slerp, translation linear.
        """
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        s = self.stamps
        if self.static or len(s) == 1:
            valid = np.ones(len(t), bool) if self.static else np.isclose(t, s[0], rtol=0, atol=1e-9)
            pose = pose_from_quaternion(self.translations[0], self.quaternions[0])
            return np.repeat(pose[None], len(t), axis=0), valid
        j = np.clip(np.searchsorted(s, t, side="right"), 1, len(s) - 1)
        t0, t1 = s[j - 1], s[j]
        f = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
        on_sample = (t == t0) | (t == t1)
        valid = (t >= s[0]) & (t <= s[-1]) & ((t1 - t0 <= max_gap_s) | on_sample)
        q0, q1 = self.quaternions[j - 1], self.quaternions[j]
        dot = np.sum(q0 * q1, axis=1)
        q1 = np.where(dot[:, None] < 0, -q1, q1)
        theta = np.arccos(np.clip(np.abs(dot), 0.0, 1.0))
        sin = np.sin(theta)
        small = sin < 1e-9
        safe = np.where(small, 1.0, sin)
        w0 = np.where(small, 1.0 - f, np.sin((1.0 - f) * theta) / safe)
        w1 = np.where(small, f, np.sin(f * theta) / safe)
        q = w0[:, None] * q0 + w1[:, None] * q1
        trans = (1.0 - f)[:, None] * self.translations[j - 1] + f[:, None] * self.translations[j]
        poses = np.stack([pose_from_quaternion(tr, qq) for tr, qq in zip(trans, q, strict=True)]) if len(t) else np.empty((0, 4, 4))
        return poses, valid


class TfTree:
    """The transform tree of a bag's ``/tf`` and ``/tf_static`` messages: one parent per frame."""

    def __init__(self, tracks: list[PoseTrack]) -> None:
        self.edges: dict[str, PoseTrack] = {}
        for track in tracks:
            old = self.edges.get(track.child)
            if old is not None and old.parent != track.parent:
                raise DataError(f"tf frame {track.child!r} has two parents, {old.parent!r} and {track.parent!r}", field="tf")
            if old is None or track.static:
                self.edges[track.child] = track

    def ancestors(self, frame: str) -> list[str]:
        """``frame`` and its parents up to the root."""
        chain = [frame]
        while chain[-1] in self.edges and len(chain) <= len(self.edges):
            chain.append(self.edges[chain[-1]].parent)
        return chain

    def lookup(self, parent: str, child: str, t: np.ndarray, *, max_gap_s: float) -> tuple[np.ndarray, np.ndarray] | None:
        """``parent_from_child`` at times ``t`` composed along the tree, or None when unconnected."""
        chain = self.ancestors(child)
        if parent not in chain:
            return None
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        out = np.repeat(np.eye(4)[None], len(t), axis=0)
        valid = np.ones(len(t), bool)
        for frame in chain[: chain.index(parent)]:
            poses, ok = self.edges[frame].interpolate(t, max_gap_s=max_gap_s)
            out = poses @ out
            valid &= ok
        return out, valid


def _stamp(header: Any) -> float:
    return float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)


def _pixels(msg: Any, channels: int, dtype: np.dtype, where: str) -> np.ndarray:
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    row = w * channels * np.dtype(dtype).itemsize
    data = np.asarray(msg.data, dtype=np.uint8).reshape(-1)
    if h <= 0 or w <= 0 or step < row or data.size < step * h:
        raise DataError(f"{where}: {w}x{h} {msg.encoding} image needs {h} rows of step >= {row} bytes, got step {step} and {data.size} bytes")
    rows = np.ascontiguousarray(data[: step * h].reshape(h, step)[:, :row])
    order = ">" if int(msg.is_bigendian) else "<"
    return rows.view(np.dtype(dtype).newbyteorder(order)).reshape(h, w, channels).astype(dtype)


def _decode_compressed(msg: Any, where: str) -> np.ndarray:
    data = np.asarray(msg.data, dtype=np.uint8).reshape(-1)
    image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if image is None:
        raise DataError(f"{where}: cannot decode the {msg.format!r} CompressedImage ({data.size} bytes); the data is corrupt")
    return image


def decode_rgb(msg: Any, msgtype: str, *, where: str) -> np.ndarray:
    """An ``Image`` / ``CompressedImage`` message as (H, W, 3) uint8 RGB.

    Args:
        msg: the deserialised message. msgtype: its ROS type name.
        where: ``"topic /x message 3"``, used in errors.

    Raises:
        DataError: unknown encoding (naming the supported ones) or corrupt data.
    """
    if msgtype == COMPRESSED_IMAGE:
        fmt = str(msg.format).lower()
        if not any(k in fmt for k in ("jpeg", "jpg", "png")) or "compresseddepth" in fmt:
            raise DataError(f"{where}: unsupported CompressedImage format {msg.format!r}; supported for rgb: {', '.join(RGB_ENCODINGS)}")
        image = _decode_compressed(msg, where)
        if image.dtype != np.uint8:
            raise DataError(f"{where}: compressed rgb must be 8-bit, got {image.dtype}")
        if image.ndim == 2:
            return np.repeat(image[:, :, None], 3, axis=2)
        code = cv2.COLOR_BGRA2RGB if image.shape[2] == 4 else cv2.COLOR_BGR2RGB
        return cv2.cvtColor(image, code)
    enc = str(msg.encoding)
    channels = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1, "8UC1": 1}.get(enc)
    if channels is None:
        raise DataError(f"{where}: unsupported rgb encoding {enc!r}; supported: {', '.join(RGB_ENCODINGS)}")
    px = _pixels(msg, channels, np.dtype(np.uint8), where)
    if channels == 1:
        return np.repeat(px, 3, axis=2)
    rgb = px[:, :, :3] if enc.startswith("rgb") else px[:, :, 2::-1]
    return np.ascontiguousarray(rgb)


def decode_depth(msg: Any, msgtype: str, *, where: str) -> np.ndarray:
    """A depth ``Image`` (16UC1 mm, 32FC1 m) or ``compressedDepth`` message as (h, w) float32 metres, 0 = invalid."""
    if msgtype == COMPRESSED_IMAGE:
        fmt = str(msg.format)
        if "compresseddepth" not in fmt.lower() or "rvl" in fmt.lower():
            raise DataError(f"{where}: unsupported depth CompressedImage format {fmt!r}; supported: {', '.join(DEPTH_ENCODINGS)}")
        raw = np.asarray(msg.data, dtype=np.uint8).reshape(-1).tobytes()
        start = raw.find(b"\x89PNG")
        if start < 0:
            raise DataError(f"{where}: compressedDepth data holds no PNG; the data is corrupt")
        png = cv2.imdecode(np.frombuffer(raw[start:], np.uint8), cv2.IMREAD_UNCHANGED)
        if png is None or png.dtype != np.uint16 or png.ndim != 2:
            raise DataError(f"{where}: cannot decode the compressedDepth PNG as 16-bit greyscale")
        if fmt.strip().upper().startswith("32FC1"):
            if start < 12:
                raise DataError(f"{where}: 32FC1 compressedDepth lacks its 12-byte quantisation header")
            quant_a, quant_b = np.frombuffer(raw[4:12], dtype="<f4").astype(np.float64)
            value = png.astype(np.float64)
            with np.errstate(divide="ignore", invalid="ignore"):
                depth = np.where(value > 0, quant_a / (value - quant_b), 0.0)
        else:
            depth = png.astype(np.float64) / 1000.0
    else:
        enc = str(msg.encoding)
        if enc in ("16UC1", "mono16"):
            depth = _pixels(msg, 1, np.dtype(np.uint16), where)[:, :, 0].astype(np.float64) / 1000.0
        elif enc == "32FC1":
            depth = _pixels(msg, 1, np.dtype(np.float32), where)[:, :, 0].astype(np.float64)
        else:
            raise DataError(f"{where}: unsupported depth encoding {enc!r}; supported: {', '.join(DEPTH_ENCODINGS)}")
    depth = depth.astype(np.float32)
    depth[~np.isfinite(depth) | (depth < 0)] = 0.0
    return depth


def is_rosbag(path: str | Path) -> bool:
    """A ROS 1 ``.bag`` file or a ROS 2 bag folder (with ``metadata.yaml``)."""
    path = Path(path)
    return (path.suffix == ".bag" and not path.is_dir()) or (path / "metadata.yaml").is_file()


@dataclass(slots=True, kw_only=True, eq=False)
class _Stream:
    topic: str
    msgtype: str
    connections: list[Any]
    stamps: np.ndarray
    logtimes: np.ndarray
    cache: dict[int, tuple[str, bytes]]
    """Raw messages by index: the window read last (sequential reads cost one bag query per window)."""


class RosbagSequence:
    """The rgb-d frames of a bag with poses: the duck-typed interface of ``Scenario``.

    Attributes:
        root: the bag path. topics: the topics read.
        frame_ids: (N,) int64 indices of the kept rgb messages in their topic.
        timestamps: (N,) float64 header stamps, seconds. world_from_camera: (N, 4, 4).
        intrinsics: of the rgb images (from camera_info K). depth_size: (w, h) of depth.
        skipped: every rgb message left out, with why; ``skipped_poses`` those without pose.
    """

    def __init__(self, *, root: Path, reader: Any, topics: RosbagTopics, rgb: _Stream, depth: _Stream, intrinsics: Intrinsics,
                 depth_size: tuple[int, int], positions: np.ndarray, depth_positions: np.ndarray, world_from_camera: np.ndarray,
                 skipped: tuple[SkippedFrame, ...]) -> None:
        self.root = root
        self.topics = topics
        self.intrinsics = intrinsics
        self.depth_size: tuple[int, int] | None = depth_size
        self.skipped = skipped
        self.skipped_poses = tuple((s.index, s.index, s.detail) for s in skipped if s.reason is SkipReason.NO_POSE)
        self.query: Any = None
        self.annotations_dir: Path | None = None
        self._reader = reader
        self._rgb, self._depth = rgb, depth
        self._positions, self._depth_positions = positions, depth_positions
        self.frame_ids = positions.astype(np.int64)
        self.timestamps = rgb.stamps[positions].copy()
        self.world_from_camera = world_from_camera
        self._position = {int(f): i for i, f in enumerate(self.frame_ids)}

    @property
    def name(self) -> str:
        """The bag's name (file stem of a ``.bag``, folder name of a ROS 2 bag)."""
        return self.root.stem if self.root.suffix == ".bag" else self.root.name

    @property
    def env(self) -> str:
        """The folder holding the bag (the ``env`` of a scenario)."""
        return self.root.parent.name

    @property
    def has_depth(self) -> bool:
        """Always True: every kept frame was paired with a depth message."""
        return True

    @property
    def duration_s(self) -> float:
        return float(self.timestamps[-1] - self.timestamps[0])

    @property
    def trajectory_length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.world_from_camera[:, :3, 3], axis=0), axis=1).sum())

    def _message(self, stream: _Stream, i: int) -> Any:
        if self._reader is None:
            raise DataError("the bag is closed", path=self.root)
        if i not in stream.cache:
            stream.cache.clear()
            # Messages come in bag-time order, so a bag-time window is a contiguous index range.
            start = int(stream.logtimes[i])
            stop = int(stream.logtimes[min(i + PREFETCH, len(stream.logtimes)) - 1]) + 1
            first = int(np.searchsorted(stream.logtimes, start, side="left"))
            try:
                for j, (conn, _, raw) in enumerate(self._reader.messages(stream.connections, start=start, stop=stop)):
                    stream.cache[first + j] = (conn.msgtype, raw)
            except _read_errors() as exc:
                raise DataError(f"topic {stream.topic} message {i}: cannot read it ({exc}); the bag is corrupt", path=self.root) from exc
        if i not in stream.cache:
            raise DataError(f"topic {stream.topic} message {i} vanished from the bag", path=self.root)
        msgtype, raw = stream.cache[i]
        return _deserialize(self._reader, raw, msgtype, self.root, f"topic {stream.topic} message {i}")

    def position_of(self, frame_id: int) -> int:
        """Position of the frame made from rgb message ``frame_id``."""
        try:
            return self._position[int(frame_id)]
        except KeyError as exc:
            raise DataError(f"no frame {frame_id} in this bag's frames (skipped or out of range)", path=self.root) from exc

    def __len__(self) -> int:
        return len(self.frame_ids)

    def __getitem__(self, i: int) -> Frame:
        if not -len(self) <= i < len(self):
            raise IndexError(f"frame position {i} out of range for {len(self)} frames")
        i %= len(self)
        index, dindex = int(self._positions[i]), int(self._depth_positions[i])
        where = f"topic {self._rgb.topic} message {index}"
        try:
            rgb = decode_rgb(self._message(self._rgb, index), self._rgb.msgtype, where=where)
            dwhere = f"topic {self._depth.topic} message {dindex}"
            depth = decode_depth(self._message(self._depth, dindex), self._depth.msgtype, where=dwhere)
        except DataError as exc:
            raise DataError(exc.message, path=self.root) from exc
        if rgb.shape[:2] != (self.intrinsics.height, self.intrinsics.width):
            raise DataError(f"{where}: image is {rgb.shape[1]}x{rgb.shape[0]}, camera_info says "
                            f"{self.intrinsics.width}x{self.intrinsics.height}", path=self.root)
        return Frame(index=index, timestamp=float(self.timestamps[i]), rgb=rgb, intrinsics=self.intrinsics,
                     world_from_camera=self.world_from_camera[i].copy(), depth=depth, source=f"{self.root}:{where}")

    def frames(self, *, stride: int = 1) -> Iterator[Frame]:
        """Iterate over frames in order, decoding one at a time."""
        for i in range(0, len(self), stride):
            yield self[i]

    def frame_by_id(self, frame_id: int) -> Frame:
        return self[self.position_of(frame_id)]

    def close(self) -> None:
        """Close the bag; frames can no longer be read."""
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    def __enter__(self) -> RosbagSequence:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _deserialize(reader: Any, raw: bytes, msgtype: str, path: Path, where: str) -> Any:
    from rosbags.highlevel import AnyReaderError

    try:
        return reader.deserialize(raw, msgtype)
    except (AnyReaderError, ValueError, IndexError, KeyError) as exc:
        raise DataError(f"{where}: cannot deserialise {msgtype} ({exc}); the bag is corrupt", path=path) from exc



def _open_reader(path: Path) -> Any:
    if not path.exists():
        raise DataError("bag not found (expected a ROS 1 .bag file or a ROS 2 bag folder with metadata.yaml)", path=path)
    if not is_rosbag(path):
        raise DataError("not a ROS bag: expected a .bag file (ROS 1) or a folder with metadata.yaml (ROS 2); "
                        "for a .db3 or .mcap file pass the folder holding it", path=path)
    try:
        from rosbags.highlevel import AnyReader, AnyReaderError
        from rosbags.rosbag1 import ReaderError as Reader1Error
        from rosbags.rosbag2 import ReaderError as Reader2Error
        from rosbags.typesys import Stores, get_typestore
    except ImportError as exc:
        raise BackendError("reading ROS bags needs the rosbags package: pip install 'signscene[io]'") from exc
    store = get_typestore(Stores.ROS1_NOETIC if path.suffix == ".bag" else Stores.ROS2_HUMBLE)
    try:
        reader = AnyReader([path], default_typestore=store)
        reader.open()
    except (AnyReaderError, Reader1Error, Reader2Error, OSError, ValueError, KeyError, EOFError) as exc:
        raise DataError(f"cannot read the bag ({exc}); is it complete (not truncated or still recording)?", path=path) from exc
    return reader


def _namespace(topic: str) -> list[str]:
    parts = [p for p in topic.split("/") if p]
    if parts and parts[-1] in ("compressed", "compressedDepth"):
        parts = parts[:-1]
    return parts[:-1]


def _choose(topics: dict[str, str | None], *, what: str, option: str, given: str | None, types: tuple[str, ...],
            path: Path, keep: Callable[[str], bool] = lambda name: True,
            score: Callable[[str, str | None], Any] = lambda name, msgtype: 0) -> str | None:
    """The topic named ``given`` (checked), else the unique best-scoring candidate, else None."""
    candidates = sorted(n for n, t in topics.items() if t in types and keep(n))
    flag = "--" + option.replace("_", "-")
    if given is not None:
        if given not in topics:
            raise DataError(f"{what} topic {given!r} is not in the bag; candidates of type {' / '.join(types)}: "
                            f"{', '.join(candidates) or 'none'}", path=path, field=option)
        if topics[given] not in types:
            raise DataError(f"{what} topic {given!r} has type {topics[given]}, expected {' or '.join(types)}", path=path, field=option)
        return given
    if not candidates:
        return None
    scores = {n: score(n, topics[n]) for n in candidates}
    best = max(scores.values())
    top = [n for n in candidates if scores[n] == best]
    if len(top) > 1:
        raise DataError(f"several {what} topics fit: {', '.join(top)}; choose one with {option}= ({flag} TOPIC)", path=path, field=option)
    return top[0]


def _missing(what: str, option: str, types: tuple[str, ...], topics: dict[str, str | None], path: Path) -> DataError:
    listing = ", ".join(f"{n} ({t})" for n, t in sorted(topics.items())) or "none"
    return DataError(f"no {what} topic found (none of type {' / '.join(types)} fits); topics in the bag: {listing}; "
                     f"pass {option}= (--{option.replace('_', '-')} TOPIC)", path=path, field=option)


def _rgb_score(name: str, msgtype: str) -> tuple[bool, ...]:
    low = name.lower()
    return (name in KNOWN_RGB, "color" in low or "rgb" in low, msgtype == IMAGE,
            low.endswith(("image_raw", "image_rect_color", "image_color")))


def _depth_score(name: str, msgtype: str) -> tuple[bool, ...]:
    low = name.lower()
    aligned = any(k in low for k in ("aligned", "registered", "depth_to_rgb", "depth_to_color"))
    return (name in KNOWN_DEPTH, aligned, "colorized" not in low, msgtype == IMAGE, name.endswith("compressedDepth"))


def _index(reader: Any, info: Any, topic: str, path: Path) -> tuple[_Stream, Any]:
    """Header stamps (and bag times, to fetch each message again) of one image topic."""
    stamps: list[float] = []
    logtimes: list[int] = []
    first = None
    for conn, logtime, raw in reader.messages(info.connections):
        msg = _deserialize(reader, raw, conn.msgtype, path, f"topic {topic} message {len(stamps)}")
        first = msg if first is None else first
        stamps.append(_stamp(msg.header))
        logtimes.append(int(logtime))
    if first is None:
        raise DataError(f"topic {topic} has no messages", path=path)
    stamp_arr = np.array(stamps)
    if np.all(stamp_arr == 0):
        log.warning("%s: topic %s has zero header stamps; using the bag's receive times", path, topic)
        stamp_arr = np.array(logtimes, dtype=np.float64) * 1e-9
    stream = _Stream(topic=topic, msgtype=info.msgtype, connections=list(info.connections), stamps=stamp_arr,
                     logtimes=np.array(logtimes, dtype=np.int64), cache={})
    return stream, first


def _all_messages(reader: Any, info: Any, topic: str, path: Path) -> list[Any]:
    return [_deserialize(reader, raw, c.msgtype, path, f"topic {topic} message {i}")
            for i, (c, _, raw) in enumerate(reader.messages(info.connections))]


def _intrinsics(msg: Any, rgb_size: tuple[int, int], topic: str, path: Path) -> Intrinsics:
    k = np.asarray(msg.K if hasattr(msg, "K") else msg.k, dtype=np.float64).reshape(-1)
    if k.size != 9 or k[0] <= 0 or k[4] <= 0 or not np.allclose(k[6:], [0, 0, 1]):
        raise DataError(f"topic {topic}: K is not a camera matrix [fx,0,cx, 0,fy,cy, 0,0,1]: {k.tolist()}", path=path, field="K")
    width, height = (int(msg.width), int(msg.height)) if msg.width and msg.height else rgb_size
    if (width, height) != rgb_size:
        raise DataError(f"topic {topic} is for {width}x{height} images but the rgb images are {rgb_size[0]}x{rgb_size[1]}; "
                        "pass the camera_info topic of the rgb stream (--info-topic)", path=path, field="info_topic")
    distortion = np.asarray(msg.D if hasattr(msg, "D") else msg.d, dtype=np.float64)
    if distortion.size and np.any(np.abs(distortion) > 1e-6):
        log.warning("%s: %s has distortion %s; images are used unrectified (prefer an image_rect topic)", path, topic, distortion.round(4).tolist())
    return Intrinsics(fx=float(k[0]), fy=float(k[4]), cx=float(k[2]), cy=float(k[5]), width=width, height=height)


def _tf_tree(reader: Any, topics: dict[str, Any], path: Path) -> TfTree | None:
    samples: dict[tuple[str, str, bool], list[tuple[float, Any, Any]]] = {}
    for topic, info in topics.items():
        for msg in _all_messages(reader, info, topic, path):
            for tf in msg.transforms:
                key = (_norm_frame(tf.header.frame_id), _norm_frame(tf.child_frame_id), "static" in topic)
                tr, rot = tf.transform.translation, tf.transform.rotation
                samples.setdefault(key, []).append((_stamp(tf.header), (tr.x, tr.y, tr.z), (rot.x, rot.y, rot.z, rot.w)))
    if not samples:
        return None
    return TfTree([PoseTrack.from_samples(p, c, s, static=st) for (p, c, st), s in sorted(samples.items())])


def _time_range(tracks: list[PoseTrack]) -> tuple[float, float] | None:
    dynamic = [t for t in tracks if not t.static]
    if not dynamic:
        return None
    return max(t.stamps[0] for t in dynamic), min(t.stamps[-1] for t in dynamic)


def open_rosbag(
    path: str | Path,
    *,
    rgb_topic: str | None = None,
    depth_topic: str | None = None,
    info_topic: str | None = None,
    odom_topic: str | None = None,
    world_frame: str | None = None,
    camera_frame: str | None = None,
    base_from_camera: np.ndarray | None = None,
    max_dt: float = 0.05,
    max_pose_gap_s: float = 1.0,
    strict: bool = False,
) -> RosbagSequence:
    """Open a ROS 1 ``.bag`` or a ROS 2 bag folder (sqlite3 or mcap) as a frame sequence.

    Args:
        path: the ``.bag`` file or the rosbag2 folder (holding ``metadata.yaml``).
        rgb_topic, depth_topic, info_topic, odom_topic: topic names; None finds them (module doc).
        world_frame: tf frame used as world when there is no odometry (default odom, else map, else root).
        camera_frame: tf frame of the camera (default: the rgb messages' ``header.frame_id``).
        base_from_camera: (4, 4) extrinsic used when tf does not link odometry's child frame to the camera.
        max_dt: largest |depth stamp - rgb stamp| paired, seconds.
        max_pose_gap_s: largest time between the two pose samples an rgb stamp is interpolated between.
        strict: raise instead of warning when the camera extrinsic has to be assumed.

    Raises:
        DataError: missing or ambiguous topics (listing candidates), unknown encodings, streams
            that never pair (with the time offsets found), unreadable bags.
        BackendError: rosbags is not installed.
    """
    path = Path(path)
    if max_dt < 0 or max_pose_gap_s < 0:
        raise DataError(f"max_dt and max_pose_gap_s must be >= 0, got {max_dt}, {max_pose_gap_s}", field="max_dt")
    if base_from_camera is not None:
        base_from_camera = np.asarray(base_from_camera, dtype=np.float64)
        rotation = base_from_camera[:3, :3] if base_from_camera.shape == (4, 4) else np.zeros((3, 3))
        if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6) or not np.allclose(base_from_camera[3], [0, 0, 0, 1]):
            raise DataError("base_from_camera must be a 4x4 rigid transform", field="base_from_camera")
    reader = _open_reader(path)
    try:
        return _build(reader, path, rgb_topic, depth_topic, info_topic, odom_topic, world_frame, camera_frame,
                      base_from_camera, max_dt, max_pose_gap_s, strict)
    except _read_errors() as exc:
        reader.close()
        raise DataError(f"cannot read the bag's messages ({exc}); the bag is corrupt or truncated", path=path) from exc
    except BaseException:
        reader.close()
        raise


def _read_errors() -> tuple[type[BaseException], ...]:
    """What rosbags and its storage raise on damaged data (rosbags is imported by then)."""
    import sqlite3

    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error

    return (AnyReaderError, Reader1Error, Reader2Error, sqlite3.Error, OSError, EOFError)


def _build(reader: Any, path: Path, rgb_topic: str | None, depth_topic: str | None, info_topic: str | None, odom_topic: str | None,
           world_frame: str | None, camera_frame: str | None, base_from_camera: np.ndarray | None, max_dt: float,
           max_pose_gap_s: float, strict: bool) -> RosbagSequence:
    infos = reader.topics
    types = {name: info.msgtype for name, info in infos.items()}
    images = (IMAGE, COMPRESSED_IMAGE)
    skip_rgb = ("depth", "infra", "/ir/", "confidence", "disparity")
    rgb_name = _choose(types, what="rgb", option="rgb_topic", given=rgb_topic, types=images, path=path,
                       keep=lambda n: not any(k in n.lower() for k in skip_rgb), score=_rgb_score)
    if rgb_name is None:
        raise _missing("rgb", "rgb_topic", images, types, path)
    depth_name = _choose(types, what="depth", option="depth_topic", given=depth_topic, types=images, path=path,
                         keep=lambda n: "depth" in n.lower() and n != rgb_name, score=_depth_score)
    if depth_name is None:
        raise _missing("depth", "depth_topic", images, types, path)
    ns = _namespace(rgb_name)

    def info_score(name: str, msgtype: str) -> tuple[int, bool]:
        other = _namespace(name + "/x")
        common = next((i for i, (a, b) in enumerate(zip(ns, other, strict=False)) if a != b), min(len(ns), len(other)))
        return common, other == ns

    info_name = _choose(types, what="camera_info", option="info_topic", given=info_topic, types=(CAMERA_INFO,), path=path, score=info_score)
    if info_name is None:
        raise _missing("camera_info", "info_topic", (CAMERA_INFO,), types, path)
    odom_name = _choose(types, what="odometry", option="odom_topic", given=odom_topic, types=(ODOMETRY,), path=path)
    tf_names = tuple(sorted(n for n, t in types.items() if t in TF_MESSAGES))

    rgb, first_rgb = _index(reader, infos[rgb_name], rgb_name, path)
    depth, first_depth = _index(reader, infos[depth_name], depth_name, path)
    try:
        rgb0 = decode_rgb(first_rgb, rgb.msgtype, where=f"topic {rgb_name} message 0")
        depth0 = decode_depth(first_depth, depth.msgtype, where=f"topic {depth_name} message 0")
    except DataError as exc:
        raise DataError(exc.message, path=path) from exc
    cam_info = _all_messages(reader, infos[info_name], info_name, path)
    if not cam_info:
        raise DataError(f"topic {info_name} has no messages", path=path, field="info_topic")
    intrinsics = _intrinsics(cam_info[0], (rgb0.shape[1], rgb0.shape[0]), info_name, path)
    rgb_frame = _norm_frame(first_rgb.header.frame_id)
    if _norm_frame(first_depth.header.frame_id) not in (rgb_frame, ""):
        log.warning("%s: depth frame %r differs from rgb frame %r: depth is used as if registered to the rgb camera "
                    "(record aligned depth, e.g. /camera/aligned_depth_to_color/image_raw)", path, first_depth.header.frame_id, rgb_frame)
    camera = _norm_frame(camera_frame) if camera_frame is not None else rgb_frame
    tree = _tf_tree(reader, {n: infos[n] for n in tf_names}, path) if tf_names else None

    t = rgb.stamps
    poses, valid, pose_tracks, pose_source = _camera_poses(reader, infos, path, t, odom_name=odom_name, tree=tree, camera=camera,
                                                           world_frame=world_frame, base_from_camera=base_from_camera,
                                                           max_pose_gap_s=max_pose_gap_s, strict=strict)

    order = np.argsort(depth.stamps, kind="stable")
    ds = depth.stamps[order]
    right = np.clip(np.searchsorted(ds, t), 0, len(ds) - 1)
    left = np.clip(right - 1, 0, len(ds) - 1)
    pick = np.where(np.abs(ds[left] - t) <= np.abs(ds[right] - t), left, right)
    offset = ds[pick] - t
    paired = np.abs(offset) <= max_dt
    keep = paired & valid
    span = _time_range(pose_tracks)
    if not keep.any():
        raise DataError(_no_pairs(t, depth.stamps, offset, paired, valid, span, max_dt, pose_source), path=path)
    skipped = []
    for i in np.flatnonzero(~keep):
        if not paired[i]:
            skipped.append(SkippedFrame(index=int(i), stamp=float(t[i]), reason=SkipReason.NO_DEPTH,
                                        detail=f"nearest depth {offset[i]:+.3f} s away (max_dt {max_dt} s)"))
        else:
            where = f"outside the pose stamps [{span[0]:.3f}, {span[1]:.3f}] s" if span else "without a pose"
            skipped.append(SkippedFrame(index=int(i), stamp=float(t[i]), reason=SkipReason.NO_POSE,
                                        detail=f"stamp {t[i]:.3f} s {where} or in a gap > {max_pose_gap_s} s ({pose_source})"))
    if skipped:
        log.warning("%s: skipped %d of %d rgb messages (%d without depth within %g s, %d without pose)", path, len(skipped), len(t),
                    int((~paired).sum()), max_dt, int((paired & ~valid).sum()))
    positions = np.flatnonzero(keep)
    topics = RosbagTopics(rgb=rgb_name, depth=depth_name, info=info_name, odom=odom_name, tf=tf_names)
    return RosbagSequence(root=path, reader=reader, topics=topics, rgb=rgb, depth=depth, intrinsics=intrinsics,
                          depth_size=(depth0.shape[1], depth0.shape[0]), positions=positions,
                          depth_positions=order[pick][positions], world_from_camera=poses[positions], skipped=tuple(skipped))


def _camera_poses(reader: Any, infos: dict[str, Any], path: Path, t: np.ndarray, *, odom_name: str | None, tree: TfTree | None,
                  camera: str, world_frame: str | None, base_from_camera: np.ndarray | None, max_pose_gap_s: float,
                  strict: bool) -> tuple[np.ndarray, np.ndarray, list[PoseTrack], str]:
    """``world_from_camera`` at the rgb stamps ``t``, which are valid, the pose tracks used, and a description."""
    if odom_name is not None:
        odom_msgs = _all_messages(reader, infos[odom_name], odom_name, path)
        if not odom_msgs:
            raise DataError(f"topic {odom_name} has no messages", path=path, field="odom_topic")
        samples = [(_stamp(m.header), (m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z),
                    (m.pose.pose.orientation.x, m.pose.pose.orientation.y, m.pose.pose.orientation.z, m.pose.pose.orientation.w))
                   for m in odom_msgs]
        track = PoseTrack.from_samples(_norm_frame(odom_msgs[0].header.frame_id), _norm_frame(odom_msgs[0].child_frame_id), samples)
        world_from_base, valid = track.interpolate(t, max_gap_s=max_pose_gap_s)
        pose_tracks = [track]
        found = tree.lookup(track.child, camera, t, max_gap_s=max_pose_gap_s) if tree is not None else None
        if track.child == camera:
            base_from_cam = np.repeat(np.eye(4)[None], len(t), axis=0)
        elif found is not None:
            assert tree is not None
            base_from_cam, ok = found
            valid &= ok
            chain = tree.ancestors(camera)
            pose_tracks += [tree.edges[f] for f in chain[: chain.index(track.child)]]
        else:
            if base_from_camera is None:
                message = (f"tf does not link odometry frame {track.child!r} to camera frame {camera!r}: assuming the camera "
                           f"sits at the base origin looking along its +x (BASE_FROM_OPTICAL); pass base_from_camera or record /tf_static")
                if strict:
                    raise DataError(message, path=path, field="base_from_camera")
                log.warning("%s: %s", path, message)
            extrinsic = BASE_FROM_OPTICAL if base_from_camera is None else np.asarray(base_from_camera, dtype=np.float64)
            base_from_cam = np.repeat(extrinsic[None], len(t), axis=0)
        poses = world_from_base @ base_from_cam
        pose_source = f"odometry {odom_name}"
    else:
        if tree is None:
            raise DataError("no poses: the bag has neither a nav_msgs/Odometry topic nor /tf; pass --odom-topic", path=path, field="odom_topic")
        chain = tree.ancestors(camera)
        world = _norm_frame(world_frame) if world_frame is not None else next((f for f in ("odom", "map") if f in chain), chain[-1])
        found = tree.lookup(world, camera, t, max_gap_s=max_pose_gap_s)
        if found is None or world == camera:
            raise DataError(f"tf has no chain from world frame {world!r} to camera frame {camera!r} (the camera's chain is "
                            f"{' -> '.join(chain)}); pass world_frame / camera_frame", path=path, field="world_frame")
        poses, valid = found
        pose_tracks = [tree.edges[f] for f in chain[: chain.index(world)]]
        pose_source = f"tf {world} -> {camera}"
    return poses, valid, pose_tracks, pose_source


def _no_pairs(t: np.ndarray, depth_stamps: np.ndarray, offset: np.ndarray, paired: np.ndarray, valid: np.ndarray,
              span: tuple[float, float] | None, max_dt: float, pose_source: str) -> str:
    parts = []
    if not paired.any():
        med = float(np.median(depth_stamps) - np.median(t))
        parts.append(f"no rgb message has depth within max_dt={max_dt} s: depth stamps are {abs(med):.2f} s "
                     f"{'behind' if med < 0 else 'ahead of'} rgb (median stamps; the closest pair is "
                     f"{float(np.min(np.abs(offset))):.3f} s apart); pass --max-dt or check clocks")
    if not valid.any():
        where = f"pose stamps span [{span[0]:.3f}, {span[1]:.3f}] s" if span else "no pose samples"
        parts.append(f"no rgb stamp has a pose from {pose_source}: rgb stamps span [{t[0]:.3f}, {t[-1]:.3f}] s, {where}; "
                     "check the pose topic and clocks")
    if not parts:
        parts.append(f"{int(paired.sum())} rgb messages have depth within {max_dt} s and {int(valid.sum())} have a pose, "
                     "but none has both; check clocks or pass --max-dt")
    return "; ".join(parts)


def open_sequence(
    path: str | Path,
    *,
    rgb_topic: str | None = None,
    depth_topic: str | None = None,
    info_topic: str | None = None,
    odom_topic: str | None = None,
    max_dt: float = 0.05,
    camera_convention: str = "opencv",
    check_gravity: bool = True,
    strict: bool = False,
    bad_poses: str = "raise",
) -> Any:
    """A scenario folder (:func:`~signscene.io.signgapore.open_scenario`) or a ROS bag (:func:`open_rosbag`).

    Topic options and ``max_dt`` apply to bags; ``camera_convention``, ``check_gravity`` and
    ``bad_poses`` to scenario folders.
    """
    storage = [p.name for p in Path(path).glob("*") if p.suffix in (".db3", ".mcap")] if Path(path).is_dir() else []
    if storage and not is_rosbag(path):
        raise DataError(f"looks like a ROS 2 bag ({', '.join(sorted(storage))}) but has no metadata.yaml; "
                        "recreate it with `ros2 bag reindex`", path=path)
    if is_rosbag(path):
        return open_rosbag(path, rgb_topic=rgb_topic, depth_topic=depth_topic, info_topic=info_topic,
                           odom_topic=odom_topic, max_dt=max_dt, strict=strict)
    from signscene.io.signgapore import open_scenario

    return open_scenario(path, camera_convention=camera_convention, check_gravity=check_gravity, strict=strict, bad_poses=bad_poses)


def convert_rosbag(sequence: RosbagSequence, out: str | Path, *, on_frame: Callable[[int], Any] | None = None) -> Path:
    """Write ``sequence`` as a SiGNgapore scenario folder ``out`` (PNG images, depth in mm).

    Raises:
        DataError: ``out`` exists and is not empty.
    """
    from signscene.io.signgapore import ScenarioWriter

    out = Path(out)
    if out.exists() and any(out.iterdir()):
        raise DataError("output folder exists and is not empty; choose a new folder", path=out)
    with ScenarioWriter(out, intrinsics=sequence.intrinsics) as writer:
        for n, frame in enumerate(sequence.frames(), start=1):
            writer.write_frame(frame)
            if on_frame is not None:
                on_frame(n)
    return out
