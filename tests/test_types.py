from __future__ import annotations

import numpy as np
import pytest

from signscene.errors import DataError
from signscene.types import Failure, Frame, Intrinsics

K = Intrinsics(fx=50.0, fy=50.0, cx=31.5, cy=23.5, width=64, height=48)


def _frame(**overrides: object) -> Frame:
    kwargs: dict[str, object] = dict(
        index=0, timestamp=0.0, rgb=np.zeros((48, 64, 3), np.uint8), intrinsics=K, world_from_camera=np.eye(4)
    )
    kwargs.update(overrides)
    return Frame(**kwargs)  # type: ignore[arg-type]


def test_intrinsics_matrix_round_trip() -> None:
    assert Intrinsics.from_matrix(K.matrix, width=64, height=48) == K


@pytest.mark.parametrize(
    "kwargs",
    [dict(fx=0.0), dict(fy=-1.0), dict(cx=float("nan")), dict(width=0)],
)
def test_intrinsics_rejects_bad_values(kwargs: dict[str, float]) -> None:
    base = dict(fx=50.0, fy=50.0, cx=31.5, cy=23.5, width=64, height=48)
    base.update(kwargs)
    with pytest.raises(DataError):
        Intrinsics(**base)  # type: ignore[arg-type]


def test_frame_depth_intrinsics_scaled() -> None:
    f = _frame(depth=np.ones((24, 32), np.float32))
    assert f.depth_intrinsics.width == 32 and f.depth_intrinsics.fx == 25.0


@pytest.mark.parametrize(
    "overrides, field",
    [
        (dict(rgb=np.zeros((48, 64), np.uint8)), "rgb"),
        (dict(rgb=np.zeros((48, 64, 3), np.float32)), "rgb"),
        (dict(rgb=np.zeros((40, 64, 3), np.uint8)), "intrinsics"),
        (dict(world_from_camera=np.full((4, 4), np.nan)), "world_from_camera"),
        (dict(world_from_camera=np.diag([1.0, 1.0, -1.0, 1.0])), "world_from_camera"),
        (dict(world_from_camera=np.eye(3)), "world_from_camera"),
        (dict(depth=np.ones((24, 32), np.float64)), "depth"),
        (dict(depth=np.ones((24, 32), np.float32), confidence=np.ones((10, 10), np.uint8)), "confidence"),
        (dict(timestamp=float("inf")), "timestamp"),
    ],
)
def test_frame_validation_names_field(overrides: dict[str, object], field: str) -> None:
    with pytest.raises(DataError) as info:
        _frame(**overrides)
    assert info.value.field == field


def test_detection_validation() -> None:
    from signscene.types import Detection

    d = Detection(label="sign", box_xyxy=(1.0, 2.0, 3.0, 4.0), score=0.5, backend="test")
    assert d.mask is None and d.text == ""
    for kwargs in (dict(box_xyxy=(3.0, 0.0, 1.0, 2.0)), dict(score=1.5), dict(mask=np.zeros((2, 2), np.uint8))):
        base = dict(label="sign", box_xyxy=(1.0, 2.0, 3.0, 4.0), score=0.5, backend="test")
        base.update(kwargs)
        with pytest.raises(DataError):
            Detection(**base)  # type: ignore[arg-type]


def test_failure_json_keeps_the_key_order_and_drops_a_missing_frame() -> None:
    import json

    read = Failure(stage="read", frame=5, message="cannot decode image")
    assert json.dumps(read.to_json_dict()) == '{"stage": "read", "frame": 5, "message": "cannot decode image"}'
    goal = Failure(stage="match", frame=None, message="not on any sign")
    assert json.dumps(goal.to_json_dict()) == '{"stage": "match", "message": "not on any sign"}'
    with pytest.raises(AttributeError):
        read.stage = "signs"  # type: ignore[misc]
