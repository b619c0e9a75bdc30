"""Keyframes and tracking between them, on hand-placed poses and an analytic board."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from scenes import level_camera_pose
from raycast import Board, Box, cast
from signscene.errors import ConfigError
from signscene.fuse import FusionConfig, KeyframeConfig, KeyframeSelector, SceneBuilder
from signscene.pipeline import Pipeline, PipelineConfig
from signscene.types import Detection, Frame, Intrinsics

K = Intrinsics(fx=300.0, fy=300.0, cx=159.5, cy=119.5, width=320, height=240)
BOARD = Board(center=np.array([5.0, 0.0, 2.0]), face_normal=np.array([-1.0, 0.0, 0.0]), width=1.2, height=0.6)
_TEXTURE = (np.random.default_rng(0).random((K.height, K.width, 3)) * 255).astype(np.uint8)


def _frame(pose: np.ndarray, index: int, *, fps: float = 30.0, rgb: np.ndarray | None = None, boxes=()) -> tuple[Frame, np.ndarray]:
    depth, ids = cast(K, pose, boards=[BOARD], boxes=list(boxes))
    rgb = _TEXTURE if rgb is None else rgb
    return Frame(index=index, timestamp=index / fps, rgb=rgb, intrinsics=K, world_from_camera=pose, depth=depth), ids


def _board_detection(ids: np.ndarray) -> list[Detection]:
    mask = ids == 10
    ys, xs = np.nonzero(mask)
    return [Detection(label="sign", box_xyxy=(float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1)),
                      score=0.9, backend="test", mask=mask)]


def _posed(pose: np.ndarray, index: int, *, fps: float = 30.0, rgb: np.ndarray | None = None) -> Frame:
    """A frame with no depth: all keyframe selection looks at is the pose, the time and the pixels."""
    return Frame(index=index, timestamp=index / fps, rgb=_TEXTURE if rgb is None else rgb, intrinsics=K, world_from_camera=pose)


def _decisions(poses: list[np.ndarray], config: KeyframeConfig | None = None, fps: float = 30.0) -> list[int]:
    selector = KeyframeSelector(config)
    return [i for i, pose in enumerate(poses) if selector.is_keyframe(_posed(pose, i, fps=fps))]


def test_keyframes_follow_motion_rotation_and_time() -> None:
    cfg = KeyframeConfig(min_translation_m=0.25, min_rotation_deg=8.0, max_interval_s=1.0, min_sharpness_ratio=0.0)
    # Walking at 1.5 m/s at 30 frames/s: 0.05 m a frame, a keyframe every 5 frames (0.25 m).
    assert _decisions([level_camera_pose(0.05 * i, 0, 1.5, 0.0) for i in range(16)], cfg) == [0, 5, 10, 15]
    # Turning on the spot at 2 degrees a frame: every 4 frames (8 degrees).
    assert _decisions([level_camera_pose(0, 0, 1.5, np.radians(2.0 * i)) for i in range(13)], cfg) == [0, 4, 8, 12]
    # Standing still: one a second.
    assert _decisions([level_camera_pose(0, 0, 1.5, 0.0)] * 61, cfg) == [0, 30, 60]
    # Off: every frame.
    assert _decisions([level_camera_pose(0, 0, 1.5, 0.0)] * 4, KeyframeConfig(enabled=False)) == [0, 1, 2, 3]


def test_blurred_candidate_is_deferred_only_when_frames_are_dense() -> None:
    cfg = KeyframeConfig(min_translation_m=0.25, max_interval_s=100.0, min_sharpness_ratio=0.6, max_defer_s=0.25)
    blurred = cv2.GaussianBlur(_TEXTURE, (0, 0), 3.0)
    poses = [level_camera_pose(0.05 * i, 0, 1.5, 0.0) for i in range(12)]

    def run(fps: float, blurred_frames: set[int]) -> tuple[list[int], int]:
        selector = KeyframeSelector(cfg)
        chosen = [
            i for i, pose in enumerate(poses)
            if selector.is_keyframe(_posed(pose, i, fps=fps, rgb=blurred if i in blurred_frames else None))
        ]
        return chosen, selector.deferred

    # Frame 5 is due but smeared: the sharp frame 6 is taken instead.
    assert run(30.0, {5}) == ([0, 6, 11], 1)
    # Blurred for longer than max_defer_s (0.25 s = 7.5 frames at 30/s): taken anyway.
    chosen, deferred = run(30.0, set(range(5, 12)))
    assert chosen[:2] == [0, 5 + deferred] and 1 <= deferred <= 7
    # At 2 frames/s the next frame is 0.5 s away: a blurred frame is its own viewpoint, no deferral.
    assert run(2.0, {5}) == ([0, 5, 10], 0)


def test_keyframe_config_is_checked() -> None:
    with pytest.raises(ConfigError):
        KeyframeConfig(min_sharpness_ratio=1.5)
    with pytest.raises(ConfigError):
        KeyframeConfig(min_translation_m=-1.0)


def _confirmed_builder() -> SceneBuilder:
    builder = SceneBuilder(FusionConfig())
    for i, pose in enumerate([level_camera_pose(0, 0, 1.5, 0.0), level_camera_pose(1, -0.5, 1.5, 0.1)]):
        frame, ids = _frame(pose, i)
        builder.add(frame, signs=_board_detection(ids))
    return builder


def test_predicted_board_matches_its_true_projection() -> None:
    builder = _confirmed_builder()
    frame, ids = _frame(level_camera_pose(2.0, 0.3, 1.5, -0.05), 2)
    (pred,) = builder.predict_signs(frame)
    true = _board_detection(ids)[0]
    assert pred.backend == "tracked" and pred.text == ""
    np.testing.assert_allclose(pred.box_xyxy, true.box_xyxy, atol=3.0)  # pixels, at 3 m
    iou = (pred.mask & true.mask).sum() / (pred.mask | true.mask).sum()
    assert iou > 0.9
    # Added as a tracked observation it gives a view but does not confirm the sign.
    builder.add(frame, tracked_signs=[pred])
    (sign,) = builder.build().signs
    assert sign.observations == 3 and 2 in {v.frame_index for v in sign.views}


def test_no_prediction_when_hidden_behind_or_out_of_view() -> None:
    builder = _confirmed_builder()
    # A person-sized box between the camera and the board.
    person = Box(center=np.array([3.0, 0.0, 1.5]), size=np.array([0.5, 1.6, 3.0]), yaw=0.0)
    frame, _ = _frame(level_camera_pose(2.0, 0.0, 1.5, 0.0), 2, boxes=(person,))
    assert builder.predict_signs(frame) == []
    # Looking away, and from behind the board.
    assert builder.predict_signs(_frame(level_camera_pose(2.0, 0.0, 1.5, np.pi / 2), 3)[0]) == []
    assert builder.predict_signs(_frame(level_camera_pose(8.0, 0.0, 1.5, np.pi), 4)[0]) == []


def test_a_sign_seen_by_the_detector_once_is_not_confirmed_by_tracking() -> None:
    builder = SceneBuilder(FusionConfig(sign_min_observations=2))
    frame, ids = _frame(level_camera_pose(0, 0, 1.5, 0.0), 0)
    builder.add(frame, signs=_board_detection(ids))
    assert builder.predict_signs(_frame(level_camera_pose(0.5, 0, 1.5, 0.0), 1)[0]) == []  # unconfirmed: not tracked
    assert builder.build().signs == ()


class _CountingDetector:
    name = "counting"

    def __init__(self) -> None:
        self.calls = 0

    def detect_signs(self, frame: Frame) -> list[Detection]:
        self.calls += 1
        return _board_detection(cast(K, frame.world_from_camera, boards=[BOARD])[1])


class _NoPaths:
    def segment_paths(self, frame: Frame) -> np.ndarray:
        return np.zeros((frame.intrinsics.height, frame.intrinsics.width), bool)


@pytest.mark.parametrize("enabled", [True, False])
def test_pipeline_runs_the_detector_on_keyframes_only(enabled: bool) -> None:
    frames = [_frame(level_camera_pose(0.05 * i, 0.01 * i, 1.5, 0.0), i)[0] for i in range(31)]
    detector = _CountingDetector()
    config = PipelineConfig(structures=None, parser=None, keyframes=KeyframeConfig(
        enabled=enabled, min_translation_m=0.25, min_sharpness_ratio=0.0))
    pipe = Pipeline(config, backends={"signs": detector, "paths": _NoPaths()})
    returned = [pipe.add(f) for f in frames]
    scene = pipe.scene()
    summary = scene.provenance["keyframes"]
    assert summary["frames"] == 31
    if enabled:
        # 0.05 m a frame: a keyframe every 5 frames; the 24 others are tracked.
        assert detector.calls == summary["keyframes"] == 7 and summary["tracked_frames"] == 24
        assert all(d.backend == "tracked" for i, dets in enumerate(returned) if i % 5 and i > 10 for d in dets)
        # Followed in every frame once a second keyframe has confirmed it.
        assert [i for i, dets in enumerate(returned) if not dets] == [1, 2, 3, 4]
    else:
        assert detector.calls == 31 and summary["tracked_frames"] == 0
    (sign,) = scene.signs
    assert np.linalg.norm(sign.position - BOARD.center) < 0.03
    assert sign.observations == (27 if enabled else 31)


def test_build_command_turns_keyframes_off(tmp_path, capsys) -> None:
    import json

    from signscene.cli import main
    from signscene.io import ScenarioWriter

    with ScenarioWriter(tmp_path / "S1", intrinsics=K) as writer:
        for i in range(12):  # 0.05 m a frame at 30 frames/s: 2 keyframes by default (test above)
            grey = np.full((K.height, K.width, 3), 128, np.uint8)  # no text: the OCR detector returns at once
            writer.write_frame(_frame(level_camera_pose(0.05 * i, 0, 1.5, 0.0), i, rgb=grey)[0])
    args = ["build", str(tmp_path / "S1"), "--parser", "none", "--structures", "none", "--json", "--no-keyframes",
            "--backend-option", "signs.recognize=false", "--out", str(tmp_path / "b.signscene")]
    assert main(args) == 0
    every = json.loads(capsys.readouterr().out)["keyframes"]
    assert (every["enabled"], every["frames"], every["keyframes"], every["tracked_frames"]) == (False, 12, 12, 0)
