"""Write small ROS 1 / ROS 2 bags with rosbags' writers, for the bag reader's tests."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from signscene.geometry import invert, quaternion_from_pose
from signscene.types import Frame, Intrinsics

RGB = "/camera/color/image_raw"
DEPTH = "/camera/aligned_depth_to_color/image_raw"
INFO = "/camera/color/camera_info"
ODOM = "/odom"
OPTICAL = "camera_color_optical_frame"


@dataclass
class BagContent:
    """Everything a test bag holds: (stamp, payload) lists per stream."""

    intrinsics: Intrinsics
    images: list[tuple[float, np.ndarray]]
    depths: list[tuple[float, np.ndarray]]
    odom: list[tuple[float, np.ndarray]] | None = None
    """(stamp, world_from_base) samples; child frame ``base_link``, parent ``odom``."""
    tf: list[tuple[float, str, str, np.ndarray]] = field(default_factory=list)
    """Dynamic (stamp, parent, child, parent_from_child)."""
    tf_static: list[tuple[str, str, np.ndarray]] = field(default_factory=list)
    rgb_encoding: str = "rgb8"
    depth_encoding: str = "16UC1"
    rgb_topic: str = RGB
    depth_topic: str = DEPTH
    info_topic: str = INFO
    odom_topic: str = ODOM
    camera_frame: str = OPTICAL
    extra_images: list[str] = field(default_factory=list)
    """Further image topics (rgb8 copies of the images), to test auto-detection."""
    extra_infos: list[str] = field(default_factory=list)
    pad_rows: int = 0


def _typestore(ros: int) -> Any:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)
    if "tf2_msgs/msg/TFMessage" not in ts.types:
        ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
    return ts


class _Msgs:
    def __init__(self, ts: Any, ros: int) -> None:
        self.ts, self.ros = ts, ros
        self.T = ts.types

    def header(self, stamp: float, frame: str) -> Any:
        sec = int(np.floor(stamp))
        time = self.T["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(round((stamp - sec) * 1e9)))
        cls = self.T["std_msgs/msg/Header"]
        return cls(seq=0, stamp=time, frame_id=frame) if self.ros == 1 else cls(stamp=time, frame_id=frame)

    def image(self, stamp: float, frame: str, pixels: np.ndarray, encoding: str, pad: int = 0) -> Any:
        h, w = pixels.shape[:2]
        rows = pixels.reshape(h, -1).view(np.uint8)
        step = rows.shape[1] + pad
        data = np.zeros((h, step), np.uint8)
        data[:, : rows.shape[1]] = rows
        return self.T["sensor_msgs/msg/Image"](header=self.header(stamp, frame), height=h, width=w, encoding=encoding,
                                               is_bigendian=0, step=step, data=data.reshape(-1))

    def compressed(self, stamp: float, frame: str, fmt: str, data: bytes) -> Any:
        return self.T["sensor_msgs/msg/CompressedImage"](header=self.header(stamp, frame), format=fmt,
                                                         data=np.frombuffer(data, np.uint8).copy())

    def camera_info(self, stamp: float, frame: str, k: Intrinsics) -> Any:
        roi = self.T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        mats = {"d": np.zeros(5), "k": k.matrix.reshape(-1), "r": np.eye(3).reshape(-1),
                "p": np.hstack([k.matrix, np.zeros((3, 1))]).reshape(-1)}
        if self.ros == 1:
            mats = {key.upper(): v for key, v in mats.items()}
        return self.T["sensor_msgs/msg/CameraInfo"](header=self.header(stamp, frame), height=k.height, width=k.width,
                                                    distortion_model="plumb_bob", binning_x=0, binning_y=0, roi=roi, **mats)

    def _pose(self, a_from_b: np.ndarray) -> tuple[Any, Any]:
        t, q = quaternion_from_pose(a_from_b)
        return (self.T["geometry_msgs/msg/Vector3"](x=t[0], y=t[1], z=t[2]),
                self.T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))

    def odometry(self, stamp: float, world_from_base: np.ndarray) -> Any:
        T = self.T
        t, q = self._pose(world_from_base)
        pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=t.x, y=t.y, z=t.z), orientation=q)
        zero = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
        twist = T["geometry_msgs/msg/TwistWithCovariance"](twist=T["geometry_msgs/msg/Twist"](linear=zero, angular=zero),
                                                          covariance=np.zeros(36))
        return T["nav_msgs/msg/Odometry"](header=self.header(stamp, "odom"), child_frame_id="base_link",
                                          pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                                          twist=twist)

    def tf(self, items: list[tuple[float, str, str, np.ndarray]]) -> Any:
        out = []
        for stamp, parent, child, a_from_b in items:
            t, q = self._pose(a_from_b)
            out.append(self.T["geometry_msgs/msg/TransformStamped"](header=self.header(stamp, parent), child_frame_id=child,
                                                                    transform=self.T["geometry_msgs/msg/Transform"](translation=t, rotation=q)))
        return self.T["tf2_msgs/msg/TFMessage"](transforms=out)


def encode_rgb(m: _Msgs, stamp: float, frame: str, rgb: np.ndarray, encoding: str, pad: int = 0) -> tuple[str, Any]:
    if encoding in ("jpeg", "png"):
        ok, buf = cv2.imencode("." + encoding, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        assert ok
        return "sensor_msgs/msg/CompressedImage", m.compressed(stamp, frame, f"rgb8; {encoding} compressed bgr8", buf.tobytes())
    alpha = np.full(rgb.shape[:2] + (1,), 255, np.uint8)
    pixels = {"rgb8": rgb, "bgr8": rgb[..., ::-1], "rgba8": np.concatenate([rgb, alpha], 2),
              "bgra8": np.concatenate([rgb[..., ::-1], alpha], 2), "mono8": rgb[..., :1]}.get(encoding, rgb)
    return "sensor_msgs/msg/Image", m.image(stamp, frame, np.ascontiguousarray(pixels), encoding, pad)


def encode_depth(m: _Msgs, stamp: float, frame: str, depth_m: np.ndarray, encoding: str, pad: int = 0) -> tuple[str, Any]:
    mm = np.rint(np.nan_to_num(depth_m.astype(np.float64)) * 1000.0).astype(np.uint16)
    if encoding == "compressedDepth":
        ok, buf = cv2.imencode(".png", mm)
        assert ok
        header = np.array([0], "<i4").tobytes() + np.array([0.0, 0.0], "<f4").tobytes()
        return "sensor_msgs/msg/CompressedImage", m.compressed(stamp, frame, "16UC1; compressedDepth png", header + buf.tobytes())
    if encoding == "32FC1":
        return "sensor_msgs/msg/Image", m.image(stamp, frame, depth_m.astype(np.float32), "32FC1", pad)
    return "sensor_msgs/msg/Image", m.image(stamp, frame, mm, encoding, pad)


def write_bag(path: Path, content: BagContent, *, ros: int = 1, storage: str = "sqlite3") -> Path:
    """Write ``content`` as a ROS 1 ``.bag`` (``ros=1``) or a ROS 2 folder (sqlite3 / mcap). Returns ``path``."""
    ts = _typestore(ros)
    m = _Msgs(ts, ros)
    records: list[tuple[float, str, str, Any]] = []
    c = content
    for stamp, rgb in c.images:
        records.append((stamp, c.rgb_topic, *encode_rgb(m, stamp, c.camera_frame, rgb, c.rgb_encoding, c.pad_rows)))
        for topic in c.extra_images:
            records.append((stamp, topic, *encode_rgb(m, stamp, c.camera_frame, rgb, "rgb8")))
    for stamp, depth in c.depths:
        records.append((stamp, c.depth_topic, *encode_depth(m, stamp, c.camera_frame, depth, c.depth_encoding, c.pad_rows)))
    for topic in [c.info_topic, *c.extra_infos]:
        records.append((c.images[0][0], topic, "sensor_msgs/msg/CameraInfo", m.camera_info(c.images[0][0], c.camera_frame, c.intrinsics)))
    for stamp, pose in c.odom or []:
        records.append((stamp, c.odom_topic, "nav_msgs/msg/Odometry", m.odometry(stamp, pose)))
    for item in c.tf:
        records.append((item[0], "/tf", "tf2_msgs/msg/TFMessage", m.tf([item])))
    if c.tf_static:
        records.append((0.0, "/tf_static", "tf2_msgs/msg/TFMessage", m.tf([(0.0, p, ch, x) for p, ch, x in c.tf_static])))
    records.sort(key=lambda r: r[0])
    if ros == 1:
        from rosbags.rosbag1 import Writer as Writer1

        writer: Any = Writer1(path)
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer as Writer2

        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
    serialize = ts.serialize_ros1 if ros == 1 else ts.serialize_cdr
    connections: dict[str, Any] = {}
    with writer:
        for stamp, topic, msgtype, msg in records:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=ts)
            # Bag receive times 10 ms after the header stamp, like a live recording.
            writer.write(connections[topic], int(round((stamp + 0.01) * 1e9)), serialize(msg, msgtype))
    return path


def content_from_frames(frames: list[Frame], *, base_from_camera: np.ndarray, **options: Any) -> BagContent:
    """Bag content of simulated frames: odometry of ``base_link`` and a static base -> optical extrinsic."""
    k = frames[0].intrinsics
    depths = []
    for f in frames:
        assert f.depth is not None
        depths.append((f.timestamp, f.depth))
    odom = [(f.timestamp, f.world_from_camera @ invert(base_from_camera)) for f in frames]
    return BagContent(intrinsics=k, images=[(f.timestamp, f.rgb) for f in frames], depths=depths, odom=odom,
                      tf_static=[("base_link", OPTICAL, base_from_camera)], **options)
