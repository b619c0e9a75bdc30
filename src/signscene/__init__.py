"""SignScene: visual sign grounding for mapless navigation.

Reads navigational signs from an RGB-D stream with odometry, fuses a sign-centric 3D map,
renders it as a top-down abstract map and grounds a sign's instruction to a subgoal.

    from signscene import Pipeline, PipelineConfig
    pipe = Pipeline(PipelineConfig(signs="ocr", paths="seeded"))
    for frame in frames:                # open_sequence(PATH), a ROS bag, a list of Frames
        pipe.add(frame)
    result = pipe.ground("pharmacy")    # .subgoal, .candidate, .sign, .map

``open_sequence`` opens any recording we read (a SiGNgapore / Stray scenario folder, a ROS
bag, a Record3D file, a TUM RGB-D folder); ``open_scenario`` a SiGNgapore scenario with its
query. These, ``Pipeline``, ``PipelineConfig``, ``FrameSource`` and ``SignScene`` are imported
on first use, so ``import signscene`` stays light.
"""

from signscene.errors import BackendError, ConfigError, DataError, SignSceneError, VLMResponseError
from signscene.lazy import lazy_attributes
from signscene.types import Frame, Intrinsics

__version__ = "0.1.0"

_LAZY = {
    "FrameSource": "signscene.pipeline",
    "Pipeline": "signscene.pipeline",
    "PipelineConfig": "signscene.pipeline",
    "SignScene": "signscene.map.scene",
    "open_scenario": "signscene.io",
    "open_sequence": "signscene.io",
}

__all__ = [
    "BackendError",
    "ConfigError",
    "DataError",
    "Frame",
    "FrameSource",
    "Intrinsics",
    "Pipeline",
    "PipelineConfig",
    "SignScene",
    "SignSceneError",
    "VLMResponseError",
    "__version__",
    "open_scenario",
    "open_sequence",
]


__getattr__ = lazy_attributes(__name__, _LAZY)
