"""What a :class:`~signscene.pipeline.Pipeline` is built from: backends, fusion, reading, grounding.

:class:`BuildConfig` names the perception backends and the fusion parameters (all that
``signscene build`` needs); :class:`PipelineConfig` adds how signs are read and goals grounded.
:data:`STAGES` are the stages the pipeline times, :class:`FrameSource` what it reads.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from signscene.errors import ConfigError
from signscene.fuse import FusionConfig
from signscene.fuse.keyframes import KeyframeConfig
from signscene.map.render import RenderConfig
from signscene.reason.match import DEFAULT_MATCH_THRESHOLD
from signscene.truth import TRUTH_BACKEND
from signscene.types import Frame

__all__ = ["ROLES", "STAGES", "BuildConfig", "FrameSource", "PipelineConfig", "resolve_structures"]


@dataclass(frozen=True, slots=True, kw_only=True)
class BuildConfig:
    """Which backends build the scene, and how.

    Attributes:
        signs: sign detector name (``signscene backends`` lists them).
        structures: structure detector name (default: geometric: escalators and stairs, up
            or down, travelators and lifts, from depth and edges, offline), or None
            (``"none"``) for none; ``"annotations"`` is the simulator's truth, an ablation
            that must be named and that the scene's provenance labels as oracle.
        paths: path segmenter name.
        depth: depth estimator name; None (the default) fuses the sensor depth at its own
            resolution (fastest; low-resolution depth is handled by the fusion).
        masks: mask refiner of the sign and structure detections' boxes (e.g. ``"sam2"``);
            None (the default) keeps the detectors' own masks.
        stride: use every n-th frame.
        keyframes: which frames get the full perception pass; the others only track the
            boards already fused (:mod:`signscene.fuse.keyframes`). On by default;
            ``KeyframeConfig(enabled=False)`` runs every backend on every frame.
        fusion: fusion parameters.
        backend_options: extra keyword options per role, e.g. ``{"signs": {"min_score": 0.5}}``.
    """

    signs: str = "ocr"
    structures: str | None = "geometric"
    paths: str = "seeded"
    depth: str | None = None
    masks: str | None = None
    stride: int = 1
    keyframes: KeyframeConfig = field(default_factory=KeyframeConfig)
    fusion: FusionConfig = field(default_factory=FusionConfig)
    backend_options: dict[str, dict[str, Any]] = field(default_factory=dict)


def resolve_structures(name: str | None) -> str | None:
    """The structure detector a ``--structures`` value names: None for ``"none"``.

    Raises:
        ConfigError: for ``"auto"``, which used to mean simulator truth wherever an
            ``annotations/`` folder existed; truth must now be asked for by name.
    """
    if name is None or name in ("", "none"):
        return None
    if name == "auto":
        raise ConfigError(
            "structures 'auto' is gone: it silently read the simulator's true structures; pass 'geometric' (the "
            f"default, offline, from depth), 'none', another detector name, or '{TRUTH_BACKEND}' (simulator truth, "
            "the same as bench --oracle structures)"
        )
    return name


ROLES = ("signs", "structures", "paths", "depth", "masks")
"""The perception roles a :class:`BuildConfig` names a backend for."""

STAGES = ("read", "keyframes", "depth", "signs", "structures", "paths", "masks", "track", "fuse", "parse")
"""The stages timed in ``provenance["timings_s"]``, in pipeline order."""


@runtime_checkable
class FrameSource(Protocol):
    """What the pipeline reads: anything that yields :class:`~signscene.types.Frame`\\ s in order.

    A :class:`~signscene.io.signgapore.Scenario`, a ROS bag sequence and a plain ``list`` of
    frames all are one.
    """

    def __iter__(self) -> Iterator[Frame]: ...


@dataclass(frozen=True, slots=True, kw_only=True)
class PipelineConfig(BuildConfig):
    """A :class:`~signscene.build.BuildConfig` (the perception backends and fusion) plus
    how signs are read and goals grounded.

    Attributes:
        parser: sign parser name (``offline``, ``vlm``, ``agrawal``, ``reasonnav``), or None
            to leave the signs unread.
        reasoner: ``geometric`` (offline) or ``vlm``.
        vlm: VLM spec for a ``vlm`` parser or reasoner (None: ``$SIGNSCENE_VLM``).
        vlm_options: options for ``create_vlm`` (``cache_path``, ``no_cache``, ``retry``...).
        max_views: best views parsed per sign (the paper's temporal filtering).
        match_threshold: fuzzy location-match threshold (0-100) for a goal.
        render: how the map around a goal's sign is drawn for the reasoner.
    """

    parser: str | None = "offline"
    reasoner: str = "geometric"
    vlm: str | None = None
    vlm_options: dict[str, Any] = field(default_factory=dict)
    max_views: int = 3
    match_threshold: float = DEFAULT_MATCH_THRESHOLD
    render: RenderConfig = field(default_factory=RenderConfig)

    def __post_init__(self) -> None:
        if self.stride < 1:
            raise ConfigError(f"stride must be at least 1, got {self.stride}")
        if self.max_views < 1:
            raise ConfigError(f"max_views must be at least 1, got {self.max_views}")
