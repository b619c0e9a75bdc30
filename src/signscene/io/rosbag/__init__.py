"""ROS 1 and ROS 2 bags as a frame stream, read with ``rosbags`` (no ROS install needed).

The parts:

- :mod:`~signscene.io.rosbag.reader`: :func:`open_rosbag`, :class:`RosbagSequence`,
  :func:`open_sequence`, :func:`convert_rosbag`, and how rgb, depth and poses are synchronised.
- :mod:`~signscene.io.rosbag.topics`: which topics are read; common drivers' defaults and the
  auto-detection rules.
- :mod:`~signscene.io.rosbag.decode`: image, depth and camera_info messages as arrays.
- :mod:`~signscene.io.rosbag.poses`: pose tracks, the tf tree, interpolation and the frame
  conventions (:data:`BASE_FROM_OPTICAL`).
- :mod:`~signscene.io.rosbag.bag`: opening, indexing and deserialising (``rosbags`` is
  imported only there, and only when a bag is opened).
"""

from signscene.io.rosbag.bag import is_rosbag
from signscene.io.rosbag.decode import DEPTH_ENCODINGS, RGB_ENCODINGS, decode_depth, decode_rgb
from signscene.io.rosbag.poses import BASE_FROM_OPTICAL, PoseTrack
from signscene.io.rosbag.reader import RosbagSequence, SkippedFrame, SkipReason, convert_rosbag, open_rosbag, open_sequence
from signscene.io.rosbag.topics import COMPRESSED_IMAGE as COMPRESSED_IMAGE  # noqa: F401 (public, never in __all__)
from signscene.io.rosbag.topics import IMAGE as IMAGE  # noqa: F401 (public, never in __all__)
from signscene.io.rosbag.topics import RosbagTopics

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
