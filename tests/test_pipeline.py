"""The Python API (signscene.Pipeline) on plain lists of synthetic frames.

That it builds the same scene and subgoals as ``signscene build`` + ``signscene ground`` on a
simulated scenario is checked in ``test_bench.py::test_default_pipeline_reads_no_truth``.
"""

from __future__ import annotations

import pytest
from scenes import make_frames

from signscene import DataError, Pipeline, PipelineConfig
from signscene.errors import ConfigError
from signscene.fuse import KeyframeConfig
from signscene.pipeline import STAGES, FrameSource
from signscene.timing import timed


def test_a_list_of_frames_is_a_frame_source_and_stride_applies() -> None:
    frames = make_frames(5)
    assert isinstance(frames, FrameSource)
    pipe = Pipeline(PipelineConfig(stride=2, parser=None))
    done: list[int] = []
    pipe.extend(frames, on_frame=done.append)
    assert pipe.frames_added == 3 and done == [1, 2, 3]  # frames 0, 2, 4
    scene = pipe.scene()
    # Noise pictures of a floor seen from 1.5 m: no board, nothing from the simulator.
    assert scene.signs == ()
    prov = scene.provenance
    assert prov["frames"] == 3 and prov["stride"] == 2 and prov["oracle"] == [] and prov["failures"] == []
    assert list(prov["timings_s"]) == list(STAGES)
    assert prov["backends"] == {"signs": "ocr", "structures": "geometric", "paths": "seeded", "depth": "sensor-native",
                                "masks": "detector"}


def test_a_failing_stage_is_recorded_per_frame_or_raised_when_strict() -> None:
    pipe = Pipeline(PipelineConfig(parser=None, keyframes=KeyframeConfig(enabled=False)))  # every frame runs every stage
    for frame in make_frames(3, depth_size=None):  # the geometric structure detector needs depth
        pipe.add(frame)
    assert [(f.stage, f.frame) for f in pipe.failures] == [("structures", 0), ("structures", 1), ("structures", 2)]
    assert "has no depth" in pipe.failures[0].message
    assert pipe.scene().provenance["failures"] == [
        {"stage": "structures", "frame": i, "message": pipe.failures[i].message} for i in range(3)
    ]
    assert pipe._views == {}  # no sign, so no frame is worth keeping for parsing
    with pytest.raises(DataError, match="has no depth"):
        Pipeline(PipelineConfig(parser=None), strict=True).add(make_frames(1, depth_size=None)[0])


def test_ground_without_signs_says_why() -> None:
    pipe = Pipeline()
    pipe.extend(make_frames(2))
    result = pipe.ground("Pharmacy")
    assert result.candidate is None and result.subgoal is None and result.sign is None and result.map is None
    assert result.failures[0].stage == "match" and "not on any sign" in result.failures[0].message
    assert result.failures[0].frame is None


def test_bad_sources_and_configs_are_clear_errors() -> None:
    with pytest.raises(DataError, match="not a signscene.Frame"):
        Pipeline(PipelineConfig(parser=None)).extend([make_frames(1)[0], "frame.png"])  # type: ignore[list-item]
    with pytest.raises(ConfigError, match="root=SCENARIO_DIR"):
        Pipeline(PipelineConfig(signs="annotations"))
    with pytest.raises(ConfigError, match="stride"):
        PipelineConfig(stride=0)
    with pytest.raises(ConfigError, match="auto"):
        Pipeline(PipelineConfig(structures="auto"))


def test_timed_adds_up_and_counts_a_failed_block() -> None:
    timings: dict[str, float] = {"signs": 1.0}
    with timed("signs", into=timings):
        pass
    with pytest.raises(ValueError), timed("paths", into=timings):
        raise ValueError("boom")
    assert timings["signs"] >= 1.0 and timings["paths"] >= 0.0 and set(timings) == {"signs", "paths"}


class _CountingDetector:
    """A sign detector that finds nothing and counts its calls (a live robot's own detector)."""

    def __init__(self) -> None:
        self.calls = 0

    def detect_signs(self, frame):  # type: ignore[no-untyped-def]
        self.calls += 1
        return []


def test_given_backends_replace_the_named_ones() -> None:
    detector = _CountingDetector()
    pipe = Pipeline(PipelineConfig(structures=None, parser=None), backends={"signs": detector})
    frames = make_frames(3)
    assert pipe.add(frames[0]) == [] and pipe.add(frames[1], detect_signs=False) == []
    assert detector.calls == 1 and pipe.frames_added == 2
    assert pipe.backends["signs"] == "given" and pipe.backends["structures"] == "none"
    with pytest.raises(ConfigError, match="unknown perception role"):
        Pipeline(PipelineConfig(parser=None), backends={"sign": detector})
