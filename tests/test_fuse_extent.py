"""A board's fused extent when a pillar or the image border hides part of it in some views."""

from __future__ import annotations

import numpy as np
import pytest

from raycast import Box
from scenes import level_camera_pose
from signscene.fuse import FusionConfig, SceneBuilder
from signscene.fuse.extent import SignExtent, fused_extent
from test_fuse import BOARD, _detections, _frame

# 1.5 m in front of the 1.2 m board, on the reader's right (-y): from near the board's axis it
# hides 0.2 to 0.35 m of the board's right side; from y = 1.2 it hides nothing.
PILLAR = Box(center=np.array([3.5, -0.35, 1.5]), size=np.array([0.3, 0.3, 3.0]), yaw=0.0)
HIDDEN_POSES = [level_camera_pose(x, y, 1.5, 0.0) for x, y in [(0, 0), (1, 0.1), (2, -0.1)]]
CLEAR_POSE = level_camera_pose(1.5, 1.2, 1.5, -0.25)


def _observe(builder: SceneBuilder, pose: np.ndarray, index: int):
    frame, ids = _frame(pose, index, boxes=(PILLAR,))
    (det,) = _detections(ids, 10)
    depth, k = builder._depth_for(frame, None)
    obs = builder._sign_observation(frame, det, depth, k, (1.0, 1.0))
    builder.add(frame, signs=[det])
    return obs


def test_sides_hidden_by_a_pillar_are_flagged_and_not_averaged_in() -> None:
    builder = SceneBuilder(FusionConfig())
    hidden = [_observe(builder, pose, i) for i, pose in enumerate(HIDDEN_POSES)]
    for obs in hidden:
        assert obs.hidden[0] and not obs.hidden[1] and not obs.hidden[3]  # right hidden; left and top seen
        assert obs.size[0] < 1.0  # the mask stops at the pillar
    clear = _observe(builder, CLEAR_POSE, len(HIDDEN_POSES))
    assert clear.hidden == (False, False, False, False) and clear.size[0] == pytest.approx(1.2, abs=0.04)
    (sign,) = builder.build().signs
    # The mean of the four masks' widths is about 1.0 m; the right edge comes from the clear view.
    assert sign.size_m == pytest.approx((1.2, 0.6), abs=0.04)
    assert np.linalg.norm(sign.position - BOARD.center) < 0.03


def test_a_board_never_seen_whole_keeps_its_largest_visible_extent() -> None:
    builder = SceneBuilder(FusionConfig())
    widths = [float(_observe(builder, pose, i).size[0]) for i, pose in enumerate(HIDDEN_POSES)]
    (sign,) = builder.build().signs
    assert sign.size_m[0] >= max(widths) - 0.03 > float(np.mean(widths))


def test_fused_extent_averages_each_side_over_the_views_that_saw_it() -> None:
    normal = np.array([-1.0, 0.0, 0.0])  # sign y axis (reader's left) is world +y here
    center = np.array([5.0, 0.0, 2.0])

    def extent(right: float, left: float, hidden: tuple[bool, bool, bool, bool]) -> SignExtent:
        return SignExtent(right=np.array([5.0, right, 2.0]), left=np.array([5.0, left, 2.0]), bottom=1.7, top=2.3, hidden=hidden)

    got = fused_extent(center, normal, [
        extent(-0.3, 0.62, (True, False, False, False)),
        extent(-0.5, 0.58, (True, False, False, False)),
        extent(-0.6, 0.6, (False, False, False, False)),
    ])
    assert got is not None
    np.testing.assert_allclose(got[1], [1.2, 0.6])  # right from the one clear view, left the mean of three
    np.testing.assert_allclose(got[0], [5.0, 0.0, 2.0], atol=1e-12)
    # No view saw the right side: the outermost hidden one bounds it.
    got = fused_extent(center, normal, [extent(-0.3, 0.6, (True,) + (False,) * 3), extent(-0.5, 0.6, (True,) + (False,) * 3)])
    assert got is not None and got[1][0] == pytest.approx(1.1)
    assert fused_extent(center, normal, []) is None


def test_views_with_a_hidden_side_get_the_whole_boards_box() -> None:
    # Parsing fits the board onto a view's box: the box of a view the pillar cut must reach
    # the board's hidden edge, where the board would be seen without the pillar.
    builder = SceneBuilder(FusionConfig())
    for i, pose in enumerate(HIDDEN_POSES + [CLEAR_POSE]):
        _observe(builder, pose, i)
    (sign,) = builder.build().signs
    for view in sign.views:
        frame, ids = _frame((HIDDEN_POSES + [CLEAR_POSE])[view.frame_index], view.frame_index)  # no pillar
        (whole,) = _detections(ids, 10)
        np.testing.assert_allclose(view.box_xyxy, whole.box_xyxy, atol=4.0)  # pixels, at 3 to 5 m
    cut = _detections(_frame(HIDDEN_POSES[0], 0, boxes=(PILLAR,))[1], 10)[0].box_xyxy
    first = next(v for v in sign.views if v.frame_index == 0)
    assert first.box_xyxy[0] == cut[0] and first.box_xyxy[2] > cut[2] + 20  # left edge the detector's, right edge moved out
