"""Build a SignScene from a recorded scenario: perception per frame, then fusion (and sign parsing).

:func:`build_scene` runs :class:`~signscene.pipeline.Pipeline` over a scenario's frames and
reads the parsing views back from the recording. Per-frame failures (a corrupt image, a frame
without depth) are recorded with stage, frame and message, and the build goes on;
``strict=True`` raises them instead. The configuration types live in
:mod:`signscene.pipeline` and are re-exported here.
"""

from __future__ import annotations

from collections.abc import Callable

from signscene.errors import SignSceneError
from signscene.io.signgapore import Scenario
from signscene.map.scene import SignScene
from signscene.pipeline import TRUTH_BACKEND, BuildConfig, Pipeline, resolve_structures, truth_roles
from signscene.timing import timed

__all__ = ["TRUTH_BACKEND", "BuildConfig", "SignParserFn", "build_scene", "resolve_structures", "truth_roles"]

SignParserFn = Callable[[SignScene, Scenario], SignScene]
"""Parses the signs of a built scene (using the scenario's frames) and returns it with cues."""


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
    pipe = Pipeline(config, root=scenario.root, strict=strict, keep_views=False)
    timings = pipe.timings_s
    done = 0
    for position in range(0, len(scenario), config.stride):
        try:
            with timed("read", into=timings):
                frame = scenario[position]
        except SignSceneError as exc:
            pipe.record_failure("read", int(scenario.frame_ids[position]), exc)
        else:
            pipe.add(frame)
        done += 1
        if on_frame is not None:
            on_frame(done)
    scene = pipe.fused()
    if parse_signs is not None:
        with timed("parse", into=timings):
            scene = parse_signs(scene, scenario)
    provenance = dict(scene.provenance)
    provenance.update(
        scenario=str(scenario.root),
        frames_total=len(scenario),
        stride=config.stride,
        keyframes=pipe.keyframe_summary(),
        oracle=pipe.oracle,
        timings_s={k: round(v, 4) for k, v in timings.items()},
        failures=[f.to_json_dict() for f in pipe.failures] + list(provenance.get("failures", [])),
    )
    if scenario.skipped_poses:
        skipped = dict(provenance.get("skipped", {}))
        skipped["bad_pose"] = len(scenario.skipped_poses)
        provenance["skipped"] = dict(sorted(skipped.items()))
    return SignScene(signs=scene.signs, structures=scene.structures, paths=scene.paths, provenance=provenance)
