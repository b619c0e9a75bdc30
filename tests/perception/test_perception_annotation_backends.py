from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from signscene.errors import DataError
from signscene.io.annotations import AnnotationWriter
from signscene.perception import create
from signscene.types import Frame, Intrinsics

FRAME_ID = 7


def frame(index: int = FRAME_ID, width: int = 8, height: int = 6) -> Frame:
    k = Intrinsics(fx=5, fy=5, cx=(width - 1) / 2, cy=(height - 1) / 2, width=width, height=height)
    return Frame(index=index, timestamp=0.0, rgb=np.zeros((height, width, 3), np.uint8), intrinsics=k,
                 world_from_camera=np.eye(4))


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    ids = np.zeros((6, 8), np.int32)
    ids[0:2, 1:4] = 1001  # sign board, object 4
    ids[3:5, 0:2] = 2001  # "structure" whose class comes from the world
    ids[3:6, 6:8] = 2002  # kind is the class itself
    ids[5, 0:6] = 3  # path
    ids[2, 4:8] = 4  # another path instance
    writer = AnnotationWriter(tmp_path)
    writer.write_mask(FRAME_ID, ids)
    writer.write_instances(
        env_type="mall_a",
        instances={
            1001: {"kind": "sign", "object_id": 4},
            2001: {"kind": "structure", "object_id": 0},
            2002: {"kind": "lift", "object_id": 1},
            3: {"kind": "path", "object_id": 0},
            4: {"kind": "path", "object_id": 1},
            9: {"kind": "wall", "object_id": 0},
        },
        world={
            "signs": [{"id": 4, "rows": [{"location": "Cinema", "instruction": "left"},
                                         {"location": "Food Court", "instruction": "up-escalator"}]}],
            "structures": [{"id": 0, "structure_class": "escalator"}, {"id": 1, "structure_class": "lift"}],
        },
        queries=[],
    )
    return tmp_path


def test_signs(scenario: Path) -> None:
    (sign,) = create("signs", "annotations", scenario_dir=scenario).detect_signs(frame())
    assert sign.label == "sign" and sign.backend == "annotations" and sign.score == 1.0
    assert sign.box_xyxy == (1.0, 0.0, 4.0, 2.0)
    assert sign.mask is not None and sign.mask.sum() == 6 and sign.mask.shape == (6, 8)
    assert sign.text == "Cinema\nFood Court"


def test_structures(scenario: Path) -> None:
    found = create("structures", "annotations", scenario_dir=scenario).detect_structures(frame())
    assert sorted((d.label, d.box_xyxy) for d in found) == [("escalator", (0.0, 3.0, 2.0, 5.0)), ("lift", (6.0, 3.0, 8.0, 6.0))]
    assert all(d.backend == "annotations" for d in found)


def test_paths(scenario: Path) -> None:
    mask = create("paths", "annotations", scenario_dir=scenario).segment_paths(frame())
    assert mask.dtype == np.bool_ and mask.shape == (6, 8)
    assert mask.sum() == 10 and mask[5, :6].all() and mask[2, 4:].all()


def test_missing_frame_mask(scenario: Path) -> None:
    with pytest.raises(DataError, match="file not found"):
        create("signs", "annotations", scenario_dir=scenario).detect_signs(frame(index=8))


def test_mask_resolution_mismatch(scenario: Path) -> None:
    with pytest.raises(DataError, match="must be at the RGB resolution"):
        create("paths", "annotations", scenario_dir=scenario).segment_paths(frame(width=16, height=12))


def test_unknown_structure_class(scenario: Path) -> None:
    writer = AnnotationWriter(scenario)
    ids = np.zeros((6, 8), np.int32)
    ids[0, 0] = 5
    writer.write_mask(FRAME_ID, ids)
    writer.write_instances(env_type="x", instances={5: {"kind": "structure", "object_id": 9}}, world={}, queries=[])
    with pytest.raises(DataError, match="expected one of escalator, stairs, lift, travelator"):
        create("structures", "annotations", scenario_dir=scenario).detect_structures(frame())


@pytest.mark.parametrize(
    ("face_towards_camera", "angle_deg", "detected"),
    [(True, 0.0, True), (True, 75.0, True), (True, 85.0, False), (False, 0.0, False)],
)
def test_signs_seen_from_behind_or_edge_on_are_not_detected(
    tmp_path: Path, face_towards_camera: bool, angle_deg: float, detected: bool
) -> None:
    # The camera sits at the world origin. The board is 3 m along +x; its outward face normal
    # (-x of the sign frame) points back at the camera, turned by angle_deg about z.
    ids = np.zeros((6, 8), np.int32)
    ids[0:2, 1:4] = 1001
    a = np.deg2rad(angle_deg)
    outward = np.array([-np.cos(a), np.sin(a), 0.0]) * (1.0 if face_towards_camera else -1.0)
    x_axis = -outward
    world_from_sign = np.eye(4)
    world_from_sign[:3, 0] = x_axis
    world_from_sign[:3, 1] = np.cross([0.0, 0.0, 1.0], x_axis)
    world_from_sign[:3, 3] = [3.0, 0.0, 0.0]
    writer = AnnotationWriter(tmp_path)
    writer.write_mask(FRAME_ID, ids)
    writer.write_instances(
        env_type="mall_a",
        instances={1001: {"kind": "sign", "object_id": 4}},
        world={"signs": [{"id": 4, "rows": [{"location": "Cinema", "instruction": "left"}],
                          "world_from_sign": world_from_sign.tolist()}]},
        queries=[],
    )
    found = create("signs", "annotations", scenario_dir=tmp_path).detect_signs(frame())
    assert len(found) == int(detected)
