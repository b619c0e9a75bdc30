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

Modules: :mod:`~signscene.io.signgapore.layout` (file columns, camera convention, IMU and gravity
check types), :mod:`~signscene.io.signgapore.csvfiles` (odometry, IMU and camera matrix
readers), :mod:`~signscene.io.signgapore.reader` (:class:`Scenario`), :mod:`~signscene.io.signgapore.opening`
(:func:`open_scenario`: validation and warnings) and
:mod:`~signscene.io.signgapore.writer` (:class:`ScenarioWriter`).
"""

from signscene.io.signgapore.csvfiles import Odometry, read_camera_matrix, read_imu, read_odometry
from signscene.io.signgapore.layout import (
    DEPTH_SUFFIXES,
    IMAGE_SUFFIXES,
    IMU_HEADER,
    ODOMETRY_HEADER,
    CameraConvention,
    GravityCheck,
    ImuData,
)
from signscene.io.signgapore.opening import open_scenario
from signscene.io.signgapore.reader import Scenario
from signscene.io.signgapore.writer import ScenarioWriter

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
    "DEPTH_SUFFIXES",
    "IMAGE_SUFFIXES",
    "IMU_HEADER",
    "ODOMETRY_HEADER",
]
