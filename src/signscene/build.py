"""Build a SignScene from a scenario: perception per frame, then fusion (and sign parsing).

The stage that ties the backends to :class:`~signscene.fuse.SceneBuilder`. Per-frame
failures of a backend (a corrupt image, a frame without depth) are recorded with stage,
frame and message, and the build goes on; ``strict=True`` raises them instead.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from signscene.errors import ConfigError, SignSceneError
from signscene.fuse import FusionConfig, SceneBuilder
from signscene.io.signgapore import Scenario
from signscene.perception import registry
from signscene.scene import SignScene

__all__ = ["TRUTH_BACKEND", "BuildConfig", "SignParserFn", "build_scene", "resolve_structures", "truth_roles"]

log = logging.getLogger(__name__)

TRUTH_BACKEND = "annotations"
"""The backend name that reads simulator truth (``annotations/``); never a default."""

SignParserFn = Callable[[SignScene, Scenario], SignScene]
"""Parses the signs of a built scene (using the scenario's frames) and returns it with cues."""


@dataclass(frozen=True, slots=True, kw_only=True)
class BuildConfig:
    """Which backends build the scene, and how.

    Attributes:
        signs: sign detector name (``signscene backends`` lists them).
        structures: structure detector name (default ``"geometric"``, the offline detector
            of escalators and stairs from depth), or None for none; ``"annotations"``
            (simulator truth) is an ablation that must be named.
        paths: path segmenter name.
        depth: depth estimator name, or None to fuse the sensor depth at its own resolution
            (fastest; low-resolution depth is handled by the fusion).
        masks: mask refiner name (e.g. ``"sam2"``) applied to the sign and structure
            detections, or None to keep the detectors' own masks.
        stride: use every n-th frame.
        fusion: fusion parameters.
        backend_options: extra keyword options per role, e.g. ``{"signs": {"min_score": 0.5}}``.
    """

    signs: str = "ocr"
    structures: str | None = "geometric"
    paths: str = "seeded"
    depth: str | None = None
    masks: str | None = None
    stride: int = 1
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


def truth_roles(backends: dict[str, str]) -> list[str]:
    """The roles of ``backends`` (role -> backend name) that read simulator truth, sorted."""
    return sorted(role for role, name in backends.items() if name == TRUTH_BACKEND)


def _create(role: str, name: str, scenario: Scenario, options: dict[str, Any]) -> Any:
    opts = dict(options)
    if name == TRUTH_BACKEND:
        opts.setdefault("scenario_dir", scenario.root)
    return registry.create(role, name, **opts)


def build_scene(
    scenario: Scenario,
    config: BuildConfig | None = None,
    *,
    parse_signs: SignParserFn | None = None,
    on_frame: Callable[[int], None] | None = None,
    strict: bool = False,
) -> SignScene:
    """Run perception on every (stride-th) frame of ``scenario`` and fuse the results.

    Args:
        scenario: an opened scenario.
        config: backends and parameters.
        parse_signs: parses the fused signs (e.g. the offline or VLM parser with temporal
            merge); None leaves the signs without cues.
        on_frame: called after each frame with the number of frames done (progress bars).
        strict: raise per-frame failures instead of recording them.

    Returns:
        The SignScene; ``provenance`` records the resolved backends, ``oracle`` (the roles
        whose backend read simulator truth, ``[]`` for perception only), timings, skips and
        failures.
    """
    config = config or BuildConfig()
    structures_name = resolve_structures(config.structures)
    opts = config.backend_options
    sign_detector = _create("signs", config.signs, scenario, opts.get("signs", {}))
    structure_detector = (
        _create("structures", structures_name, scenario, opts.get("structures", {})) if structures_name else None
    )
    path_segmenter = _create("paths", config.paths, scenario, opts.get("paths", {}))
    depth_estimator = _create("depth", config.depth, scenario, opts.get("depth", {})) if config.depth else None
    mask_refiner = _create("masks", config.masks, scenario, opts.get("masks", {})) if config.masks else None
    backends = {
        "signs": config.signs,
        "structures": structures_name or "none",
        "paths": config.paths,
        "depth": config.depth or "sensor-native",
        "masks": config.masks or "detector",
    }
    builder = SceneBuilder(config.fusion, backends=backends)
    timings = {"read": 0.0, "depth": 0.0, "signs": 0.0, "structures": 0.0, "paths": 0.0, "masks": 0.0, "fuse": 0.0, "parse": 0.0}
    failures: list[dict[str, Any]] = []
    done = 0
    for position in range(0, len(scenario), config.stride):
        stage = "read"
        frame_id = int(scenario.frame_ids[position])
        try:
            t0 = time.perf_counter()
            frame = scenario[position]
            t1 = time.perf_counter()
            timings["read"] += t1 - t0
            depth = None
            if depth_estimator is not None:
                stage = "depth"
                depth = depth_estimator.estimate_depth(frame).depth
            t2 = time.perf_counter()
            timings["depth"] += t2 - t1
            stage = "signs"
            signs = sign_detector.detect_signs(frame)
            t3 = time.perf_counter()
            timings["signs"] += t3 - t2
            stage = "structures"
            structures = structure_detector.detect_structures(frame) if structure_detector is not None else []
            t4 = time.perf_counter()
            timings["structures"] += t4 - t3
            stage = "paths"
            path_mask = path_segmenter.segment_paths(frame)
            t5 = time.perf_counter()
            timings["paths"] += t5 - t4
            if mask_refiner is not None:
                stage = "masks"
                signs = mask_refiner.refine_masks(frame, signs)
                structures = mask_refiner.refine_masks(frame, structures)
                t6 = time.perf_counter()
                timings["masks"] += t6 - t5
                t5 = t6
            stage = "fuse"
            builder.add(frame, signs=signs, structures=structures, path_mask=path_mask, depth=depth)
            timings["fuse"] += time.perf_counter() - t5
        except SignSceneError as exc:
            if strict:
                raise
            log.warning("frame %d: %s failed: %s", frame_id, stage, exc)
            failures.append({"stage": stage, "frame": frame_id, "message": str(exc)})
        done += 1
        if on_frame is not None:
            on_frame(done)
    scene = builder.build()
    if parse_signs is not None:
        t0 = time.perf_counter()
        scene = parse_signs(scene, scenario)
        timings["parse"] = time.perf_counter() - t0
    provenance = dict(scene.provenance)
    provenance.update(
        scenario=str(scenario.root),
        frames_total=len(scenario),
        stride=config.stride,
        oracle=truth_roles(backends),
        timings_s={k: round(v, 4) for k, v in timings.items()},
        failures=failures + list(provenance.get("failures", [])),
    )
    if scenario.skipped_poses:
        skipped = dict(provenance.get("skipped", {}))
        skipped["bad_pose"] = len(scenario.skipped_poses)
        provenance["skipped"] = dict(sorted(skipped.items()))
    return SignScene(signs=scene.signs, structures=scene.structures, paths=scene.paths, provenance=provenance)
