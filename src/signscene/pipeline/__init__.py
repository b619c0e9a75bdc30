"""The Python API: frames in, a SignScene and grounded subgoals out.

::

    from signscene import Pipeline, PipelineConfig
    pipe = Pipeline(PipelineConfig(signs="ocr", paths="seeded"))
    for frame in frames:                # any iterable of signscene.Frame: a Scenario, a bag, a list
        pipe.add(frame)
    result = pipe.ground("pharmacy")    # .subgoal (3D, world), .candidate, .sign, .map (image)

:meth:`Pipeline.add` is incremental: a live robot calls it once per frame and may call
:meth:`~Pipeline.scene` or :meth:`~Pipeline.ground` at any time. Each frame goes through the
perception backends (sign detector, structure detector, path segmenter, optional depth
estimator and mask refiner) and into :class:`~signscene.fuse.SceneBuilder`; the pipeline
keeps only the frames that are among some sign's best views (the ones parsing reads), so its
memory stays bounded on long streams. Signs are parsed when a scene is asked for, and a
sign whose pose and views have not changed since the last call is not parsed again.

``signscene build`` runs the same code through :func:`signscene.build.build_scene`, which
reads the parsing views back from the recording instead of keeping them.

:mod:`.config` holds what a pipeline is built from (:class:`BuildConfig`,
:class:`PipelineConfig`, :data:`STAGES`, :class:`FrameSource`); :mod:`.core` the
:class:`Pipeline` itself.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from signscene.pipeline.config import (
    STAGES,
    BuildConfig,
    FrameSource,
    PipelineConfig,
    resolve_structures,
)
from signscene.lazy import lazy_attributes
from signscene.truth import TRUTH_BACKEND, truth_roles

if TYPE_CHECKING:
    from signscene.pipeline.core import Pipeline

__all__ = [
    "STAGES",
    "TRUTH_BACKEND",
    "BuildConfig",
    "FrameSource",
    "Pipeline",
    "PipelineConfig",
    "resolve_structures",
    "truth_roles",
]


# Pipeline is imported on first use: it pulls in every stage (fusion, perception, reasoning),
# and the configs above are read by code (the CLI's flags among it) that runs none of them.
__getattr__ = lazy_attributes(__name__, {"Pipeline": "signscene.pipeline.core"})
