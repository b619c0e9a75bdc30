""":class:`Pipeline`: perception, fusion, sign reading and grounding on a stream of frames.

The package docstring (:mod:`signscene.pipeline`) shows the API; the configuration types are in
:mod:`signscene.pipeline.config`.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from signscene.errors import ConfigError, DataError, SignSceneError
from signscene.fuse import SceneBuilder
from signscene.fuse.keyframes import KeyframeSelector
from signscene.map.scene import SceneSign, SignParse, SignScene, SignView
from signscene.parallel import in_task, worker_cache
from signscene.perception import registry
from signscene.pipeline.config import (
    ROLES,
    STAGES,
    BuildConfig,
    FrameSource,
    PipelineConfig,
    resolve_structures,
)
from signscene.reason.ground import Grounding, Reasoner, ground
from signscene.reason.match import DEFAULT_MATCH_THRESHOLD
from signscene.signs.base import SignParser
from signscene.timing import timed
from signscene.truth import TRUTH_BACKEND, truth_roles
from signscene.types import Detection, Failure, Frame

__all__ = ["Pipeline"]

log = logging.getLogger(__name__)

_END = object()
"""What ``next`` returns at the end of a frame source."""

_ParseKey = tuple[bytes, tuple[float, float], tuple[SignView, ...]]
_Parsed = tuple[tuple[SignView, ...], tuple[Any, ...], tuple[SignParse, ...], tuple[np.ndarray, ...]]


class Pipeline:
    """Perception, fusion, sign reading and grounding on a stream of frames (:mod:`signscene.pipeline`).

    Args:
        config: backends and parameters (default: the offline, perception-only pipeline).
        root: the recording's folder; only the ``annotations`` backends (simulator truth)
            need it.
        strict: raise a frame's failure instead of recording it and going on.
        keep_views: keep the frames parsing needs (False when the caller can read them
            back, as :func:`~signscene.build.build_scene` does from the recording).
        parser: a sign parser object to use instead of ``config.parser``.
        reasoner: a reasoner object to use instead of ``config.reasoner``.
        backends: perception objects by role (``signs``, ``structures``, ``paths``,
            ``depth``, ``masks``) to use instead of the ones ``config`` names, e.g. a live
            robot's detectors; ``provenance["backends"]`` calls each ``"given"``.

    Attributes:
        failures: the :class:`~signscene.types.Failure` of every frame that failed, in order.
        timings_s: seconds spent per stage (:data:`STAGES`).
        frames_added: frames passed to :meth:`add`.
        tracked_frames: frames that were not keyframes (boards tracked, no backend run).
    """

    def __init__(
        self,
        config: BuildConfig | None = None,
        *,
        root: str | Path | None = None,
        strict: bool = False,
        keep_views: bool = True,
        parser: SignParser | None = None,
        reasoner: Reasoner | None = None,
        backends: Mapping[str, Any] | None = None,
    ) -> None:
        self.config = config if config is not None else PipelineConfig()
        self.root = None if root is None else Path(root)
        self.strict = strict
        self.keep_views = keep_views
        cfg = self.config
        given = dict(backends or {})
        unknown = sorted(set(given) - set(ROLES))
        if unknown:
            raise ConfigError(f"unknown perception role(s) {', '.join(unknown)} in backends; the roles are {', '.join(ROLES)}")
        structures = resolve_structures(cfg.structures)
        names = {"signs": cfg.signs, "structures": structures, "paths": cfg.paths, "depth": cfg.depth, "masks": cfg.masks}
        made = {
            role: given[role] if role in given else (self._create(role, name, cfg.backend_options) if name else None)
            for role, name in names.items()
        }
        self._signs, self._structures, self._paths = made["signs"], made["structures"], made["paths"]
        self._depth, self._masks = made["depth"], made["masks"]
        absent = {"structures": "none", "depth": "sensor-native", "masks": "detector"}
        self.backends = {
            role: "given" if role in given else (names[role] or absent[role]) for role in ROLES
        }
        self._builder = SceneBuilder(cfg.fusion, backends=self.backends)
        self._keyframes = KeyframeSelector(cfg.keyframes)
        self.tracked_frames = 0
        self._parser = parser
        self._reasoner = reasoner
        self._views: dict[int, Frame] = {}
        self._parsed: dict[_ParseKey, _Parsed] = {}
        self.failures: list[Failure] = []
        self.timings_s = dict.fromkeys(STAGES, 0.0)
        self.frames_added = 0

    def _create(self, role: str, name: str, options: dict[str, dict[str, Any]]) -> Any:
        """The backend ``name`` for ``role``; inside an executor's task (a benchmark scenario, one
        input of a batch build) made once per worker and kept for its next tasks, since the
        backends hold no per-stream state and models take seconds to load."""
        opts = dict(options.get(role, {}))
        if name == TRUTH_BACKEND:
            if self.root is None:
                raise ConfigError(
                    f"the {TRUTH_BACKEND!r} {role} backend reads simulator truth from a scenario folder: "
                    "give Pipeline(root=SCENARIO_DIR), or choose a perception backend"
                )
            opts.setdefault("scenario_dir", self.root)
            return registry.create(role, name, **opts)
        if in_task():
            key = ("perception", role, name, json.dumps(opts, sort_keys=True, default=repr))
            return worker_cache(key, lambda: registry.create(role, name, **opts))
        return registry.create(role, name, **opts)

    @property
    def oracle(self) -> list[str]:
        """The roles whose backend reads simulator truth (``[]``: perception only)."""
        return truth_roles(self.backends)

    # --- frames in -------------------------------------------------------------------------

    def add(self, frame: Frame, *, detect_signs: bool = True) -> list[Detection]:
        """Run perception on one frame and fuse it (a failure is recorded, or raised if strict).

        Returns the frame's sign detections (a robot servoing to a board needs them);
        ``detect_signs=False`` skips the sign detector (a scan for floor and structures).
        A frame that is not a keyframe (``config.keyframes``) runs no backend: the boards
        already fused are projected into it and returned as ``"tracked"`` detections.
        """
        self.frames_added += 1
        signs: list[Detection] = []
        t = self.timings_s
        with timed("keyframes", into=t):
            keyframe = self._keyframes.is_keyframe(frame)
        stage = "track" if not keyframe else "depth"
        try:
            if not keyframe:
                self.tracked_frames += 1
                with timed("track", into=t):
                    if self.config.keyframes.track_signs:
                        signs = self._builder.predict_signs(frame)
                    self._builder.add(frame, tracked_signs=signs)
                self._keep_view(frame)
                return signs
            with timed("depth", into=t):
                depth = self._depth.estimate_depth(frame).depth if self._depth is not None else None
            stage = "signs"
            with timed("signs", into=t):
                signs = self._signs.detect_signs(frame) if detect_signs else []
            stage = "structures"
            with timed("structures", into=t):
                structures = self._structures.detect_structures(frame) if self._structures is not None else []
            stage = "paths"
            with timed("paths", into=t):
                path_mask = self._paths.segment_paths(frame)
            if self._masks is not None:
                stage = "masks"
                with timed("masks", into=t):
                    signs = self._masks.refine_masks(frame, signs)
                    structures = self._masks.refine_masks(frame, structures)
            stage = "fuse"
            with timed("fuse", into=t):
                self._builder.add(frame, signs=signs, structures=structures, path_mask=path_mask, depth=depth)
        except SignSceneError as exc:
            self.record_failure(stage, frame.index, exc)
        self._keep_view(frame)
        return signs

    def _keep_view(self, frame: Frame) -> None:
        if self.keep_views:
            wanted = self._builder.view_frame_ids()
            if frame.index in wanted:
                self._views[frame.index] = frame
            for index in [i for i in self._views if i not in wanted]:
                del self._views[index]

    def extend(self, frames: FrameSource, *, on_frame: Callable[[int], None] | None = None) -> None:
        """:meth:`add` every ``config.stride``-th frame of ``frames``; ``on_frame(n)`` after each."""
        stride = self.config.stride
        done = 0
        source = iter(frames)
        position = 0
        while True:
            with timed("read", into=self.timings_s):
                frame = next(source, _END)
            if frame is _END:
                break
            position += 1
            if (position - 1) % stride:
                continue
            if not isinstance(frame, Frame):
                raise DataError(f"a frame source yielded {type(frame).__name__}, not a signscene.Frame", field="frames")
            self.add(frame)
            done += 1
            if on_frame is not None:
                on_frame(done)

    def keyframe_summary(self) -> dict[str, Any]:
        """``{"enabled", "frames", "keyframes", "deferred_blurred", "tracked_frames"}`` so far."""
        sel = self._keyframes
        return {
            "enabled": self.config.keyframes.enabled, "frames": self.frames_added, "keyframes": sel.keyframes,
            "deferred_blurred": sel.deferred, "tracked_frames": self.tracked_frames,
        }

    def record_failure(self, stage: str, frame_index: int, exc: SignSceneError) -> None:
        """Record that ``stage`` failed on a frame (or raise ``exc`` when strict)."""
        if self.strict:
            raise exc
        log.warning("frame %d: %s failed: %s", frame_index, stage, exc)
        self.failures.append(Failure(stage=stage, frame=int(frame_index), message=str(exc)))

    # --- scene and goals out ---------------------------------------------------------------

    def fused(self) -> SignScene:
        """The fused scene so far, signs unread (the builder keeps going)."""
        return self._builder.build()

    @property
    def parser(self) -> SignParser | None:
        """The sign parser (built on first use from ``config.parser``), or None."""
        if self._parser is None and getattr(self.config, "parser", None) is not None:
            from signscene.signs.understand import make_parser

            cfg = self.config
            self._parser = make_parser(cfg.parser, vlm_spec=cfg.vlm, vlm_options=cfg.vlm_options)  # type: ignore[attr-defined]
        return self._parser

    @property
    def reasoner(self) -> Reasoner:
        """The reasoner (built on first use from ``config.reasoner``)."""
        if self._reasoner is None:
            from signscene.reason.factory import make_reasoner

            cfg = self.config
            self._reasoner = make_reasoner(
                getattr(cfg, "reasoner", "geometric"), vlm_spec=getattr(cfg, "vlm", None),
                vlm_options=getattr(cfg, "vlm_options", None),
            )
        return self._reasoner

    def scene(self) -> SignScene:
        """The SignScene of every frame added so far, its signs read by the parser.

        ``provenance`` names the backends, ``oracle`` (the roles that read simulator truth),
        the stride, per-stage timings and the recorded failures (as JSON, like the rest of it).
        """
        scene = self.fused()
        parser = self.parser
        if parser is not None:
            with timed("parse", into=self.timings_s):
                scene = scene.with_signs(tuple(self._read(sign, parser) for sign in scene.signs))
        provenance = dict(scene.provenance)
        provenance.update(
            stride=self.config.stride,
            keyframes=self.keyframe_summary(),
            oracle=self.oracle,
            timings_s={k: round(v, 4) for k, v in self.timings_s.items()},
            failures=[f.to_json_dict() for f in self.failures] + list(provenance.get("failures", [])),
        )
        return SignScene(signs=scene.signs, structures=scene.structures, paths=scene.paths, provenance=provenance)

    def _read(self, sign: SceneSign, parser: SignParser) -> SceneSign:
        from signscene.signs.pipeline import read_sign

        key: _ParseKey = (np.asarray(sign.world_from_sign, np.float64).tobytes(), sign.size_m, sign.views)
        if key not in self._parsed:
            frames = [self._views[v.frame_index] for v in sign.views if v.frame_index in self._views]
            if not frames:
                reason = "no view within tau_dist / tau_angle" if not sign.views else "no kept frame (keep_views=False)"
                return sign.with_cues((), (SignParse(frame_index=-1, parser=parser.name, cues=(), failure=reason),))
            read = read_sign(sign, frames, parser, max_views=getattr(self.config, "max_views", 3))
            self._parsed[key] = (read.views, read.cues, read.parses, read.crops)
        views, cues, parses, crops = self._parsed[key]
        return SceneSign(
            id=sign.id, world_from_sign=sign.world_from_sign, size_m=sign.size_m, observations=sign.observations,
            views=views, cues=cues, parses=parses, crops=crops, text=sign.text,
        )

    def ground(self, goal: str, *, scene: SignScene | None = None) -> Grounding:
        """Ground ``goal`` in the scene so far (or in ``scene``): the matched sign, the chosen
        candidate, its 3D subgoal in the world frame and the rendered map.

        Never raises for a goal that cannot be grounded: ``failures`` says why.
        """
        threshold = getattr(self.config, "match_threshold", DEFAULT_MATCH_THRESHOLD)
        render = getattr(self.config, "render", None)
        return ground(scene if scene is not None else self.scene(), goal, self.reasoner, threshold=threshold, render=render)

    def run(self, frames: FrameSource, *, on_frame: Callable[[int], None] | None = None) -> SignScene:
        """:meth:`extend` with ``frames``, then :meth:`scene`."""
        self.extend(frames, on_frame=on_frame)
        return self.scene()

