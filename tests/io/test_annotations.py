from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from signscene.errors import DataError
from signscene.io.annotations import AnnotationWriter, QueryTruth, read_annotations


def test_annotations_round_trip(tmp_path: Path) -> None:
    w = AnnotationWriter(tmp_path)
    ids = np.zeros((6, 8), np.int32)
    ids[2:4, 3:6] = 1001
    w.write_mask(7, ids)
    w.write_instances(
        env_type="mall_a",
        instances={1001: {"kind": "sign", "object_id": 1}, 3: {"kind": "path", "object_id": 0}},
        world={"signs": [{"id": 1}]},
        queries=[QueryTruth(destination="Cinema", answer="C", sign_id=1, instruction="left", branch_id=2)],
    )
    a = read_annotations(tmp_path)
    assert a.env_type == "mall_a" and a.ids_of_kind("sign") == [1001]
    assert a.queries == (QueryTruth(destination="Cinema", answer="C", sign_id=1, instruction="left", branch_id=2),)
    np.testing.assert_array_equal(a.mask(7), ids)


def test_missing_annotations_say_so(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="no simulator annotations"):
        read_annotations(tmp_path)


def test_malformed_annotations(tmp_path: Path) -> None:
    (tmp_path / "annotations").mkdir()
    (tmp_path / "annotations" / "instances.json").write_text('{"version": 1, "instances": 3}')
    with pytest.raises(DataError, match="malformed"):
        read_annotations(tmp_path)
