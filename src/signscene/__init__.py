"""SignScene: visual sign grounding for mapless navigation.

Reads navigational signs from an RGB-D stream with odometry, fuses a sign-centric 3D map,
renders it as a top-down abstract map and grounds a sign's instruction to a subgoal.
"""

from signscene.errors import BackendError, ConfigError, DataError, SignSceneError, VLMResponseError
from signscene.types import Frame, Intrinsics

__version__ = "0.1.0"

__all__ = [
    "BackendError",
    "ConfigError",
    "DataError",
    "Frame",
    "Intrinsics",
    "SignSceneError",
    "VLMResponseError",
    "__version__",
]
